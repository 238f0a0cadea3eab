"""Fuzzing the kinematics with random, near-singular and extreme poses and lengths.

Property: inverse kinematics and the structure matrix either raise
:class:`PoseError` naming a cable (or the pose argument) or return finite values
that satisfy the model's identities (unit directions, ``|C - p| = l_f``,
``l = l_f + r_p beta``, ``A^T`` columns built from ``u``). Forward kinematics
never raises for positive finite lengths, never returns NaN, and when it
reports success the lengths of its pose match the input.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import cablerobot as cr
from cablerobot.errors import PoseError

from . import strategies as fz


def _check_geometry(r: cr.Robot, pose: np.ndarray, model: str) -> cr.CableGeometry | None:
    try:
        geo = cr.cable_geometry(r, pose, model)
        AT = cr.structure_matrix(r, pose, model)
    except PoseError as exc:
        fz.assert_typed_error(exc)
        msg = str(exc)
        assert "cable" in msg or "`poses`" in msg, msg
        return None
    except Exception as exc:  # the property: nothing else escapes
        pytest.fail(f"kinematics raised {type(exc).__name__}: {exc} at pose {pose!r}")
    for name in ("lengths", "free_lengths", "unit_vectors", "platform_points", "rb", "leaving_points",
                 "swivel_angles", "wrap_angles", "rotation"):
        assert np.all(np.isfinite(getattr(geo, name))), f"{name} not finite at pose {pose!r}"
    assert np.all(np.isfinite(AT))
    scale = max(1.0, float(np.max(np.abs(geo.platform_points))), float(np.max(np.abs(r.frame_anchors))))
    assert np.all(geo.lengths > 0)
    np.testing.assert_allclose(np.linalg.norm(geo.unit_vectors, axis=-1), 1.0, atol=1e-9)
    straight = np.linalg.norm(geo.leaving_points - geo.platform_points, axis=-1)
    np.testing.assert_allclose(straight, geo.free_lengths, rtol=1e-9, atol=1e-12 * scale)
    if model == "standard" or not r.has_pulleys:
        np.testing.assert_allclose(geo.lengths, geo.free_lengths, rtol=0, atol=0)
        anchors = np.broadcast_to(r.frame_anchors, geo.leaving_points.shape)
        np.testing.assert_allclose(geo.leaving_points, anchors)
    else:
        assert np.all((geo.wrap_angles >= 0) & (geo.wrap_angles < 2 * np.pi + 1e-12))
        np.testing.assert_allclose(geo.lengths, geo.free_lengths + r.pulley_radii * geo.wrap_angles,
                                   rtol=1e-12, atol=1e-12 * scale)
        # the leaving point lies on the pulley: distance r_p from the pulley centre
        centre = r.frame_anchors + np.einsum(
            "mij,mj->mi", r.pulley_rotations,
            np.stack([np.cos(geo.swivel_angles), np.sin(geo.swivel_angles), np.zeros(r.m)], axis=-1)
            * r.pulley_radii[:, None])
        np.testing.assert_allclose(np.linalg.norm(geo.leaving_points - centre, axis=-1), r.pulley_radii,
                                   atol=1e-9 * scale)
    u = geo.unit_vectors
    if r.motion_pattern == "3R3T":
        np.testing.assert_allclose(AT[:3], u.T)
        np.testing.assert_allclose(AT[3:], np.cross(geo.rb, u).T, atol=1e-12 * scale)
    elif r.motion_pattern == "3T":
        np.testing.assert_allclose(AT, u.T)
    else:
        np.testing.assert_allclose(AT[:2], u[:, :2].T)
    return geo


@fz.examples(100)
@given(name=st.sampled_from(fz.BUNDLED), model=st.sampled_from(["pulley", "standard"]), data=st.data())
def test_inverse_kinematics_finite_or_pose_error(name, model, data):
    r = fz.robot(name)
    pose = data.draw(fz.any_poses(name))
    _check_geometry(r, pose, model)


@fz.examples(60)
@given(data=st.data())
def test_pulley_robots_near_singular(pulley_robot, data):
    """Planar and point-mass robots with pulleys (H1's fixture) at poses near the pulley axes and rims."""
    r = pulley_robot
    i = data.draw(st.integers(0, r.m - 1))
    eps = data.draw(st.sampled_from([0.0, 1e-300, 1e-12, 1e-9, 1e-6, 1e-3, 0.1]))
    t = data.draw(st.floats(-2.0, 2.0))
    d = np.array(data.draw(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3)))
    p = r.frame_anchors[i] + r.pulley_rotations[i][:, 2] * t + eps * d
    full = np.zeros(6)
    full[:3] = p - r.platform_anchors[i]
    if r.motion_pattern == "1R2T":
        full[2] = 0.0
    _check_geometry(r, full[list(r.pose_indices)], "pulley")


@fz.examples(40)
@given(name=st.sampled_from(fz.BUNDLED), k=st.integers(1, 4), data=st.data())
def test_batch_error_names_batch_index_or_matches_loop(name, k, data):
    r = fz.robot(name)
    poses = np.array([data.draw(fz.any_poses(name)) for _ in range(k)])
    try:
        batch = cr.cable_lengths(r, poses)
    except PoseError as exc:
        assert "batch index" in str(exc), str(exc)
        return
    loop = np.array([cr.cable_lengths(r, p) for p in poses])
    np.testing.assert_allclose(batch, loop, rtol=1e-12, atol=0)


@fz.examples(100)
@given(pose=st.one_of(
    st.lists(st.one_of(st.floats(), st.sampled_from([1e12, 1e13, -1e300, 5e-324])), min_size=0, max_size=8),
    st.lists(st.lists(st.floats(-2, 2), min_size=6, max_size=6), min_size=0, max_size=3)))
def test_malformed_pose_arrays(pose):
    r = fz.robot("copacabana")
    arr = np.asarray(pose, dtype=float)
    ok_shape = arr.ndim >= 1 and arr.shape[-1] == 6
    ok_values = bool(np.all(np.isfinite(arr)) and np.all(np.abs(arr) <= 1e12))
    try:
        lengths = cr.cable_lengths(r, pose)
    except PoseError as exc:
        fz.assert_typed_error(exc)
        assert not (ok_shape and ok_values) or "cable" in str(exc)
        return
    assert ok_shape and ok_values
    assert lengths.shape == (*arr.shape[:-1], r.m) and np.all(np.isfinite(lengths))


@fz.examples(25)
@given(name=st.sampled_from(fz.BUNDLED), data=st.data())
def test_forward_kinematics_of_ik(name, data):
    """FK from the lengths of a (possibly near-singular) pose: finite, and consistent when it succeeds."""
    r = fz.robot(name)
    pose = data.draw(st.one_of(fz.interior_poses(name), fz.near_singular_poses(name)))
    try:
        lengths = cr.cable_lengths(r, pose)
    except PoseError:
        return
    if np.any(lengths > 1e6):  # beyond any workspace; FK of far-away poses is covered by garbage lengths
        return
    fk = cr.forward_kinematics(r, lengths, max_iterations=50)
    _check_fk(r, fk, lengths, near=pose)


@fz.examples(25)
@given(name=st.sampled_from(fz.BUNDLED), data=st.data())
def test_forward_kinematics_garbage_lengths(name, data):
    r = fz.robot(name)
    lengths = np.array(data.draw(st.lists(
        st.one_of(st.floats(1e-9, 1e3), st.sampled_from([5e-324, 1e-300, 1e6, 1e12])),
        min_size=r.m, max_size=r.m)))
    guess = data.draw(st.one_of(st.none(), fz.any_poses(name)))
    try:
        fk = cr.forward_kinematics(r, lengths, guess=guess, max_iterations=30)
    except PoseError as exc:  # a bad guess
        assert guess is not None
        fz.assert_typed_error(exc)
        return
    _check_fk(r, fk, lengths)


def _check_fk(r: cr.Robot, fk: cr.ForwardKinematicsResult, lengths: np.ndarray,
              near: np.ndarray | None = None) -> None:
    assert np.all(np.isfinite(fk.pose)), fk
    assert np.isfinite(fk.residual)
    assert isinstance(fk.message, str) and fk.message
    if fk.success:
        assert fk.residual <= 1e-6
        try:
            np.testing.assert_allclose(cr.cable_lengths(r, fk.pose), lengths, atol=1e-6)
        except PoseError:
            # the generated pose lies exactly on a pulley rim or swivel axis (boundary of the valid set);
            # FK's angle wrapping moves it by ~1e-16 rad across that boundary
            assert near is not None and np.max(np.abs(fk.pose - near)) < 1e-9, (fk.pose, near)


@fz.examples(60)
@given(lengths=st.lists(st.one_of(st.floats(), st.sampled_from([0.0, -1.0, 1e13])), min_size=0, max_size=9))
def test_forward_kinematics_rejects_bad_lengths(lengths):
    r = fz.robot("pointmass4")
    arr = np.asarray(lengths, dtype=float)
    good = arr.shape == (r.m,) and bool(np.all(np.isfinite(arr) & (arr > 0) & (arr <= 1e12)))
    try:
        fk = cr.forward_kinematics(r, lengths, max_iterations=20)
    except ValueError as exc:
        fz.assert_typed_error(exc)
        assert not good, str(exc)
        return
    assert good
    _check_fk(r, fk, arr)


@fz.examples(40)
@given(name=st.sampled_from(fz.BUNDLED), data=st.data())
def test_motor_angle_round_trip(name, data):
    r = fz.robot(name)
    pose = data.draw(fz.interior_poses(name))
    lengths = cr.cable_lengths(r, pose)
    phi = cr.motor_angles_from_lengths(r, lengths)
    assert np.all(np.isfinite(phi))
    np.testing.assert_allclose(cr.lengths_from_motor_angles(r, phi), lengths, rtol=1e-12, atol=1e-12)
    fk = cr.forward_kinematics_from_motor_angles(r, phi)
    assert fk.success
    np.testing.assert_allclose(fk.pose, pose, atol=1e-7)
