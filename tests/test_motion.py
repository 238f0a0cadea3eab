"""Waypoint paths, their timing, timed trajectories and the trajectory files (cablerobot.motion)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from cablerobot.model.io import load_robot
from cablerobot.motion import (
    ArcTo,
    Dwell,
    LineTo,
    MotionError,
    PathLimits,
    TimedTrajectory,
    build_path,
    load_pose_csv,
    load_waypoints,
    plan_timing,
    time_path,
)

LIM = PathLimits(v_max=0.4, a_max=1.5, j_max=20.0)
RATE = 2000.0
H = 1.0 / RATE

# a spatial path with lines, an arc, blends everywhere and rotation along the way
START6 = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
MOVES6 = [
    LineTo([0.4, 0.0, 1.0, 0.1, 0.0, 0.3]),
    LineTo([0.4, 0.3, 1.1, 0.1, -0.2, 0.3], speed=0.25),
    ArcTo([0.1, 0.3, 1.1, 0.0, 0.0, 0.0], centre=[0.25, 0.3, 1.1], normal=[0, 0, 1]),
    LineTo([0.1, 0.0, 0.9, 0.0, 0.1, -0.4]),
]
BLEND = 0.05


@pytest.fixture(scope="module")
def spatial():
    path = build_path(START6, MOVES6, "3R3T", blend=BLEND)
    return path, time_path(path, LIM, RATE), plan_timing(path, LIM)


# -- the geometric path ----------------------------------------------------------------------------

def test_path_has_the_expected_spans(spatial):
    path, _, timing = spatial
    assert [sp.kind for sp in path.spans] == ["line", "blend", "line", "blend", "arc", "blend", "line"]
    assert not any(path.stop_after)
    assert timing.joint_speed[0] == 0.0 and timing.joint_speed[-1] == 0.0
    assert np.all(timing.joint_speed[1:-1] > 0.0)


def test_derivatives_are_those_of_the_pose(spatial):
    path = spatial[0]
    s = np.linspace(1e-4, path.length - 1e-4, 2001)
    h = 1e-6
    pt, plus, minus = path.evaluate(s), path.evaluate(s + h), path.evaluate(s - h)
    assert np.abs((plus.pose - minus.pose) / (2 * h) - pt.d_ds).max() < 1e-6
    assert np.abs((plus.d_ds - minus.d_ds) / (2 * h) - pt.d2_ds2).max() < 1e-4


def test_continuity_at_joints_and_blends(spatial):
    path = spatial[0]
    eps = 1e-9
    for s in path.joints():
        a, b = path.evaluate(s - eps), path.evaluate(s + eps)
        assert np.abs(a.pose - b.pose).max() < 1e-8
        assert np.abs(a.d_ds - b.d_ds).max() < 1e-7
        assert np.abs(a.d2_ds2 - b.d2_ds2).max() < 1e-6  # C2: every joint here is a blend end


def test_blends_stay_within_the_blend_radius_of_the_corner(spatial):
    path = spatial[0]
    corners = [np.array(m.pose[:3]) for m in MOVES6[:-1]]
    blends = [k for k, sp in enumerate(path.spans) if sp.kind == "blend"]
    assert len(blends) == len(corners)
    for k, corner in zip(blends, corners, strict=True):
        s = np.linspace(path.s_start[k], path.s_start[k + 1], 501)
        dist = np.linalg.norm(path.evaluate(s).pose[:, :3] - corner, axis=1)
        assert dist.max() <= BLEND + 1e-12
        assert dist.min() > 0.01 * BLEND  # the corner is cut (the joint line -> arc is close to tangent)
    # a pure translation: the blend starts and ends at the blend radius from the corner
    path = build_path([0.0, 0.0], [LineTo([0.5, 0.0]), LineTo([0.5, 0.5])], "2T", blend=BLEND)
    s = np.linspace(path.s_start[1], path.s_start[2], 501)
    dist = np.linalg.norm(path.evaluate(s).pose - [0.5, 0.0], axis=1)
    assert dist.max() <= BLEND * (1 + 1e-12)
    assert dist[0] == pytest.approx(BLEND, rel=1e-12) and dist[-1] == pytest.approx(BLEND, rel=1e-12)
    assert dist.min() == pytest.approx(0.1875 * np.sqrt(2) * BLEND, rel=1e-9)  # hand-checked midpoint


def test_orientation_is_slerp_along_a_line():
    a, b = [0.1, -0.3, 0.5], [-0.4, 0.6, 2.5]
    path = build_path([0, 0, 1, *a], [LineTo([1, 0, 1, *b])], "3R3T")
    s = np.linspace(0.0, path.length, 41)
    rots = Rotation.from_euler("xyz", [a, b])
    want = Slerp([0.0, path.length], rots)(s)
    got = Rotation.from_euler("xyz", path.evaluate(s).pose[:, 3:])
    assert np.abs((got.inv() * want).magnitude()).max() < 1e-12
    # position and rotation progress uniformly: s^2 = |dr|^2 + (1 m/rad * angle)^2
    angle = (rots[0].inv() * rots[1]).magnitude()
    assert path.length == pytest.approx(np.hypot(1.0, angle), rel=1e-12)


def test_euler_angles_are_continuous_across_pi():
    path = build_path([0, 0, 1, 0, 0, 3.0], [LineTo([0, 0, 1, 0, 0, -3.0])], "3R3T")
    gam = path.evaluate(np.linspace(0, path.length, 101)).pose[:, 5]
    assert np.all(np.diff(gam) > 0) and gam[-1] == pytest.approx(2 * np.pi - 3.0)


def test_planar_phi_is_linear_over_several_turns():
    path = build_path([0.0, 0.0, 0.0], [LineTo([0.0, 0.0, 4 * np.pi])], "1R2T")
    pt = path.evaluate(np.linspace(0, path.length, 9))
    assert pt.pose[:, 2] == pytest.approx(np.linspace(0, 4 * np.pi, 9))
    assert np.all(pt.d2_ds2 == 0.0)


def test_unblended_corner_is_a_stop_and_tangent_joint_is_not():
    moves = [LineTo([0.5, 0.0]), LineTo([0.5, 0.5]), ArcTo([0.0, 1.0], centre=[0.0, 0.5, 0.0])]
    path = build_path([0.0, 0.0], moves, "2T")
    assert path.stop_after == (True, False)
    tr = time_path(path, LIM, RATE)
    i = np.argmin(np.linalg.norm(tr.poses - [0.5, 0.0], axis=1))
    assert np.abs(tr.velocities[i]).max() < 1e-3


# -- timing ----------------------------------------------------------------------------------------

def test_velocities_and_accelerations_equal_finite_differences(spatial):
    _, tr, _ = spatial
    fd_v = (tr.poses[2:] - tr.poses[:-2]) / (2 * H)
    fd_a = (tr.velocities[2:] - tr.velocities[:-2]) / (2 * H)
    assert np.abs(fd_v - tr.velocities[1:-1]).max() < 1e-5
    # jerk jumps (bang-bang profile) leave an error of j_max * h / 4 at the switching samples
    assert np.abs(fd_a - tr.accelerations[1:-1]).max() < 0.01
    # and so the accelerations are continuous: no step between samples beyond what jerk allows
    assert np.abs(np.diff(tr.accelerations, axis=0)).max() < 0.05


def test_path_limits_are_respected(spatial):
    path, tr, timing = spatial
    t = np.linspace(0, timing.duration, 50001)
    s, sd, sdd, sddd = timing.state(t)
    assert np.all(np.diff(s) >= -1e-12) and sd.min() >= -1e-9
    assert sd.max() <= LIM.v_max * (1 + 1e-9)
    assert np.abs(sdd).max() <= LIM.a_max * (1 + 1e-9)
    assert np.abs(sddd).max() <= LIM.j_max * (1 + 1e-9)
    # the numerical jerk of s agrees
    assert np.abs(np.diff(sdd) / np.diff(t)).max() <= LIM.j_max * (1 + 1e-6)
    # the programmed speed of the second move and the arc's normal acceleration bound
    k = path.span_index(s)
    assert sd[k == 2].max() <= 0.25 * (1 + 1e-9)
    assert np.all(timing.speed_limit <= LIM.v_max)
    assert tr.poses[-1] == pytest.approx(path.end, abs=1e-12)
    assert np.abs(tr.velocities[-1]).max() < 1e-12


def test_straight_line_limits_on_the_sampled_poses():
    moves = [LineTo([0.3, 0.0, 1.0]), LineTo([0.6, 0.0, 1.0], speed=0.1), LineTo([1.5, 0.0, 1.0])]
    path = build_path([0.0, 0.0, 1.0], moves, "3T")
    assert path.stop_after == (False, False)  # collinear joints are passed at speed
    tr = time_path(path, LIM, RATE)
    v, a = tr.velocities[:, 0], tr.accelerations[:, 0]
    jerk = np.diff(a) / H
    assert np.abs(v).max() <= LIM.v_max * (1 + 1e-9) and np.abs(v).max() > 0.99 * LIM.v_max
    assert np.abs(a).max() <= LIM.a_max * (1 + 1e-9)
    assert np.abs(jerk).max() <= LIM.j_max * (1 + 1e-6)
    slow = (tr.poses[:, 0] > 0.3 + 1e-9) & (tr.poses[:, 0] < 0.6 - 1e-9)
    assert v[slow].max() <= 0.1 * (1 + 1e-9)
    assert np.abs(tr.velocities[:, 1:]).max() == 0.0


def test_axis_and_normal_acceleration_limits_on_an_arc():
    lim = PathLimits(v_max=1.0, a_max=0.5, j_max=10.0, v_axis=(0.3, 0.2, 1.0))
    path = build_path([0.2, 0.0, 0.0], [ArcTo([0.2, 0.0, 0.0], centre=[0.0, 0.0, 0.0])], "3T")  # full circle
    tr = time_path(path, lim, RATE)
    assert np.abs(tr.velocities[:, 0]).max() <= 0.3 * (1 + 1e-9)
    assert np.abs(tr.velocities[:, 1]).max() <= 0.2 * (1 + 1e-9)
    # tangential <= a_max and normal <= a_max (orthogonal on a circle)
    assert np.linalg.norm(tr.accelerations, axis=1).max() <= np.sqrt(2) * 0.5 * (1 + 1e-9)
    assert np.abs(np.linalg.norm(tr.poses[:, :2], axis=1) - 0.2).max() < 1e-12


def test_dwells_and_eta():
    moves = [LineTo([0.3, 0.0], eta=0.2), Dwell(0.75), LineTo([0.3, 0.3]),
             LineTo([0.0, 0.3], eta=0.9, blend=0.0)]
    path = build_path([0.0, 0.0], moves, "2T", blend=0.05)
    assert [sp.kind for sp in path.spans] == ["line", "line", "blend", "line"]
    timing = plan_timing(path, LIM)
    tr = time_path(path, LIM, RATE)
    at_corner = np.all(tr.poses == [0.3, 0.0], axis=1)
    assert (tr.t[at_corner].max() - tr.t[at_corner].min()) == pytest.approx(0.75, abs=2 * H)
    assert timing.span_start[1] - (timing.span_start[0] + timing.span_duration[0]) == pytest.approx(0.75)
    assert set(tr.eta[tr.poses[:, 1] < 0.3 - 0.05]) == {0.2}  # modal through the dwell and the second line
    assert tr.eta[-1] == 0.9
    blend = path.spans[2]
    assert (blend.eta0, blend.eta1) == (0.2, 0.9)


# -- timed trajectories ----------------------------------------------------------------------------

def test_at_batch_equals_loop_and_hits_samples(spatial):
    _, tr, _ = spatial
    rng = np.random.default_rng(1)
    tq = np.sort(rng.uniform(-0.1, tr.duration + 0.1, 40))
    batch = tr.at(tq)
    for k, tk in enumerate(tq):
        one = tr.at(tk)
        for name in ("pose", "velocity", "acceleration"):
            assert np.array_equal(getattr(one, name)[0], getattr(batch, name)[k])
    ex = tr.at(tr.t[::97])
    assert np.array_equal(ex.pose, tr.poses[::97]) and np.array_equal(ex.acceleration, tr.accelerations[::97])
    assert ex.eta is None


def test_at_interpolates_consistently_between_samples(spatial):
    _, tr, _ = spatial
    coarse = TimedTrajectory(tr.t[::50], tr.poses[::50], tr.velocities[::50], tr.accelerations[::50])
    t = np.linspace(coarse.t[0] + 0.01, coarse.t[-1] - 0.01, 3001)
    h = 1e-5
    st, plus, minus = coarse.at(t), coarse.at(t + h), coarse.at(t - h)
    assert np.abs((plus.pose - minus.pose) / (2 * h) - st.velocity).max() < 1e-6
    assert np.abs((plus.velocity - minus.velocity) / (2 * h) - st.acceleration).max() < 1e-4
    # and close to the fine trajectory (quintic Hermite over 25 ms)
    inside = tr.t <= coarse.t[-1]
    assert np.abs(coarse.at(tr.t[inside]).pose - tr.poses[inside]).max() < 1e-5


def test_sample_at_the_control_rate(spatial):
    _, tr, _ = spatial
    re = tr.sample(RATE)
    assert len(re) == len(tr) and np.abs(re.t - tr.t).max() < 1e-12
    assert np.abs(re.poses - tr.poses).max() < 1e-12
    low = tr.sample(100.0)
    assert np.allclose(np.diff(low.t), 0.01) and low.t[-1] >= tr.t[-1] - 1e-12


def test_npz_and_csv_round_trips(tmp_path, spatial):
    _, tr, _ = spatial
    rng = np.random.default_rng(0)
    tr = TimedTrajectory(tr.t, tr.poses + rng.normal(0, 1e-3, tr.poses.shape), tr.velocities,
                         tr.accelerations, rng.uniform(0, 1, len(tr)), "3R3T")  # fmt: skip
    back = TimedTrajectory.load_npz(tr.save_npz(tmp_path / "plan.npz"))
    for name in ("t", "poses", "velocities", "accelerations", "eta"):
        assert np.array_equal(getattr(back, name), getattr(tr, name))
    assert back.motion_pattern == "3R3T"
    path = tr.save_csv(tmp_path / "plan.csv")
    header = path.read_text().splitlines()[0].split(",")
    assert header[:7] == ["t", "x", "y", "z", "alpha", "beta", "gamma"] and header[-1] == "eta"
    assert header[7] == "v_x" and header[13] == "a_x"
    back = TimedTrajectory.load_csv(path, "3R3T")
    for name in ("t", "poses", "velocities", "accelerations", "eta"):
        assert np.abs(getattr(back, name) - getattr(tr, name)).max() <= 1e-12


def test_timed_trajectory_validation_is_one_line():
    t, y = np.arange(4.0), np.zeros((4, 3))
    cases = [
        (dict(t=[0, 1, 1, 2]), "trajectory: row 2: field 't' = 1.0 is not after the previous 1.0"),
        (dict(poses=np.zeros((4, 2))), "trajectory: poses has shape (4, 2), expected (4, 3)"),
        (dict(velocities=np.where(np.arange(12).reshape(4, 3) == 7, np.nan, 0.0)),
         "trajectory: row 2: field 'v_y' is not finite"),
        (dict(eta=[0, 0.5, 1.2, 1]), "trajectory: row 2: field 'eta' = 1.2 is not in [0, 1]"),
    ]  # fmt: skip
    for change, start in cases:
        kw = dict(t=t, poses=y, velocities=y, accelerations=y, motion_pattern="3T") | change
        with pytest.raises(MotionError) as exc:
            TimedTrajectory(**kw)
        assert str(exc.value).startswith(start) and "\n" not in str(exc.value)
    tr = TimedTrajectory(t, y, y, y, motion_pattern="1R2T")
    tr.check_robot(load_robot("planar4"))
    with pytest.raises(MotionError, match="poses are 1R2T"):
        tr.check_robot(load_robot("copacabana"))


def test_bad_trajectory_files_name_line_and_field(tmp_path):
    f = tmp_path / "bad.csv"
    f.write_text("t,x,y,v_x,v_y,a_x,a_y\n0,0,0,0,0,0,0\n0.1,0,abc,0,0,0,0\n", encoding="utf-8")
    with pytest.raises(MotionError, match=r"bad\.csv: line 3: field 'y': not a number: 'abc'$"):
        TimedTrajectory.load_csv(f)
    f.write_text("t,x,y,v_x,v_y,a_x,a_y\n0,0,0,0,0,0,0\n0,0,0,0,0,0,0\n", encoding="utf-8")
    with pytest.raises(MotionError, match=r"bad\.csv: line 3: field 't' = 0\.0 is not after"):
        TimedTrajectory.load_csv(f)
    f.write_text("t,x,q\n0,0,0\n", encoding="utf-8")
    with pytest.raises(MotionError, match=r"bad\.csv: line 1: pose columns \['x', 'q'\] are none of"):
        TimedTrajectory.load_csv(f)
    g = tmp_path / "bad.npz"
    np.savez(g, t=np.zeros(2))
    with pytest.raises(MotionError, match=r"bad\.npz: missing arrays \['poses'"):
        TimedTrajectory.load_npz(g)


# -- files: TOML waypoints and CSV poses -----------------------------------------------------------

WAYPOINTS = """
motion_pattern = "3R3T"
angles = "deg"
v_max = 0.3
a_max = 1.0
j_max = 10.0
blend = 0.03

[[waypoint]]
pose = [0.0, 0.0, 1.0, 0, 0, 0]
eta = 0.4
dwell = 0.5

[[waypoint]]
pose = [0.4, 0.0, 1.0, 0, 0, 20]
speed = 0.2

[[waypoint]]
pose = [0.4, 0.4, 1.0, 0, 0, 20]
arc = { radius = 0.2, normal = [0, 0, 1] }
eta = 0.7
blend = 0.0

[[waypoint]]
pose = [0.0, 0.4, 1.0, 0, 10, 0]
"""


def test_toml_waypoints(tmp_path):
    f = tmp_path / "w.toml"
    f.write_text(WAYPOINTS, encoding="utf-8")
    prog = load_waypoints(f, load_robot("copacabana"))
    assert prog.limits == PathLimits(0.3, 1.0, 10.0)
    path = prog.path
    assert [sp.kind for sp in path.spans] == ["line", "blend", "arc", "line"]
    assert path.dwell_start == 0.5 and path.stop_after[-1]  # no blend at the arc's end: a corner stop
    arc = path.spans[2].piece
    assert arc.centre == pytest.approx([0.4, 0.2, 1.0]) and arc.dphi == pytest.approx(np.pi)
    tr = prog.timed(500.0)
    assert tr.poses[-1] == pytest.approx([0.0, 0.4, 1.0, 0.0, np.radians(10), 0.0], abs=1e-12)
    assert tr.eta[0] == 0.4 and tr.eta[-1] == 0.7
    assert np.all(tr.poses[tr.t <= 0.5] == tr.poses[0])


@pytest.mark.parametrize(("edit", "message"), [
    (("v_max = 0.3\n", ""), r"w\.toml: v_max: missing"),
    (("blend = 0.03", "blend = -1"), r"w\.toml: blend: must be >= 0, got -1$"),
    (("speed = 0.2", "sped = 0.2"), r"w\.toml: waypoint\[1\]\.sped: unknown field"),
    (("pose = [0.4, 0.4, 1.0, 0, 0, 20]", "pose = [0.4, 0.4, 1.0]"), r"w\.toml: waypoint\[2\]\.pose \(3R3T"),
    (("eta = 0.7", "eta = 1.7"), r"w\.toml: waypoint\[2\]\.eta: must lie in \[0, 1\], got 1\.7$"),
    (("radius = 0.2", "radius = 0.1"), r"w\.toml: waypoint\[2\]\.arc\.radius: radius 0\.1 m is smaller"),
    (("radius = 0.2,", "radius = 0.2, centre = [0, 0, 0],"), r"waypoint\[2\]\.arc: give exactly one of"),
    (("v_max = 0.3", "v_max = [0.3"), r"w\.toml: not valid TOML"),
    (('motion_pattern = "3R3T"', 'motion_pattern = "1R2T"'), r"motion_pattern: the file is '1R2T'"),
])  # fmt: skip
def test_bad_waypoint_files_are_one_line(tmp_path, edit, message):
    f = tmp_path / "w.toml"
    f.write_text(WAYPOINTS.replace(*edit), encoding="utf-8")
    with pytest.raises(MotionError, match=message) as exc:
        load_waypoints(f, "3R3T")
    assert "\n" not in str(exc.value)


def test_csv_of_timed_poses_differentiated_by_a_smoothing_spline(tmp_path):
    t = np.linspace(0.0, 2 * np.pi, 400)
    f = tmp_path / "poses.csv"
    rows = ["t,x,y,phi"] + [f"{a!r},{0.1 * math.sin(a)!r},0.2,{0.05 * math.sin(2 * a)!r}" for a in t.tolist()]
    f.write_text("\n".join(rows) + "\n", encoding="utf-8")
    tr = load_pose_csv(f, "1R2T")
    inner = slice(10, -10)
    assert tr.velocities[inner, 0] == pytest.approx(0.1 * np.cos(t[inner]), abs=1e-5)
    assert tr.accelerations[inner, 0] == pytest.approx(-0.1 * np.sin(t[inner]), abs=1e-3)
    assert tr.velocities[inner, 2] == pytest.approx(0.1 * np.cos(2 * t[inner]), abs=1e-4)
    assert np.abs(tr.velocities[:, 1]).max() < 1e-9
    assert tr.motion_pattern == "1R2T" and tr.eta is None


def test_bad_pose_csv_names_line_and_field(tmp_path):
    f = tmp_path / "p.csv"
    body = "".join(f"{k * 0.1},{k},0\n" for k in range(6))
    f.write_text("t,x,y\n" + body.replace("0.30000000000000004,3,0", "0.3,3,nan"), encoding="utf-8")
    with pytest.raises(MotionError, match=r"p\.csv: line 5: field 'y' is not finite"):
        load_pose_csv(f)
    f.write_text("t,x,y\n" + body.replace("0.4,4", "0.1,4"), encoding="utf-8")
    with pytest.raises(MotionError, match=r"p\.csv: line 6: field 't' = 0\.1 is not after"):
        load_pose_csv(f)
    f.write_text("t,x,y,z\n" + "".join(f"{k},{k},0,1\n" for k in range(6)), encoding="utf-8")
    with pytest.raises(MotionError, match=r"are 3T, expected 2T"):
        load_pose_csv(f, "2T")
