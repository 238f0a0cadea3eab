"""``cablerobot export-c``: where the exported limits and gains come from (issue 18 item 3).

For every community robot (WireX, CASPR) and every bundled one, the export without a scenario writes the
robot's own force limits, ``kp`` / ``ki`` as ``suggest_gains`` derives them and the documented rules for the
rest (computed here from the robot, not read from the exporter); a scenario's ``[controller]`` values are
taken where it sets them; a scenario for another robot, or with limits outside the robot's rating, is
refused with exit code 2 and one line. Only the Python export runs here (no C build: tests/test_export_c.py
builds and replays).
"""

from __future__ import annotations

import functools
import re
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
from tests.community_data import CASPR_DIR, WIREX_DIR

import cablerobot as cr
from cablerobot.cli.main import main
from cablerobot.control.supervision import SupervisorOptions
from cablerobot.control.tuning import suggest_gains
from cablerobot.deploy import controller_parameters, export_c
from cablerobot.errors import ModelError, ScenarioError
from cablerobot.simulation import load_scenario
from cablerobot.simulation.scenario import scenario_from_dict
from cablerobot.studies.path_study import default_path

ROOT = Path(__file__).resolve().parents[1]
BOX8 = ROOT / "tests" / "data" / "box8.toml"
#: every robot the export is checked on: WireX files, CASPR model folders, the bundled robots
ROBOT_SPECS = (
    [str(p) for p in sorted(WIREX_DIR.glob("*.wcrfx"))]
    + [str(p) for p in sorted(CASPR_DIR.iterdir()) if p.is_dir()]
    + list(cr.bundled_robots())
)


def _spec_id(spec: str) -> str:
    return Path(spec).name


@functools.cache
def robot_of(spec: str) -> cr.Robot:
    with warnings.catch_warnings():  # the importers' notes on defaulted drive data
        warnings.simplefilter("ignore")
        return cr.load_robot(spec)


def robot_rules(robot: cr.Robot) -> dict[str, float | np.ndarray]:
    """The parameters the export's documented rules give without a scenario, computed here.

    Limits: the robot's, f_max capped at 0.9 x what a drive pulls (motor_torque_max gear_ratio / drum_radius),
    f_min raised to 5 % of the smallest capped f_max (3 significant digits) where lower;
    kp, ki: suggest_gains with kv = 16.7 at the middle of the default path; output limit: 0.1 x the smallest
    motor speed limit; force margin: 1.5 % of the smallest f_max - f_min; kd 0, no feed-forward, integral
    leak 1 s, dt 1 ms.
    """
    p = default_path(robot)
    pose = (np.asarray(p.start, dtype=float) + np.asarray(p.end, dtype=float)) / 2
    s = suggest_gains(robot, pose, kv=16.7)
    pull = np.asarray(robot.motor_torque_max) * np.asarray(robot.gear_ratios) / np.asarray(robot.drum_radii)
    f_max = np.minimum(np.asarray(robot.f_max, dtype=float), 0.9 * pull)
    f_min = np.maximum(np.asarray(robot.f_min, dtype=float), float(f"{0.05 * float(np.min(f_max)):.3g}"))
    return {
        "f_min": f_min,
        "f_max": f_max,
        "kv": 16.7,
        "kp": s.kp,
        "ki": s.ki,
        "kd": 0.0,
        "output_limit": 0.1 * float(np.min(robot.motor_speed_max)),
        "force_margin": 0.015 * float(np.min(f_max - f_min)),
        "dt": 1e-3,
        "velocity_feedforward": 0.0,
        "integral_leak_time": 1.0,
        "pose": pose,
    }


# ---- reading cr_robot_params.h back -----------------------------------------------------------------


def _c_number(text: str) -> float:
    text = text.strip()
    return {"HUGE_VAL": np.inf, "(-HUGE_VAL)": -np.inf}[text] if "HUGE_VAL" in text else float(text)


def header_array(head: str, name: str) -> np.ndarray:
    m = re.search(rf"static const double crp_{name}\[[^\]]+\] = \{{([^}}]*)\}};", head)
    assert m, f"crp_{name}[] missing in cr_robot_params.h"
    return np.array([_c_number(v) for v in m.group(1).replace("\n", " ").split(",")])


def header_value(head: str, name: str) -> float:
    m = re.search(rf"static const (?:double|int) crp_{name} = ([^;]+);", head)
    assert m, f"crp_{name} missing in cr_robot_params.h"
    return _c_number(m.group(1))


def sup_value(head: str, name: str) -> float:
    m = re.search(rf"o->{name} = ([^;]+);", head)
    assert m, f"o->{name} missing in crp_fill_sup"
    return _c_number(m.group(1))


def _one_error_line(capsys) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    err = [ln for ln in lines if not ln.startswith("cablerobot: warning: ")]
    assert len(err) == 1, lines
    assert err[0].startswith("cablerobot: error: ")
    return err[0]


# ---- without a scenario: the robot's limits, derived gains ------------------------------------------


@pytest.mark.parametrize("spec", ROBOT_SPECS, ids=_spec_id)
def test_export_writes_the_robots_limits_and_derived_gains(spec, tmp_path):
    robot = robot_of(spec)
    kind = "apc" if robot.m > robot.n else "std"  # m = n: APC is refused (tests/test_export_c.py)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = export_c(robot, tmp_path / "out", controller=kind)
    # the derived parameters pass the plausibility checks of control/tuning.py on every robot
    assert [str(w.message) for w in caught] == []
    head = (tmp_path / "out" / "cr_robot_params.h").read_text()
    want = robot_rules(robot)
    np.testing.assert_array_equal(header_array(head, "f_min"), want["f_min"])
    np.testing.assert_array_equal(header_array(head, "f_max"), want["f_max"])
    for key in ("kv", "dt", "output_limit", "velocity_feedforward", "integral_leak_time"):
        assert header_value(head, key) == want[key], key
    assert f"#define CRP_CONTROLLER_APC {int(kind == 'apc')}" in head
    if kind == "apc":
        # exactly suggest_gains' doubles (the header's literals read back to the same double)
        assert header_value(head, "kp") == want["kp"] and header_value(head, "ki") == want["ki"]
        assert header_value(head, "kd") == 0.0
        assert header_value(head, "force_margin") == want["force_margin"]
        assert 0.0 < header_value(head, "force_margin") < 0.25 * float(np.min(want["f_max"] - want["f_min"]))
        np.testing.assert_allclose(res.parameters.gain_pose, want["pose"], rtol=0, atol=0)
    else:
        for key in ("kp", "ki", "kd", "force_margin"):  # no force loop
            assert header_value(head, key) == 0.0, key
    # the supervisor's force thresholds follow the robot's limits (SupervisorOptions.for_robot's rule,
    # by hand: scaled by max f_max / 700 N, loss_force at most 30 % of the f_min APC plans with)
    d = SupervisorOptions()
    scale = max(1.0, float(np.max(robot.f_max)) / 700.0)
    assert sup_value(head, "force_high") == d.force_high * scale
    planned = want["f_min"] if kind == "apc" else robot.f_min  # STD plans no force: the robot's f_min
    assert sup_value(head, "loss_force") == min(d.loss_force, 0.3 * float(np.min(planned)))
    src = res.parameters.sources
    capped = bool(np.any(want["f_max"] < robot.f_max))  # a drive pulls less than f_max: f_max capped
    raised = bool(np.any(want["f_min"] > robot.f_min))  # CASPR's 0 N: the 5 % floor
    assert src["f_min"] == ("robot: floor" if raised else "robot")
    assert src["f_max"] == ("robot: drives" if capped else "robot")
    assert src["kp"] == src["ki"] == ("tuning" if kind == "apc" else "unused")


def test_the_set_covers_every_motion_pattern_and_both_controllers():
    """suggest_gains is used for every motion pattern (the loop gain does not depend on it)."""
    robots = [robot_of(s) for s in ROBOT_SPECS]
    assert {r.motion_pattern for r in robots} == {"3R3T", "1R2T", "2T", "3T"}
    assert any(r.m == r.n for r in robots) and sum(r.m > r.n for r in robots) > 20
    assert len({float(np.max(r.f_max)) for r in robots}) > 5  # not all rated like copacabana


def test_cli_summary_names_values_and_sources(tmp_path, capsys):
    spec = str(CASPR_DIR / "CAROCA")
    robot = robot_of(spec)
    assert main(["export-c", spec, "--out", str(tmp_path / "c")]) == 0
    out = capsys.readouterr().out
    want = robot_rules(robot)
    lines = {ln.split()[0]: ln for ln in out.splitlines() if ln.startswith("  ")}
    assert float(np.max(robot.f_max)) != 700.0  # the old export wrote handling_short's 700 N here
    assert re.search(rf"f_max +{float(robot.f_max[0]):.6g} N \(every cable\) +robot$", lines["f_max"])
    assert f"{want['kp']:.6g} (rad/s)/N" in lines["kp"] and "tuning: suggest_gains at pose" in lines["kp"]
    assert f"{want['ki']:.6g}" in lines["ki"] and "tuning" in lines["ki"]
    assert f"{want['force_margin']:.6g} N" in lines["force_margin"] and "robot" in lines["force_margin"]
    assert f"{want['output_limit']:.6g} rad/s" in lines["output_limit"]
    for key in ("kv", "kd", "dt"):
        assert re.search(r" default(:|$)", lines[key]), lines[key]
    assert set(lines) >= {"f_min", "f_max", "kv", "kp", "ki", "kd", "output_limit", "force_margin", "dt"}


def test_std_summary_marks_the_force_loop_unused(tmp_path, capsys):
    assert main(["export-c", "planar4", "--controller", "std", "--out", str(tmp_path / "s")]) == 0
    lines = {ln.split()[0]: ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("  ")}
    for key in ("kp", "ki", "kd", "force_margin", "output_limit"):
        assert "unused by STD" in lines[key], lines[key]
    assert lines["f_max"].rstrip().endswith("robot") and "200 N" in lines["f_max"]  # planar4's own rating


def test_gains_that_cannot_be_derived_are_an_error_not_a_default():
    """A loop gain g that is not finite and positive (here: rigid cables, EA = inf): no kp / ki
    can be derived; the export says so and what to do instead of writing some constant."""
    robot = cr.load_robot("copacabana")
    rigid = robot.replace(EA=np.full(robot.m, np.inf))
    with pytest.raises(ModelError, match=r"cannot derive kp, ki: .* g = .* is inf N/rad.*controller\.kp"):
        controller_parameters(rigid)
    # STD needs no force gains
    assert controller_parameters(rigid, controller="std").kp == 0.0


# ---- with a scenario -----------------------------------------------------------------------------


def test_copacabana_with_handling_short_takes_the_scenario(tmp_path):
    robot = cr.load_robot("copacabana")
    sc = load_scenario("handling_short")
    c = sc.controller
    head_dir = tmp_path / "hs"
    p = export_c(robot, head_dir, scenario="handling_short").parameters
    head = (head_dir / "cr_robot_params.h").read_text()
    for key in ("kv", "kp", "ki", "kd", "output_limit", "force_margin", "integral_leak_time"):
        assert header_value(head, key) == getattr(c, key), key
        # what the file sets is the scenario's; integral_leak_time it leaves to the default
        src = "default" if key == "integral_leak_time" else "scenario handling_short"
        assert p.sources[key] == src, key
    np.testing.assert_array_equal(header_array(head, "f_max"), np.full(robot.m, c.f_max))
    np.testing.assert_array_equal(header_array(head, "f_min"), np.full(robot.m, c.f_min))
    assert header_value(head, "dt") == sc.control_period
    assert "--scenario handling_short" in head  # the regenerate line


def test_scenario_values_where_set_robot_rules_elsewhere(tmp_path):
    robot = cr.load_robot("copacabana")
    path = tmp_path / "partial.toml"
    path.write_text(
        'robot = "copacabana"\ncontrol_period = 0.002\n'
        "[controller]\nkp = 0.015\nf_max = 600.0\nforce_margin = 5.0\n"
    )
    sc = load_scenario(path)
    p = controller_parameters(robot, path)
    tag = f"scenario {path}"
    assert (p.kp, p.sources["kp"]) == (0.015, tag)
    np.testing.assert_array_equal(p.f_max, np.full(robot.m, 600.0))
    np.testing.assert_array_equal(p.f_min, robot.f_min)
    assert (p.sources["f_max"], p.sources["f_min"]) == (tag, "robot")
    assert (p.force_margin, p.dt, p.sources["dt"]) == (5.0, 0.002, tag)
    # ki is derived, at the scenario's home (as run_handling derives it), with the kv used
    home = sc.trajectory.home()
    assert (p.ki, p.sources["ki"]) == (suggest_gains(robot, home, kv=16.7).ki, "tuning")
    np.testing.assert_array_equal(p.gain_pose, home)
    assert p.output_limit == 0.1 * float(np.min(robot.motor_speed_max))
    assert p.sources["output_limit"] == "robot"
    # a scenario built in code without a robot field fits any robot
    anyrobot = scenario_from_dict({"controller": {"kp": 0.01, "ki": 0.5}})
    q = controller_parameters(cr.load_robot("planar4"), anyrobot)
    assert (q.kp, q.ki) == (0.01, 0.5) and q.sources["f_max"] == "robot"


def test_scenario_for_another_robot_exits_2(tmp_path, capsys):
    robots = tmp_path / "robots"
    robots.mkdir()
    shutil.copy(BOX8, robots / "box8.toml")
    sc = tmp_path / "box8_scenario.toml"
    # the robot path is relative to the scenario's folder
    sc.write_text('robot = "robots/box8.toml"\n[controller]\nkp = 0.01\n')
    out = tmp_path / "out"
    assert main(["export-c", "copacabana", "--scenario", str(sc), "--out", str(out)]) == 2
    line = _one_error_line(capsys)
    assert "'copacabana'" in line and str(robots / "box8.toml") in line, line
    assert not out.exists()
    # a bundled scenario is written for copacabana
    assert main(["export-c", str(BOX8), "--scenario", "handling_short", "--out", str(out)]) == 2
    line = _one_error_line(capsys)
    assert "robot = 'copacabana'" in line and "'box8'" in line, line
    assert main(["export-c", "planar4", "--scenario", "handling_default", "--out", str(out)]) == 2
    assert "'planar4'" in _one_error_line(capsys)
    # the same robot: the very file the scenario names, or a copy of the same model elsewhere
    assert main(["export-c", str(robots / "box8.toml"), "--scenario", str(sc), "--out", str(out)]) == 0
    assert header_value((out / "cr_robot_params.h").read_text(), "kp") == 0.01
    assert main(["export-c", str(BOX8), "--scenario", str(sc), "--out", str(out), "--force"]) == 0
    # a CASPR model folder is the *_cables.xml file in it
    caspr = tmp_path / "caroca.toml"
    caspr.write_text(f'robot = "{CASPR_DIR / "CAROCA"}"\n')
    cables = str(CASPR_DIR / "CAROCA" / "CAROCA_cables.xml")
    assert main(["export-c", cables, "--scenario", str(caspr), "--out", str(out), "--force"]) == 0
    assert main(["export-c", str(CASPR_DIR / "IPAnema_1"), "--scenario", str(caspr), "--out", str(out),
                 "--force"]) == 2  # fmt: skip
    assert "CAROCA" in _one_error_line(capsys)


def test_scenario_limits_beyond_the_rating_are_refused(tmp_path, capsys):
    robot = cr.load_robot("copacabana")
    rpath = tmp_path / "weak3.toml"
    cr.save_robot(robot.replace(name="weak3", f_max=np.where(np.arange(robot.m) == 2, 500.0, 700.0)), rpath)
    weak = cr.load_robot(rpath)
    out = tmp_path / "out"
    cases = (
        ("f_max = 600.0", ("controller.f_max = 600 N", "cable 3", "f_max = 500 N", "<= 500 N")),
        ("f_max = 800.0", ("controller.f_max = 800 N", "cable 1", "f_max = 700 N", "and 7 more cables")),
        ("f_min = 20.0", ("controller.f_min = 20 N", "cable 1", "f_min = 50 N", ">= 50 N")),
    )
    for text, parts in cases:
        sc = tmp_path / "limits.toml"
        sc.write_text(f'robot = "weak3.toml"\n[controller]\n{text}\n')
        assert main(["export-c", str(rpath), "--scenario", str(sc), "--out", str(out)]) == 2
        line = _one_error_line(capsys)
        for part in parts:
            assert part in line, (part, line)
        assert not out.exists()
        with pytest.raises(ScenarioError):
            controller_parameters(weak, load_scenario(sc).with_changes(robot=str(rpath)))
    # inside the rating: accepted; the derived force margin follows the scenario's narrower range
    sc.write_text('robot = "weak3.toml"\n[controller]\nf_min = 100.0\nf_max = 450.0\n')
    p = controller_parameters(weak, sc)
    assert p.force_margin == pytest.approx(0.015 * 350.0) and p.sources["force_margin"] == "robot"
