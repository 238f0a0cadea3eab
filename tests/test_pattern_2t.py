"""Motion pattern "2T": a point mass in the world x-y plane, pose ``[x, y]``, n = 2 (CASPR's P_XY / P_XZ).

Lengths against independent formulas (``|a_i - [x, y, 0]|``; the pulley model reduced to the plane,
derived here from the tangent condition), ``dl/dx = -A`` by finite differences, ``FK(IK(y)) = y``
(hypothesis), batch equals loop, the fast kernels on both backends, cross-checks against the same
robot as "3T" and "1R2T", drives, statics (``A^T f = w_c``) on a robot after CASPR's 2_DoF_VSD, and
errors for wrong pose sizes.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cablerobot import (
    PoseError,
    Robot,
    cable_geometry,
    cable_lengths,
    forward_kinematics,
    gravity_wrench,
    lengths_from_motor_angles,
    motor_angles_from_lengths,
    preload_forces,
    structure_matrix,
)
from cablerobot.kinematics import box_guess, full_poses, reduce_poses
from cablerobot.kinematics.fast import _PY_KERNELS, FastRobot, _ik_numpy, fast_kinematics, resolve_backend
from cablerobot.model.robot import MOTION_PATTERNS

FD_STEP = 1e-6  # m
FD_TOL = 1e-7
POSE_TOL = 1e-9  # m
#: CASPR 2_DoF_VSD (models/.../2_DoF_VSD_cables.xml): frame anchors at the corners of a 0.47 m x 0.75 m
#: rectangle (the joint range q_min..q_max is 0.01..0.46 x 0.01..0.74), mass 1 kg, force limits 3..80 N
VSD_ANCHORS = [(0.0, 0.0), (0.47, 0.0), (0.47, 0.75), (0.0, 0.75)]
VSD_INTERIOR = ([0.06, 0.06], [0.41, 0.69])
RP = 0.02  # m, pulley radius of the pulley variant
BACKENDS = ["numpy", pytest.param("c", marks=pytest.mark.skipif(resolve_backend("auto") != "c",
                                                              reason="C core not built"))]  # fmt: skip


def _frame_from_axis(axis_xy: np.ndarray) -> np.ndarray:
    """Pulley frame with its swivel axis (z column) in the x-y plane and y along world z."""
    z = np.array([axis_xy[0], axis_xy[1], 0.0]) / math.hypot(*axis_xy)
    y = np.array([0.0, 0.0, 1.0])
    return np.column_stack([np.cross(y, z), y, z])


def make_2t(anchors, *, rp=0.0, axes=None, mass=1.0, f_min=3.0, f_max=80.0, name="vsd") -> Robot:
    """A 2T robot: frame anchors ``(m, 2)`` in the x-y plane, optional pulleys with in-plane swivel axes."""
    a = np.array([[x, y, 0.0] for x, y in anchors])
    m = len(a)
    one = np.ones(m)
    if axes is None:
        rots = np.broadcast_to(np.eye(3), (m, 3, 3))
    else:
        rots = np.array([_frame_from_axis(v) for v in axes])
    return Robot(
        name=name, motion_pattern="2T", cable_names=tuple(str(i + 1) for i in range(m)),
        frame_anchors=a, platform_anchors=np.zeros((m, 3)), pulley_radii=one * rp, pulley_rotations=rots,
        drum_radii=one * 0.02, gear_ratios=one * 3.0, motor_inertias=one * 1e-5, motor_torque_max=one * 5.0,
        motor_speed_max=one * 300.0, length_offsets=np.linspace(0.1, 0.4, m), EA=one * 1.3e4, damping=one,
        f_min=one * f_min, f_max=one * f_max, platform_mass=mass, platform_cog=np.zeros(3),
        platform_inertia=np.eye(3) * 1e-3, gravity=[0.0, -9.81, 0.0],
    )  # fmt: skip


#: swivel axes along the frame edges (the axis lines never cross the interior): +-y, as the planar fixture
EDGE_AXES = [(0.0, -1.0), (0.0, -1.0), (0.0, 1.0), (0.0, 1.0)]
#: swivel axes at 45 deg, in each corner's supporting cone (the axis line touches the frame only there)
DIAGONAL_AXES = [(1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)]

VSD = make_2t(VSD_ANCHORS)
VSD_PULLEY = make_2t(VSD_ANCHORS, rp=RP, axes=EDGE_AXES)
VSD_DIAG = make_2t(VSD_ANCHORS, rp=RP, axes=DIAGONAL_AXES)
#: pulleys left at the identity frame (swivel axis world z, out of the plane; as WireX's 2DIPAnema2)
VSD_ZAXIS = make_2t(VSD_ANCHORS, rp=RP)
TRIANGLE = make_2t([(0.0, 0.75), (0.47, 0.75), (0.235, 0.0)], name="tri")
TWO = make_2t([(0.0, 0.75), (0.47, 0.75)], name="two")  # m = n = 2, suspended
ROBOTS = {"vsd": VSD, "vsd_pulley": VSD_PULLEY, "vsd_diag": VSD_DIAG, "vsd_zaxis": VSD_ZAXIS,
          "triangle": TRIANGLE, "two": TWO}  # fmt: skip
INTERIOR = {k: VSD_INTERIOR for k in ROBOTS} | {"two": ([0.06, 0.06], [0.41, 0.6])}


def _poses(key: str, rng: np.random.Generator, k: int | None = None) -> np.ndarray:
    lo, hi = (np.array(v) for v in INTERIOR[key])
    return lo + (hi - lo) * rng.random((2,) if k is None else (k, 2))


xs = st.floats(VSD_INTERIOR[0][0], VSD_INTERIOR[1][0])
ys = st.floats(VSD_INTERIOR[0][1], VSD_INTERIOR[1][1])


# ---- independent reference: the pulley model reduced to the plane ---------------------------------
def planar_pulley(a: np.ndarray, axis: np.ndarray, rp: float, p: np.ndarray) -> tuple[float, np.ndarray]:
    """Length and leaving point of a cable over a pulley whose swivel axis ``axis`` lies in the plane.

    In the pulley's plane (coordinates along ``e``, the unit normal from the axis towards ``p``, and
    the axis ``z``) the pulley centre is ``(r_p, 0)``, the cable enters at the anchor ``(0, 0)``
    moving along ``+z`` and runs on the circle ``P(t) = (r_p (1 - cos t), r_p sin t)`` with tangent
    ``T(t) = (sin t, cos t)``. Leaving at ``t`` towards ``p``: ``p - centre = Rot(-t) (-r_p, l_f)``,
    so ``t = angle(-r_p, l_f) - angle(p - centre)`` (mod 2 pi) and ``l = l_f + r_p t``.
    """
    z = axis / np.linalg.norm(axis)
    d = p - a
    dz = float(d @ z)
    perp = d - dz * z
    e = perp / np.linalg.norm(perp)
    qe, qz = float(np.linalg.norm(perp)) - rp, dz
    lf = math.sqrt(qe * qe + qz * qz - rp * rp)
    t = (math.atan2(lf, -rp) - math.atan2(qz, qe)) % (2 * math.pi)
    return lf + rp * t, a + rp * (1 - math.cos(t)) * e + rp * math.sin(t) * z


# ---- the pattern itself ---------------------------------------------------------------------------
def test_pattern_definition_and_pose_embedding():
    assert MOTION_PATTERNS["2T"] == (2, (0, 1))
    assert (VSD.n, VSD.pose_size, VSD.m, VSD.redundancy) == (2, 2, 4, 2)
    assert (TWO.redundancy, TRIANGLE.redundancy) == (0, 1)
    y = np.random.default_rng(0).random((5, 3, 2))
    full = full_poses(VSD, y)
    assert full.shape == (5, 3, 6)
    np.testing.assert_array_equal(full[..., 2:], 0.0)
    np.testing.assert_array_equal(reduce_poses(VSD, full), y)


def test_caspr_vsd_anchors_match_the_community_file(community_dir):
    """The test robot's anchors are those of CASPR's 2_DoF_VSD ``basic`` cable set (read-only data)."""
    path = community_dir / "caspr" / "2_DoF_VSD" / "2_DoF_VSD_cables.xml"
    text = re.sub(r"<!DOCTYPE[^>]*>", "", path.read_text())  # an external DTD name only; not resolved
    basic = ET.fromstring(text).find("cable_set[@id='basic']")
    frame = [[float(v) for v in c.find("attachments")[0].findtext("location").split()] for c in basic]
    np.testing.assert_allclose(np.array(frame)[:, :2], VSD_ANCHORS)
    np.testing.assert_array_equal(np.array(frame)[:, 2], 0.0)


# ---- inverse kinematics ---------------------------------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(x=xs, y=ys)
def test_standard_lengths_are_distances_in_the_plane(x, y):
    p = np.array([x, y, 0.0])
    expected = np.linalg.norm(VSD.frame_anchors - p, axis=1)
    np.testing.assert_allclose(cable_lengths(VSD, [x, y]), expected, rtol=0, atol=1e-14)
    # the pulley robot in the standard model ignores its pulleys
    np.testing.assert_allclose(cable_lengths(VSD_PULLEY, [x, y], "standard"), expected, rtol=0, atol=1e-14)
    AT = structure_matrix(VSD, [x, y])
    np.testing.assert_allclose(AT, ((VSD.frame_anchors - p) / expected[:, None])[:, :2].T, atol=1e-14)


@pytest.mark.parametrize(("key", "axes"), [("vsd_pulley", EDGE_AXES), ("vsd_diag", DIAGONAL_AXES)])
@settings(max_examples=30, deadline=None)
@given(x=xs, y=ys)
def test_pulley_lengths_match_the_planar_formula(key, axes, x, y):
    robot = ROBOTS[key]
    p = np.array([x, y, 0.0])
    geo = cable_geometry(robot, [x, y])
    for i in range(robot.m):
        length, C = planar_pulley(robot.frame_anchors[i], np.r_[axes[i], 0.0], RP, p)
        assert geo.lengths[i] == pytest.approx(length, abs=1e-12)
        np.testing.assert_allclose(geo.leaving_points[i], C, atol=1e-12)
    # everything stays in the plane and u is the unit vector from the platform to the leaving point
    np.testing.assert_allclose(geo.unit_vectors[:, 2], 0.0, atol=1e-15)
    np.testing.assert_allclose(geo.leaving_points[:, 2], 0.0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(geo.leaving_points - p, axis=1), geo.free_lengths, atol=1e-12)
    np.testing.assert_allclose(structure_matrix(robot, [x, y]), geo.unit_vectors[:, :2].T, atol=1e-15)
    # a pulley only adds length: l >= |a - p| - r_p... and more than the straight free length
    assert np.all(geo.lengths >= geo.free_lengths)


def test_pulley_lengths_tend_to_the_standard_model():
    y = np.array([0.2, 0.3])
    ref = cable_lengths(VSD, y)
    gaps = [np.max(np.abs(cable_lengths(make_2t(VSD_ANCHORS, rp=r, axes=EDGE_AXES), y) - ref))
            for r in (1e-2, 1e-4, 1e-6)]  # fmt: skip
    assert gaps[0] > gaps[1] > gaps[2] and gaps[2] < 1e-5


@pytest.mark.parametrize("key", ["vsd", "vsd_pulley", "vsd_diag", "vsd_zaxis", "triangle", "two"])
@pytest.mark.parametrize("model", ["pulley", "standard"])
def test_length_jacobian_is_minus_A(key, model):
    robot = ROBOTS[key]
    for pose in _poses(key, np.random.default_rng(1), 8):
        J = np.column_stack([
            (cable_lengths(robot, pose + e, model) - cable_lengths(robot, pose - e, model)) / (2 * FD_STEP)
            for e in np.eye(2) * FD_STEP
        ])  # fmt: skip
        np.testing.assert_allclose(J, -structure_matrix(robot, pose, model).T, rtol=0, atol=FD_TOL)


@pytest.mark.parametrize("model", ["pulley", "standard"])
def test_same_as_the_robot_as_3t_and_as_1r2t(model):
    """A 2T robot is a 3T robot held at z = 0 and a 1R2T robot (zero platform anchors) at phi = 0."""
    poses = _poses("vsd_pulley", np.random.default_rng(2), 20)
    for robot in (VSD_PULLEY, VSD_ZAXIS):
        as3t = robot.replace(motion_pattern="3T")
        as1r2t = robot.replace(motion_pattern="1R2T")
        p3 = np.column_stack([poses, np.zeros(20)])
        np.testing.assert_array_equal(cable_lengths(robot, poses, model), cable_lengths(as3t, p3, model))
        np.testing.assert_array_equal(cable_lengths(robot, poses, model), cable_lengths(as1r2t, p3, model))
        AT = structure_matrix(robot, poses, model)
        assert AT.shape == (20, 2, 4)
        np.testing.assert_array_equal(AT, structure_matrix(as3t, p3, model)[:, :2])
        np.testing.assert_array_equal(AT, structure_matrix(as1r2t, p3, model)[:, :2])


@pytest.mark.parametrize("key", ["vsd", "vsd_pulley", "two"])
def test_batch_equals_loop(key):
    robot = ROBOTS[key]
    poses = _poses(key, np.random.default_rng(3), 12).reshape(3, 4, 2)
    L, AT = cable_lengths(robot, poses), structure_matrix(robot, poses)
    assert L.shape == (3, 4, robot.m) and AT.shape == (3, 4, 2, robot.m)
    for idx in np.ndindex(3, 4):
        np.testing.assert_array_equal(L[idx], cable_lengths(robot, poses[idx]))
        np.testing.assert_array_equal(AT[idx], structure_matrix(robot, poses[idx]))
    fk = forward_kinematics(robot, L[:2, :2])
    assert fk.pose.shape == (2, 2, 2) and fk.success.shape == (2, 2)
    for idx in np.ndindex(2, 2):
        one = forward_kinematics(robot, L[idx])
        np.testing.assert_array_equal(fk.pose[idx], one.pose)


# ---- forward kinematics ---------------------------------------------------------------------------
@pytest.mark.parametrize("key", ["vsd", "vsd_pulley", "vsd_diag", "vsd_zaxis", "triangle", "two"])
@pytest.mark.parametrize("model", ["pulley", "standard"])
@settings(max_examples=10, deadline=None)
@given(data=st.data())
def test_fk_recovers_ik_pose(key, model, data):
    """Cold start from the box (for m = n = 2 the box centre is on the anchor line: the start moves
    along gravity and FK finds the hanging solution)."""
    robot = ROBOTS[key]
    lo, hi = INTERIOR[key]
    y = np.array([data.draw(st.floats(lo[0], hi[0])), data.draw(st.floats(lo[1], hi[1]))])
    fk = forward_kinematics(robot, cable_lengths(robot, y, model), model=model)
    assert fk.success, fk.message
    np.testing.assert_allclose(fk.pose, y, rtol=0, atol=POSE_TOL)
    assert fk.residual <= 1e-9


def test_two_cables_mirror_solution_and_box_guess():
    y = np.array([0.3, 0.2])
    lengths = cable_lengths(TWO, y, "standard")
    g = box_guess(TWO, lengths, "standard")
    assert g[1] < 0.75  # moved from the anchor line (singular A^T) to the gravity side
    mirror = forward_kinematics(TWO, lengths, guess=[0.3, 1.2], model="standard")
    assert mirror.success
    np.testing.assert_allclose(mirror.pose, [0.3, 1.3], atol=POSE_TOL)  # reflected across y = 0.75
    # a regular robot keeps the box centre
    np.testing.assert_allclose(box_guess(VSD, cable_lengths(VSD, y)), [0.235, 0.375], atol=0.2)


def test_fk_from_drives_round_trip():
    y = np.array([0.12, 0.51])
    L = cable_lengths(VSD_PULLEY, y)
    phi = motor_angles_from_lengths(VSD_PULLEY, L)
    # l = l_0 + R_D phi / i_G, phi grows when cable is paid out
    np.testing.assert_allclose(VSD_PULLEY.length_offsets + 0.02 * phi / 3.0, L, atol=1e-14)
    np.testing.assert_allclose(lengths_from_motor_angles(VSD_PULLEY, phi), L, atol=1e-14)
    from cablerobot import forward_kinematics_from_motor_angles

    fk = forward_kinematics_from_motor_angles(VSD_PULLEY, phi)
    assert fk.success
    np.testing.assert_allclose(fk.pose, y, atol=POSE_TOL)


# ---- fast kernels ---------------------------------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("key", ["vsd", "vsd_pulley", "vsd_diag", "vsd_zaxis", "two"])
@pytest.mark.parametrize("model", ["pulley", "standard"])
def test_fast_kinematics_equals_reference(key, backend, model):
    robot = ROBOTS[key]
    fr = FastRobot.from_robot(robot, model)
    assert fr.pattern == 3 and fr.n == 2
    for pose in _poses(key, np.random.default_rng(4), 20):
        lengths, AT = fast_kinematics(fr, pose, backend)
        assert AT.shape == (2, robot.m)
        np.testing.assert_allclose(lengths, cable_lengths(robot, pose, model), rtol=0, atol=1e-12)
        np.testing.assert_allclose(AT, structure_matrix(robot, pose, model), rtol=0, atol=1e-12)


def test_plain_python_loop_kernel_equals_numpy_for_2t():
    fr = FastRobot.from_robot(VSD_DIAG)
    pose6 = full_poses(VSD_DIAG, [0.3, 0.25])
    outs = []
    for kern in (_PY_KERNELS["_ik_loops"], _ik_numpy):
        lengths, AT = np.empty(4), np.empty((2, 4))
        assert kern(pose6, fr.frame_anchors, fr.platform_anchors, fr.pulley_radii, fr.pulley_rotations,
                    fr.pattern, 1e-9, lengths, AT) == 0  # fmt: skip
        outs.append((lengths, AT))
    np.testing.assert_allclose(outs[0][0], outs[1][0], atol=1e-13)
    np.testing.assert_allclose(outs[0][1], outs[1][1], atol=1e-13)


# ---- errors ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
def test_wrong_pose_sizes_name_the_expected_size(backend):
    for bad in ([0.1, 0.2, 0.0], [0.1], [0.1, 0.2, 0.0, 0.0, 0.0, 0.0]):
        for f in (cable_lengths, structure_matrix, gravity_wrench):
            with pytest.raises(PoseError, match=r"shape \(\.\.\., 2\).*2T.*\[x, y\].*got \(" + str(len(bad))):
                f(VSD, bad)
        with pytest.raises(PoseError, match=r"shape \(2,\) \(\[x, y\]\), got \(" + str(len(bad))):
            fast_kinematics(FastRobot.from_robot(VSD), bad, backend)
    with pytest.raises(PoseError, match=r"`guess` with shape \(\.\.\., 2\)"):
        forward_kinematics(VSD, cable_lengths(VSD, [0.2, 0.2]), guess=[0.2, 0.2, 0.0])
    with pytest.raises(PoseError, match="cable 3: platform anchor coincides with frame anchor"):
        cable_lengths(VSD, [0.47, 0.75])
    with pytest.raises(PoseError, match="cable 3: platform anchor coincides with frame anchor"):
        fast_kinematics(FastRobot.from_robot(VSD), [0.47, 0.75], backend)
    with pytest.raises(PoseError, match=r"cable 1: platform anchor lies on the pulley's swivel axis"):
        cable_lengths(VSD_PULLEY, [0.0, 0.3])  # on the frame edge x = 0: cable 1's swivel axis line


def test_pose_errors_show_the_pose_as_given():
    """The pose in the message is the user's [x, y] (as in fast_kinematics), not the internal 6-vector."""
    expected = r" at pose \[0.47 0.75\] at batch index \(1,\)$"
    with pytest.raises(PoseError, match="cable 3: platform anchor coincides with frame anchor" + expected):
        cable_lengths(VSD, [[0.2, 0.2], [0.47, 0.75]])
    with pytest.raises(PoseError, match=r"swivel axis at pose \[0.  0.3\]$"):
        structure_matrix(VSD_PULLEY, [0.0, 0.3])


# ---- statics --------------------------------------------------------------------------------------
def test_vsd_forces_balance_gravity_within_limits():
    """CASPR 2_DoF_VSD-like robot at an interior pose (q_initial = [0.235, 0.375]): A^T f = w_c."""
    for robot in (VSD, VSD_PULLEY):
        for y in ([0.235, 0.375], [0.1, 0.6], [0.4, 0.1]):
            w = gravity_wrench(robot, y)
            np.testing.assert_allclose(w, [0.0, 9.81], atol=1e-12)  # w_c = -m g, g = [0, -9.81]
            AT = structure_matrix(robot, y)
            for eta in (0.0, 0.5, 1.0):
                res = preload_forces(robot, y, w, eta=eta)
                assert res.feasible, res.message
                np.testing.assert_allclose(AT @ res.forces, w, atol=1e-9)
                assert np.all(res.forces >= robot.f_min - 1e-9) and np.all(res.forces <= robot.f_max + 1e-9)
            # eta = 0.5 with no active bound is the closed form f = f_m - A^T+ (A^T f_m - w_c) (DESIGN 3.3)
            fm = 0.5 * (robot.f_min + robot.f_max)
            cf = fm - np.linalg.pinv(AT) @ (AT @ fm - w)
            if np.all((cf > robot.f_min) & (cf < robot.f_max)):
                np.testing.assert_allclose(preload_forces(robot, y, w, eta=0.5).forces, cf, atol=1e-8)


def test_statics_without_and_with_one_redundant_cable():
    y = np.array([0.2, 0.35])
    w = gravity_wrench(TWO, y)
    res = preload_forces(TWO, y, w, eta=0.5)  # m = n: the unique distribution
    np.testing.assert_allclose(res.forces, np.linalg.solve(structure_matrix(TWO, y), w), rtol=1e-10)
    assert res.feasible == bool(np.all((res.forces >= TWO.f_min) & (res.forces <= TWO.f_max)))
    res3 = preload_forces(TRIANGLE, y, gravity_wrench(TRIANGLE, y), eta=0.5)
    assert res3.feasible
    np.testing.assert_allclose(structure_matrix(TRIANGLE, y) @ res3.forces, [0.0, 9.81], atol=1e-9)


def test_stiffness_is_the_xy_block_of_the_3t_robot():
    from cablerobot import stiffness_matrix

    y = np.array([0.15, 0.45])
    f = np.array([20.0, 30.0, 40.0, 25.0])
    K = stiffness_matrix(VSD_PULLEY, y, f)
    K3 = stiffness_matrix(VSD_PULLEY.replace(motion_pattern="3T"), np.r_[y, 0.0], f)
    assert K.shape == (2, 2)
    np.testing.assert_allclose(K, K3[:2, :2], rtol=1e-12, atol=1e-9)


# ---- the pattern branches elsewhere (minimal edits for 2T) ----------------------------------------
def test_other_modules_handle_2t():
    from cablerobot.analysis.stiffness_figures import translational_stiffness
    from cablerobot.cli.info import format_robot_summary
    from cablerobot.cli.kinematics import format_kinematics
    from cablerobot.simulation.mismatch import Mismatch, perturbed_robot
    from cablerobot.studies.workspace import vertical_path_poses

    text = format_kinematics(VSD_PULLEY, [0.2, 0.3])
    assert "pose: x = 0.2 m, y = 0.3 m" in text
    assert "structure matrix A^T (2 x 4)" in text
    rows = [ln.split()[0] for ln in text.splitlines() if ln.startswith(("f_", "m_"))]
    assert rows == ["f_x", "f_y"]
    assert "2T (point mass, x-y plane)" in format_robot_summary(VSD)
    plant = perturbed_robot(VSD, Mismatch(), seed=1)
    assert np.any(plant.frame_anchors[:, :2] != VSD.frame_anchors[:, :2])
    np.testing.assert_array_equal(plant.frame_anchors[:, 2], 0.0)  # stays in the plane
    np.testing.assert_array_equal(plant.platform_anchors[:, 2], 0.0)
    # a point mass stays one point: its anchor error is one offset shared by every cable
    offsets = plant.platform_anchors - VSD.platform_anchors
    assert np.any(offsets != 0.0) and np.all(offsets == offsets[0])
    from cablerobot import load_robot

    pm = load_robot("pointmass4")
    moved = perturbed_robot(pm, Mismatch(), seed=2).platform_anchors - pm.platform_anchors
    assert np.all(moved == moved[0]) and np.any(moved[0] != 0.0)
    k, d = translational_stiffness(VSD, np.diag([3.0, 1.0]))
    assert float(k) == 1.0 and np.abs(d).tolist() == [0.0, 1.0]
    with pytest.raises(ValueError, match="vertical path in z"):
        vertical_path_poses(VSD, count=3)
