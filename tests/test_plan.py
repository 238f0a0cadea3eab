"""``cablerobot plan`` and :mod:`cablerobot.studies.plan` (issue 21): programmed paths timed under the limits.

The time-optimal timing must keep the limits at every sample of the written trajectory (the dense check),
be tight (a uniform 5 % speed-up crosses a limit) and be consistent (velocities and accelerations are the
derivatives of the poses); it runs on copacabana and on community robots (CASPR CAROCA and IPAnema_2, WireX
COPacabana_Handling_2016).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from tests.community_data import CASPR_DIR, WIREX_DIR

from cablerobot import load_robot
from cablerobot.cli.main import main
from cablerobot.motion import TimedTrajectory, gcode_path, load_waypoints
from cablerobot.studies.path_study import default_path
from cablerobot.studies.plan import forces_along, path_sections, time_optimal_trajectory

GCODE = """(copacabana: a rectangle in the x-z plane)
G21 G90 G18
G1 X0 Y0 Z500 F30000
G1 X400 Z500
G2 X600 Z700 I0 K200
G1 X600 Z1500
G4 P200
G1 X0 Z1500 (ETA 0.3)
G1 X0 Z500
"""


@pytest.fixture(scope="module")
def copa():
    return load_robot("copacabana")


@pytest.fixture(scope="module")
def square(tmp_path_factory, copa):
    f = tmp_path_factory.mktemp("plan") / "square.nc"
    f.write_text(GCODE)
    return f, gcode_path(f, copa)


def _faster(traj: TimedTrajectory, k: float) -> TimedTrajectory:
    """The same path run ``k`` times as fast (uniform time scaling)."""
    return TimedTrajectory(traj.t / k, traj.poses, traj.velocities * k, traj.accelerations * k * k,
                           eta=traj.eta, motion_pattern=traj.motion_pattern)


def test_sections_split_at_stops_with_their_dwells(square):
    _, path = square
    secs = path_sections(path)
    # stops: the corner at X600 Z1500 (dwell 0.2 s) and the corner at X0 Z1500; the line-arc-line is tangent
    assert [round(d, 6) for _, _, d in secs] == [0.2, 0.0, 0.0]
    assert secs[0][0] == 0.0 and secs[-1][1] == pytest.approx(path.length)
    assert secs[0][1] == pytest.approx(0.4 + np.pi * 0.2 / 2 + 0.8)


@pytest.mark.parametrize("eta", [None, 0.2, 0.5])
def test_time_optimal_keeps_the_limits_at_every_sample_and_is_tight(copa, square, eta):
    _, path = square
    plan = time_optimal_trajectory(copa, path, eta=eta, points=120)
    traj = plan.trajectory
    assert plan.check.slack.min() >= -1e-6  # the dense check at 1 kHz
    assert np.all(np.diff(traj.t) > 0) and traj.duration == pytest.approx(
        sum(r.duration for r in plan.sections) + 0.2, abs=2e-3)
    # re-evaluated independently at the returned samples: the same forces, inside the limits
    again = forces_along(copa, traj, eta=eta, any_distribution=traj.eta is None)
    assert again.feasible.all() and again.slack.min() >= -1e-6
    assert np.all(again.forces >= copa.f_min - 1e-6) and np.all(again.forces <= copa.f_max + 1e-6)
    assert 0.3 < plan.share_within_margin <= 1.0  # the margin is used between grid points, not crossed
    # tight: 5 % faster crosses a force limit or a cable speed limit
    fast = _faster(traj, 1.05)
    f5 = forces_along(copa, fast, eta=eta, margin=5.0)  # APC's planning limits, as planned
    from cablerobot.statics.dynamics import cable_velocities

    speed = np.abs(cable_velocities(copa, fast.poses, fast.velocities))
    speed_max = copa.motor_speed_max * copa.drum_radii / copa.gear_ratios
    assert f5.slack.min() < -1.0 or not f5.feasible.all() or np.any(speed > speed_max * 1.01)


def test_the_samples_are_consistent_derivatives(copa, square):
    _, path = square
    traj = time_optimal_trajectory(copa, path, eta=0.5, points=120).trajectory
    dt = np.diff(traj.t)
    mid_v = 0.5 * (traj.velocities[1:] + traj.velocities[:-1])
    moving = dt < 1.5e-3  # leave out the dwell's jump and section joints
    fd = (np.diff(traj.poses, axis=0) / dt[:, None])[moving]
    np.testing.assert_allclose(fd, mid_v[moving], atol=2e-2)  # 0.5 % of 4 m/s
    # the path is followed: every sample lies on the programmed rectangle (x-z plane, y = 0)
    assert np.all(np.abs(traj.poses[:, 1]) < 1e-12)


def test_eta_changes_the_time(copa, square):
    _, path = square
    d = {eta: time_optimal_trajectory(copa, path, eta=eta, points=100).duration for eta in (0.2, 0.5)}
    assert d[0.2] > d[0.5] > 0.0  # at eta 0.2 the preload comes close to f_min under acceleration


def _waypoints(tmp_path, robot, name: str):
    """A waypoint file over the middle of the robot's default path, out, sideways and back, blended."""
    dp = default_path(robot)
    a, b = dp.start + 0.3 * (dp.end - dp.start), dp.start + 0.7 * (dp.end - dp.start)
    lo, hi = np.min(robot.frame_anchors, axis=0), np.max(robot.frame_anchors, axis=0)
    side = np.zeros(robot.pose_size)
    side[0] = 0.1 * (hi[0] - lo[0])
    poses = [a, b, b + side, a]
    lines = ["v_max = 0.5", "a_max = 2.0", "j_max = 20.0", "blend = 0.0", ""]
    for p in poses:
        lines += ["[[waypoint]]", f"pose = [{', '.join(repr(float(x)) for x in p)}]", ""]
    f = tmp_path / f"{name}.toml"
    f.write_text("\n".join(lines))
    return f


@pytest.mark.parametrize(("name", "source"), [
    ("copacabana", "copacabana"),
    ("CAROCA", str(CASPR_DIR / "CAROCA")),
    ("IPAnema_2", str(CASPR_DIR / "IPAnema_2")),
    ("COPacabana_Handling_2016", str(WIREX_DIR / "COPacabana_Handling_2016.wcrfx")),
])
def test_cli_plan_waypoints_time_optimal_on_several_robots(tmp_path, capsys, name, source):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = load_robot(source)
    wp = _waypoints(tmp_path, robot, name)
    assert len(load_waypoints(wp, robot).path.spans) == 3
    out = tmp_path / "plan"
    rc = main(["plan", source, "--waypoints", str(wp), "--time-optimal", "--points", "90", "--out", str(out)])
    text, err = capsys.readouterr()
    assert rc == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert s["timing"] == "time-optimal" and s["share_inside"] == 1.0
    assert s["smallest_distance_to_limits_N"] > -1e-6
    assert len(s["sections"]) == 3  # corner stops without blends
    traj = TimedTrajectory.load_npz(out / "plan.npz")
    assert traj.duration == pytest.approx(s["duration_s"]) and "time-optimal" in text
    # the program's own (jerk-limited, 0.5 m/s) timing of the same file is slower
    rc = main(["plan", source, "--waypoints", str(wp), "--out", str(tmp_path / "slow")])
    assert rc == 0
    slow = json.loads((tmp_path / "slow" / "summary.json").read_text())
    assert slow["duration_s"] > s["duration_s"]


def test_cli_plan_gcode_and_bad_input(tmp_path, capsys, square):
    f, _ = square
    out = tmp_path / "g"
    assert main(["plan", "copacabana", "--gcode", str(f), "--time-optimal", "--eta", "0.5", "--points", "100",
                 "--out", str(out)]) == 0
    capsys.readouterr()
    names = {p.name for p in out.iterdir()}
    assert names == {"plan.npz", "plan.csv", "forces.csv", "plan.png", "summary.json"}
    header = (out / "forces.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["t", "f1"] and header[-3:] == ["limiting_cable", "limit", "slack"]
    bad = tmp_path / "bad.nc"
    bad.write_text("G21\nG1 X0 Y0 Z500 F1000\nG5 X1\n")
    rc = main(["plan", "copacabana", "--gcode", str(bad), "--out", str(tmp_path / "b")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and ":3" in err and "G5" in err, err
    assert not (tmp_path / "b").exists()
    rc = main(["plan", "copacabana", "--csv", str(out / "plan.csv"), "--time-optimal", "--out",
               str(tmp_path / "c")])
    assert rc == 2 and "--time-optimal needs a path" in capsys.readouterr().err
