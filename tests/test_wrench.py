"""gravity_wrench: the sign convention, payload torques, planar/point-mass reductions, errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cablerobot import cable_geometry, gravity_wrench, load_robot, preload_forces, structure_matrix


def test_platform_at_rest_is_mg_up():
    robot = load_robot("copacabana")
    poses = np.array([[0, 0, 1, 0, 0, 0], [0.2, -0.1, 1.5, 0.1, -0.2, 0.3]], dtype=float)
    w = gravity_wrench(robot, poses)
    np.testing.assert_allclose(w, [[0, 0, 13.9 * 9.81, 0, 0, 0]] * 2, atol=1e-12)


def test_payload_torque_about_reference_point():
    robot = load_robot("copacabana")
    pose = np.array([0.1, 0.2, 1.0, 0.2, -0.1, 0.4])
    cog = np.array([0.05, -0.02, 0.1])
    m = 3.0
    R = Rotation.from_euler("xyz", pose[3:]).as_matrix()
    g = np.array([0, 0, -9.81])
    expected = -np.concatenate([(13.9 + m) * g, np.cross(R @ cog, m * g)])
    np.testing.assert_allclose(gravity_wrench(robot, pose, m, cog), expected, atol=1e-12)
    ext = np.array([1.0, -2.0, 3.0, 0.1, 0.2, -0.3])
    np.testing.assert_allclose(gravity_wrench(robot, pose, m, cog, ext), expected - ext, atol=1e-12)
    # default payload cog = platform cog (origin here): no torque
    np.testing.assert_allclose(gravity_wrench(robot, pose, m)[3:], 0.0, atol=1e-12)


def test_platform_cog_off_the_reference_point_gives_a_rotated_torque():
    """The platform's own centre of gravity (not only the payload's) is rotated and gives a torque."""
    cog = np.array([0.1, -0.04, 0.03])
    robot = load_robot("copacabana").replace(platform_cog=cog)
    pose = np.array([0.1, 0.2, 1.0, 0.2, -0.1, 0.5])
    R = Rotation.from_euler("xyz", pose[3:]).as_matrix()
    g = np.array([0, 0, -9.81])
    expected = -np.concatenate([13.9 * g, np.cross(R @ cog, 13.9 * g)])
    np.testing.assert_allclose(gravity_wrench(robot, pose), expected, atol=1e-12)
    assert np.abs(expected[3:5]).min() > 0.1  # the torque is really there
    # payload without its own cog sits at the platform's cog
    np.testing.assert_allclose(gravity_wrench(robot, pose, 2.0), expected * (15.9 / 13.9), atol=1e-12)


def test_cable_forces_balance_gravity_physically():
    """Sum of f_i u_i plus the weight vanishes, and so does the torque about r: independent of A^T."""
    robot = load_robot("copacabana")
    pose = np.array([0.1, -0.2, 1.2, 0.1, -0.05, 0.2])
    cog = np.array([0.03, 0.01, -0.05])
    res = preload_forces(robot, pose, gravity_wrench(robot, pose, 2.0, cog), 0.3)
    geo = cable_geometry(robot, pose)
    F = res.forces[:, None] * geo.unit_vectors
    g = robot.gravity
    R = geo.rotation
    np.testing.assert_allclose(F.sum(0) + (robot.platform_mass + 2.0) * g, 0.0, atol=1e-9)
    torque = np.cross(geo.rb, F).sum(0) + np.cross(R @ cog, 2.0 * g)
    np.testing.assert_allclose(torque, 0.0, atol=1e-9)


def test_planar_and_point_mass():
    planar = load_robot("planar4")
    pose = np.array([0.1, 0.2, 0.3])
    cog = np.array([0.05, 0.0, 0.0])
    w = gravity_wrench(planar, pose, 1.0, cog)
    R = Rotation.from_euler("z", 0.3).as_matrix()
    g = np.array([0, -9.81, 0])
    mz = np.cross(R @ cog, 1.0 * g)[2]
    np.testing.assert_allclose(w, [0.0, 3.0 * 9.81, -mz], atol=1e-12)
    pm = load_robot("pointmass4")
    np.testing.assert_allclose(gravity_wrench(pm, [0.1, 0.2, 1.0], 0.5), [0, 0, 1.5 * 9.81], atol=1e-12)
    # planar: A^T f = w_c with forces in the plane
    res = preload_forces(planar, pose, w, 0.5)
    np.testing.assert_allclose(structure_matrix(planar, pose) @ res.forces, w, atol=1e-9)


def test_batch_equals_loop():
    robot = load_robot("copacabana")
    rng = np.random.default_rng(0)
    poses = np.column_stack(
        [rng.uniform(-0.3, 0.3, (20, 2)), rng.uniform(0.5, 1.5, 20), rng.uniform(-0.2, 0.2, (20, 3))]
    )
    mass = rng.uniform(0, 5, 20)
    cog = rng.uniform(-0.1, 0.1, (20, 3))
    ext = rng.normal(size=(20, 6))
    w = gravity_wrench(robot, poses, mass, cog, ext)
    for i in range(20):
        np.testing.assert_allclose(w[i], gravity_wrench(robot, poses[i], mass[i], cog[i], ext[i]), atol=1e-12)


def test_errors():
    robot = load_robot("copacabana")
    pose = [0, 0, 1, 0, 0, 0]
    with pytest.raises(ValueError, match="payload_mass"):
        gravity_wrench(robot, pose, -1.0)
    with pytest.raises(ValueError, match="payload_cog"):
        gravity_wrench(robot, pose, 1.0, [0.1, 0.2])
    with pytest.raises(ValueError, match="external_wrench"):
        gravity_wrench(robot, pose, external_wrench=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="external_wrench"):
        gravity_wrench(load_robot("planar4"), [0, 0, 0], external_wrench=np.zeros(6))
