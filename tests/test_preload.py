"""Exact preload force distribution: equilibrium, limits, optimality against independent solvers,
continuity along the paper's path, batching, backends and input errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cablerobot import (
    PoseError,
    Robot,
    _ccore,
    force_distribution_exists,
    gravity_wrench,
    load_robot,
    nullspace,
    preload_forces,
    structure_matrix,
)
from cablerobot.statics import align_nullspace, preload_exact, pseudo_inverse_and_nullspace


def subset(robot: Robot, idx: list[int], **changes: object) -> Robot:
    """Robot with the cables ``idx`` (repeats allowed) and further field changes."""
    return robot.select_cables(idx, **changes)


def spatial9() -> Robot:
    """copacabana with a ninth cable (rho = 3)."""
    base = load_robot("copacabana")
    r = subset(base, [*range(8), 0])
    a = np.array(r.frame_anchors)
    b = np.array(r.platform_anchors)
    a[8] = [0.0, 1.9, 2.9]
    b[8] = [0.0, 0.1, 0.12]
    return r.replace(frame_anchors=a, platform_anchors=b, name="spatial9")


def planar10() -> Robot:
    """Planar robot with 10 cables (rho = 7)."""
    base = load_robot("planar4")
    r = subset(base, [0, 1, 2, 3, 0, 1, 2, 3, 0, 1])
    t = np.deg2rad(np.arange(10) * 36.0 + 9.0)
    a = np.stack([1.3 * np.cos(t), 1.3 * np.sin(t), np.zeros(10)], axis=-1)
    tb = t + np.deg2rad(25.0) * (-1) ** np.arange(10)
    b = np.stack([0.1 * np.cos(tb), 0.08 * np.sin(tb), np.zeros(10)], axis=-1)
    return r.replace(frame_anchors=a, platform_anchors=b, name="planar10")


def pointmass8() -> Robot:
    """Point mass with 8 cables to the corners of a cube (rho = 5)."""
    base = load_robot("pointmass4")
    r = subset(base, [0, 1, 2, 3, 0, 1, 2, 3])
    a = np.array([[x, y, z] for x in (-1.5, 1.5) for y in (-1.5, 1.5) for z in (0.0, 3.0)])
    return r.replace(frame_anchors=a, name="pointmass8")


#: name -> (robot factory, interior box low, high)
ROBOTS = {
    "copacabana": (lambda: load_robot("copacabana"), [-0.4, -0.4, 0.5, -0.15, -0.15, -0.15],
                   [0.4, 0.4, 1.8, 0.15, 0.15, 0.15]),
    "copacabana7": (lambda: subset(load_robot("copacabana"), [0, 1, 2, 3, 4, 5, 6]),
                    [-0.2, -0.2, 0.8, -0.05, -0.05, -0.05], [0.2, 0.2, 1.5, 0.05, 0.05, 0.05]),
    "spatial9": (spatial9, [-0.4, -0.4, 0.5, -0.15, -0.15, -0.15], [0.4, 0.4, 1.8, 0.15, 0.15, 0.15]),
    "planar4": (lambda: load_robot("planar4"), [-0.5, -0.5, -0.3], [0.5, 0.5, 0.3]),
    "planar10": (planar10, [-0.4, -0.4, -0.3], [0.4, 0.4, 0.3]),
    "pointmass4": (lambda: load_robot("pointmass4"), [-0.4, -0.4, 0.8], [0.4, 0.4, 2.0]),
    "pointmass8": (pointmass8, [-0.5, -0.5, 1.0], [0.5, 0.5, 2.0]),
}  # fmt: skip
_CACHE: dict[str, Robot] = {}


def robot_named(name: str) -> Robot:
    if name not in _CACHE:
        _CACHE[name] = ROBOTS[name][0]()
    return _CACHE[name]


def random_case(name: str, rng: np.random.Generator, k: int, wscale: float = 0.3):
    """Poses in the box, gravity plus a payload and a random disturbance, random eta."""
    robot = robot_named(name)
    lo, hi = (np.array(v) for v in ROBOTS[name][1:])
    poses = lo + (hi - lo) * rng.random((k, robot.pose_size))
    mass = rng.uniform(0.0, 0.5 * robot.platform_mass, k)
    cog = rng.uniform(-0.05, 0.05, (k, 3))
    if robot.motion_pattern == "1R2T":
        cog[:, 2] = 0.0
    fscale = float(np.mean(robot.f_max)) * wscale
    tscale = fscale * (0.05 if robot.motion_pattern != "3T" else 1.0)
    ext = rng.normal(0.0, 1.0, (k, robot.n)) * np.where(np.arange(robot.n) < 3, fscale, tscale)
    if robot.motion_pattern == "1R2T":
        ext[:, 2] *= tscale / fscale
    w = gravity_wrench(robot, poses, mass, cog, ext)
    eta = rng.random(k)
    return robot, poses, w, eta


def test_robot_zoo_has_all_redundancies():
    rhos = {name: robot_named(name).redundancy for name in ROBOTS}
    assert rhos == {"copacabana": 2, "copacabana7": 1, "spatial9": 3, "planar4": 1, "planar10": 7,
                    "pointmass4": 1, "pointmass8": 5}  # fmt: skip
    for name in ROBOTS:  # full rank in the interior boxes
        robot, poses, _, _ = random_case(name, np.random.default_rng(1), 50)
        nullspace(structure_matrix(robot, poses))


def _check_invariants(robot, poses, w, res, rel=1e-9):
    AT = structure_matrix(robot, poses)
    f = res.forces
    assert np.all(np.isfinite(f)) and np.all(np.isfinite(res.lam))
    wf = np.einsum("...nm,...m->...n", AT, f)
    scale = np.maximum(np.abs(w).max(axis=-1), 1.0)
    assert np.all(np.abs(wf - w).max(axis=-1) <= rel * scale * 10 + 1e-9 * np.abs(f).max())
    feas = np.asarray(res.feasible)
    lo, hi = robot.f_min - res.tol, robot.f_max + res.tol
    assert np.all((f >= lo) | ~feas[..., None]) and np.all((f <= hi) | ~feas[..., None])
    viol = np.maximum(f - robot.f_max, robot.f_min - f).max(axis=-1)
    np.testing.assert_allclose(res.margin, -viol, atol=1e-12)
    assert np.all(np.asarray(res.violation)[~feas] > 0) and np.all(np.asarray(res.violation)[feas] == 0)


@pytest.mark.parametrize("name", sorted(ROBOTS))
@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), wscale=st.sampled_from([0.05, 0.3, 1.0]))
def test_equilibrium_and_limits_hypothesis(name, seed, wscale):
    """A^T f = w_c (1e-9 relative) for every result, limits for every feasible one."""
    robot, poses, w, eta = random_case(name, np.random.default_rng(seed), 40, wscale)
    res = preload_forces(robot, poses, w, eta)
    _check_invariants(robot, poses, w, res)
    ok, _ = force_distribution_exists(structure_matrix(robot, poses), w, robot.f_min, robot.f_max)
    # the exact solver's verdicts agree with the LP oracle away from the boundary
    assert np.all((res.feasible == ok) | (np.abs(res.margin) < 1e-5))


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_exact_equals_slsqp_where_slsqp_succeeds(name):
    robot, poses, w, eta = random_case(name, np.random.default_rng(7), 60)
    ex = preload_forces(robot, poses, w, eta)
    sl = preload_forces(robot, poses, w, eta, method="slsqp")
    good = sl.status == "optimal"
    assert good.sum() >= 10
    np.testing.assert_allclose(sl.forces[good], ex.forces[good], atol=1e-6, rtol=0)
    # where the exact solver proves infeasibility SLSQP must not claim success
    assert not np.any(good & (ex.status == "infeasible"))
    # SLSQP's own flag is not trusted: a violating result is reported as such
    assert np.all(sl.feasible == (sl.violation == 0))


@pytest.mark.parametrize("name", ["copacabana", "planar4", "spatial9"])
def test_exact_equals_cobyla_roughly(name):
    robot, poses, w, eta = random_case(name, np.random.default_rng(3), 6, 0.05)
    ex = preload_forces(robot, poses, w, eta)
    co = preload_forces(robot, poses, w, eta, method="cobyla")
    good = (co.status == "optimal") & ex.feasible
    assert good.any()
    np.testing.assert_allclose(co.forces[good], ex.forces[good], atol=1e-3 * robot.f_max.max())


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_exact_equals_independent_qp(name):
    """Against daqp (a separate dual active-set QP) on the same projection problem."""
    daqp = pytest.importorskip("daqp")
    robot, poses, w, eta = random_case(name, np.random.default_rng(11), 80)
    res = preload_forces(robot, poses, w, eta)
    AT = structure_matrix(robot, poses)
    for i in np.flatnonzero(res.feasible)[:40]:
        N = nullspace(AT[i])
        fp = np.linalg.pinv(AT[i]) @ w[i]
        fref = eta[i] * robot.f_max + (1 - eta[i]) * robot.f_min
        lam0 = N.T @ (fref - fp)
        x, _, flag, _ = daqp.solve(np.eye(N.shape[1]), -lam0, np.ascontiguousarray(N), robot.f_max - fp,
                                   robot.f_min - fp, np.zeros(robot.m, dtype=np.intc))  # fmt: skip
        assert flag >= 1
        np.testing.assert_allclose(res.forces[i], fp + N @ x, atol=1e-7)


def test_infeasible_gets_minimax_distribution():
    """Infeasible: forces minimise the largest violation (= -LP margin), equilibrium still holds."""
    for name in ("copacabana", "copacabana7", "spatial9", "planar10"):
        robot, poses, w, eta = random_case(name, np.random.default_rng(5), 200, 1.0)
        res = preload_forces(robot, poses, w, eta)
        bad = res.status == "infeasible"
        assert bad.sum() >= 5, name
        _, margin = force_distribution_exists(structure_matrix(robot, poses)[bad], w[bad], robot.f_min,
                                              robot.f_max)  # fmt: skip
        np.testing.assert_allclose(res.violation[bad], -margin, atol=1e-6 * robot.f_max.max())
        assert "violation" in res.message and "infeasible" in res.message


def test_single_pose_and_messages():
    robot = load_robot("copacabana")
    pose = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    res = preload_forces(robot, pose, gravity_wrench(robot, pose), 0.5)
    assert res.forces.shape == (8,) and res.lam.shape == (2,)
    assert res.status == "optimal" and res.feasible is True and isinstance(res.margin, float)
    bad = preload_forces(robot, [0.0, 0.0, 2.99, 0.0, 0.0, 0.0], gravity_wrench(robot, pose), 0.5)
    assert bad.status == "infeasible" and bad.feasible is False and bad.violation > 0
    assert f"{bad.violation:.6g} N" in bad.message
    top = [0.0, 0.0, 2.99, 0.0, 0.0, 0.0]
    sl = preload_forces(robot, top, gravity_wrench(robot, pose), 0.5, method="slsqp")
    assert sl.status == "violated" and not sl.feasible


def test_batch_equals_loop_and_eta_broadcast():
    robot = load_robot("copacabana")
    z = np.linspace(0.3, 2.9, 40)
    poses = np.zeros((40, 6))
    poses[:, 2] = z
    w = gravity_wrench(robot, poses)
    eta = np.array([0.2, 0.5, 0.8])[:, None]
    res = preload_forces(robot, poses, w, eta)
    assert res.forces.shape == (3, 40, 8) and res.status.shape == (3, 40)
    for k in range(3):
        for i in range(0, 40, 7):
            one = preload_forces(robot, poses[i], w[i], float(eta[k, 0]))
            np.testing.assert_allclose(one.forces, res.forces[k, i], atol=1e-9)
            assert one.status == res.status[k, i]
    # limits broadcast per cable and per pose
    f_max = np.linspace(600, 700, 8)
    r2 = preload_forces(robot, poses, w, 0.9, f_min=40.0, f_max=f_max)
    assert np.all(r2.forces[r2.feasible] <= f_max + 1e-6)
    # preload grows with eta where feasible
    both = res.feasible[0] & res.feasible[2]
    assert np.all(res.forces[2][both].sum(-1) > res.forces[0][both].sum(-1))


@pytest.mark.parametrize("name", ["copacabana", "copacabana7", "spatial9", "planar10"])
def test_c_and_numpy_backends_agree(name):
    if not _ccore.available():
        pytest.skip("C core not built (or CABLEROBOT_DISABLE_CCORE set)")
    robot, poses, w, eta = random_case(name, np.random.default_rng(9), 150, 0.6)
    a = preload_forces(robot, poses, w, eta, backend="c")
    b = preload_forces(robot, poses, w, eta, backend="numpy")
    np.testing.assert_array_equal(a.status, b.status)
    np.testing.assert_allclose(a.forces, b.forces, atol=1e-8)


def _path(z0: float, z1: float, step: float) -> np.ndarray:
    z = np.arange(z0, z1 + step / 2, step)
    poses = np.zeros((len(z), 6))
    poses[:, 2] = z
    return poses


def test_continuity_along_vertical_path():
    """z in [0.3, 2.0], 1 mm: forces and aligned lambda change by O(step); half the step, half the jumps."""
    robot = load_robot("copacabana")
    jumps = {}
    for step in (1e-3, 5e-4):
        poses = _path(0.3, 2.0, step)
        w = gravity_wrench(robot, poses)
        pinv, N = pseudo_inverse_and_nullspace(structure_matrix(robot, poses))
        N = align_nullspace(N)
        for eta in (0.2, 0.5, 0.8):
            res = preload_forces(robot, poses, w, eta, N=N)
            assert np.all(res.feasible)
            df = np.abs(np.diff(res.forces, axis=0)).max()
            dl = np.abs(np.diff(res.lam, axis=0)).max()
            jumps[step, eta] = (df, dl)
            assert df < 2.0 and dl < 2.0, (step, eta, df, dl)
            # lambda in the aligned basis reproduces the forces: f = A^{T+} w_c + N lam
            fp = np.einsum("kmn,kn->km", pinv, w)
            np.testing.assert_allclose(fp + np.einsum("kmr,kr->km", N, res.lam), res.forces, atol=1e-9)
    for eta in (0.2, 0.5, 0.8):
        ratio_f = jumps[5e-4, eta][0] / jumps[1e-3, eta][0]
        ratio_l = jumps[5e-4, eta][1] / jumps[1e-3, eta][1]
        assert 0.4 < ratio_f < 0.6 and 0.4 < ratio_l < 0.6, (eta, ratio_f, ratio_l)


def test_unaligned_lambda_may_jump_but_forces_do_not():
    robot = load_robot("copacabana")
    poses = _path(0.3, 2.0, 1e-3)
    w = gravity_wrench(robot, poses)
    AT = structure_matrix(robot, poses)
    N = align_nullspace(nullspace(AT))
    a = preload_forces(robot, None, w, 0.5, AT=AT)
    b = preload_forces(robot, None, w, 0.5, AT=AT, N=N)
    np.testing.assert_allclose(a.forces, b.forces, atol=1e-9)
    np.testing.assert_allclose(np.einsum("kmr,km->kr", N, a.forces), b.lam, atol=1e-8)


def test_input_errors():
    robot = load_robot("copacabana")
    pose = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    w = gravity_wrench(robot, pose)
    for eta in (-0.1, 1.1, float("nan")):
        with pytest.raises(ValueError, match="eta"):
            preload_forces(robot, pose, w, eta)
    with pytest.raises(ValueError, match=r"f_min must be < f_max.*cable 4\b"):
        preload_forces(robot, pose, w, 0.5, f_min=[50, 50, 50, 800, 50, 50, 50, 50])
    with pytest.raises(ValueError, match="f_min"):
        preload_forces(robot, pose, w, 0.5, f_min=[50.0, 60.0])
    with pytest.raises(ValueError, match="w_c"):
        preload_forces(robot, pose, w[:3], 0.5)
    with pytest.raises(ValueError, match="method"):
        preload_forces(robot, pose, w, 0.5, method="SLSQP")
    with pytest.raises(PoseError):
        preload_forces(robot, [0.0, 0.0, 1.0], w, 0.5)
    with pytest.raises(ValueError, match="broadcast"):
        preload_forces(robot, np.zeros((3, 6)) + pose, np.tile(w, (4, 1)), 0.5)
    with pytest.raises(ValueError, match="warm_start"):
        preload_forces(robot, pose, w, 0.5, method="slsqp", warm_start=[1.0, 2.0])
    with pytest.raises(ValueError, match="`N`"):
        preload_forces(robot, pose, w, 0.5, N=np.eye(8)[:, :2])


def test_low_level_single_pose_matches_robot_api():
    robot = load_robot("copacabana")
    rng = np.random.default_rng(2)
    _, poses, w, eta = random_case("copacabana", rng, 30, 0.5)
    AT = structure_matrix(robot, poses)
    res = preload_forces(robot, poses, w, eta)
    for i in range(30):
        fref = eta[i] * robot.f_max + (1 - eta[i]) * robot.f_min
        one = preload_exact(AT[i], w[i], fref, robot.f_min, robot.f_max)
        assert (int(one.status) == 0) == bool(res.feasible[i])
        np.testing.assert_allclose(one.forces, res.forces[i], atol=1e-7)
