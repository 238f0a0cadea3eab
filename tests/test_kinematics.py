"""Inverse kinematics, structure matrix: WireX reference values, the standard-model limit,
``dl/dx = -A`` by finite differences, batch equals loop, undefined poses."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from cablerobot import (
    PoseError,
    cable_geometry,
    cable_lengths,
    load_robot,
    rotation_matrix,
    structure_matrix,
)
from cablerobot.kinematics import structure_matrix_from_geometry

REF_TOL = 1e-9  # m, rad and (dimensionless / m) for A^T: WireX reference values
FD_STEP = 1e-6  # m or rad
FD_TOL = 1e-7


def _reference_cases(community_dir):
    data = json.loads((community_dir / "wirex_reference_copacabana.json").read_text())
    for case in data["poses"]:
        pose = np.r_[case["pose_xyz_m"], np.radians(case["pose_abc_deg"])]
        yield pose, case


def test_pulley_model_matches_wirex_reference(copacabana, community_dir):
    cases = list(_reference_cases(community_dir))
    assert len(cases) == 3
    for pose, case in cases:
        geo = cable_geometry(copacabana, pose, "pulley")
        np.testing.assert_allclose(geo.lengths, case["cable_lengths_pulley_m"], rtol=0, atol=REF_TOL)
        np.testing.assert_allclose(geo.wrap_angles, case["wrap_angle_rad"], rtol=0, atol=REF_TOL)
        np.testing.assert_allclose(geo.swivel_angles, case["swivel_angle_rad"], rtol=0, atol=REF_TOL)
        np.testing.assert_allclose(
            structure_matrix(copacabana, pose), case["structure_matrix_pulley_AT"], rtol=0, atol=REF_TOL
        )
        np.testing.assert_allclose(
            cable_lengths(copacabana, pose, "standard"),
            case["cable_lengths_standard_m"],
            rtol=0,
            atol=REF_TOL,
        )


def test_reference_poses_as_one_batch(copacabana, community_dir):
    poses, cases = zip(*_reference_cases(community_dir), strict=True)
    lengths = cable_lengths(copacabana, np.array(poses))
    assert lengths.shape == (3, 8)
    np.testing.assert_allclose(lengths, [c["cable_lengths_pulley_m"] for c in cases], rtol=0, atol=REF_TOL)


def test_geometry_is_consistent(copacabana, interior_poses):
    """Leaving points are tangent points: |C - p| = l_f, u is a unit vector, l = l_f + r_p beta."""
    poses = interior_poses(copacabana, np.random.default_rng(1), 50)
    geo = cable_geometry(copacabana, poses)
    np.testing.assert_allclose(
        np.linalg.norm(geo.leaving_points - geo.platform_points, axis=-1), geo.free_lengths, atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.norm(geo.unit_vectors, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(
        geo.lengths, geo.free_lengths + copacabana.pulley_radii * geo.wrap_angles, atol=1e-12
    )
    # the leaving point lies on the pulley circle: distance r_p from its centre a + R_A Rz(gamma) [r_p, 0, 0]
    centre_local = (
        np.stack(
            [np.cos(geo.swivel_angles), np.sin(geo.swivel_angles), np.zeros_like(geo.swivel_angles)], axis=-1
        )
        * copacabana.pulley_radii[:, None]
    )
    centres = copacabana.frame_anchors + np.einsum("mij,kmj->kmi", copacabana.pulley_rotations, centre_local)
    np.testing.assert_allclose(
        np.linalg.norm(geo.leaving_points - centres, axis=-1),
        np.broadcast_to(copacabana.pulley_radii, (50, 8)),
        atol=1e-12,
    )
    # and the cable leaves tangentially: (C - M) . (p - C) = 0
    tang = np.einsum("kmi,kmi->km", geo.leaving_points - centres, geo.platform_points - geo.leaving_points)
    np.testing.assert_allclose(tang, 0.0, atol=1e-12)


@pytest.mark.parametrize("radius", [0.0, 1e-13])
def test_zero_pulley_radius_is_standard_model(copacabana, interior_poses, radius):
    robot = copacabana.replace(pulley_radii=np.full(8, radius))
    poses = interior_poses(copacabana, np.random.default_rng(2), 20)
    np.testing.assert_allclose(
        cable_lengths(robot, poses), cable_lengths(copacabana, poses, "standard"), rtol=0, atol=1e-11
    )
    np.testing.assert_allclose(
        structure_matrix(robot, poses), structure_matrix(copacabana, poses, "standard"), rtol=0, atol=1e-11
    )


def test_pulley_lengths_converge_to_standard_as_radius_shrinks(copacabana):
    pose = np.array([0.1, -0.2, 1.1, 0.05, 0.02, -0.04])
    std = cable_lengths(copacabana, pose, "standard")
    gaps = [
        np.max(np.abs(cable_lengths(copacabana.replace(pulley_radii=np.full(8, r)), pose) - std))
        for r in (1e-2, 1e-4, 1e-6)
    ]
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[2] < 1e-5  # the gap shrinks linearly with r_p (about 2 r_p)


def _perturbed(robot, pose, dx):
    """Pose moved by x = [dr; w] (spatial: R <- expm([w]x) R), in the robot's pose convention."""
    pose = np.array(pose, dtype=float)
    if robot.motion_pattern == "3R3T":
        w = dx[3:]
        W = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
        R = expm(W) @ rotation_matrix(pose[3:])
        return np.r_[pose[:3] + dx[:3], Rotation.from_matrix(R).as_euler("xyz")]
    return pose + dx  # planar [x, y, phi] and point-mass [x, y, z] are additive


def _fd_jacobian(robot, pose, model):
    J = np.empty((robot.m, robot.n))
    for k in range(robot.n):
        e = np.zeros(robot.n)
        e[k] = FD_STEP
        lp = cable_lengths(robot, _perturbed(robot, pose, e), model)
        lm = cable_lengths(robot, _perturbed(robot, pose, -e), model)
        J[:, k] = (lp - lm) / (2 * FD_STEP)
    return J


@pytest.mark.parametrize("model", ["pulley", "standard"])
@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_length_jacobian_is_minus_A(pulley_robot, interior_poses, model, seed):
    """Central finite differences of the lengths along x = [r; w] equal -A (A = (A^T)^T)."""
    robot = pulley_robot
    pose = interior_poses(robot, np.random.default_rng(seed))
    A = structure_matrix(robot, pose, model).T
    np.testing.assert_allclose(_fd_jacobian(robot, pose, model), -A, rtol=0, atol=FD_TOL)


@pytest.mark.parametrize(("rho", "vz"), [(0.05, -1.0), (0.3, -1.0), (0.02, 1.0), (0.2, 0.5), (0.9, 0.05)])
def test_pulley_model_near_the_swivel_axis(pointmass4, rho, vz):
    """Also with the platform point closer to the swivel axis than the pulley centre (rho < r_p), above or
    below the pulley: the leaving point stays a tangent point and dl/dx = -A holds."""
    rp = 0.25
    robot = pointmass4.replace(
        pulley_radii=np.full(4, rp), pulley_rotations=np.broadcast_to(np.eye(3), (4, 3, 3))
    )
    pose = robot.frame_anchors[3] + np.array([rho, 0.0, vz])  # the floor cable, swivel axis +z
    geo = cable_geometry(robot, pose)
    assert np.linalg.norm(geo.leaving_points[3] - pose) == pytest.approx(geo.free_lengths[3], abs=1e-12)
    assert 0.0 < geo.wrap_angles[3] < 2 * np.pi
    np.testing.assert_allclose(
        _fd_jacobian(robot, pose, "pulley"), -structure_matrix(robot, pose).T, rtol=0, atol=FD_TOL
    )


def test_wrap_angle_grows_continuously_across_rho_equal_rp(pointmass4):
    rp = 0.25
    robot = pointmass4.replace(
        pulley_radii=np.full(4, rp), pulley_rotations=np.broadcast_to(np.eye(3), (4, 3, 3))
    )
    rhos = np.linspace(0.2, 0.3, 101)  # below the pulley, crossing rho = r_p
    poses = robot.frame_anchors[3] + np.stack([rhos, 0 * rhos, np.full_like(rhos, -1.0)], axis=-1)
    lengths = cable_lengths(robot, poses)[:, 3]
    assert np.max(np.abs(np.diff(lengths, 2))) < 1e-6  # smooth: no kink at rho = r_p


_GEOMETRY_FIELDS = (
    "lengths",
    "free_lengths",
    "unit_vectors",
    "platform_points",
    "rb",
    "leaving_points",
    "swivel_angles",
    "wrap_angles",
    "rotation",
)


@pytest.mark.parametrize("model", ["pulley", "standard"])
def test_batch_equals_loop(pulley_robot, interior_poses, model):
    robot = pulley_robot
    poses = interior_poses(robot, np.random.default_rng(3), 6)
    flat = cable_geometry(robot, poses, model)
    nested = cable_geometry(robot, poses.reshape(2, 3, -1), model)
    assert flat.lengths.shape == (6, robot.m)
    assert nested.lengths.shape == (2, 3, robot.m)
    assert nested.unit_vectors.shape == (2, 3, robot.m, 3)
    assert nested.rotation.shape == (2, 3, 3, 3)
    AT = structure_matrix(robot, poses, model)
    assert AT.shape == (6, robot.n, robot.m)
    np.testing.assert_array_equal(
        structure_matrix(robot, poses.reshape(2, 3, -1), model), AT.reshape(2, 3, robot.n, robot.m)
    )
    for k, pose in enumerate(poses):
        single = cable_geometry(robot, pose, model)
        assert single.lengths.shape == (robot.m,)
        np.testing.assert_allclose(single.lengths, flat.lengths[k], rtol=0, atol=1e-15)
        np.testing.assert_allclose(single.unit_vectors, flat.unit_vectors[k], rtol=0, atol=1e-15)
        np.testing.assert_allclose(single.wrap_angles, flat.wrap_angles[k], rtol=0, atol=1e-15)
        np.testing.assert_allclose(structure_matrix_from_geometry(robot, single), AT[k], rtol=0, atol=1e-15)
        np.testing.assert_allclose(
            cable_lengths(robot, pose, model), nested.lengths[k // 3, k % 3], rtol=0, atol=1e-15
        )
    # a batch of one equals the first entry of the batch (every field, not only lengths/u/beta)
    one = cable_geometry(robot, poses[:1], model)
    for name in _GEOMETRY_FIELDS:
        np.testing.assert_allclose(
            getattr(one, name), getattr(flat, name)[:1], rtol=0, atol=1e-15, err_msg=name
        )


def test_structure_matrix_columns(copacabana):
    """Column i is [u_i; (R b_i) x u_i], u_i from the platform anchor towards the leaving point."""
    pose = np.array([0.2, 0.1, 1.3, 0.1, -0.05, 0.2])
    geo = cable_geometry(copacabana, pose)
    AT = structure_matrix(copacabana, pose)
    R = rotation_matrix(pose[3:])
    for i in range(copacabana.m):
        u = geo.leaving_points[i] - (pose[:3] + R @ copacabana.platform_anchors[i])
        u /= np.linalg.norm(u)
        np.testing.assert_allclose(
            AT[:, i], np.r_[u, np.cross(R @ copacabana.platform_anchors[i], u)], atol=1e-14
        )


def test_pose_inside_pulley_raises_naming_cable_and_pose(copacabana):
    i = 4
    centre = copacabana.frame_anchors[i] + copacabana.pulley_rotations[i] @ [
        copacabana.pulley_radii[i] * 0.9,
        0,
        0,
    ]
    pose = np.r_[centre - copacabana.platform_anchors[i], 0, 0, 0]
    with pytest.raises(
        PoseError, match=r"cable 5: platform anchor lies inside the pulley at pose \["
    ):
        cable_lengths(copacabana, pose)
    cable_lengths(copacabana, pose, "standard")  # the standard model is defined there


def test_pose_on_swivel_axis_raises_naming_cable_and_pose(copacabana):
    i = 2
    on_axis = copacabana.frame_anchors[i] + 0.5 * copacabana.pulley_rotations[i][:, 2]
    pose = np.r_[on_axis - copacabana.platform_anchors[i], 0, 0, 0]
    batch = np.stack([np.array([0, 0, 1.0, 0, 0, 0]), pose])
    with pytest.raises(
        PoseError, match=r"cable 3: .*swivel axis at pose \[.*\] at batch index \(1,\)"
    ):
        structure_matrix(copacabana, batch)


def test_bad_pose_shape_and_values(copacabana, planar4):
    with pytest.raises(PoseError, match=r"shape \(\.\.\., 6\).*got \(3,\)"):
        cable_lengths(copacabana, [0, 0, 1])
    with pytest.raises(PoseError, match=r"shape \(\.\.\., 3\).*1R2T"):
        cable_lengths(planar4, [0, 0, 1, 0, 0, 0])
    with pytest.raises(PoseError, match="non-finite"):
        cable_lengths(copacabana, [0, 0, np.nan, 0, 0, 0])
    with pytest.raises(ValueError, match="model must be 'pulley' or 'standard'"):
        cable_lengths(copacabana, [0, 0, 1, 0, 0, 0], model="pully")


def test_rotation_convention_matches_scipy_extrinsic_xyz():
    angles = np.random.default_rng(4).uniform(-3, 3, (10, 3))
    np.testing.assert_allclose(
        rotation_matrix(angles), Rotation.from_euler("xyz", angles).as_matrix(), atol=1e-14
    )


@pytest.mark.parametrize("pulley_robot", ["1R2T"], indirect=True)
def test_planar_robot_stays_in_plane_with_pulleys(pulley_robot, interior_poses):
    geo = cable_geometry(pulley_robot, interior_poses(pulley_robot, np.random.default_rng(5), 10))
    np.testing.assert_allclose(geo.unit_vectors[..., 2], 0.0, atol=1e-15)


def test_bundled_copacabana_loads_with_paper_values():
    r = load_robot("copacabana")
    assert (r.m, r.n, r.redundancy) == (8, 6, 2)
    assert r.platform_mass == 13.9
    np.testing.assert_array_equal(r.pulley_radii, 0.035)
    np.testing.assert_array_equal(r.f_min, 50.0)
    np.testing.assert_array_equal(r.f_max, 700.0)
    np.testing.assert_array_equal(r.drum_radii, 0.05)
    np.testing.assert_array_equal(r.gear_ratios, 5.0)
    np.testing.assert_array_equal(r.EA, 6e5)


@pytest.mark.parametrize("backend", ["numpy", "c"])
def test_fast_kernel_agrees_near_the_swivel_axis(pointmass4, backend):
    """The single-pose fast kernel uses the same (signed) wrap angle as cable_geometry."""
    from cablerobot import _ccore
    from cablerobot.kinematics.fast import FastRobot, fast_kinematics

    if backend == "c" and not _ccore.available():
        pytest.skip("C core not built")
    eye = np.broadcast_to(np.eye(3), (4, 3, 3))
    robot = pointmass4.replace(pulley_radii=np.full(4, 0.25), pulley_rotations=eye)
    fast = FastRobot.from_robot(robot)
    for offset in ([0.05, 0.0, -1.0], [0.02, 0.01, 1.0], [0.6, 0.1, 0.3]):
        pose = robot.frame_anchors[3] + np.array(offset)
        lengths, AT = fast_kinematics(fast, pose, backend)
        np.testing.assert_allclose(lengths, cable_lengths(robot, pose), rtol=0, atol=1e-12)
        np.testing.assert_allclose(AT, structure_matrix(robot, pose), rtol=0, atol=1e-12)
