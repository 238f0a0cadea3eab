"""Reopening a streamed workspace run (issue 13 follow-up): ``open_workspace_run`` and
``cablerobot view --workspace DIR``.

References: the result :func:`compute_workspace` (``out_dir``) returned (every field equal,
NaN equal to NaN); the in-memory run; for the viewer, the positions feasible at every
orientation taken directly from the full arrays (every ``count // MAX_POINTS``-th, as the
viewer drew ``workspace.npz`` before).
"""

from __future__ import annotations

import dataclasses
import json
import re
import shutil
import tracemalloc

import numpy as np
import pytest

import cablerobot
from cablerobot import load_robot
from cablerobot.analysis import WorkspaceGrid, compute_workspace, open_workspace_run
from cablerobot.analysis.chunk_store import RESULT
from cablerobot.analysis.workspace_run import run_workspace
from cablerobot.cli.main import main
from cablerobot.errors import ScenarioError

CHUNK = 11


@pytest.fixture(scope="module")
def copa():
    robot = load_robot("copacabana")
    grid = WorkspaceGrid.from_bounds(robot, [(-0.4, 1.6, 5), (-0.5, 0.5, 3), (0.4, 2.2, 3)],
                                     [[0.0, 0.0, 0.0], [0.15, 0.0, -0.2]])
    return robot, grid


def _assert_same(a, b) -> None:
    """Every field of two WorkspaceResults equal (arrays: shape, dtype, values with NaN = NaN)."""
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "grid":
            assert len(x.axes) == len(y.axes)
            assert all(np.array_equal(p, q) for p, q in zip(x.axes, y.axes, strict=True))
            assert np.array_equal(x.orientations, y.orientations)
            assert x.orientations.shape == y.orientations.shape and x.axis_names == y.axis_names
        elif isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            assert isinstance(x, np.ndarray) and isinstance(y, np.ndarray), f.name
            assert x.shape == y.shape and x.dtype == y.dtype, f.name
            assert np.array_equal(x, y, equal_nan=True), f.name
        else:
            assert x == y, f.name


def test_reopen_equals_streamed_result_feasible(copa, tmp_path) -> None:
    robot, grid = copa
    res = compute_workspace(robot, grid, [0.0, 0.5, 1.0], chunk=CHUNK, payload_mass=1.5,
                            payload_cog=[0.0, 0.0, -0.05], verify=True, out_dir=tmp_path / "run",
                            num_workers=1)
    assert res.feasible.any() and not res.feasible.all()
    for path in (tmp_path, tmp_path / "run"):  # the CLI's --out folder or the run folder
        back = open_workspace_run(path)
        _assert_same(res, back)
        assert isinstance(back.feasible, np.memmap) and not back.feasible.flags.writeable
        assert back.oracle_disagreements == res.oracle_disagreements == 0
    mem = compute_workspace(robot, grid, [0.0, 0.5, 1.0], chunk=CHUNK, payload_mass=1.5,
                            payload_cog=[0.0, 0.0, -0.05], verify=True, scheduler="sync")
    for name in ("valid", "feasible", "margin", "forces", "oracle_margin"):
        assert np.array_equal(getattr(mem, name), getattr(back, name), equal_nan=True), name


def test_reopen_equals_streamed_result_wrench_set_interference(copa, tmp_path) -> None:
    robot, grid = copa
    verts = np.array([[8.0, 0, 0, 0, 0, 0], [-8.0, 0, 0, 0, 0, 0], [0, 8.0, 0, 0, 0, 0.5]])
    res = compute_workspace(robot, grid, 0.4, chunk=CHUNK, kind="wrench-set", wrench_set=verts,
                            interference=0.002, keep_forces=False, out_dir=tmp_path, num_workers=1)
    back = open_workspace_run(tmp_path)
    _assert_same(res, back)
    assert back.kind == "wrench-set" and np.array_equal(back.wrench_set, verts)
    assert back.forces is None and back.info["interference_clearance"] == 0.002
    assert back.set_feasible.any() and back.interference_free is not None
    assert np.isfinite(back.capacity_margin[back.valid]).all()


def test_incomplete_run_is_refused_with_the_missing_count(copa, tmp_path) -> None:
    robot, grid = copa
    n = -(-grid.size // CHUNK)
    with pytest.raises(KeyboardInterrupt):
        run_workspace(robot, grid, 0.5, tmp_path, chunk=CHUNK, stop_after=2, num_workers=1)
    with pytest.raises(ScenarioError, match=rf"{n - 2} of {n} chunks missing.*--resume") as exc:
        open_workspace_run(tmp_path)
    assert "\n" not in str(exc.value)
    res = run_workspace(robot, grid, 0.5, tmp_path, chunk=CHUNK, resume=True, num_workers=1)
    assert res.info["chunks_reused"] == 2
    _assert_same(res, open_workspace_run(tmp_path))


def test_older_folder_and_unassembled_arrays_are_refused_then_resume_repairs(copa, tmp_path) -> None:
    robot, grid = copa
    res = run_workspace(robot, grid, [0.3, 0.7], tmp_path, chunk=CHUNK, num_workers=1)
    data = json.loads((tmp_path / RESULT).read_text())
    assert data["robot"]["name"] == robot.name and data["grid"]["axis_names"] == ["x", "y", "z"]
    (tmp_path / RESULT).unlink()  # as written by the version before result.json
    with pytest.raises(ScenarioError, match=r"older version.*--resume.*reuses every chunk"):
        open_workspace_run(tmp_path)
    again = run_workspace(robot, grid, [0.3, 0.7], tmp_path, chunk=CHUNK, resume=True, num_workers=1)
    assert again.info["chunks_computed"] == 0  # the old folder resumes: same run key
    _assert_same(again, open_workspace_run(tmp_path))
    for name in ("margin", "forces"):
        assert np.array_equal(getattr(res, name), getattr(again, name), equal_nan=True)
    (tmp_path / "arrays" / "margin.npy").unlink()
    with pytest.raises(ScenarioError, match=r"margin\.npy.*not assembled.*--resume"):
        open_workspace_run(tmp_path)
    # starting over removes the old result.json with the old run
    with pytest.raises(KeyboardInterrupt):
        run_workspace(robot, grid, 0.5, tmp_path, chunk=CHUNK, force=True, stop_after=1, num_workers=1)
    assert not (tmp_path / RESULT).exists()
    with pytest.raises(ScenarioError, match="chunks missing"):
        open_workspace_run(tmp_path)


def test_not_a_run_folder(tmp_path) -> None:
    with pytest.raises(ScenarioError, match="no such folder"):
        open_workspace_run(tmp_path / "nothing")
    with pytest.raises(ScenarioError, match="not a workspace run folder"):
        open_workspace_run(tmp_path)
    assert cablerobot.open_workspace_run is open_workspace_run


# --------------------------------------------------------------------------- viewer


def _reference_points(res, max_points: int) -> tuple[list[np.ndarray], list[np.ndarray], list[int]]:
    """Positions feasible at every orientation from the full arrays (the viewer's former way)."""
    E, O = res.feasible.shape[:2]
    feas = np.asarray(res.feasible).reshape(E, O, -1)
    marg = np.asarray(res.margin, dtype=float).reshape(E, O, -1)
    mesh = np.stack(np.meshgrid(*res.grid.axes, indexing="ij"), axis=-1).reshape(-1, len(res.grid.axes))
    if mesh.shape[1] == 2:
        mesh = np.column_stack([mesh, np.zeros(len(mesh))])
    pts, mg, counts = [], [], []
    for e in range(E):
        ok = feas[e].all(axis=0)
        m = np.min(np.where(feas[e], marg[e], np.inf), axis=0)
        step = max(1, int(ok.sum()) // max_points)
        pts.append(mesh[ok][::step])
        mg.append(m[ok][::step])
        counts.append(int(ok.sum()))
    return pts, mg, counts


def test_view_loader_blocks_and_subsampling_match_the_full_arrays(copa, tmp_path, monkeypatch) -> None:
    import cablerobot.viz.workspace as vw

    robot, grid = copa
    res = run_workspace(robot, grid, [0.0, 1.0], tmp_path, chunk=CHUNK, num_workers=1)
    assert np.asarray(res.total_orientation_feasible).sum(axis=(1, 2, 3)).min() >= 4
    for max_points, block in ((2, 3), (1, 1), (2, 4), (20_000, 1 << 20)):  # steps 2 and 5, blocks across
        monkeypatch.setattr(vw, "MAX_POINTS", max_points)
        monkeypatch.setattr(vw, "BLOCK_POSITIONS", block)
        ws = vw.load_workspace(tmp_path, robot)
        pts, mg, counts = _reference_points(res, max_points)
        assert ws.counts == counts and ws.total == grid.size // grid.shape[0]
        for e in range(2):
            assert np.array_equal(ws.points[e], pts[e]) and np.array_equal(ws.margin[e], mg[e])
        full = _reference_points(res, 1 << 30)[1]  # every feasible position: the colour scale's top
        assert ws.margin_max == max(float(np.max(m)) for m in full if m.size)
        traces = vw.workspace_traces(ws)
        assert [t["meta"]["points"] for t in traces] == counts
        assert [len(t["x"]) for t in traces] == [len(p) for p in pts]


def test_view_loader_reads_no_grid_sized_float_array(tmp_path, monkeypatch) -> None:
    import cablerobot.viz.workspace as vw

    robot = load_robot("pointmass4")
    grid = WorkspaceGrid.from_bounds(robot, [(-1.0, 1.0, 40), (-0.6, 1.2, 40), (0.2, 2.2, 40)])
    res = run_workspace(robot, grid, [0.2, 0.8], tmp_path, chunk=8000, keep_forces=False, fsync=False)
    assert res.feasible.sum() > 10_000
    monkeypatch.setattr(vw, "MAX_POINTS", 200)
    monkeypatch.setattr(vw, "BLOCK_POSITIONS", 4096)
    tracemalloc.start()
    try:
        ws = vw.load_workspace(tmp_path, robot)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    grid_float64 = 8 * grid.size  # one float per position: what a full mesh or margin copy would take
    assert peak < grid_float64 / 2, peak
    pts, _, counts = _reference_points(res, 200)
    assert ws.counts == counts and all(np.array_equal(a, b) for a, b in zip(ws.points, pts, strict=True))


def _page_data(html) -> list[dict]:
    """The figure's data as written into the page (the JSON passed to Plotly.newPlot)."""
    text = html.read_text("utf-8")
    start = text.index("[", text.index("Plotly.newPlot("))
    return json.JSONDecoder().raw_decode(text[start:])[0]


def _cli_workspace(robot: str, out, capsys) -> None:
    code = main(["workspace", robot, "--grid", "-1", "1", "5", "-0.6", "1.2", "4", "0.2", "2.2", "4",
                 "--eta", "0.2", "0.8", "--no-figures", "--no-progress", "--no-mesh", "--workers", "1",
                 "--out", str(out)])
    _, err = capsys.readouterr()
    assert code == 0, err


def test_cli_view_opens_a_large_run_folder(tmp_path, capsys, monkeypatch) -> None:
    pytest.importorskip("plotly")
    import cablerobot.cli.workspace as cw

    _cli_workspace("pointmass4", tmp_path / "small", capsys)  # writes workspace.npz
    monkeypatch.setattr(cw, "EXPORT_MAX_POSES", 10)  # as a grid over 10^6 poses: no workspace.npz
    _cli_workspace("pointmass4", tmp_path / "big", capsys)
    assert (tmp_path / "small" / "workspace.npz").is_file()
    assert not (tmp_path / "big" / "workspace.npz").exists()
    pages = {}
    for name, arg in {"npz": tmp_path / "small" / "workspace.npz", "dir": tmp_path / "big",
                      "run": tmp_path / "big" / "run", "smalldir": tmp_path / "small"}.items():
        html = tmp_path / f"{name}.html"
        code = main(["view", "pointmass4", "--workspace", str(arg), "--out", str(html)])
        _, err = capsys.readouterr()
        assert code == 0, err
        pages[name] = [t for t in _page_data(html) if (t.get("meta") or {}).get("kind") == "workspace"]
    ref = open_workspace_run(tmp_path / "big")
    feasible = np.asarray(ref.total_orientation_feasible).reshape(2, -1)
    for name, traces in pages.items():
        assert [t["meta"]["eta"] for t in traces] == [0.2, 0.8], name
        assert [t["meta"]["points"] for t in traces] == [int(f.sum()) for f in feasible], name
        for a, b in zip(traces, pages["npz"], strict=True):  # the same points from npz and run folder
            assert (a["x"], a["y"], a["z"], a["marker"]["color"]) == (b["x"], b["y"], b["z"],
                                                                      b["marker"]["color"]), name


def test_cli_view_workspace_errors(tmp_path, capsys) -> None:
    pytest.importorskip("plotly")
    robot = load_robot("pointmass4")
    grid = WorkspaceGrid.from_bounds(robot, [(-1.0, 1.0, 4), (-0.6, 1.2, 3), (0.2, 2.2, 3)])
    with pytest.raises(KeyboardInterrupt):
        run_workspace(robot, grid, 0.5, tmp_path / "run", chunk=5, stop_after=1, num_workers=1)
    cases = {tmp_path: "chunks missing.*--resume", tmp_path / "none": "no such file or folder",
             tmp_path / "run" / "chunks": "without workspace.npz"}
    for arg, msg in cases.items():
        code = main(["view", "pointmass4", "--workspace", str(arg), "--out", str(tmp_path / "v.html")])
        _, err = capsys.readouterr()
        assert code != 0 and len(err.strip().splitlines()) == 1, err
        assert "--workspace" in err and re.search(msg, err), err
    shutil.rmtree(tmp_path / "run")


def test_cli_and_engine_agree_on_the_run_folder_name():
    from cablerobot.analysis import workspace_run
    from cablerobot.cli import workspace as cli_workspace

    assert cli_workspace.RUN_SUBDIR == workspace_run.RUN_SUBDIR
