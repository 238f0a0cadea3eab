"""Stiffness matrix: finite differences of the restoring wrench, symmetry, derived figures."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from cablerobot import cable_geometry, load_robot, structure_matrix
from cablerobot.analysis import (
    cable_stiffnesses,
    compliance_displacement,
    mass_matrix,
    natural_frequencies,
    smallest_stiffness,
    stiffness_matrix,
    stiffness_matrix_from_geometry,
    translational_stiffness,
)

POSES = {
    "copacabana": [
        [0.1, -0.2, 1.2, 0.1, -0.05, 0.2],
        [0.0, 0.0, 0.6, 0.0, 0.0, 0.0],
        [-0.3, 0.25, 1.8, -0.1, 0.1, -0.3],
    ],
    "planar4": [[0.1, 0.05, 0.1], [0.0, 0.0, 0.0], [-0.2, 0.1, -0.2]],
    "pointmass4": [[0.1, 0.2, 1.0], [0.0, 0.0, 1.2]],
}


def _perturb(robot, pose, dx):
    pose = np.asarray(pose, float)
    if robot.motion_pattern == "3R3T":  # small rotation about world axes, applied on the left
        R = Rotation.from_rotvec(dx[3:]) * Rotation.from_euler("xyz", pose[3:])
        return np.concatenate([pose[:3] + dx[:3], R.as_euler("xyz")])
    return pose + dx


def _fd_stiffness(robot, pose, f0, model, h=1e-6):
    """-d(restoring wrench)/dx by central differences; cables are springs about (l0, f0)."""
    l0 = cable_geometry(robot, pose, model).lengths
    k = cable_stiffnesses(robot, l0, f0)

    def wrench(x):
        f = f0 + k * (cable_geometry(robot, x, model).lengths - l0)
        return structure_matrix(robot, x, model) @ f

    n = robot.n
    K = np.zeros((n, n))
    for j in range(n):
        d = np.zeros(n)
        d[j] = h
        K[:, j] = -(wrench(_perturb(robot, pose, d)) - wrench(_perturb(robot, pose, -d))) / (2 * h)
    return K


def _gravity_forces(robot, pose, lam, model="pulley"):
    """Cable forces balancing the platform weight (cog at the origin): f = A^T+ w + N lam."""
    AT = structure_matrix(robot, pose, model)
    w = np.zeros(robot.n)
    w[2 if robot.motion_pattern != "1R2T" else 1] = robot.platform_mass * 9.81
    N = scipy.linalg.null_space(AT)
    return np.linalg.pinv(AT) @ w + N @ lam


@pytest.mark.parametrize("name", sorted(POSES))
@pytest.mark.parametrize("model", ["pulley", "standard"])
def test_total_and_geometric_stiffness_match_finite_differences(name, model):
    robot = load_robot(name)
    rng = np.random.default_rng(1)
    for pose in POSES[name]:
        f0 = rng.uniform(robot.f_min, robot.f_max)
        K = stiffness_matrix(robot, pose, f0, model)
        Kfd = _fd_stiffness(robot, pose, f0, model)
        scale = np.abs(K).max()
        np.testing.assert_allclose(K, Kfd, atol=1e-7 * scale)
        Kg = stiffness_matrix(robot, pose, f0, model, part="geometric")
        Kel = stiffness_matrix(robot, pose, f0, model, part="elastic")
        np.testing.assert_allclose(Kg, Kfd - Kel, atol=1e-7 * scale)
        np.testing.assert_allclose(Kel + Kg, K, rtol=1e-14, atol=1e-9)
        assert np.abs(Kg).max() > 1e-6 * scale  # the geometric part is not negligible-by-construction


@settings(max_examples=15, deadline=None)
@given(
    x=st.floats(-0.4, 0.4), y=st.floats(-0.4, 0.4), z=st.floats(0.4, 1.9),
    angles=st.tuples(*[st.floats(-0.25, 0.25)] * 3), seed=st.integers(0, 2**16),
)
def test_pulley_stiffness_matches_finite_differences_everywhere(x, y, z, angles, seed):
    robot = load_robot("copacabana")
    pose = [x, y, z, *angles]
    f0 = np.random.default_rng(seed).uniform(50.0, 700.0, robot.m)
    K = stiffness_matrix(robot, pose, f0)
    np.testing.assert_allclose(K, _fd_stiffness(robot, pose, f0, "pulley"), atol=1e-7 * np.abs(K).max())


def test_elastic_part_is_symmetric_and_uses_unstretched_length():
    robot = load_robot("copacabana")
    pose = POSES["copacabana"][0]
    f = np.linspace(60.0, 650.0, 8)
    Kel = stiffness_matrix(robot, pose, f, part="elastic")
    np.testing.assert_allclose(Kel, Kel.T, rtol=0, atol=1e-9 * np.abs(Kel).max())
    l = cable_geometry(robot, pose).lengths
    k = cable_stiffnesses(robot, l, f)
    l_u = robot.EA / k
    np.testing.assert_allclose(robot.EA / l_u * (l - l_u), f, rtol=1e-10)  # the plant's spring law
    extra = 1.5
    k_extra = cable_stiffnesses(robot, l, f, extra_lengths=extra)
    np.testing.assert_allclose(k_extra, robot.EA / ((l + extra) / (1 + f / robot.EA)), rtol=1e-14)
    assert np.all(k_extra < k)


@pytest.mark.parametrize("name", sorted(POSES))
@pytest.mark.parametrize("model", ["pulley", "standard"])
def test_symmetric_when_cables_exert_no_moment(name, model):
    robot = load_robot(name)
    for pose in POSES[name]:
        f = _gravity_forces(robot, pose, np.full(robot.redundancy, 400.0), model)
        K = stiffness_matrix(robot, pose, f, model)
        np.testing.assert_allclose(K, K.T, rtol=0, atol=1e-9 * np.abs(K).max())


def test_antisymmetric_part_is_half_the_cable_moment():
    robot = load_robot("copacabana")
    pose = POSES["copacabana"][0]
    f = np.linspace(60.0, 650.0, 8)
    K = stiffness_matrix(robot, pose, f)
    tau = (structure_matrix(robot, pose) @ f)[3:]
    anti = 0.5 * (K - K.T)
    expected = np.zeros((6, 6))
    expected[3:, 3:] = 0.5 * np.array([[0, -tau[2], tau[1]], [tau[2], 0, -tau[0]], [-tau[1], tau[0], 0]])
    np.testing.assert_allclose(anti, expected, atol=1e-9 * np.abs(K).max())


def test_batch_equals_loop_and_forces_broadcast_over_geometry():
    robot = load_robot("copacabana")
    poses = np.array(POSES["copacabana"])
    rng = np.random.default_rng(3)
    forces = rng.uniform(50, 700, (2, len(poses), 8))  # e.g. two etas at the same poses
    geo = cable_geometry(robot, poses)
    K = stiffness_matrix_from_geometry(robot, geo, forces)
    assert K.shape == (2, len(poses), 6, 6)
    for e in range(2):
        for i, pose in enumerate(poses):
            K_one = stiffness_matrix(robot, pose, forces[e, i])
            np.testing.assert_allclose(K[e, i], K_one, rtol=1e-12, atol=1e-6)


def test_translational_stiffness_and_compliance_against_inverse():
    robot = load_robot("copacabana")
    for pose in POSES["copacabana"]:
        f = _gravity_forces(robot, pose, np.array([300.0, -100.0]))
        K = stiffness_matrix(robot, pose, f)
        k_t, d = translational_stiffness(robot, K)
        C = np.linalg.inv(K)
        np.testing.assert_allclose(k_t, 1.0 / np.linalg.eigvalsh(C[:3, :3]).max(), rtol=1e-9)
        dx = np.linalg.solve(K, np.concatenate([10.0 * d, np.zeros(3)]))  # 10 N in the worst direction
        np.testing.assert_allclose(np.linalg.norm(dx[:3]), compliance_displacement(robot, K), rtol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(d), 1.0)
        lam, v = smallest_stiffness(robot, K)
        np.testing.assert_allclose(K @ v, lam * v, atol=1e-6 * np.abs(K).max())
        assert lam == pytest.approx(np.linalg.eigvalsh(K).min())


def test_mass_matrix_gives_kinetic_energy():
    robot = load_robot("copacabana").replace(platform_cog=[0.02, -0.03, 0.05])
    pose = np.array([0.1, 0.2, 1.0, 0.2, -0.1, 0.4])
    pm, pc = 2.5, np.array([0.0, 0.1, -0.2])
    M = mass_matrix(robot, pose, pm, pc)
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    R = Rotation.from_euler("xyz", pose[3:]).as_matrix()
    rng = np.random.default_rng(0)
    for _ in range(5):
        v, w = rng.normal(size=3), rng.normal(size=3)
        vc = v + np.cross(w, R @ robot.platform_cog)
        vp = v + np.cross(w, R @ pc)
        Iw = R @ robot.platform_inertia @ R.T
        T = 0.5 * robot.platform_mass * vc @ vc + 0.5 * w @ Iw @ w + 0.5 * pm * vp @ vp
        x = np.concatenate([v, w])
        assert 0.5 * x @ M @ x == pytest.approx(T, rel=1e-12)


def test_natural_frequencies_match_scipy_generalised_eigenproblem():
    robot = load_robot("copacabana")
    poses = np.array(POSES["copacabana"])
    f = np.stack([_gravity_forces(robot, p, np.array([200.0, 100.0])) for p in poses])
    K = stiffness_matrix(robot, poses, f)
    M = mass_matrix(robot, poses)
    freq = natural_frequencies(robot, K, M)
    for i in range(len(poses)):
        w = scipy.linalg.eigh(K[i], M[i], eigvals_only=True)
        np.testing.assert_allclose(freq[i], np.sqrt(w) / (2 * np.pi), rtol=1e-9)
    assert np.all(freq > 1.0)  # a stiff robot: several Hz at least


def test_planar_and_point_mass_shapes():
    for name in ("planar4", "pointmass4"):
        robot = load_robot(name)
        poses = np.array(POSES[name])
        f = np.full((len(poses), robot.m), 50.0)
        K = stiffness_matrix(robot, poses, f)
        assert K.shape == (len(poses), 3, 3)
        k_t, d = translational_stiffness(robot, K)
        assert k_t.shape == (len(poses),)
        assert d.shape == (len(poses), 2 if name == "planar4" else 3)
        assert mass_matrix(robot, poses).shape == (len(poses), 3, 3)


def test_errors_are_clear():
    robot = load_robot("copacabana")
    pose = POSES["copacabana"][0]
    with pytest.raises(ValueError, match=r"forces.*\(\.\.\., 8\)"):
        stiffness_matrix(robot, pose, np.ones(7))
    with pytest.raises(ValueError, match="non-finite"):
        stiffness_matrix(robot, pose, [np.nan] + [1.0] * 7)
    with pytest.raises(ValueError, match="part must be one of"):
        stiffness_matrix(robot, pose, np.ones(8), part="elastc")
    with pytest.raises(ValueError, match="extra_lengths"):
        stiffness_matrix(robot, pose, np.ones(8), extra_lengths=-1.0)
    with pytest.raises(ValueError, match="-EA"):  # no unstretched length: k would be 0 or negative
        cable_stiffnesses(robot, np.full(8, 2.0), np.full(8, -robot.EA[0]))
    with pytest.raises(ValueError, match="-EA"):
        stiffness_matrix(robot, pose, np.r_[np.ones(7), -2.0 * robot.EA[7]])
    with pytest.raises(ValueError, match="not positive definite"):
        natural_frequencies(robot, -np.eye(6), np.eye(6))
    with pytest.raises(ValueError, match="not stable"):
        compliance_displacement(robot, np.diag([-1.0, 1, 1, 1, 1, 1]))
    with pytest.raises(ValueError, match="test_force"):
        compliance_displacement(robot, np.eye(6), test_force=0.0)
    with pytest.raises(ValueError, match="singular"):
        translational_stiffness(robot, np.diag([1.0, 1, 1, 0, 0, 0]))
