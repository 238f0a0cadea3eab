"""The prepared one-pose APIs (``PreloadPlanner``, ``KinematicsPlanner``) on the compiled C core.

References are the package's batched public functions, called once per robot on all poses:
``preload_forces(..., method="exact", backend="numpy")`` (the vectorised numpy implementation, not
the loops the core ports) and ``cable_lengths`` / ``structure_matrix``. Both paths of the planners
are checked against them: the compiled core (``cablerobot._cr_core``) and the numpy/numba fallback
used without it (forced here by making the loader's import fail, as on a machine without a C
compiler at install).
"""

from __future__ import annotations

import shutil
import threading
import warnings
import zlib

import numpy as np
import pytest

import cablerobot as cr
from cablerobot import _ccore
from cablerobot.errors import PoseError

#: relative force tolerance planner vs reference (times max(1, |f|_inf))
F_RTOL = 1e-9
#: kinematics tolerance (m, and 1 for A^T)
K_TOL = 1e-12
POSES = 150

ROBOTS = {
    "copacabana": lambda: cr.load_robot("copacabana"),  # 3R3T, pulleys, rho = 2
    "planar4": lambda: cr.load_robot("planar4"),  # 1R2T, rho = 1
    "pointmass4": lambda: cr.load_robot("pointmass4"),  # 3T, rho = 1
    "square6": lambda: cr.load_robot("copacabana").select_cables(range(6)),  # m = n
    "copacabana10": lambda: cr.load_robot("copacabana").select_cables([*range(8), 3, 6]),  # rho = 4
}
_CACHE: dict[str, cr.Robot] = {}


def robot_named(name: str) -> cr.Robot:
    if name not in _CACHE:
        _CACHE[name] = ROBOTS[name]()
    return _CACHE[name]


@pytest.fixture(params=["compiled", "fallback"])
def path(request, monkeypatch):
    """Which implementation the planners use; "fallback" simulates a failed build."""
    if request.param == "compiled":
        if not _ccore.available():
            pytest.skip(f"compiled core not available: {_ccore.reason()}")
    else:
        _fail_import(monkeypatch)
        monkeypatch.setitem(_ccore._STATE, "warned", True)  # the warning has its own test
    return request.param


def _fail_import(monkeypatch) -> None:
    def no_core():
        raise ImportError("simulated: extension not built")

    monkeypatch.setattr(_ccore, "_import", no_core)
    for key in ("module", "reason", "warned"):
        monkeypatch.delitem(_ccore._STATE, key, raising=False)


def sample_poses(robot: cr.Robot, rng: np.random.Generator, k: int) -> np.ndarray:
    """Central 70 % of the frame anchors' box; small angles."""
    a = robot.frame_anchors
    c, h = (a.min(0) + a.max(0)) / 2, (a.max(0) - a.min(0)) / 2 * 0.7
    pos = rng.uniform(c - h, c + h, (k, 3))
    if robot.motion_pattern == "3R3T":
        return np.column_stack([pos, rng.uniform(-0.2, 0.2, (k, 3))])
    if robot.motion_pattern == "1R2T":
        return np.column_stack([pos[:, :2], rng.uniform(-0.3, 0.3, k)])
    return pos[:, : robot.pose_size]


def cases(robot: cr.Robot, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses, wrenches (half balanced by forces inside the limits, half gravity x 0.3 ... 4), eta."""
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    poses = sample_poses(robot, rng, POSES)
    AT = cr.structure_matrix(robot, poses)
    half = POSES // 2
    w = np.empty((POSES, robot.n))
    f_in = rng.uniform(robot.f_min, robot.f_max, (half, robot.m))
    w[:half] = np.einsum("bnm,bm->bn", AT[:half], f_in)
    grav = cr.gravity_wrench(robot, poses[half:])
    w[half:] = grav * rng.uniform(0.3, 4.0, (POSES - half, 1))
    eta = rng.uniform(0, 1, POSES)
    eta[::7] = 0.0
    eta[3::7] = 1.0
    return poses, w, eta


def test_compiled_core_is_the_extension():
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no C compiler: the fallback is the expected path")
    assert _ccore.available(), _ccore.reason()
    mod = _ccore.load()
    assert mod.__file__.endswith((".so", ".pyd")), mod.__file__
    # the cdef's view of the workspace is the compiled struct
    assert mod.lib.cr_workspace_struct_size() == mod.ffi.sizeof("cr_workspace")
    assert mod.lib.cr_pattern_dof(0) == 6 and mod.lib.cr_pattern_dof(3) == 2
    robot = cr.load_robot("copacabana")
    assert cr.PreloadPlanner(robot).compiled and cr.KinematicsPlanner(robot).compiled


@pytest.mark.parametrize("name", list(ROBOTS))
def test_preload_planner_matches_preload_forces(name, path):
    robot = robot_named(name)
    poses, w, eta = cases(robot, name)
    ref = cr.preload_forces(robot, poses, w, eta, method="exact", backend="numpy")
    planner = cr.PreloadPlanner(robot)
    assert planner.compiled == (path == "compiled")
    out = np.empty(robot.m)
    n_feasible = 0
    for k in range(POSES):
        res = planner.solve(poses[k], w[k], eta[k])
        assert res.feasible == bool(ref.feasible[k]), (k, res.message, ref.status[k])
        assert res.status == ref.status[k]
        if robot.redundancy >= 3 and not res.feasible:
            continue  # documented: the core's best effort is not Python's least-violation LP
        scale = max(1.0, float(np.abs(ref.forces[k]).max()))
        assert np.abs(res.forces - ref.forces[k]).max() <= F_RTOL * scale, k
        assert res.iterations == ref.iterations[k]
        assert res.margin == pytest.approx(float(ref.margin[k]), abs=F_RTOL * scale)
        # the no-allocation path gives the same numbers into the caller's array
        res2 = planner.solve(poses[k], w[k], eta[k], out=out)
        assert res2.forces is out and np.array_equal(out, res.forces)
        n_feasible += res.feasible
    # identity independent of the reference: the forces balance the wrench
    AT = cr.structure_matrix(robot, poses[-1])
    res = planner.solve(poses[-1], w[-1], eta[-1])
    np.testing.assert_allclose(AT @ res.forces, w[-1], atol=1e-7 * (1 + np.abs(w[-1]).max()))
    assert 0 < n_feasible or robot.redundancy == 0


@pytest.mark.parametrize("name", list(ROBOTS))
def test_kinematics_planner_matches_lengths_and_structure(name, path):
    robot = robot_named(name)
    poses, _, _ = cases(robot, name)
    lengths, AT = cr.cable_lengths(robot, poses), cr.structure_matrix(robot, poses)
    kin = cr.KinematicsPlanner(robot)
    out = (np.empty(robot.m), np.empty((robot.n, robot.m)))
    for k in range(0, POSES, 3):
        lk, ATk = kin.lengths_and_structure(poses[k])
        np.testing.assert_allclose(lk, lengths[k], rtol=K_TOL, atol=K_TOL)
        np.testing.assert_allclose(ATk, AT[k], rtol=0, atol=K_TOL)
        got = kin.lengths_and_structure(poses[k], out=out)
        assert got[0] is out[0] and got[1] is out[1] and np.array_equal(out[1], ATk)


def test_standard_model(path):
    robot = robot_named("copacabana")
    poses, w, eta = cases(robot, "copacabana")
    kin = cr.KinematicsPlanner(robot, model="standard")
    planner = cr.PreloadPlanner(robot, model="standard")
    ref = cr.preload_forces(robot, poses[:20], w[:20], eta[:20], model="standard", backend="numpy")
    for k in range(20):
        np.testing.assert_allclose(
            kin.lengths_and_structure(poses[k])[1],
            cr.structure_matrix(robot, poses[k], "standard"),
            atol=K_TOL,
        )
        res = planner.solve(poses[k], w[k], eta[k])
        assert res.feasible == bool(ref.feasible[k])
        np.testing.assert_allclose(
            res.forces, ref.forces[k], rtol=0, atol=F_RTOL * max(1, np.abs(ref.forces[k]).max())
        )


def _pose_at_frame_anchor(robot: cr.Robot, i: int) -> np.ndarray:
    """Point-mass pose that puts platform anchor ``i`` on its frame anchor (or into its pulley)."""
    return (robot.frame_anchors[i] - robot.platform_anchors[i])[: robot.pose_size]


@pytest.mark.parametrize("cable", [0, 2])
def test_pose_errors_name_the_cable_from_one(cable, path):
    robot = robot_named("pointmass4")
    pose = _pose_at_frame_anchor(robot, cable)
    with pytest.raises(PoseError) as py:
        cr.cable_lengths(robot, pose)
    label = robot.cable_label(cable)
    assert py.value.args[0].startswith(label)
    planner, kin = cr.PreloadPlanner(robot), cr.KinematicsPlanner(robot)
    with pytest.raises(PoseError, match=f"^{label}: "):
        planner.solve(pose, np.zeros(robot.n), 0.5)
    with pytest.raises(PoseError, match=f"^{label}: "):
        kin.lengths_and_structure(pose)


def test_bad_input_is_typed(path):
    robot = robot_named("copacabana")
    planner, kin = cr.PreloadPlanner(robot), cr.KinematicsPlanner(robot)
    pose = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    w = cr.gravity_wrench(robot, pose)
    with pytest.raises(PoseError, match=r"shape \(6,\)"):
        planner.solve(pose[:3], w, 0.5)
    with pytest.raises(PoseError, match=r"shape \(6,\)"):
        kin.lengths_and_structure(np.zeros((2, 6)))
    with pytest.raises(ValueError, match="w_c"):
        planner.solve(pose, w[:3], 0.5)
    with pytest.raises(ValueError, match="eta"):
        planner.solve(pose, w, 1.5)
    for bad in (np.nan, np.inf):
        p = pose.copy()
        p[2] = bad
        with pytest.raises(PoseError, match="non-finite"):
            planner.solve(p, w, 0.5)
        with pytest.raises(PoseError, match="non-finite"):
            kin.lengths_and_structure(p)
    fmin = robot.f_min.copy()
    fmin[4] = robot.f_max[4]
    with pytest.raises(ValueError, match=f"{robot.cable_label(4)} has f_min"):
        cr.PreloadPlanner(robot, f_min=fmin)
    with pytest.raises(ValueError, match="model"):
        cr.PreloadPlanner(robot, model="pulleys")


def test_messages_name_cables_and_the_unique_case(path):
    robot = robot_named("copacabana")
    pose = np.array([0.0, 0.0, 3.0, 0.0, 0.0, 0.0])  # high up: infeasible (preload_forces doctest)
    w = cr.gravity_wrench(robot, np.zeros(6))
    res = cr.PreloadPlanner(robot).solve(pose, w, 0.2)
    ref = cr.preload_forces(robot, pose, w, 0.2)
    assert not res.feasible and res.status == "infeasible" and res.violation > 0
    assert res.message == ref.message
    sq = robot_named("square6")
    p = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    res = cr.PreloadPlanner(sq).solve(p, cr.gravity_wrench(sq, p), 0.7)
    assert res.message == cr.preload_forces(sq, p, cr.gravity_wrench(sq, p), 0.7).message
    assert "m = n" in res.message


def test_fallback_warns_once_and_gives_the_same_results(monkeypatch):
    robot = robot_named("planar4")
    poses, w, eta = cases(robot, "planar4")
    fast = [cr.PreloadPlanner(robot).solve(poses[k], w[k], eta[k]).forces for k in range(5)]
    _fail_import(monkeypatch)
    with pytest.warns(UserWarning, match="C core is not available") as rec:
        planner = cr.PreloadPlanner(robot)
    assert len(rec) == 1 and not planner.compiled and not _ccore.available()
    assert "simulated" in _ccore.reason()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no second warning
        kin = cr.KinematicsPlanner(robot)
        assert not kin.compiled
        for k in range(5):
            np.testing.assert_allclose(
                planner.solve(poses[k], w[k], eta[k]).forces, fast[k], rtol=1e-9, atol=1e-9
            )


def test_env_variable_disables_the_core(monkeypatch):
    _fail_import(monkeypatch)
    monkeypatch.setattr(_ccore, "_import", lambda: pytest.fail("import attempted"))
    monkeypatch.setenv(_ccore.ENV_DISABLE, "1")
    assert not _ccore.available() and _ccore.ENV_DISABLE in _ccore.reason()


# ---- input checks: the planners raise what the batch functions raise ---------------------------
def _message(fn) -> tuple[type, str]:
    with pytest.raises(ValueError) as exc:
        fn()
    return type(exc.value), str(exc.value)


@pytest.mark.parametrize("entry", [1e300, -1e13, np.inf, np.nan])
def test_pose_beyond_the_magnitude_cap_names_the_pose(entry, path):
    robot = robot_named("copacabana")
    planner, kin = cr.PreloadPlanner(robot), cr.KinematicsPlanner(robot)
    pose = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    w = cr.gravity_wrench(robot, pose)
    pose[2] = entry
    what = "non-finite" if not np.isfinite(entry) else r"values beyond \+-1e\+12"
    for call in (lambda: planner.solve(pose, w, 0.5), lambda: kin.lengths_and_structure(pose)):
        with pytest.raises(PoseError, match=f"^`pose` has {what}"):
            call()
    # the batch function's message, for its argument `poses`
    kind, ref = _message(lambda: cr.preload_forces(robot, pose, w, 0.5, method="exact"))
    kind_p, got = _message(lambda: planner.solve(pose, w, 0.5))
    assert kind is kind_p is PoseError and got == ref.replace("`poses`", "`pose`")


@pytest.mark.parametrize("entry", [1e302, -2e12, np.inf, np.nan])
def test_wrench_and_eta_checks_are_those_of_preload_forces(entry, path):
    robot = robot_named("copacabana")
    planner = cr.PreloadPlanner(robot)
    pose = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    w = cr.gravity_wrench(robot, pose)
    w[4] = entry
    assert _message(lambda: planner.solve(pose, w, 0.5)) == _message(
        lambda: cr.preload_forces(robot, pose, w, 0.5, method="exact")
    )
    w = cr.gravity_wrench(robot, pose)
    for eta in (np.nan, -0.1, 1.5):
        kind, msg = _message(lambda eta=eta: planner.solve(pose, w, eta))
        assert (kind, msg) == _message(lambda eta=eta: cr.preload_forces(robot, pose, w, eta, method="exact"))
        assert msg.startswith("eta must lie in [0, 1]")
    # just inside the caps: solved, not refused
    w[0] = 1e12
    assert planner.solve(pose, w, 0.5).status == "infeasible"


def test_out_arrays_are_checked(path):
    robot = robot_named("copacabana")
    planner, kin = cr.PreloadPlanner(robot), cr.KinematicsPlanner(robot)
    pose = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    w = cr.gravity_wrench(robot, pose)
    for bad in (np.empty(robot.m + 1), np.empty(robot.m, dtype=np.float32), [0.0] * robot.m):
        with pytest.raises(ValueError, match=r"`out` a float64 ndarray with shape \(8,\)"):
            planner.solve(pose, w, 0.5, out=bad)
    with pytest.raises(ValueError, match=r"`out\[1\]` a float64 ndarray with shape \(6, 8\)"):
        kin.lengths_and_structure(pose, out=(np.empty(8), np.empty((8, 6))))
    with pytest.raises(ValueError, match="tuple"):
        kin.lengths_and_structure(pose, out=np.empty(8))


# ---- threads: one copy per thread ---------------------------------------------------------------
def _in_threads(work, k: int) -> list:
    got: list = [None] * k
    errors: list = []

    def run(i: int) -> None:
        try:
            got[i] = work(i)
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(k)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    return got


def test_copies_in_threads_give_the_single_thread_results(path):
    """Four threads, each with its own ``copy()`` of the planners, give exactly the single-thread
    answers (a planner shared by the threads did not: its C workspace and buffers are per planner)."""
    robot = robot_named("copacabana10")
    poses, w, eta = cases(robot, "copacabana10")
    rounds, k_poses = (10, POSES) if path == "compiled" else (1, 30)  # the fallback is slow
    poses, w, eta = poses[:k_poses], w[:k_poses], eta[:k_poses]
    kin, planner = cr.KinematicsPlanner(robot), cr.PreloadPlanner(robot)
    want_l = np.array([kin.lengths_and_structure(p)[0] for p in poses])
    want_AT = np.array([kin.lengths_and_structure(p)[1] for p in poses])
    want_f = np.array([planner.solve(poses[k], w[k], eta[k]).forces for k in range(k_poses)])

    def work(i: int):
        my_kin, my_planner = kin.copy(), planner.copy()
        assert my_kin.compiled == kin.compiled and my_planner.compiled == planner.compiled
        ls, ATs, fs = [], [], []
        for _ in range(rounds):
            for k in range(k_poses):
                lk, ATk = my_kin.lengths_and_structure(poses[k])
                ls.append(lk)
                ATs.append(ATk)
                fs.append(my_planner.solve(poses[k], w[k], eta[k]).forces)
        return np.array(ls), np.array(ATs), np.array(fs)

    for ls, ATs, fs in _in_threads(work, 4):
        assert np.array_equal(ls, np.tile(want_l, (rounds, 1)))
        assert np.array_equal(ATs, np.tile(want_AT, (rounds, 1, 1)))
        assert np.array_equal(fs, np.tile(want_f, (rounds, 1)))


def test_copy_shares_the_read_only_data_and_owns_its_buffers(path):
    robot = robot_named("copacabana")
    planner = cr.PreloadPlanner(robot, f_min=60.0, model="standard")
    twin = planner.copy()
    assert twin.robot is planner.robot and twin.model == "standard"
    assert twin.f_min is planner.f_min and not twin.f_min.flags.writeable and twin.f_min[0] == 60.0
    kin = cr.KinematicsPlanner(robot)
    kin2 = kin.copy()
    pose = np.array([0.1, 0.0, 1.0, 0.0, 0.0, 0.1])
    if path == "compiled":
        assert twin._core.ws != planner._core.ws and twin._f is not planner._f
        assert kin2._core.ws != kin._core.ws and kin2._AT is not kin._AT
    a = kin.lengths_and_structure(pose)
    kin2.lengths_and_structure(pose + 0.05)  # does not touch kin's results
    assert np.array_equal(kin.lengths_and_structure(pose)[1], a[1])
