"""Controllers and the handling simulation on robots other than copacabana (issue 9 items 3, 5, 8, 9).

- box8 (tests/data/box8.toml): an 8-cable robot of a different geometry; on the
  handling_short motions its rotated carry pose is infeasible for a moment, and
  APC must get its pose accuracy back afterwards (it kept ~40-60 mrad while STD
  recovered to ~17 mrad: the force PID's integral wound up outside ker A^T);
- robots without redundancy (m = n): STD runs, APC refuses with one line;
- fault cables are numbered from 1 (or named) in scenario files;
- controller gains checked against the robot's drive data.
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cablerobot import cable_lengths, load_robot, motor_angles_from_lengths, structure_matrix
from cablerobot.control import ApcController, SampledReference, SupervisorOptions
from cablerobot.control.tuning import check_gains, force_loop_gains, suggest_gains
from cablerobot.errors import ModelError, ScenarioError
from cablerobot.simulation import load_scenario, run_handling
from cablerobot.studies.faults import run_fault_study, score_fault_run

DATA = Path(__file__).parent / "data"
BOX8 = load_robot(DATA / "box8.toml")
SHORT = load_scenario("handling_short")
HOME = np.array([0.0, 0.0, 1.2, 0.0, 0.0, 0.0])


def _rot_err(log):
    e = log.target_pose[:, 3:] - log.true_pose[:, 3:]
    return np.linalg.norm(np.mod(e + np.pi, 2 * np.pi) - np.pi, axis=1)


def _suspended6():
    """A suspended 6-cable robot (m = n, RoboCrane-like): frame hexagon 2 m, platform triangle pairs."""
    six = BOX8.select_cables(range(6), name="crane6")
    ang_a = np.radians([-20, 20, 100, 140, 220, 260])
    ang_b = np.radians([-50, 50, 70, 170, 190, 290])
    a = np.stack([1.6 * np.cos(ang_a), 1.6 * np.sin(ang_a), np.full(6, 2.5)], axis=1)
    b = np.stack([0.2 * np.cos(ang_b), 0.2 * np.sin(ang_b), np.full(6, 0.1)], axis=1)
    return six.replace(frame_anchors=a, platform_anchors=b, pulley_radii=np.zeros(6))


# --------------------------------------------------------------------------- item 5: APC recovery


@pytest.fixture(scope="module")
def box8_logs():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the box8 run must not trip a plausibility warning
        return {c: run_handling(BOX8, SHORT, c) for c in ("std", "apc")}


def test_box8_has_an_infeasible_stretch(box8_logs):
    apc = box8_logs["apc"]
    bad = np.flatnonzero(~apc.feasible)
    assert bad.size > 0 and apc.t[bad[-1]] < 11.0  # infeasible at the rotated carry pose, then feasible
    assert any(e.kind == "infeasible" for e in apc.events)


def test_box8_apc_recovers_pose_accuracy_once_feasible(box8_logs):
    std, apc = box8_logs["std"], box8_logs["apc"]
    last_bad = apc.t[np.flatnonzero(~apc.feasible)[-1]]
    a, b = apc.jam_window
    sel = (apc.t > last_bad + 1.0) & ((apc.t < a) | (apc.t > b + 0.5))
    assert sel.sum() > 100
    e_std, e_apc = _rot_err(std)[sel], _rot_err(apc)[sel]
    rms_std, rms_apc = np.sqrt(np.mean(e_std**2)), np.sqrt(np.mean(e_apc**2))
    assert rms_apc <= 1.5 * rms_std, (rms_apc, rms_std)
    assert e_apc[-50:].max() <= 1.5 * max(e_std[-50:].max(), 5e-3)  # to the end of the run
    p_std = np.linalg.norm(std.target_pose[sel, :3] - std.true_pose[sel, :3], axis=1)
    p_apc = np.linalg.norm(apc.target_pose[sel, :3] - apc.true_pose[sel, :3], axis=1)
    assert np.sqrt(np.mean(p_apc**2)) <= 1.5 * np.sqrt(np.mean(p_std**2))


def _box9():
    """box8 plus a ninth cable (redundancy 3: the general solver path, not the rho <= 2 kernel)."""
    r = BOX8.select_cables([*range(8), 0], name="box9")
    a, b = np.array(r.frame_anchors), np.array(r.platform_anchors)
    a[8], b[8] = [0.0, 1.5, 2.5], [0.0, -0.15, 0.15]
    return r.replace(frame_anchors=a, platform_anchors=b, cable_names=tuple(str(i + 1) for i in range(9)))


@pytest.mark.parametrize("robot", [BOX8, _box9()], ids=["box8", "box9"])
def test_force_integral_stays_in_the_nullspace_after_infeasible_cycles(robot):
    # clamped infeasible targets give a force error outside ker A^T; the integral must not keep it
    y = np.array([0.0, 0.0, 1.2, 0.05, 0.0, 0.08])
    ref = SampledReference(0.0, 1e-3, y[None, :], np.array([0.5]))
    ctl = ApcController(robot, ref, supervision=SupervisorOptions(enabled=False), integral_leak_time=0.0)
    phi = motor_angles_from_lengths(robot, cable_lengths(robot, y))
    AT = structure_matrix(robot, y)
    big = np.linspace(1500.0, 3000.0, robot.m)  # a wrench no distribution inside [40, 800] N gives
    for k in range(300):
        ctl.step(k * 1e-3, phi, big)
    assert not ctl.feasible
    P = np.linalg.pinv(AT) @ AT  # projector onto range(A), orthogonal to ker A^T
    integral = ctl.pid.integral
    assert np.linalg.norm(integral) > 0.0
    assert np.linalg.norm(P @ integral) <= 1e-9 * max(1.0, np.linalg.norm(integral))


@pytest.mark.parametrize("robot", [BOX8, _box9()], ids=["box8", "box9"])
def test_force_integral_outside_the_nullspace_decays_with_the_leak_time(robot):
    # infeasible cycles leave a part outside ker A^T; once feasible (the force error then lies in ker A^T)
    # that part decays exactly as exp(-t / integral_leak_time)
    y = np.array([0.0, 0.0, 1.2, 0.05, 0.0, 0.08])
    ref = SampledReference(0.0, 1e-3, y[None, :], np.array([0.5]))
    tau = 0.05
    ctl = ApcController(robot, ref, supervision=SupervisorOptions(enabled=False), integral_leak_time=tau)
    phi = motor_angles_from_lengths(robot, cable_lengths(robot, y))
    P = np.linalg.pinv(structure_matrix(robot, y)) @ structure_matrix(robot, y)
    big = np.linspace(1500.0, 3000.0, robot.m)
    for k in range(300):
        ctl.step(k * 1e-3, phi, big)
    assert not ctl.feasible
    outside0 = np.linalg.norm(P @ ctl.pid.integral)
    assert outside0 > 1e-3  # the leak keeps some of it while infeasible
    for k in range(300, 400):
        ctl.step(k * 1e-3, phi, np.full(robot.m, 300.0))  # a feasible distribution itself
    assert ctl.feasible
    np.testing.assert_allclose(np.linalg.norm(P @ ctl.pid.integral), outside0 * np.exp(-0.1 / tau), rtol=1e-6)


def test_integral_leak_time_must_be_a_time():
    ref = SampledReference(0.0, 1e-3, HOME[None, :], np.array([0.5]))
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ModelError, match="integral_leak_time"):
            ApcController(BOX8, ref, integral_leak_time=bad)


def test_box8_cable_loss_does_not_freeze_healthy_winches():
    # losing cable 5 leaves box8 infeasible; cables that merely go slack then must not be declared lost
    # one after the other with their winches stopped (APC collapsed to 573 mm while STD kept 22 mm)
    sc = SHORT.with_changes(faults=[{"kind": "cable_loss", "cable": 5, "t_start": 3.0}])
    logs = {c: run_handling(BOX8, sc, c) for c in ("std", "apc")}
    err = {c: np.linalg.norm(g.target_pose[:, :3] - g.true_pose[:, :3], axis=1) for c, g in logs.items()}
    assert err["apc"].max() <= 1.5 * err["std"].max(), (err["apc"].max(), err["std"].max())
    lost = [e for e in logs["apc"].events if e.kind == "cable_loss"]
    assert lost and lost[0].cable == 4  # the real loss is found
    assert len(lost) <= 2  # at most one slack cable flagged at the moment of the loss, none later
    assert all(e.t < 3.1 for e in lost)


def test_apc_steps_on_a_point_mass_in_a_plane():
    # a 2T robot's observed wrench has 2 entries: the supervisor's wrench check crashed on it
    corners = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    r = load_robot("pointmass4").select_cables(range(4), name="pm2")
    r = r.replace(motion_pattern="2T", frame_anchors=np.c_[corners, np.zeros(4)],
                  platform_anchors=np.zeros((4, 3)), pulley_radii=np.zeros(4),
                  gravity=np.array([0.0, -9.81, 0.0]))
    y = np.array([1.0, 0.8])
    ref = SampledReference(0.0, 1e-3, y[None, :], np.array([0.5]))
    ctl = ApcController(r, ref)
    phi = motor_angles_from_lengths(r, cable_lengths(r, y))
    for k in range(5):
        omega = ctl.step(k * 1e-3, phi, np.full(4, 200.0))
    assert np.all(np.isfinite(omega)) and ctl.feasible


def test_saturated_drive_above_f_max_reduces_nothing():
    # 0.9 x the last good force >= f_max: the cap equals f_max, so no 'force_limit_reduced' event (it
    # was logged as "f_max 700 -> 700 N" at every re-plan)
    ref = SampledReference(0.0, 1e-3, HOME[None, :], np.array([0.5]))
    ctl = ApcController(BOX8, ref)
    sup = ctl.supervisor
    sup.drive_saturated[2] = True
    sup._f_good[2] = 2.0 * BOX8.f_max[2]
    sup._f_good[3] = 0.5 * BOX8.f_max[3]
    sup.drive_saturated[3] = True
    ctl._react(0.0)
    events = [e for e in sup.events if e.kind == "force_limit_reduced"]
    assert [e.cable for e in events] == [3]
    assert ctl.f_max_effective[2] == BOX8.f_max[2] and ctl.f_max_effective[3] < BOX8.f_max[3]


def test_box8_scenario_file_runs_with_its_robot():
    sc = load_scenario(DATA / "box8_handling.toml")
    assert Path(sc.robot).name == "box8.toml"
    log = run_handling(None, sc, "apc", duration=0.3)
    assert log.robot == "box8" and np.all(np.isfinite(log.forces_target))


# --------------------------------------------------------------------------- item 3: m = n


def test_std_handling_runs_without_redundancy_and_apc_refuses():
    six = _suspended6()
    assert six.m == six.n == 6
    sc = SHORT.with_changes(object=None, duration=2.0, faults=[])
    log = run_handling(six, sc, "std")
    assert np.all(np.isfinite(log.true_pose))
    err = np.linalg.norm(log.target_pose[:, :3] - log.true_pose[:, :3], axis=1)
    assert err.max() < 0.05
    with pytest.raises(ModelError) as exc:
        run_handling(six, sc, "apc")
    msg = str(exc.value)
    assert msg == (
        "APC needs redundant cables: robot 'crane6' has m = n = 6 (redundancy 0); use STD (position control)"
    )
    assert "\n" not in msg
    ref = SampledReference(0.0, 1e-3, HOME[None, :], np.array([0.5]))
    with pytest.raises(ModelError, match=r"m = n = 6 \(redundancy 0\)"):
        ApcController(six, ref)


def test_handling_study_refuses_apc_before_running_std():
    from cablerobot.studies.handling import run_handling_study

    with pytest.raises(ModelError, match="APC needs redundant cables"):
        run_handling_study(_suspended6(), SHORT, "both", duration=0.1)
    res = run_handling_study(_suspended6(), SHORT.with_changes(object=None, duration=0.5), "std")
    assert set(res.traces) == {"std"}


def test_fault_study_cable_loss_leaving_no_redundancy_is_reported_honestly():
    r7 = BOX8.select_cables([0, 1, 2, 3, 4, 5, 7], name="box7")
    spec = {"kind": "cable_loss", "cable": 5, "t_start": 1.0}
    sc = SHORT.with_changes(object=None, duration=2.0, faults=[spec])
    log = run_handling(r7, sc, "apc")
    kinds = [e.kind for e in log.events]
    assert "cable_loss" in kinds and "fallback_std" in kinds
    r = score_fault_run("cable_loss", spec, log, "apc", redundancy=r7.redundancy)
    assert r.cable == 5 and r.detected
    assert r.reaction.startswith("no redundancy left (6 cables left for n = 6): APC runs as STD")
    std = score_fault_run("cable_loss", spec, run_handling(r7, sc, "std"), "std", redundancy=r7.redundancy)
    assert "no redundancy left" not in std.reaction  # STD has no redundancy to lose


def test_fault_study_on_a_robot_without_redundancy_runs_std_only():
    sc = SHORT.with_changes(object=None, duration=1.5, faults=[])
    faults = {"bias": {"kind": "sensor_bias", "cable": 2, "t_start": 0.5, "duration": 0.5}}
    with pytest.warns(UserWarning, match="fault study without APC: APC needs redundant cables"):
        res = run_fault_study(_suspended6(), sc, faults)
    assert [r.controller for r in res] == ["std"] and res[0].cable == 2
    with pytest.raises(ModelError, match="redundancy 0"):
        run_fault_study(_suspended6(), sc, faults, controllers=("apc",))


# --------------------------------------------------------------------------- item 8: cable numbering


def test_fault_cable_is_the_one_based_number():
    spec = {"kind": "sensor_bias", "cable": 3, "t_start": 0.1, "magnitude": 80.0}
    sc = SHORT.with_changes(faults=[spec])
    log = run_handling(BOX8, sc, "std", duration=0.3)
    before, after = log.t < 0.1, log.t > 0.12
    jump = log.forces_measured[after].mean(0) - log.forces_measured[before].mean(0)
    assert int(np.argmax(jump)) == 2 and jump[2] > 60.0  # cable 3 = row 2
    inject = next(e for e in log.events if e.kind == "inject_sensor_bias")
    assert inject.cable == 2 and "on cable 3 " in inject.reason


def test_fault_cable_by_name():
    named = BOX8.replace(cable_names=tuple(f"W{i + 1}" for i in range(8)))
    sc = SHORT.with_changes(faults=[{"kind": "sensor_bias", "cable": "W6", "t_start": 0.1}])
    log = run_handling(named, sc, "std", duration=0.2)
    inject = next(e for e in log.events if e.kind == "inject_sensor_bias")
    assert inject.cable == 5 and "cable 6 ('W6')" in inject.reason
    bad = SHORT.with_changes(faults=[{"kind": "cable_loss", "cable": "W9", "t_start": 0.1}])
    with pytest.raises(ScenarioError, match=r"faults\[0\]\.cable: no cable named 'W9'"):
        run_handling(named, bad, "std", duration=0.2)


@pytest.mark.parametrize("bad", [0, -1, True, 1.5, ""])
def test_fault_cable_zero_and_junk_rejected_with_the_numbering(bad):
    with pytest.raises(ScenarioError, match=r"faults\[0\]\.cable: .*numbered from 1") as exc:
        SHORT.with_changes(faults=[{"kind": "cable_loss", "cable": bad, "t_start": 1.0}])
    if bad == 0:
        assert "0 is not a cable: the first cable is 1" in str(exc.value)


def test_fault_cable_beyond_the_robot_rejected():
    sc = SHORT.with_changes(faults=[{"kind": "cable_loss", "cable": 9, "t_start": 1.0}])
    with pytest.raises(ScenarioError, match=r"the robot has 8 cables \(1\.\.8\), got 9.*numbered from 1"):
        run_handling(BOX8, sc, "apc", duration=0.1)


def test_fault_report_numbers_cables_from_one(tmp_path):
    from cablerobot.studies.faults import FaultResult, write_fault_report

    r = FaultResult("cable_loss", "cable_loss", "apc", 5, 3.0, True, 0.03, "cable_loss, replan", 1.0, 0.01,
                    True, 3)
    write_fault_report([r], tmp_path)
    md = (tmp_path / "faults.md").read_text()
    assert "| cable 5 |" in md
    assert (tmp_path / "faults.csv").read_text().splitlines()[1].split(",")[-2] == "5"


# --------------------------------------------------------------------------- item 9: controller defaults


def test_suggested_gains_keep_the_poles_of_the_tuned_robot():
    cop = load_robot("copacabana")
    s = suggest_gains(cop, HOME)
    # the bundled, hand-tuned gains (docs/scenario-format.md)
    assert s.kp == pytest.approx(0.02, rel=0.05) and s.ki == pytest.approx(1.0, rel=0.05)
    for robot in (BOX8, BOX8.replace(EA=BOX8.EA * 4, gear_ratios=BOX8.gear_ratios / 2)):
        t = suggest_gains(robot, HOME)
        g = np.median(force_loop_gains(robot, HOME))
        wn, zeta = np.sqrt(g * t.ki), (t.kv + g * t.kp) / (2 * np.sqrt(g * t.ki))
        assert wn == pytest.approx(np.sqrt(s.g * s.ki)) and zeta == pytest.approx((s.kv + s.g * s.kp)
                                                                                  / (2 * np.sqrt(s.g * s.ki)))
    stiff = BOX8.replace(EA=BOX8.EA * 4, gear_ratios=BOX8.gear_ratios / 2)  # g x 8
    assert suggest_gains(stiff, HOME).kp == pytest.approx(suggest_gains(BOX8, HOME).kp / 8)


def test_force_loop_gain_is_k_times_drum_over_gear():
    y = np.array([0.2, -0.1, 1.0, 0.0, 0.0, 0.1])
    from cablerobot.analysis import cable_stiffnesses
    from cablerobot.kinematics.drives import lengths_from_motor_angles

    g = force_loop_gains(BOX8, y)
    # independent: stiffness EA/l from the analysis layer times dl/dphi of the drive model (finite difference)
    phi = motor_angles_from_lengths(BOX8, cable_lengths(BOX8, y))
    dl = (lengths_from_motor_angles(BOX8, phi + 1e-3) - lengths_from_motor_angles(BOX8, phi - 1e-3)) / 2e-3
    np.testing.assert_allclose(cable_stiffnesses(BOX8, cable_lengths(BOX8, y)) * dl, g, rtol=1e-6)


def test_scenario_without_force_gains_uses_the_robot_derived_ones():
    from cablerobot.simulation.runner import _controller

    sc = SHORT.with_changes(controller={"kv": 16.7, "force_margin": 10.0, "f_min": 50.0, "f_max": 700.0})
    ref = SampledReference(0.0, 1e-3, HOME[None, :], np.array([0.2]))
    stiff = BOX8.replace(EA=BOX8.EA * 4)
    ctl = _controller("apc", stiff, ref, sc)
    s = suggest_gains(stiff, HOME)
    assert ctl.pid.kp == pytest.approx(s.kp) and ctl.pid.ki == pytest.approx(s.ki)
    assert SHORT.controller.kp == 0.02  # a scenario that sets them keeps them


@pytest.mark.parametrize(
    ("changes", "param"),
    [
        ({"kp": 0.5}, "controller.kp"),  # crossover beyond the cycle
        ({"kp": 0.001, "ki": 20.0}, "controller.ki"),  # badly damped
        ({"force_margin": 250.0}, "controller.force_margin"),
        ({"output_limit": 900.0}, "controller.output_limit"),
        ({"kv": 700.0}, "controller.kv"),
    ],
)
def test_implausible_gains_warn_naming_the_parameter(changes, param):
    base = {"kv": 16.7, "kp": 0.02, "ki": 1.0, "force_margin": 10.0, "f_min": 50.0, "f_max": 700.0}
    sc = SHORT.with_changes(controller={**base, **changes})
    with pytest.warns(UserWarning) as rec:
        run_handling(BOX8, sc, "apc", duration=0.02)
    msgs = [str(w.message) for w in rec if param + " =" in str(w.message)]
    assert msgs and all("\n" not in m for m in msgs)


def test_scenario_limits_beyond_the_robots_rating_are_refused():
    """box8's cables are rated 800 N: a scenario's f_max of 1000 N is no warning but an error (a controller
    never commands more than the robot can take), naming the cable and the rating."""
    base = {"kv": 16.7, "kp": 0.02, "ki": 1.0, "force_margin": 10.0, "f_min": 50.0}
    for key, value, word in (("f_max", 1000.0, "above"), ("f_min", 10.0, "below")):
        sc = SHORT.with_changes(controller={**base, "f_max": 700.0, key: value})
        for kind in ("std", "apc"):
            with pytest.raises(ScenarioError, match=f"controller.{key} = {value:g} N is {word} the robot's "
                                                   "rating of cable 1"):
                run_handling(BOX8, sc, kind, duration=0.02)


def test_drive_bandwidth_and_speed_checks():
    home = HOME
    msgs = check_gains(BOX8, home, kv=16.7, kp=0.1, ki=1.0, kp_velocity=0.05)  # drive bw 200 rad/s
    assert any("drive's bandwidth" in m for m in msgs)
    msgs = check_gains(BOX8, home, kv=16.7, peak_cable_speed=np.full(8, 5.0))  # 5 m/s x 150 rad/m
    assert any(m.startswith("trajectory: cable") and "speed limit" in m for m in msgs)
    assert any("velocity_feedforward" in m for m in msgs)
    assert check_gains(BOX8, home, kv=16.7, kp=0.02, ki=1.0, peak_cable_speed=np.full(8, 0.3)) == []


def test_bundled_scenarios_on_copacabana_warn_nothing():
    for name in ("handling_short", "handling_default"):
        for c in ("std", "apc"):
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                run_handling(None, name, c, duration=0.02)


def test_supervisor_thresholds_follow_the_robot_force_limits():
    strong = BOX8.replace(f_max=np.full(8, 8000.0), f_min=np.full(8, 400.0))
    light = BOX8.replace(f_min=np.full(8, 5.0))
    y = np.array([0.0, 0.0, 1.2, 0.0, 0.0, 0.0])
    ref = SampledReference(0.0, 1e-3, y[None, :], np.array([0.5]))
    phi = motor_angles_from_lengths(BOX8, cable_lengths(BOX8, y))
    rng = np.random.default_rng(1)
    # 2500 N readings on a robot rated 8 kN are no sensor fault (the 700 N defaults would say "range")
    ctl = ApcController(strong, ref)
    for k in range(100):
        ctl.step(k * 1e-3, phi, 2500.0 + rng.normal(0.0, 1.0, 8))
    assert not [e for e in ctl.events if e.kind == "sensor_fault"]
    # a cable of a light robot carrying 8 N (above its f_min of 5 N) is not lost
    ctl = ApcController(light, ref)
    f = np.full(8, 100.0)
    f[3] = 8.0
    for k in range(100):
        ctl.step(k * 1e-3, phi, f + rng.normal(0.0, 0.3, 8))
    assert not [e for e in ctl.events if e.kind == "cable_loss"]
    # the bundled robot gets the plain force thresholds; its encoder range is its own (0 .. 3 diagonals
    # of cable on 100 rad/m drums, no length offsets), its trust tolerance 5 cm of cable
    copa = load_robot("copacabana")
    o = SupervisorOptions.for_robot(copa)
    assert replace(o, encoder_low=-np.inf, encoder_high=np.inf) == SupervisorOptions()
    a = copa.frame_anchors
    diag = float(np.linalg.norm(a.max(axis=0) - a.min(axis=0)))
    assert o.encoder_low == 0.0 and o.encoder_high == pytest.approx(3.0 * diag * 100.0, rel=1e-12)


def test_loss_threshold_follows_the_planned_f_min_not_the_robot_file():
    # CASPR robots often say f_min = 0; APC plans at the scenario's 50 N: a cable reading 3 N is lost
    # (before: loss_force = 0.3 x the robot's 0 N = 0, so only negative readings counted)
    zero = BOX8.replace(f_min=np.zeros(8))
    y = np.array([0.0, 0.0, 1.2, 0.0, 0.0, 0.0])
    ref = SampledReference(0.0, 1e-3, y[None, :], np.array([0.5]))
    phi = motor_angles_from_lengths(zero, cable_lengths(zero, y))
    ctl = ApcController(zero, ref, f_min=50.0, f_max=700.0)
    assert ctl.supervisor.options.loss_force == pytest.approx(15.0)
    rng = np.random.default_rng(2)
    f = np.full(8, 200.0)
    f[3] = 3.0
    for k in range(100):
        ctl.step(k * 1e-3, phi, f + rng.normal(0.0, 0.3, 8))
    loss = [e for e in ctl.events if e.kind == "cable_loss"]
    assert loss and loss[0].cable == 3 and "(should carry >= 50 N)" in loss[0].reason
    # without a controller f_min the robot's (0 N) is the floor: nothing is called lost at 3 N
    assert ApcController(zero, ref).supervisor.options.loss_force == 0.0


def test_scaled_supervisor_thresholds_print_rounded():
    strong = BOX8.replace(f_max=np.full(8, 1080.0))  # scale 1080 / 700: thresholds like 185.142857... N
    y = np.array([0.0, 0.0, 1.2, 0.0, 0.0, 0.0])
    ref = SampledReference(0.0, 1e-3, y[None, :], np.array([0.5]))
    phi = motor_angles_from_lengths(strong, cable_lengths(strong, y))
    ctl = ApcController(strong, ref, core="python")  # drives the Python supervisor's wrench check directly
    rng = np.random.default_rng(3)
    for k in range(60):
        f = np.full(8, 200.0) + rng.normal(0.0, 0.3, 8)
        if k == 40:
            f[2] += 400.0  # one reading jumps: a sensor fault naming the jump threshold
        ctl.step(k * 1e-3, phi, f)
    ctl.supervisor.wrench(0.1, np.array([0.0, 0.0, 900.0, 0, 0, 0]))  # far off its low-pass
    texts = [e.reason for e in ctl.events]
    assert any("jump larger than 46.29 N" in r for r in texts), texts
    assert any("(> 185.1 N)" in r for r in texts), texts


@pytest.mark.parametrize("core", ["python", "c"])
def test_redundancy_three_step_factorises_once_and_matches_preload_exact(monkeypatch, core):
    # rho >= 3 took preload_exact (one QR) plus a second QR for the integral's projection every cycle;
    # the Python reference now makes one LAPACK QR per cycle, the C core one Householder QR
    import importlib

    from cablerobot import _ccore

    if core == "c" and not _ccore.available():
        pytest.skip(f"compiled core not available: {_ccore.reason()}")
    exact = importlib.import_module("cablerobot.statics.exact")

    robot = _box9()
    y = np.array([0.0, 0.0, 1.2, 0.02, 0.0, 0.05])
    ref = SampledReference(0.0, 1e-3, y[None, :], np.array([0.5]))
    ctl = ApcController(robot, ref, supervision=SupervisorOptions(enabled=False), core=core)
    phi = motor_angles_from_lengths(robot, cable_lengths(robot, y))
    calls = {"n": 0}
    qr = np.linalg.qr

    def counted(*a, **k):
        calls["n"] += 1
        return qr(*a, **k)

    monkeypatch.setattr(np.linalg, "qr", counted)
    AT = structure_matrix(robot, y)
    fmin, fmax = robot.f_min.astype(float), robot.f_max.astype(float)
    fref = 0.5 * (fmin + fmax)
    for k, f in enumerate([np.linspace(150.0, 350.0, 9), np.linspace(1500.0, 3000.0, 9)]):  # feasible, not
        calls["n"] = 0
        ctl.step(k * 1e-3, phi, f)
        assert calls["n"] == (1 if core == "python" else 0)  # one factorisation of A^T per cycle
        want = exact.preload_exact(AT, AT @ f, fref, fmin, fmax)
        np.testing.assert_allclose(ctl.forces_target, np.clip(want.forces, fmin, fmax), atol=1e-6)
        assert ctl.feasible == (k == 0)
