"""Summary figures of the handling study on hand-made traces with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cablerobot import load_robot
from cablerobot.studies.handling import HandlingTrace, check_controllers
from cablerobot.studies.handling_io import load_trace_npz, save_trace_npz, trace_table
from cablerobot.studies.handling_summary import compare_controllers, format_handling_summary, summarize_trace

ROBOT = load_robot("copacabana")
NAMES = ("x", "y", "z", "alpha", "beta", "gamma")


def make_trace(controller: str = "apc", k: int = 1000, dt: float = 0.01, **overrides) -> HandlingTrace:
    """k samples at dt; all cables at 300 N, target 300 N, zero pose errors unless overridden."""
    t = np.arange(k) * dt
    f = np.full((k, 8), 300.0)
    pose = np.tile([0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (k, 1))
    kw = dict(
        controller=controller, t=t, pose_target=pose, pose_fk=pose.copy(), pose_true=pose.copy(),
        forces_true=f, forces_measured=f.copy(), forces_target=f.copy() if controller == "apc" else None,
        eta=np.full(k, 0.5), wrench_observed=np.tile([0, 0, 136.4, 0, 0, 0], (k, 1)).astype(float),
        feasible=np.ones(k, bool) if controller == "apc" else None, wall_time=1.0, pose_names=NAMES,
    )
    kw.update(overrides)
    return HandlingTrace(**kw)


def test_shares_min_max_per_cable():
    k = 1000
    f = np.full((k, 8), 300.0)
    f[:100, 0] = 20.0  # cable 1 below f_min 10 % of the time
    f[950:, 4] = 800.0  # cable 5 above f_max 5 %
    f[500:700, 1] = 49.0  # cable 2 below 20 %
    s = summarize_trace(ROBOT, make_trace(forces_measured=f))
    fb = s["forces"]
    assert fb["share_below_f_min"] == pytest.approx([0.1, 0.2, 0, 0, 0, 0, 0, 0])
    assert fb["share_above_f_max"] == pytest.approx([0, 0, 0, 0, 0.05, 0, 0, 0])
    assert fb["share_any_below_f_min"] == pytest.approx(0.3)
    assert fb["share_any_above_f_max"] == pytest.approx(0.05)
    assert fb["min_force_N"][0] == 20.0 and fb["max_force_N"][4] == 800.0
    assert fb["min_N"] == 20.0 and fb["max_N"] == 800.0
    # the true forces are untouched: no violations
    assert s["forces_true"]["share_any_below_f_min"] == 0.0


def test_shares_are_time_weighted():
    # two samples held 1 s and 3 s (sample and hold; the last holds the previous interval)
    t = np.array([0.0, 1.0, 4.0])
    f = np.full((3, 8), 300.0)
    f[1, 2] = 10.0  # held 3 s of 7 s
    s = summarize_trace(ROBOT, make_trace(k=3, t=t, forces_measured=f))
    assert s["forces"]["share_below_f_min"][2] == pytest.approx(3 / 7)


def test_exclude_window():
    k = 1000
    f = np.full((k, 8), 300.0)
    f[400:450, 5:] = 750.0  # the jam: t = 4.0 .. 4.49
    f[800:810, 0] = 40.0
    tr = make_trace(forces_measured=f, exclude=((3.995, 4.495),))
    s = summarize_trace(ROBOT, tr)["forces"]
    assert s["share_any_above_f_max"] == pytest.approx(0.05)
    assert s["share_any_above_f_max_outside"] == 0.0
    assert s["share_any_below_f_min_outside"] == pytest.approx(10 / 950)
    assert s["share_any_outside_limits_outside"] == pytest.approx(10 / 950)
    assert s["max_N_outside"] == 300.0


def test_band_shares_ignore_small_excursions():
    k = 1000
    f = np.full((k, 8), 300.0)
    f[:200, 0] = 45.0  # 5 N below f_min: strict only
    f[200:300, 1] = 35.0  # 15 N below: strict and band
    f[300:350, 2] = 715.0  # 15 N above: strict and band
    s = summarize_trace(ROBOT, make_trace(forces_measured=f), band=10.0)["forces"]
    assert s["share_any_below_f_min"] == pytest.approx(0.3)
    assert s["share_any_below_f_min_band"] == pytest.approx(0.1)
    assert s["share_any_above_f_max_band"] == pytest.approx(0.05)
    assert s["share_any_outside_limits_outside_band"] == pytest.approx(0.15)


def test_force_tracking_rms():
    k = 1000
    fm = np.full((k, 8), 300.0)
    fm[:, 0] += 3.0  # error -3 N on one cable of 8: RMS over all = sqrt(9 / 8)
    fm[::2, 1] += 4.0  # +-... half the samples 4 N on cable 2: adds 16 / 2 / 8
    s = summarize_trace(ROBOT, make_trace(forces_measured=fm))["force_tracking"]
    assert s["rms_N"] == pytest.approx(math.sqrt(9 / 8 + 16 / 16))
    assert s["max_N"] == pytest.approx(4.0)
    assert s["rms_per_cable_N"][0] == pytest.approx(3.0)
    assert s["rms_per_cable_N"][1] == pytest.approx(math.sqrt(8.0))
    assert summarize_trace(ROBOT, make_trace("std", forces_measured=fm))["force_tracking"]["rms_N"] is None


def test_pose_errors_fk_and_true():
    k = 1000
    tar = np.tile([0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (k, 1))
    fk = tar.copy()
    fk[:, 0] += 0.003  # 3 mm in x
    fk[:, 1] -= 0.004  # 4 mm in y: |e| = 5 mm everywhere
    fk[:500, 5] += 0.002  # 2 mrad gamma half of the time
    true = tar.copy()
    true[:, 2] -= np.where(np.arange(k) < 250, 0.010, 0.0)  # 10 mm sag a quarter of the time
    true[:, 3] = 2 * np.pi - 0.001  # wraps to an error of 1 mrad, not 2 pi
    s = summarize_trace(ROBOT, make_trace(pose_target=tar, pose_fk=fk, pose_true=true))
    e = s["pose_error_fk"]
    assert e["position_max_m"] == pytest.approx(0.005)
    assert e["position_rms_m"] == pytest.approx(0.005)
    assert e["rotation_max_rad"] == pytest.approx(0.002)
    assert e["rotation_rms_rad"] == pytest.approx(0.002 * math.sqrt(0.5))
    assert e["max_abs"]["y"] == pytest.approx(0.004)
    e = s["pose_error_true"]
    assert e["position_max_m"] == pytest.approx(0.010)
    assert e["position_rms_m"] == pytest.approx(0.010 * math.sqrt(0.25))
    assert e["rotation_max_rad"] == pytest.approx(0.001)


def test_energy_proxy_and_real_time_factor():
    # 100 N on every cable: tau = 1 N m, I = 1 A, 2 W per motor, 16 W over 9.99 s
    f = np.full((1000, 8), 100.0)
    s = summarize_trace(ROBOT, make_trace(forces_true=f, wall_time=0.5))
    assert s["energy_J"] == pytest.approx(16.0 * 9.99)
    assert s["mean_copper_loss_W"] == pytest.approx(16.0)
    assert s["real_time_factor"] == pytest.approx(9.99 / 0.5)
    # energy grows with f^2, independent of the robot's constants' route: doubling k_t quarters it
    r2 = ROBOT.replace(motor_torque_constant=2 * ROBOT.motor_torque_constant)
    assert summarize_trace(r2, make_trace(forces_true=f))["energy_J"] == pytest.approx(4.0 * 9.99)


def test_step_times_and_feasible_share():
    steps = np.arange(1, 101) * 1e-6
    feas = np.ones(1000, bool)
    feas[:30] = False
    s = summarize_trace(ROBOT, make_trace(step_times=steps, feasible=feas))
    assert s["step_time"]["median_s"] == pytest.approx(50.5e-6)
    assert s["step_time"]["max_s"] == pytest.approx(100e-6)
    assert s["step_time"]["p99_s"] == pytest.approx(np.percentile(steps, 99))
    assert s["feasible_share"] == pytest.approx(0.97)


def test_compare_controllers_ratios():
    tar = np.tile([0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (1000, 1))
    fk_std, fk_apc = tar.copy(), tar.copy()
    fk_std[:, 0] += 0.004
    fk_apc[:, 0] += 0.002
    std = summarize_trace(ROBOT, make_trace("std", pose_fk=fk_std))
    apc = summarize_trace(ROBOT, make_trace("apc", pose_fk=fk_apc, forces_true=np.full((1000, 8), 600.0)))
    c = compare_controllers(std, apc)
    assert c["pose_error_fk"]["position_max_m"] == pytest.approx(0.5)
    assert c["pose_error_fk"]["rotation_max_rad"] is None  # STD has no rotation error: no ratio
    assert c["energy_ratio"] == pytest.approx(4.0)


def test_trace_validation():
    with pytest.raises(ValueError, match="forces_measured"):
        make_trace(forces_measured=np.zeros((10, 8)))
    f = np.full((1000, 8), 300.0)
    f[7, 3] = np.nan
    with pytest.raises(ValueError, match=r"non-finite.*sample 7"):
        make_trace(forces_true=f)
    with pytest.raises(ValueError, match="increasing"):
        make_trace(t=np.zeros(1000))
    with pytest.raises(ValueError, match="8 cables"):
        summarize_trace(load_robot("planar4"), make_trace())


def test_check_controllers():
    assert check_controllers("std") == ("std",)
    with pytest.raises(ValueError, match="'pid'"):
        check_controllers("pid")
    with pytest.raises(ValueError, match="twice"):
        check_controllers(["apc", "apc"])


def test_npz_round_trip_and_csv(tmp_path):
    f = 300 + np.random.default_rng(1).normal(size=(1000, 8))
    tr = make_trace(forces_measured=f, exclude=((1.0, 2.0),), events={"load": 1.5}, step_times=np.ones(5))
    back = load_trace_npz(save_trace_npz(tmp_path / "a.npz", tr))
    assert back.controller == "apc" and back.exclude == ((1.0, 2.0),) and back.events == {"load": 1.5}
    np.testing.assert_array_equal(back.forces_measured, tr.forces_measured)
    assert summarize_trace(ROBOT, back) == summarize_trace(ROBOT, tr)
    header, rows = trace_table(make_trace("std"))
    assert "f8_meas" in header and "f1_tar" not in header and "feasible" not in header
    assert len(rows) == 1000 and all(len(r) == len(header) for r in rows[:3])


EVENTS = ((2.5, "sensor_fault", 3, "reads NaN"), (2.6, "replan", -1, "preload on 7 cables"),
          (4.0, "sensor_fault", 5, "frozen"))


def test_control_events_in_summary_text_and_npz(tmp_path):
    tr = make_trace(control_events=EVENTS)
    s = summarize_trace(ROBOT, tr)
    ev = s["control_events"]
    assert ev["count"] == 3 and ev["by_kind"] == {"sensor_fault": 2, "replan": 1}
    # cables numbered from 1 as in the report; -1 (no single cable) becomes None
    assert [e["cable"] for e in ev["listed"]] == [4, None, 6]
    text = format_handling_summary({"robot": "copacabana", "scenario": "x", "seed": 0,
                                    "controllers": {"apc": s}})
    assert "Controller events (APC): 3 (sensor_fault x2, replan x1)" in text
    assert "| 2.600 | replan | - | preload on 7 cables |" in text
    back = load_trace_npz(save_trace_npz(tmp_path / "e.npz", tr))
    assert back.control_events == EVENTS
    assert summarize_trace(ROBOT, make_trace())["control_events"] == {"count": 0, "by_kind": {}, "listed": []}


def test_control_events_come_from_the_simulation_log():
    from cablerobot.simulation import load_scenario, run_handling
    from cablerobot.studies.handling import trace_from_log

    fault = {"kind": "sensor_dropout", "cable": 3, "t_start": 0.2, "duration": 0.2, "mode": "nan"}  # row 2
    scen = load_scenario("handling_short").with_changes(faults=[fault])
    log = run_handling(ROBOT, scen, "apc", duration=0.6)
    tr = trace_from_log(log)
    assert any(e.kind == "sensor_fault" and e.cable == 2 for e in log.events)
    assert tr.control_events == tuple((e.t, e.kind, e.cable, e.reason) for e in log.events)


def test_format_summary_mentions_both():
    std = summarize_trace(ROBOT, make_trace("std"))
    apc = summarize_trace(ROBOT, make_trace("apc"))
    text = format_handling_summary({"robot": "copacabana", "scenario": "x", "seed": 0,
                                    "controllers": {"std": std, "apc": apc},
                                    "apc_vs_std": compare_controllers(std, apc)})
    assert "| STD |" in text and "| APC |" in text and "cable 8" in text


def test_plot_handling_writes_png(tmp_path):
    from cablerobot.studies.handling_plots import _thin, plot_handling

    t = np.linspace(0, 10, 50_000)
    y = np.zeros_like(t)
    y[31_234] = 5.0  # a one-sample spike survives thinning
    tt, yy = _thin(t, y)
    assert len(tt) <= 6002 and yy.max() == 5.0
    fig = plot_handling([make_trace("std"), make_trace("apc")], tmp_path / "h.png", f_min=50, f_max=700)
    assert (tmp_path / "h.png").stat().st_size > 10_000
    assert len(fig.axes) == 12  # 5 rows x 2 columns + the w_c,z axes


def test_study_and_figure_take_a_run_with_a_dropped_out_sensor(tmp_path):
    """A NaN force reading (sensor dropout) is a gap in the log, not an error of the report."""
    from cablerobot.simulation import load_scenario
    from cablerobot.studies.handling import run_handling_study
    from cablerobot.studies.handling_plots import plot_handling
    from cablerobot.studies.handling_summary import summarize_handling

    fault = {"kind": "sensor_dropout", "cable": 3, "t_start": 0.2, "duration": 0.3, "mode": "nan"}  # row 2
    scen = load_scenario("handling_short").with_changes(faults=[fault])
    res = run_handling_study(ROBOT, scen, "apc", duration=0.8)
    tr = res.traces["apc"]
    assert np.isnan(tr.forces_measured[:, 2]).any()
    s = summarize_trace(ROBOT, tr)
    assert s["forces"]["min_force_N"][2] is not None and np.isfinite(s["forces"]["min_force_N"][2])
    assert np.isfinite(s["force_tracking"]["rms_N"])
    assert s["control_events"]["by_kind"].get("sensor_fault", 0) >= 1
    assert "Controller events (APC)" in format_handling_summary(summarize_handling(res))
    import matplotlib.pyplot as plt

    plt.close(plot_handling([tr], tmp_path / "h.png"))
    assert (tmp_path / "h.png").stat().st_size > 0
