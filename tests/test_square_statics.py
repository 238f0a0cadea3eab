"""Statics of robots without redundancy (m = n, rho = 0): the unique force distribution.

References are independent of the code under test: ``np.linalg.solve`` for ``A^{-T} w_c``, a
plain comparison with the limits, the LP oracle, finite differences for the stiffness and a
per-pose loop for the batch. Square robots are built with ``Robot.replace`` / ``select_cables``
(the schema may still refuse ``m = n`` in files).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import cablerobot as cr
from cablerobot.analysis import cable_stiffnesses, copper_losses, motor_torques, stiffness_matrix
from cablerobot.errors import PoseError
from cablerobot.statics import (
    advanced_structure_matrix,
    align_nullspace,
    eta_has_effect,
    inverse_advanced_structure_matrix,
    nullspace,
    preload_exact,
    project_preload,
    pseudo_inverse_and_nullspace,
    pseudo_inverse_and_nullspace_qr,
)
from cablerobot.statics.exact import minimax_forces

Z_TOP = 3.0
B_Z = 0.05


def suspended6() -> cr.Robot:
    """A RoboCrane/FAST-like suspended robot: 6 cables from a hexagon above to a small hexagon on the
    platform, no pulleys, 60 kg, limits 10..700 N."""
    base = cr.load_robot("copacabana").select_cables(range(6))
    ta = np.deg2rad([5.0, 55.0, 125.0, 175.0, 245.0, 295.0])
    a = np.stack([1.6 * np.cos(ta), 1.6 * np.sin(ta), np.full(6, Z_TOP)], -1)
    tb = np.deg2rad([-20.0, 80.0, 100.0, 200.0, 220.0, 320.0])
    b = np.stack([0.25 * np.cos(tb), 0.25 * np.sin(tb), np.full(6, B_Z)], -1)
    return base.replace(
        frame_anchors=a,
        platform_anchors=b,
        pulley_radii=np.zeros(6),
        f_min=np.full(6, 10.0),
        f_max=np.full(6, 700.0),
        platform_mass=60.0,
        name="suspended6",
    )


def copacabana6() -> cr.Robot:
    """copacabana's first six cables (with pulleys): full rank, mostly infeasible under gravity."""
    return cr.load_robot("copacabana").select_cables(range(6))


def pointmass3() -> cr.Robot:
    """pointmass4 without its last cable."""
    return cr.load_robot("pointmass4").select_cables([0, 1, 2])


ROBOTS = {
    "suspended6": (suspended6, [-0.4, -0.4, 0.8, -0.15, -0.15, -0.15], [0.4, 0.4, 2.2, 0.15, 0.15, 0.15]),
    "copacabana6": (copacabana6, [-0.3, -0.3, 0.6, -0.1, -0.1, -0.1], [0.3, 0.3, 1.8, 0.1, 0.1, 0.1]),
    "pointmass3": (pointmass3, [-0.4, -0.4, 0.5], [0.4, 0.4, 2.0]),
}  # fmt: skip
_CACHE: dict[str, cr.Robot] = {}


def robot_named(name: str) -> cr.Robot:
    if name not in _CACHE:
        _CACHE[name] = ROBOTS[name][0]()
    return _CACHE[name]


def case(name: str, seed: int, k: int):
    """Random interior poses and gravity plus a random disturbance (some feasible, some not)."""
    robot = robot_named(name)
    rng = np.random.default_rng(seed)
    lo, hi = (np.array(v) for v in ROBOTS[name][1:])
    poses = lo + (hi - lo) * rng.random((k, robot.pose_size))
    ext = rng.normal(0.0, 0.05 * robot.platform_mass * 9.81, (k, robot.n))
    if robot.n == 6:
        ext[:, 3:] *= 0.05
    w = cr.gravity_wrench(robot, poses, external_wrench=ext)
    return robot, poses, w


def reference(robot, poses, w):
    """``A^{-T} w_c`` by ``np.linalg.solve`` and whether it lies inside the limits (with a tolerance)."""
    AT = cr.structure_matrix(robot, poses)
    f = np.linalg.solve(AT, w[..., None])[..., 0]
    tol = 1e-7 * max(1.0, np.abs(robot.f_max).max())
    inside = np.all((f >= robot.f_min - tol) & (f <= robot.f_max + tol), axis=-1)
    margin = np.minimum(f - robot.f_min, robot.f_max - f).min(axis=-1)
    return AT, f, inside, margin


def test_square_robots_are_accepted_and_full_rank():
    for name in ROBOTS:
        robot = robot_named(name)
        assert robot.m == robot.n and robot.redundancy == 0
        _, poses, _ = case(name, 0, 50)
        AT = cr.structure_matrix(robot, poses)
        assert np.all(np.linalg.cond(AT) < 1e6)
        assert not eta_has_effect(robot)
    assert eta_has_effect(cr.load_robot("copacabana")) and eta_has_effect(cr.load_robot("planar4"))


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_nullspace_tools_with_rho_zero(name):
    robot, poses, _ = case(name, 1, 20)
    AT = cr.structure_matrix(robot, poses)
    inv = np.linalg.inv(AT)
    N = nullspace(AT)
    assert N.shape == (20, robot.m, 0)
    P, N2 = pseudo_inverse_and_nullspace(AT)
    np.testing.assert_allclose(P, inv, atol=1e-9 * np.abs(inv).max())
    assert N2.shape == (20, robot.m, 0)
    for backend in ("numpy", "auto"):
        Pq, Nq = pseudo_inverse_and_nullspace_qr(AT, backend=backend)
        np.testing.assert_allclose(Pq, inv, atol=1e-9 * np.abs(inv).max())
        assert Nq.shape == (20, robot.m, 0)
    assert align_nullspace(N).shape == N.shape
    np.testing.assert_array_equal(advanced_structure_matrix(AT, N), AT)
    np.testing.assert_allclose(inverse_advanced_structure_matrix(AT, N), inv, atol=1e-9 * np.abs(inv).max())


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_unique_distribution_equals_solve_and_feasible_iff_inside(name):
    robot, poses, w = case(name, 2, 200)
    AT, f_ref, inside, margin = reference(robot, poses, w)
    res = cr.preload_forces(robot, poses, w, 0.5)
    scale = np.abs(f_ref).max(axis=-1, keepdims=True)
    np.testing.assert_allclose(res.forces, f_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.einsum("knm,km->kn", AT, res.forces), w, atol=1e-9 * max(1, scale.max()))
    clear = np.abs(margin) > 1e-6  # away from the boundary the verdict is unambiguous
    np.testing.assert_array_equal(np.asarray(res.feasible)[clear], inside[clear])
    assert set(np.unique(res.status)) <= {"optimal", "infeasible"}
    assert np.all((res.status == "optimal") == res.feasible)
    np.testing.assert_allclose(res.margin, margin, atol=1e-9)
    assert np.all(np.asarray(res.violation)[~res.feasible] > 0)
    assert res.lam.shape == (200, 0)
    assert "m = n" in res.message and "eta" in res.message
    assert np.all(np.isfinite(res.forces))
    if name == "suspended6":
        assert 20 <= inside.sum() <= 180  # both verdicts are exercised
    # the LP oracle (independent of the solve) agrees
    ok, lp_margin = cr.force_distribution_exists(AT, w, robot.f_min, robot.f_max)
    np.testing.assert_array_equal(ok[clear], inside[clear])
    np.testing.assert_allclose(lp_margin, margin, atol=1e-5 * max(1.0, np.abs(robot.f_max).max()))


@pytest.mark.parametrize("name", ["suspended6", "pointmass3"])
def test_every_method_and_eta_give_the_same_forces(name):
    robot, poses, w = case(name, 3, 12)
    _, f_ref, _, _ = reference(robot, poses, w)
    base = cr.preload_forces(robot, poses, w, 0.5)
    for method in ("exact", "slsqp", "cobyla"):
        for eta in (0.0, 0.37, 1.0):
            res = cr.preload_forces(robot, poses, w, eta, method=method)
            np.testing.assert_allclose(res.forces, f_ref, rtol=0, atol=1e-9)
            np.testing.assert_array_equal(res.feasible, base.feasible)
            np.testing.assert_array_equal(res.status, base.status)
            assert res.method == method and "m = n" in res.message
    # eta as a broadcast batch: (3, 1) x 12 poses gives (3, 12), all rows equal
    res = cr.preload_forces(robot, poses, w, np.array([[0.0], [0.5], [1.0]]))
    assert res.forces.shape == (3, 12, robot.m) and res.lam.shape == (3, 12, 0)
    np.testing.assert_allclose(res.forces, np.broadcast_to(f_ref, (3, 12, robot.m)), atol=1e-9)


@pytest.mark.parametrize("name", sorted(ROBOTS))
@pytest.mark.parametrize("improved", [False, True])
def test_closed_forms_give_the_unique_distribution(name, improved):
    robot, poses, w = case(name, 4, 150)
    _, f_ref, inside, margin = reference(robot, poses, w)
    res = cr.closed_form_forces(robot, poses, w, improved=improved)
    ex = cr.preload_forces(robot, poses, w, 0.2)
    np.testing.assert_allclose(res.forces, f_ref, rtol=0, atol=1e-9)
    clear = np.abs(margin) > 1e-6
    np.testing.assert_array_equal(np.asarray(res.feasible)[clear], inside[clear])
    np.testing.assert_array_equal(res.feasible, ex.feasible)
    # with m = n a violated unique distribution is proven infeasible
    assert set(np.unique(res.status)) <= {"feasible", "infeasible"}
    assert np.all(res.iterations == 0) and "m = n" in res.message


def test_batch_equals_loop_and_single_pose():
    robot, poses, w = case("suspended6", 5, 6)
    poses2, w2 = poses.reshape(2, 3, 6), w.reshape(2, 3, 6)
    for fn in (
        lambda p, ww: cr.preload_forces(robot, p, ww, 0.8),
        lambda p, ww: cr.preload_forces(robot, p, ww, 0.8, method="slsqp"),
        lambda p, ww: cr.closed_form_forces(robot, p, ww, improved=True),
    ):
        batch = fn(poses2, w2)
        assert batch.forces.shape == (2, 3, 6) and np.shape(batch.feasible) == (2, 3)
        for i in range(2):
            for j in range(3):
                one = fn(poses2[i, j], w2[i, j])
                assert one.forces.shape == (6,) and np.ndim(one.feasible) == 0
                np.testing.assert_allclose(batch.forces[i, j], one.forces, atol=1e-10)
                assert batch.status[i, j] == one.status and batch.feasible[i, j] == one.feasible
    empty = cr.preload_forces(robot, poses[:0], w[:0], 0.5)
    assert empty.forces.shape == (0, 6) and empty.lam.shape == (0, 0)


@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_low_level_kernels_route_rho_zero(backend):
    robot, poses, w = case("suspended6", 6, 40)
    AT, f_ref, inside, margin = reference(robot, poses, w)
    lo, hi = np.broadcast_to(robot.f_min, (40, 6)), np.broadcast_to(robot.f_max, (40, 6))
    fr = np.full((40, 6), 123.0)
    sol = preload_exact(AT, w, fr, lo, hi, backend=backend)
    np.testing.assert_allclose(sol.forces, f_ref, atol=1e-9)
    clear = np.abs(margin) > 1e-6
    np.testing.assert_array_equal((sol.status == 0)[clear], inside[clear])
    np.testing.assert_allclose(sol.violation, -margin, atol=1e-9)
    for i in (0, 1, 2):  # the single-pose (per-cycle) path gives the same
        one = preload_exact(AT[i], w[i], fr[i], robot.f_min, robot.f_max, backend=backend)
        np.testing.assert_allclose(one.forces, f_ref[i], atol=1e-9)
        assert int(one.status) == int(sol.status[i])
    proj = project_preload(np.zeros((40, 6, 0)), f_ref, fr, lo, hi, backend=backend)
    np.testing.assert_array_equal(proj.status, sol.status)
    lam, f, t = minimax_forces(np.zeros((40, 6, 0)), f_ref, lo, hi, backend=backend)
    assert lam.shape == (40, 0)
    np.testing.assert_allclose(f, f_ref)
    np.testing.assert_allclose(t, -margin, atol=1e-9)


def test_singular_square_pose_is_a_pose_error():
    robot = robot_named("suspended6")
    flat = [0.0, 0.0, Z_TOP - B_Z, 0.0, 0.0, 0.0]  # every cable horizontal: no vertical force
    AT = cr.structure_matrix(robot, flat)
    assert np.linalg.matrix_rank(AT) < 6
    w = cr.gravity_wrench(robot, flat)
    for call in (
        lambda: cr.preload_forces(robot, flat, w, 0.5),
        lambda: cr.preload_forces(robot, flat, w, 0.5, method="cobyla"),
        lambda: cr.closed_form_forces(robot, flat, w, improved=True),
        lambda: nullspace(AT),
        lambda: preload_exact(AT, w, np.full(6, 300.0), robot.f_min, robot.f_max),
    ):
        with pytest.raises(PoseError, match="rank deficient"):
            call()
    poses = np.array([[0.0, 0.0, 1.5, 0, 0, 0], flat])
    with pytest.raises(PoseError, match=r"batch index \(1,\)"):
        cr.preload_forces(robot, poses, cr.gravity_wrench(robot, poses), 0.5)
    # point mass in the plane of its three anchors: coplanar cables
    pm = robot_named("pointmass3")
    a = pm.frame_anchors
    inplane = a.mean(axis=0)
    with pytest.raises(PoseError, match="rank deficient"):
        cr.preload_forces(pm, inplane, cr.gravity_wrench(pm, inplane), 0.5)


def _perturb(pose, dx):
    R = Rotation.from_rotvec(dx[3:]) * Rotation.from_euler("xyz", pose[3:])
    return np.concatenate([pose[:3] + dx[:3], R.as_euler("xyz")])


@pytest.mark.parametrize("name", ["suspended6", "copacabana6"])
def test_stiffness_and_energy_with_the_unique_forces(name):
    robot = robot_named(name)
    pose = np.array([0.05, -0.03, 1.4, 0.03, -0.02, 0.04])
    AT = cr.structure_matrix(robot, pose)
    f0 = np.linalg.solve(AT, cr.gravity_wrench(robot, pose))
    K = stiffness_matrix(robot, pose, f0)
    l0 = cr.cable_lengths(robot, pose)
    k = cable_stiffnesses(robot, l0, f0)

    def wrench(x):
        return cr.structure_matrix(robot, x) @ (f0 + k * (cr.cable_lengths(robot, x) - l0))

    h = 1e-6
    K_fd = np.zeros((6, 6))
    for j in range(6):
        d = np.zeros(6)
        d[j] = h
        K_fd[:, j] = -(wrench(_perturb(pose, d)) - wrench(_perturb(pose, -d))) / (2 * h)
    np.testing.assert_allclose(K, K_fd, rtol=1e-5, atol=1e-4 * np.abs(K).max())
    p = copper_losses(robot, f0)
    tau = motor_torques(robot, f0)
    np.testing.assert_allclose(p, np.sum((tau / robot.motor_torque_constant) ** 2) * robot.motor_resistance)
    assert copper_losses(robot, np.stack([f0, 2 * f0])).shape == (2,)
