"""Forward kinematics: FK(IK(y)) = y from lengths and from motor angles, warm start, batches,
inconsistent lengths, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cablerobot import (
    cable_lengths,
    forward_kinematics,
    forward_kinematics_from_motor_angles,
    lengths_from_motor_angles,
    motor_angles_from_lengths,
)
from cablerobot.kinematics import box_guess

POSE_TOL = 1e-9  # m and rad


@pytest.mark.parametrize("model", ["pulley", "standard"])
@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_fk_recovers_ik_pose(pulley_robot, interior_poses, model, seed):
    robot = pulley_robot
    y = interior_poses(robot, np.random.default_rng(seed))
    fk = forward_kinematics(robot, cable_lengths(robot, y, model), model=model)
    assert fk.success, fk.message
    np.testing.assert_allclose(fk.pose, y, rtol=0, atol=POSE_TOL)
    assert fk.residual <= 1e-9
    assert fk.iterations >= 1


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_fk_from_motor_angles(bundled_robot, interior_poses, seed):
    robot = bundled_robot.replace(length_offsets=np.linspace(-0.5, 0.5, bundled_robot.m))
    y = interior_poses(robot, np.random.default_rng(seed))
    phi = motor_angles_from_lengths(robot, cable_lengths(robot, y))
    fk = forward_kinematics_from_motor_angles(robot, phi)
    assert fk.success, fk.message
    np.testing.assert_allclose(fk.pose, y, rtol=0, atol=POSE_TOL)


def test_motor_angle_convention(copacabana):
    """phi grows when cable is paid out: l = l_0 + R_D phi / i_G."""
    robot = copacabana.replace(length_offsets=np.full(8, 0.25))
    l = np.linspace(1.0, 3.0, 8)
    phi = motor_angles_from_lengths(robot, l)
    np.testing.assert_allclose(phi, (l - 0.25) * 5.0 / 0.05)
    np.testing.assert_allclose(lengths_from_motor_angles(robot, phi), l, rtol=0, atol=1e-14)
    assert np.all(np.diff(phi) > 0)
    # batches keep their shape
    assert motor_angles_from_lengths(robot, np.tile(l, (2, 3, 1))).shape == (2, 3, 8)


def test_motor_angle_conversion_rejects_bad_input(copacabana):
    """One value for all cables (would broadcast silently) and NaN (would propagate) are errors."""
    with pytest.raises(ValueError, match=r"lengths.*\(\.\.\., 8\)"):
        motor_angles_from_lengths(copacabana, [3.0])
    with pytest.raises(ValueError, match=r"phi.*\(\.\.\., 8\)"):
        lengths_from_motor_angles(copacabana, np.ones((2, 1)))
    with pytest.raises(ValueError, match=r"non-finite.*cable"):
        motor_angles_from_lengths(copacabana, [3.0] * 7 + [np.nan])
    with pytest.raises(ValueError, match="non-finite"):
        lengths_from_motor_angles(copacabana, [np.inf] * 8)


def test_warm_start_converges_fast(copacabana, interior_poses):
    rng = np.random.default_rng(11)
    poses = interior_poses(copacabana, rng, 8)
    for y in poses:
        l = cable_lengths(copacabana, y)
        guess = y + rng.normal(0.0, [5e-3] * 3 + [5e-3] * 3)  # the last control-cycle pose, a few mm off
        warm = forward_kinematics(copacabana, l, guess=guess)
        cold = forward_kinematics(copacabana, l)
        assert warm.success and cold.success
        np.testing.assert_allclose(warm.pose, y, rtol=0, atol=POSE_TOL)
        # both stop on xtol = 1e-15, so the last digits decide a step or two either way;
        # a warm start from a few mm off must still converge in a handful of iterations
        assert warm.iterations <= 8


def test_batch_equals_loop(pulley_robot, interior_poses):
    robot = pulley_robot
    poses = interior_poses(robot, np.random.default_rng(12), 6)
    lengths = cable_lengths(robot, poses)
    batch = forward_kinematics(robot, lengths.reshape(2, 3, robot.m))
    assert batch.pose.shape == (2, 3, robot.pose_size)
    assert batch.success.shape == batch.residual.shape == batch.iterations.shape == (2, 3)
    assert np.all(batch.success)
    flat = forward_kinematics(robot, lengths)
    assert flat.pose.shape == (6, robot.pose_size)
    for k in range(6):
        single = forward_kinematics(robot, lengths[k])
        assert np.ndim(single.pose) == 1 and isinstance(single.success, bool)
        np.testing.assert_array_equal(single.pose, flat.pose[k])
        np.testing.assert_array_equal(single.pose, batch.pose[k // 3, k % 3])
        assert single.iterations == flat.iterations[k]
    # one guess broadcast over the batch, and a guess per element
    np.testing.assert_allclose(forward_kinematics(robot, lengths, guess=poses[0]).pose, poses, atol=POSE_TOL)
    np.testing.assert_allclose(forward_kinematics(robot, lengths, guess=poses).pose, poses, atol=POSE_TOL)


def test_inconsistent_lengths_report_failure(copacabana):
    y = np.array([0.1, 0.0, 1.2, 0.0, 0.0, 0.0])
    l = cable_lengths(copacabana, y)
    l[0] += 0.05  # 8 lengths, 6 unknowns: no pose matches
    fk = forward_kinematics(copacabana, l)
    assert not fk.success
    assert fk.residual > 1e-3
    assert np.all(np.isfinite(fk.pose))


def test_box_guess_contains_pose(bundled_robot, interior_poses):
    rng = np.random.default_rng(13)
    for y in interior_poses(bundled_robot, rng, 5):
        l = cable_lengths(bundled_robot, y, "standard")
        b = np.linalg.norm(bundled_robot.platform_anchors, axis=1)
        lo = np.max(bundled_robot.frame_anchors - (l + b)[:, None], axis=0)
        hi = np.min(bundled_robot.frame_anchors + (l + b)[:, None], axis=0)
        full = np.zeros(6)
        full[list(bundled_robot.pose_indices)] = y
        assert np.all(lo <= full[:3] + 1e-12) and np.all(full[:3] <= hi + 1e-12)
        g = box_guess(bundled_robot, l)
        assert g.shape == (bundled_robot.pose_size,)
        g_full = np.zeros(6)
        g_full[list(bundled_robot.pose_indices)] = g
        assert np.all(lo <= g_full[:3] + 1e-12) and np.all(g_full[:3] <= hi + 1e-12)


def test_suspended_robot_without_redundancy_cold_start(pointmass4):
    """m = n = 3, all anchors at z = 2.5 m: A^T is singular at the box centre (on the anchor plane), so
    the start moves along gravity and FK finds the hanging pose (the centre itself stalls at z = 2.5)."""
    robot = pointmass4.select_cables([0, 1, 2])
    rng = np.random.default_rng(21)
    for y in np.column_stack([rng.uniform(-0.4, 0.4, (10, 2)), rng.uniform(0.8, 2.0, 10)]):
        lengths = cable_lengths(robot, y)
        g = box_guess(robot, lengths)
        assert g[2] < 2.5
        fk = forward_kinematics(robot, lengths)
        assert fk.success, fk.message
        np.testing.assert_allclose(fk.pose, y, rtol=0, atol=POSE_TOL)


def test_bad_lengths_are_rejected(copacabana):
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 8\)"):
        forward_kinematics(copacabana, np.ones(6))
    with pytest.raises(ValueError, match="must be finite, positive"):
        forward_kinematics(copacabana, np.r_[np.ones(7), np.nan])
    with pytest.raises(ValueError, match="must be finite, positive"):
        forward_kinematics(copacabana, np.r_[np.ones(7), -1.0])
