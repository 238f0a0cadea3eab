"""Workspace kinds (issue 12 item 2): wrench sets with the capacity margin, wrench closure and the
interference condition; each against an independent reference (HiGHS LPs, a brute-force zonotope hull)."""

from __future__ import annotations

import json
from itertools import product
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog
from scipy.spatial import ConvexHull
from tests.community_data import COMMUNITY as DATA

import cablerobot as cr
from cablerobot.analysis import WorkspaceGrid, check_interference, compute_workspace, evaluate_poses
from cablerobot.analysis.workspace import _evaluate_range, _valid_mask, result_bytes_per_pose
from cablerobot.analysis.workspace_grid import default_bounds
from cablerobot.analysis.wrench_sets import (
    CLOSURE_TOL,
    WrenchSet,
    capacity_margin,
    set_feasible_from_margin,
    wrench_closure,
    wrench_set_feasible,
)
from cablerobot.cli.main import main
from cablerobot.errors import ScenarioError
from cablerobot.statics import force_distribution_exists, gravity_wrench

ROOT = Path(__file__).resolve().parents[1]
WIREX_IPANEMA = DATA / "wirex" / "IPAnema2.wcrfx"
CASPR_CAROCA = DATA / "caspr" / "CAROCA"
GRID = ["--grid", "-0.4", "0.4", "3", "-0.4", "0.4", "2", "0.6", "1.6", "2"]


def _robot(name: str) -> cr.Robot:
    if name == "wirex":
        return cr.load_robot(str(WIREX_IPANEMA))
    if name == "caspr":
        return cr.load_robot(str(CASPR_CAROCA))
    return cr.load_robot(name)


def _random_poses(robot: cr.Robot, count: int, seed: int, tilt: float = 0.25) -> np.ndarray:
    """Valid random poses inside the default grid's box (positions) with small rotations."""
    rng = np.random.default_rng(seed)
    b = np.array([(lo, hi) for lo, hi, _ in default_bounds(robot)])
    k = b.shape[0]
    poses = np.zeros((4 * count, robot.pose_size))
    poses[:, :k] = rng.uniform(b[:, 0], b[:, 1], (4 * count, k))
    if robot.pose_size > k:
        poses[:, k:] = rng.uniform(-tilt, tilt, (4 * count, robot.pose_size - k))
    return poses[_valid_mask(robot, poses)][:count]


# ---- wrench closure --------------------------------------------------------------------------------


def _closure_lp(AT: np.ndarray) -> float:
    """HiGHS: ``max t s.t. A^T f = 0, t <= f_i <= 1`` (positive spanning of the columns)."""
    n, m = AT.shape
    c = np.zeros(m + 1)
    c[-1] = -1.0
    A_ub = np.hstack([-np.eye(m), np.ones((m, 1))])  # t - f_i <= 0
    res = linprog(c, A_ub=A_ub, b_ub=np.zeros(m), A_eq=np.hstack([AT, np.zeros((n, 1))]), b_eq=np.zeros(n),
                  bounds=[(None, 1.0)] * m + [(None, None)], method="highs")
    assert res.status == 0, res.message
    return float(res.x[-1])


def _check_closure(AT: np.ndarray) -> None:
    closed, measure = wrench_closure(AT)
    n = AT.shape[-2]
    for b in range(AT.shape[0]):
        s = _closure_lp(AT[b])
        rank = np.linalg.matrix_rank(AT[b]) == n
        if rank:
            assert measure[b] == pytest.approx(max(s, 0.0), abs=1e-7)
        if abs(s - CLOSURE_TOL) > 1e-6:
            assert bool(closed[b]) == (rank and s > CLOSURE_TOL), (b, s, measure[b])


@pytest.mark.parametrize("name", ["copacabana", "wirex", "caspr", "planar4", "pointmass4"])
def test_wrench_closure_matches_positive_spanning_lp(name):
    robot = _robot(name)
    poses = _random_poses(robot, 25, seed=1)
    AT = cr.structure_matrix(robot, poses)
    _check_closure(AT)
    closed, _ = wrench_closure(AT)
    if name == "copacabana":  # both outcomes occur on this sample (the test can fail either way)
        assert closed.any() and not closed.all()


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 5), st.integers(0, 4), st.integers(0, 2**31 - 1), st.booleans())
def test_wrench_closure_random_matrices(n, extra, seed, positive):
    rng = np.random.default_rng(seed)
    m = n + extra
    AT = rng.normal(size=(3, n, m))
    if positive and extra > 0:  # make the columns positively span: last column = -(sum of the others)
        AT[..., -1] = -AT[..., :-1].sum(-1)
    _check_closure(AT)
    if extra == 0:
        assert not wrench_closure(AT)[0].any()  # m = n is never closed


def test_wrench_closure_rank_deficient_is_open():
    AT = np.array([[1.0, -1.0, 1.0, -1.0], [0.0, 0.0, 0.0, 0.0]])  # positive nullspace, but rank 1
    closed, measure = wrench_closure(AT)
    assert not closed and measure == 0.0


# ---- capacity margin -----------------------------------------------------------------------------


def _brute_capacity_margin(AT: np.ndarray, w: np.ndarray, V: np.ndarray, lo: np.ndarray,
                           hi: np.ndarray) -> float:
    """Zonotope from every corner force vector, its hull's facets, signed distances (positive inside)."""
    m = AT.shape[1]
    corners = np.array([np.where(np.array(bits, bool), hi, lo) for bits in product((0, 1), repeat=m)])
    hull = ConvexHull(corners @ AT.T)
    eq = hull.equations  # normal . x + offset <= 0 inside, unit normals
    req = w[None] - V
    return float((-(req @ eq[:, :-1].T + eq[:, -1])).min())


@pytest.mark.parametrize("name", ["planar4", "pointmass4"])
def test_capacity_margin_matches_brute_force_hull(name):
    robot = _robot(name)
    poses = _random_poses(robot, 20, seed=2)
    AT = cr.structure_matrix(robot, poses)
    w = gravity_wrench(robot, poses)
    lo, hi = np.asarray(robot.f_min, float), np.asarray(robot.f_max, float)
    scale = float(np.max(np.abs(hi)))
    ws = WrenchSet.box(np.full(robot.n, 0.2 * scale))
    cm = capacity_margin(AT, w, ws, lo, hi)
    ref = np.array([_brute_capacity_margin(AT[b], w[b], ws.vertices, lo, hi) for b in range(len(poses))])
    np.testing.assert_allclose(cm, ref, rtol=1e-9, atol=1e-9 * scale)
    feas, first = wrench_set_feasible(AT, w, ws, lo, hi)
    tol = 1e-6 * scale
    assert np.all(feas[cm > tol]) and not np.any(feas[cm < -tol])  # sign agreement
    assert np.all((first == -1) == feas)


@settings(max_examples=30, deadline=None)
@given(st.integers(2, 3), st.integers(1, 3), st.integers(0, 2**31 - 1))
def test_capacity_margin_random_matrices(n, extra, seed):
    rng = np.random.default_rng(seed)
    m = n + extra
    AT = rng.normal(size=(n, m))
    lo, hi = rng.uniform(0.0, 1.0, m), rng.uniform(2.0, 4.0, m)
    w = AT @ rng.uniform(lo, hi)  # a wrench inside the available set
    V = rng.normal(scale=0.5, size=(4, n))
    cm = capacity_margin(AT, w, V, lo, hi)
    np.testing.assert_allclose(cm, _brute_capacity_margin(AT, w, V, lo, hi), rtol=1e-8, atol=1e-8)
    feas, _ = wrench_set_feasible(AT, w, V, lo, hi)
    if abs(cm) > 1e-6:
        assert bool(feas) == (cm > 0)


def test_capacity_margin_example_and_parallel_cables():
    AT = np.array([[1.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, -1.0]])
    assert capacity_margin(AT, [0.0, 0.0], WrenchSet.box([1.0, 1.0]), 1.0, 5.0) == pytest.approx(3.0)
    # a duplicated (parallel) column: its subsets are degenerate and skipped, the hull is the same
    AT2 = np.hstack([AT, AT[:, :1]])
    box = WrenchSet.box([1.0, 1.0]).vertices
    ref = _brute_capacity_margin(AT2, np.zeros(2), box, np.ones(5), 5 * np.ones(5))
    assert ref == pytest.approx(2.0)  # x now spans [1 + 1 - 5, 5 + 5 - 1] = [-3, 9]: -1 - (-3) = 2
    corners = [[1, 1], [-1, -1], [1, -1], [-1, 1]]
    assert capacity_margin(AT2, [0.0, 0.0], corners, 1.0, 5.0) == pytest.approx(ref)


# ---- wrench-set feasibility against the LP oracle on many points of the set -----------------------


def test_wrench_set_feasible_equals_lp_on_points_of_the_set():
    robot = _robot("copacabana")
    poses = _random_poses(robot, 12, seed=3)
    AT = cr.structure_matrix(robot, poses)
    w = gravity_wrench(robot, poses)
    lo, hi = np.asarray(robot.f_min, float), np.asarray(robot.f_max, float)
    ws = WrenchSet.box([60.0, 60.0, 60.0, 6.0, 6.0, 6.0])
    feas, first = wrench_set_feasible(AT, w, ws, lo, hi)
    assert feas.any() and not feas.all()  # both outcomes on this sample
    rng = np.random.default_rng(4)
    lam = rng.dirichlet(np.full(len(ws.vertices), 0.3), size=40)  # random points of the set
    points = np.vstack([ws.vertices, lam @ ws.vertices])
    for b in range(len(poses)):
        ok, _ = force_distribution_exists(np.broadcast_to(AT[b], (len(points), *AT[b].shape)), w[b] - points,
                                          lo, hi)
        if feas[b]:
            assert ok.all()  # convexity: the vertices decide for the whole set
        else:
            assert not ok[first[b]] and ok[: first[b]].all()  # the first failing vertex, as the LP says
        assert bool(feas[b]) == bool(ok[: len(ws.vertices)].all())


@pytest.mark.parametrize("name", ["copacabana", "pointmass4"])
def test_margin_shortcut_equals_vertex_check(name):
    """The workspace decides clear cases by the capacity margin's sign: same flags as the minimax check."""
    robot = _robot(name)
    poses = _random_poses(robot, 300, seed=5)
    AT = cr.structure_matrix(robot, poses)
    w = gravity_wrench(robot, poses)
    lo, hi = np.asarray(robot.f_min, float), np.asarray(robot.f_max, float)
    for size in (0.0, 5.0, 30.0):
        ws = WrenchSet.box(np.full(robot.n, size) * np.where(np.arange(robot.n) < 3, 1.0, 0.1))
        cm = capacity_margin(AT, w, ws, lo, hi)
        ref, _ = wrench_set_feasible(AT, w, ws, lo, hi)
        np.testing.assert_array_equal(set_feasible_from_margin(AT, w, ws, lo, hi, cm), ref)
        if size == 5.0:
            assert ref.any() and not ref.all()


# ---- WrenchSet -------------------------------------------------------------------------------------


def test_wrench_set_constructors_and_validation():
    assert WrenchSet.box([1.0, 2.0, 3.0]).vertices.shape == (8, 3)
    zero = WrenchSet.box([0.0] * 6)
    assert zero.vertices.shape == (1, 6) and zero.is_zero
    half = WrenchSet.box([1.0, 0.0, 2.0], centre=[0.0, 5.0, 0.0])
    assert half.vertices.shape == (4, 3) and np.all(half.vertices[:, 1] == 5.0)
    with pytest.raises(ScenarioError, match="expected 6 half-widths"):
        WrenchSet.box([1.0, 2.0], n=6)
    with pytest.raises(ScenarioError, match=">= 0"):
        WrenchSet.box([1.0, -2.0])
    with pytest.raises(ScenarioError, match="vertex 2, value 1 is nan"):
        WrenchSet.from_vertices([[0.0, 1.0], [np.nan, 0.0]])
    with pytest.raises(ScenarioError, match="needs 3 values"):
        WrenchSet.from_vertices([[0.0, 1.0]], n=3)
    with pytest.raises(ScenarioError, match="needs 6 values"):
        WrenchSet.box([1.0, 1.0, 1.0]).check(6)


# ---- workspace kinds -------------------------------------------------------------------------------


def _grid(robot: cr.Robot, orientations=None) -> WorkspaceGrid:
    return WorkspaceGrid.from_bounds(robot, [(lo, hi, 4.0) for lo, hi, _ in default_bounds(robot)],
                                     orientations)


def test_zero_wrench_set_equals_kind_feasible():
    robot = _robot("copacabana")
    grid = _grid(robot, [[0.0, 0.0, 0.0], [0.0, 0.0, 0.3]])
    base = compute_workspace(robot, grid, [0.2, 0.8], chunk=40)
    zero = compute_workspace(robot, grid, [0.2, 0.8], chunk=40, kind="wrench-set",
                             wrench_set=WrenchSet.box(np.zeros(6)))
    assert base.feasible.any() and not base.feasible.all()
    np.testing.assert_array_equal(zero.feasible, base.feasible)
    np.testing.assert_array_equal(zero.set_feasible, base.feasible[0])
    np.testing.assert_array_equal(zero.total_orientation_feasible, base.total_orientation_feasible)
    np.testing.assert_array_equal(np.isnan(zero.stiffness), np.isnan(base.stiffness))
    # zero set: the capacity margin is the distance of the nominal wrench to the zonotope's boundary
    assert zero.capacity_margin.dtype == np.float32 and zero.capacity_margin.shape == grid.shape
    v = zero.valid
    assert np.all(zero.capacity_margin[v][zero.set_feasible[v]] >= -1e-3)
    box = compute_workspace(robot, grid, [0.2], chunk=40, kind="wrench-set",
                            wrench_set=WrenchSet.box([40.0, 40, 40, 4, 4, 4]))
    assert box.feasible.sum() < base.feasible[0].sum()  # a larger set, a smaller workspace
    assert not np.any(box.feasible & ~base.feasible[:1])
    assert np.all(box.capacity_margin[v] <= zero.capacity_margin[v] + 1e-3)


def test_closure_kind_and_interference_condition():
    robot = _robot("copacabana")
    grid = _grid(robot)
    res = compute_workspace(robot, grid, [0.5], chunk=30, kind="closure", interference=0.1)
    poses = grid.poses().reshape(-1, robot.pose_size)
    v = res.valid.reshape(-1)
    closed, measure = wrench_closure(cr.structure_matrix(robot, poses[v]))
    np.testing.assert_array_equal(res.closure.reshape(-1)[v], closed)
    np.testing.assert_allclose(res.closure_measure.reshape(-1)[v], measure, rtol=1e-6, atol=1e-7)
    free = check_interference(robot, poses[v], clearance=0.1).free
    np.testing.assert_array_equal(res.interference_free.reshape(-1)[v], free)
    np.testing.assert_array_equal(res.feasible, res.feasible_without_interference & res.interference_free)
    np.testing.assert_array_equal(res.feasible_without_interference[0].reshape(-1)[v], closed)
    assert (~free).any()  # the condition removes something on this grid
    st = np.isfinite(res.stiffness)
    assert not np.any(st & ~res.feasible)  # values only inside the workspace
    from cablerobot.studies.workspace import format_workspace_table, summarize_workspace

    summary = summarize_workspace(res)
    tot = summary["per_eta"][0]
    assert summary["kind"] == "closure" and summary["interference_clearance_m"] == 0.1
    lost = int((res.feasible_without_interference & ~res.interference_free).sum())
    assert tot["lost_to_interference"] == lost > 0 and res.feasible.any()
    table = format_workspace_table(summary)
    assert "closure measure" in table and "lost to interference" in table


@pytest.mark.parametrize("kind", ["feasible", "wrench-set", "closure"])
def test_evaluate_poses_and_range_keep_signatures(kind):
    robot = _robot("pointmass4")
    grid = _grid(robot)
    kw = {"kind": kind, "interference": 0.0}
    if kind == "wrench-set":
        kw["wrench_set"] = WrenchSet.box([5.0, 5.0, 5.0])
    part = _evaluate_range(robot, grid, 3, 20, np.array([0.5]), **kw)
    ref = evaluate_poses(robot, grid.flat_poses(3, 20), np.array([0.5]), **kw)
    assert part.keys() == ref.keys()
    for k in part:
        np.testing.assert_array_equal(part[k], ref[k])
        assert part[k].shape[-1 if k != "forces" else -2] == 17  # pose axis last (forces: last but one)
    full = compute_workspace(robot, grid, [0.5], **kw)
    size = sum(a.nbytes for a in (full.valid, full.feasible, full.margin, full.stiffness, full.power,
                                  full.forces, full.set_feasible, full.capacity_margin, full.closure,
                                  full.closure_measure, full.interference_free,
                                  full.feasible_without_interference) if a is not None)
    assert size == result_bytes_per_pose(robot, 1, kind=kind, interference=0.0) * grid.size


def test_kind_option_errors():
    robot = _robot("copacabana")
    grid = _grid(robot)
    with pytest.raises(ScenarioError, match="expected one of feasible, wrench-set, closure"):
        compute_workspace(robot, grid, [0.5], kind="bogus")
    with pytest.raises(ScenarioError, match="needs a wrench set"):
        compute_workspace(robot, grid, [0.5], kind="wrench-set")
    with pytest.raises(ScenarioError, match="only used by workspace kind 'wrench-set'"):
        compute_workspace(robot, grid, [0.5], kind="closure", wrench_set=WrenchSet.box(np.ones(6)))
    with pytest.raises(ScenarioError, match="needs 6 values"):
        compute_workspace(robot, grid, [0.5], kind="wrench-set", wrench_set=WrenchSet.box(np.ones(3)))
    with pytest.raises(ScenarioError, match="clearance"):
        compute_workspace(robot, grid, [0.5], interference=-1.0)


# ---- CLI -------------------------------------------------------------------------------------------


def _run(capsys, *argv):
    rc = main(["workspace", *argv, "--no-progress"])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return rc, out, err


@pytest.mark.parametrize("kind", ["feasible", "wrench-set", "closure"])
def test_cli_kinds_on_copacabana(tmp_path, capsys, kind):
    out = tmp_path / kind
    extra = ["--wrench-box", "20", "20", "20", "2", "2", "2"] if kind == "wrench-set" else []
    rc, text, _ = _run(capsys, "copacabana", *GRID, "--eta", "0.5", "--orientations", "0,0,0", "0,0,0.2",
                       "--kind", kind, *extra, "--interference", "--clearance", "0.01", "--out", str(out))
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["kind"] == kind and summary["interference_clearance_m"] == 0.01
    assert "lost to interference" in text and "total orientation workspace" in text
    data = np.load(out / "workspace.npz")
    assert str(data["kind"]) == kind and data["interference_free"].shape == (2, 3, 2, 2)
    import pyarrow.parquet as pq

    cols = set(pq.read_table(out / "workspace.parquet").column_names)
    assert {"interference_free", "feasible_without_interference"} <= cols
    if kind == "wrench-set":
        assert "capacity margin" in text and data["capacity_margin"].dtype == np.float32
        assert {"capacity_margin", "set_feasible"} <= cols
        assert data["wrench_set"].shape == (64, 6)
        assert "capacity_margin_range" in summary["per_eta"][0]["total_orientation"]
        assert summary["per_eta"][0]["per_orientation"][0]["capacity_margin_range"] is not None
    if kind == "closure":
        assert "closure measure" in text and {"closure", "closure_measure"} <= cols
    assert (out / "slices_eta0.50.png").is_file() and (out / "orientations_eta0.50.png").is_file()


def test_cli_wrench_set_csv_on_shared_robot(tmp_path, capsys):
    robot = _robot("wirex")
    csv = tmp_path / "set.csv"
    csv.write_text("fx,fy,fz,mx,my,mz\n# process forces\n10,0,0,0,0,0\n-10,0,0,0,0,0\n0,0,-30,0,0,1\n")
    grid = ["--grid", *[str(v) for lo, hi, _ in default_bounds(robot) for v in (lo, hi, 5)]]
    rc, text, _ = _run(capsys, str(WIREX_IPANEMA), "--kind", "wrench-set", "--wrench-set", str(csv),
                       "--eta", "0.5", "--no-figures", *grid, "--out", str(tmp_path / "o"))
    assert rc == 0 and "3 applied wrench vertices" in text
    data = np.load(tmp_path / "o" / "workspace.npz")
    np.testing.assert_array_equal(data["wrench_set"][0], [10, 0, 0, 0, 0, 0])
    assert data["feasible"].any()
    rc, _, _ = _run(capsys, str(CASPR_CAROCA), "--kind", "closure", "--eta", "0.5", "--no-figures",
                    "--grid", *[str(v) for lo, hi, _ in default_bounds(_robot("caspr")) for v in (lo, hi, 3)],
                    "--out", str(tmp_path / "c"))
    assert rc == 0
    assert robot.n == 6


@pytest.mark.parametrize(("argv", "message"), [
    (["--wrench-box", "1", "2", "3", "4", "5", "6"], "--wrench-box needs --kind wrench-set"),
    (["--kind", "wrench-set"], "needs exactly one of --wrench-box (6 half-widths"),
    (["--kind", "wrench-set", "--wrench-box", "1", "2", "3"], "expects 6 half-widths"),
    (["--kind", "wrench-set", "--wrench-box", "1", "2", "3", "4", "5", "-6"], ">= 0"),
    (["--kind", "wrench-set", "--wrench-set", "missing.csv"], "no such file"),
    (["--interference", "--clearance", "-0.1"], "clearance"),
    (["--clearance", "0.1"], "--clearance needs --interference"),
])
def test_cli_bad_kind_options(tmp_path, capsys, argv, message):
    out = tmp_path / "o"
    rc, _, err = _run(capsys, "copacabana", *GRID, *argv, "--out", str(out))
    assert rc == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()  # checked before any computation or folder


def test_cli_bad_wrench_csv(tmp_path, capsys):
    csv = tmp_path / "bad.csv"
    csv.write_text("1,2,3,4,5,6\n1,2,3\n")
    rc, _, err = _run(capsys, "copacabana", *GRID, "--kind", "wrench-set", "--wrench-set", str(csv),
                      "--out", str(tmp_path / "o"))
    assert rc == 2 and "line 2: 3 values, expected 6 (the robot's n)" in err


def test_interference_causes_name_the_cables_and_obstacle():
    """The causes of the points lost to interference equal a per-pose recount with check_interference."""
    from cablerobot.model.obstacles import BoxObstacle
    from cablerobot.studies.workspace import format_interference_causes, interference_causes

    copa = cr.load_robot("copacabana")
    shelf = BoxObstacle("shelf", np.array([0.3, 0.3, 1.6]), np.array([0.9, 0.9, 1.8]))
    robot = copa.replace(obstacles=(shelf,))
    grid = WorkspaceGrid.from_bounds(robot, [(-0.6, 0.6, 7), (-0.6, 0.6, 7), (0.6, 1.8, 7)])
    res = compute_workspace(robot, grid, [0.5], interference=0.0, scheduler="sync")
    causes = interference_causes(res, robot)
    lost = res.feasible_without_interference[0] & ~res.interference_free
    assert causes["lost_poses"] == causes["checked_poses"] == int(lost.sum()) > 0
    chk = check_interference(robot, grid.poses()[lost])
    expect: dict[str, int] = {}
    for i in range(robot.m):
        n = int(chk.platform_hits[:, i].sum())
        if n:
            expect[f"{robot.cable_label(i)} passes through the platform"] = n
        n = int(chk.obstacle_hits[:, i, 0].sum())
        if n:
            expect[f"{robot.cable_label(i)} meets obstacle 1 ('shelf')"] = n
        for j in range(i + 1, robot.m):
            n = int(chk.cable_cable[:, i, j].sum())
            if n:
                expect[f"{robot.cable_label(i)} and {robot.cable_label(j)}"] = n
    got = {c["cause"]: c["poses"] for c in causes["causes"]}
    assert got == expect and any("shelf" in c for c in got)
    counts = [c["poses"] for c in causes["causes"]]
    assert counts == sorted(counts, reverse=True)
    assert "most often" in format_interference_causes(causes)
    sample = interference_causes(res, robot, max_poses=3)
    assert sample["checked_poses"] == 3 and sample["lost_poses"] == causes["lost_poses"]
    assert "counted on 3 of them" in format_interference_causes(sample)
    assert interference_causes(compute_workspace(robot, grid, [0.5], scheduler="sync"), robot) is None
