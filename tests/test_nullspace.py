"""Nullspace extension: orthonormal kernel, advanced structure matrix and its inverse, alignment."""

from __future__ import annotations

import numpy as np
import pytest

from cablerobot import PoseError, load_robot, structure_matrix
from cablerobot.statics import (
    advanced_structure_matrix,
    align_nullspace,
    inverse_advanced_structure_matrix,
    nullspace,
    pseudo_inverse_and_nullspace,
)


def _poses(robot, rng, k):
    if robot.motion_pattern == "3R3T":
        return np.column_stack([rng.uniform(-0.4, 0.4, (k, 2)), rng.uniform(0.5, 1.8, k),
                                rng.uniform(-0.15, 0.15, (k, 3))])  # fmt: skip
    if robot.motion_pattern == "1R2T":
        return rng.uniform(-0.4, 0.4, (k, 3))
    return np.column_stack([rng.uniform(-0.4, 0.4, (k, 2)), rng.uniform(0.8, 2.0, k)])


@pytest.mark.parametrize("name", ["copacabana", "planar4", "pointmass4"])
def test_orthonormal_kernel_and_inverse(name):
    robot = load_robot(name)
    AT = structure_matrix(robot, _poses(robot, np.random.default_rng(0), 25))
    N = nullspace(AT)
    rho = robot.redundancy
    assert N.shape == (25, robot.m, rho)
    np.testing.assert_allclose(AT @ N, 0.0, atol=1e-12)
    eye = np.broadcast_to(np.eye(rho), (25, rho, rho))
    np.testing.assert_allclose(np.swapaxes(N, -1, -2) @ N, eye, atol=1e-12)
    pinv, N2 = pseudo_inverse_and_nullspace(AT)
    np.testing.assert_allclose(pinv, np.linalg.pinv(AT), atol=1e-10)
    np.testing.assert_allclose(N2, N)
    M = advanced_structure_matrix(AT, N)
    assert M.shape == (25, robot.m, robot.m)
    Minv = inverse_advanced_structure_matrix(AT, N)
    np.testing.assert_allclose(Minv @ M, np.broadcast_to(np.eye(robot.m), M.shape), atol=1e-10)
    np.testing.assert_allclose(Minv, np.concatenate([pinv, N], axis=-1), atol=1e-10)


def test_rank_deficient_names_batch_index_and_tolerance():
    robot = load_robot("copacabana")
    AT = structure_matrix(robot, np.array([[0, 0, 1, 0, 0, 0], [0, 0, 1.2, 0, 0, 0]], float))
    bad = AT.copy()
    bad[1, 5] = 0.0  # no cable produces a torque about z: rank 5
    with pytest.raises(PoseError, match=r"batch index \(1,\).*rank_tol = 1e-10"):
        nullspace(bad)
    with pytest.raises(PoseError, match="rank_tol"):
        nullspace(bad[1])
    nullspace(bad[0])
    with pytest.raises(ValueError, match="m >= n"):
        nullspace(np.eye(6)[:, :5])  # fewer cables than degrees of freedom
    assert nullspace(np.eye(6)).shape == (6, 0)  # m = n: an empty basis
    with pytest.raises(ValueError, match="`N`"):
        advanced_structure_matrix(AT, np.zeros((8, 3)))


def test_alignment_makes_basis_continuous():
    robot = load_robot("copacabana")
    z = np.arange(0.3, 2.0, 0.001)
    poses = np.zeros((len(z), 6))
    poses[:, 2] = z
    poses[:, 5] = 0.3 * np.sin(3 * z)  # rotation changes the basis more
    AT = structure_matrix(robot, poses)
    N = nullspace(AT)
    rng = np.random.default_rng(1)
    # scramble each basis with a random orthogonal factor (and sign flips)
    Q = np.linalg.qr(rng.normal(size=(len(z), 2, 2)))[0]
    Ns = N @ Q
    A = align_nullspace(Ns)
    np.testing.assert_allclose(A[0], Ns[0])
    np.testing.assert_allclose(AT @ A, 0.0, atol=1e-12)
    np.testing.assert_allclose(np.swapaxes(A, -1, -2) @ A, np.broadcast_to(np.eye(2), Q.shape), atol=1e-12)
    # same span
    np.testing.assert_allclose(A @ np.swapaxes(A, -1, -2), N @ np.swapaxes(N, -1, -2), atol=1e-12)
    assert np.abs(np.diff(Ns, axis=0)).max() > 0.5
    step = np.abs(np.diff(A, axis=0)).max()
    assert step < 0.01, step
    # alignment is the identity on an already aligned sequence
    np.testing.assert_allclose(align_nullspace(A), A, atol=1e-12)


@pytest.mark.parametrize("backend", ["numpy", "c"])
def test_qr_pseudo_inverse_and_nullspace(backend):
    from cablerobot import _ccore

    if backend == "c" and not _ccore.available():
        pytest.skip("C core not built (or CABLEROBOT_DISABLE_CCORE set)")
    from cablerobot import gravity_wrench, preload_forces
    from cablerobot.statics import pseudo_inverse_and_nullspace_qr

    robot = load_robot("copacabana")
    poses = _poses(robot, np.random.default_rng(4), 30)
    AT = structure_matrix(robot, poses)
    P, N = pseudo_inverse_and_nullspace_qr(AT, backend=backend)
    np.testing.assert_allclose(P, np.linalg.pinv(AT), atol=1e-10)
    np.testing.assert_allclose(AT @ N, 0.0, atol=1e-12)
    np.testing.assert_allclose(np.swapaxes(N, -1, -2) @ N, np.broadcast_to(np.eye(2), (30, 2, 2)), atol=1e-12)
    Ns = nullspace(AT)  # same span as the SVD basis
    np.testing.assert_allclose(N @ np.swapaxes(N, -1, -2), Ns @ np.swapaxes(Ns, -1, -2), atol=1e-12)
    # the result's lam is expressed in the result's basis
    w = gravity_wrench(robot, poses)
    res = preload_forces(robot, poses, w, 0.3, backend=backend)
    fp = np.einsum("kmn,kn->km", np.linalg.pinv(AT), w)
    np.testing.assert_allclose(np.einsum("kmr,km->kr", res.basis, res.forces - fp), res.lam, atol=1e-8)
    bad = AT.copy()
    bad[3, 5] = 0.0
    with pytest.raises(PoseError, match=r"batch index \(3,\)"):
        pseudo_inverse_and_nullspace_qr(bad, backend=backend)
