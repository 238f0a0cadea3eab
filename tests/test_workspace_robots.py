"""The workspace on any robot: default grids from the frame box for every motion pattern, results per
orientation and for the total orientation workspace, robots without redundancy, compact chunked results
with an up-front estimate and a memory budget, 1-based cable numbering."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from tests.community_data import WIREX_DIR as WIREX

import cablerobot as cr
from cablerobot.analysis import WorkspaceGrid, compute_workspace, evaluate_poses
from cablerobot.analysis.workspace import (
    DEFAULT_MAX_MEMORY,
    estimate_workspace,
    result_bytes_per_pose,
)
from cablerobot.analysis.workspace_grid import DEFAULT_GRID_POINTS, default_bounds, suspended_frame
from cablerobot.cli.main import main
from cablerobot.errors import ScenarioError
from cablerobot.model.plausibility import frame_box

ROOT = Path(__file__).resolve().parents[1]


def _planar_point_mass() -> cr.Robot:
    """planar4 as a "2T" robot: a point mass in the x-y plane, pose [x, y]."""
    r = cr.load_robot("planar4")
    return r.replace(motion_pattern="2T", platform_anchors=np.zeros((r.m, 3)))


def _suspended() -> cr.Robot:
    """pointmass4 with every frame anchor lifted to 2.5 m: a suspended robot, flat frame box."""
    r = cr.load_robot("pointmass4")
    a = np.array(r.frame_anchors)
    a[:, 2] = 2.5
    return r.replace(frame_anchors=a, name="suspended")


ROBOTS = {
    "copacabana": lambda: cr.load_robot("copacabana"),
    "planar4": lambda: cr.load_robot("planar4"),
    "pointmass4": lambda: cr.load_robot("pointmass4"),
    "planar_point_mass_2T": _planar_point_mass,
    "suspended": _suspended,
}


def _run(capsys, *argv):
    rc = main(["workspace", *argv, "--no-progress"])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return rc, out, err


# ---- default grid -----------------------------------------------------------------------------------
@pytest.mark.parametrize("key", list(ROBOTS))
def test_default_grid_spans_the_frame_box_cell_centred(key):
    robot = ROBOTS[key]()
    bounds = default_bounds(robot)
    k = sum(1 for i in robot.pose_indices if i < 3)
    assert len(bounds) == k
    lo, hi = frame_box(robot)
    if suspended_frame(robot):  # the platform hangs below the anchors: z reaches down by the width
        lo = lo.copy()
        lo[2] = hi[2] - min(hi[0] - lo[0], hi[1] - lo[1])
    total = 1
    for j, (a, b, count) in enumerate(bounds):
        d = (hi[j] - lo[j]) / count  # cell-centred: half a cell from each face, no point on an anchor face
        assert a == pytest.approx(lo[j] + d / 2) and b == pytest.approx(hi[j] - d / 2)
        assert 3 <= count <= 60
        total *= count
    assert 0.5 * DEFAULT_GRID_POINTS[k] <= total <= 1.5 * DEFAULT_GRID_POINTS[k]  # modest: a quick run
    grid = WorkspaceGrid.default(robot)
    assert grid.size == total and grid.poses().shape[-1] == robot.pose_size
    res = compute_workspace(robot, grid, [0.5], scheduler="sync")
    assert 0 < res.feasible.sum() < res.feasible.size  # the default grid finds the workspace and its border


def test_suspended_robot_grid_reaches_below_the_anchors():
    robot = _suspended()
    assert suspended_frame(robot) and not suspended_frame(cr.load_robot("pointmass4"))
    z_lo, z_hi, _ = default_bounds(robot)[2]
    assert z_hi < 2.5 and z_lo < 2.5 - 2.0  # pointmass4's frame is 2.25 m deep in y


@pytest.mark.parametrize("key", ["pointmass4", "planar_point_mass_2T"])
def test_cli_default_grid_for_any_robot(tmp_path, capsys, key):
    robot = ROBOTS[key]()
    if key == "pointmass4":
        source = "pointmass4"
    else:
        from cablerobot.model.io import save_robot

        source = str(tmp_path / "pm2.toml")
        save_robot(robot, source)
    out = tmp_path / "w"
    rc, text, err = _run(capsys, source, "--eta", "0.5", "--out", str(out))
    assert rc == 0, err
    assert "default grid from the frame box" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["grid"]["shape"][1:] == [c for _, _, c in default_bounds(robot)]
    assert (out / "slices_eta0.50.png").stat().st_size > 10_000


@pytest.mark.parametrize("name", ["CoGiRo", "2DIPAnema2"])
def test_wirex_robots_default_workspace(tmp_path, capsys, name):
    path = WIREX / f"{name}.wcrfx"
    rc, text, err = _run(capsys, str(path), "--eta", "0.5", "--no-figures", "--out", str(tmp_path / "w"))
    assert rc == 0, err
    summary = json.loads((tmp_path / "w" / "summary.json").read_text())
    assert summary["per_eta"][0]["feasible_points"] > 0, text


# ---- orientations: per orientation and total --------------------------------------------------------
def test_per_orientation_and_total_orientation_workspace(tmp_path):
    from cablerobot.studies.workspace import (
        format_workspace_table,
        save_workspace_results,
        summarize_workspace,
    )
    from cablerobot.studies.workspace_plots import save_workspace_figures

    robot = cr.load_robot("copacabana")
    bounds = [(-1.2, 1.2, 7), (-0.9, 0.9, 5), (0.3, 2.5, 6)]
    ori = [[0.0, 0.0, 0.0], [0.0, 0.0, np.radians(25.0)]]
    res = compute_workspace(robot, WorkspaceGrid.from_bounds(robot, bounds, ori), [0.5], chunk=31)
    singles = [compute_workspace(robot, WorkspaceGrid.from_bounds(robot, bounds, [o]), [0.5]) for o in ori]
    for o, single in enumerate(singles):  # each orientation alone gives the same positions
        np.testing.assert_array_equal(res.feasible[0, o], single.feasible[0, 0])
    both = singles[0].feasible[0, 0] & singles[1].feasible[0, 0]
    np.testing.assert_array_equal(res.total_orientation_feasible[0], both)
    n0, n1, nt = (int(v.sum()) for v in (singles[0].feasible, singles[1].feasible, both))
    assert nt < n0 and nt <= n1  # the rotation loses positions: the total is smaller than either

    s = summarize_workspace(res)["per_eta"][0]
    cell = res.grid.cell_measure[0]
    assert [p["feasible_positions"] for p in s["per_orientation"]] == [n0, n1]
    assert s["per_orientation"][1]["feasible_volume"] == pytest.approx(n1 * cell)
    assert s["total_orientation"]["feasible_positions"] == nt
    assert s["total_orientation_volume"] == pytest.approx(nt * cell)
    assert "gamma = 0, 0, 25 deg" in s["per_orientation"][1]["label"]
    table = format_workspace_table(summarize_workspace(res))
    assert "total orientation workspace (feasible at all 2 orientations)" in table
    assert "orientation 1 (alpha, beta, gamma = 0, 0, 0 deg)" in table and f"{n0}/" in table

    save_workspace_results(res, tmp_path)
    data = np.load(tmp_path / "workspace.npz")
    np.testing.assert_array_equal(data["total_orientation_feasible"][0], both)
    assert data["feasible"].shape == (1, 2, 7, 5, 6)
    files = save_workspace_figures(res, tmp_path)
    assert {f.name for f in files} == {"slices_eta0.50.png", "orientations_eta0.50.png"}


def test_total_orientation_figure_names_itself():
    from cablerobot.studies.workspace_plots import plot_orientation_feasibility, plot_workspace_slices

    robot = cr.load_robot("planar4")
    grid = WorkspaceGrid.from_bounds(robot, [(-0.8, 0.8, 9), (-0.8, 0.8, 9)], [[0.0], [0.4]])
    res = compute_workspace(robot, grid, [0.5], scheduler="sync")
    title = plot_workspace_slices(res)._suptitle.get_text()
    assert "total orientation workspace (feasible at all 2 orientations)" in title
    assert f"{int(res.total_orientation_feasible.sum())} feasible positions" in title
    one = plot_workspace_slices(res, orientation=1)._suptitle.get_text()
    assert "orientation 2 (phi = 22.9 deg)" in one and f"{int(res.feasible[0, 1].sum())} feasible" in one
    fig = plot_orientation_feasibility(res)
    assert len(fig.axes) == 3 + 1  # two orientations and the total, plus the colour bar


# ---- robots without redundancy ----------------------------------------------------------------------
def test_robot_without_redundancy_unique_distribution_and_one_eta():
    robot = cr.load_robot("pointmass4").select_cables([0, 1, 2])  # m = n = 3
    grid = WorkspaceGrid.default(robot)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = compute_workspace(robot, grid, [0.0, 0.5, 1.0], scheduler="sync")
    msgs = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
    assert len(msgs) == 1 and "no redundancy" in msgs[0] and "eta has no effect" in msgs[0]
    assert res.etas.tolist() == [0.0] and not res.eta_has_effect
    # independent: the square system A^T f = w_c, feasible iff inside the limits
    poses = grid.poses().reshape(-1, 3)
    AT = cr.structure_matrix(robot, poses)
    f = np.linalg.solve(AT, cr.gravity_wrench(robot, poses)[..., None])[..., 0]
    inside = np.all((f >= robot.f_min - 1e-6) & (f <= robot.f_max + 1e-6), axis=-1)
    np.testing.assert_array_equal(res.feasible.reshape(-1), inside)
    assert 0 < inside.sum() < inside.size
    got = res.forces.reshape(-1, 3)[inside]
    np.testing.assert_allclose(got, f[inside], rtol=1e-5, atol=1e-3)  # float32 storage

    from cablerobot.studies.workspace import format_workspace_table, summarize_workspace

    s = summarize_workspace(res)
    assert s["eta_has_effect"] is False and "eta has no effect" in s["eta_note"]
    assert "any (m = n)" in format_workspace_table(s)


# ---- memory: compact results, chunks, estimate, budget ----------------------------------------------
def test_results_are_compact_and_chunking_changes_nothing():
    robot = cr.load_robot("copacabana")
    grid = WorkspaceGrid.from_bounds(robot, [(-1.0, 1.0, 5), (-0.5, 0.5, 3), (0.5, 2.5, 4)],
                                     [[0, 0, 0], [0.1, 0, 0]])
    a = compute_workspace(robot, grid, [0.2, 0.8], chunk=11, scheduler="sync")
    b = compute_workspace(robot, grid, [0.2, 0.8], chunk=4096)
    for name in ("valid", "feasible", "margin", "stiffness", "power", "forces"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert a.feasible.dtype == bool and a.margin.dtype == np.float32 and a.forces.dtype == np.float32
    kept = ("valid", "feasible", "margin", "stiffness", "power", "forces")
    nbytes = sum(getattr(a, n).nbytes for n in kept)
    assert nbytes == result_bytes_per_pose(robot, 2) * grid.size
    # the float64 chunk evaluation, rounded to float32, is what is kept
    ref = evaluate_poses(robot, grid.poses().reshape(-1, 6), [0.2, 0.8])
    np.testing.assert_array_equal(a.margin.reshape(2, -1), ref["margin"].astype(np.float32))
    np.testing.assert_array_equal(a.forces.reshape(2, -1, 8), ref["forces"].astype(np.float32))
    c = compute_workspace(robot, grid, [0.2, 0.8], keep_forces=False)
    assert c.forces is None and np.array_equal(c.feasible, a.feasible)
    assert sum(getattr(c, n).nbytes for n in ("valid", "feasible", "margin", "stiffness", "power")) == \
        result_bytes_per_pose(robot, 2, keep_forces=False) * grid.size


def test_flat_poses_equal_the_full_grid():
    robot = cr.load_robot("copacabana")
    grid = WorkspaceGrid.from_bounds(robot, [(-1, 1, 4), (0, 0, 1), (1, 2, 3)], [[0, 0, 0], [0.1, 0.2, 0.3]])
    full = grid.poses().reshape(-1, 6)
    for a, b in [(0, grid.size), (5, 17), (23, 24), (10, 10)]:
        np.testing.assert_array_equal(grid.flat_poses(a, b), full[a:b])
    idx = np.array([23, 0, 7, 7, 12])  # any flat indices (the estimate's probe), in any order
    np.testing.assert_array_equal(grid.poses_at(idx), full[idx])


def test_estimate_is_public_api():
    assert cr.estimate_workspace is estimate_workspace
    assert {"estimate_workspace", "WorkspaceEstimate"} <= set(cr.__all__)


def test_memory_budget_refuses_before_any_work():
    robot = cr.load_robot("copacabana")
    grid = WorkspaceGrid.from_bounds(robot, [(-1, 1, 20), (-1, 1, 20), (0.5, 2.5, 20)])
    need = result_bytes_per_pose(robot, 3) * grid.size
    with pytest.raises(ScenarioError, match="more than the budget"):
        compute_workspace(robot, grid, [0, 0.5, 1], max_memory=need - 1)
    est = estimate_workspace(robot, grid, [0, 0.5, 1], chunk=1000, workers=1, probe_poses=200)
    assert est.poses == 8000 and est.chunks == 8 and est.result_bytes == need
    assert est.seconds > 0 and est.working_bytes > 0 and est.peak_bytes > need
    assert "8,000 poses x 3 eta in 8 chunks" in est.describe()


def test_cli_estimate_and_memory_budget(tmp_path, capsys, monkeypatch):
    import cablerobot.cli.workspace as ws_cli

    grid = ["--grid", "-0.5", "0.5", "6", "-0.5", "0.5", "6", "0.5", "2", "6"]
    out = tmp_path / "w"
    rc, _, err = _run(capsys, *grid, "--max-memory", "1e-6", "--out", str(out))
    assert rc == 2 and err.count("\n") == 1 and "--max-memory" in err and "--force-large" in err
    assert not out.exists()  # refused before anything was written
    monkeypatch.setattr(ws_cli, "ESTIMATE_MIN_POSES", 100)
    rc, text, err = _run(capsys, *grid, "--max-memory", "1e-6", "--force-large", "--no-figures",
                         "--out", str(out))
    assert rc == 0, err
    assert text.startswith("estimate: 216 poses x 3 eta in 1 chunks of 4096") and "peak memory" in text
    assert DEFAULT_MAX_MEMORY == 2e9


def test_parquet_numbers_cables_from_1(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    from cablerobot.studies.workspace import save_workspace_results

    robot = cr.load_robot("planar4")
    grid = WorkspaceGrid.from_bounds(robot, [(-0.5, 0.5, 3), (-0.5, 0.5, 2)], [[0.0], [0.2]])
    res = compute_workspace(robot, grid, [0.5])
    save_workspace_results(res, tmp_path)
    table = pq.read_table(tmp_path / "workspace.parquet")
    assert {"f1", "f2", "f3", "f4", "orientation", "phi"} <= set(table.column_names)
    assert "f0" not in table.column_names
    assert table.num_rows == grid.size
    f4 = np.asarray(table.column("f4"))
    np.testing.assert_array_equal(f4, res.forces[0].reshape(-1, 4)[:, 3])
    assert sorted(set(table.column("orientation").to_pylist())) == [1, 2]
