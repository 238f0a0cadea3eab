"""Faults (issue 6): injection from the scenario, detection, reaction, no NaN commands; the fault CLI."""

import json

import numpy as np
import pytest

from cablerobot.cli.main import main
from cablerobot.control import ApcController, SampledReference, StdController
from cablerobot.errors import ScenarioError
from cablerobot.simulation import load_scenario, run_handling
from cablerobot.studies.faults import DEFAULT_FAULTS, DETECTING_EVENTS, score_fault_run

SHORT = load_scenario("handling_short")
TOL = 5.0  # N, sensor bias


def _run(spec, controller="apc", duration=None):
    return run_handling(None, SHORT.with_changes(faults=[spec]), controller, duration=duration)


def _check_commands(log):
    assert np.all(np.isfinite(log.omega_cmd))
    assert np.all(np.abs(log.omega_cmd) <= 628.0 + 1e-9)
    if log.controller == "apc":
        assert np.all(np.isfinite(log.forces_target))


SINGLE_CABLE = [
    "sensor_dropout_nan", "sensor_dropout_freeze", "sensor_bias", "encoder_glitch", "torque_saturation",
]


@pytest.mark.parametrize("name", SINGLE_CABLE)
def test_fault_detected_and_handled(name):
    spec = DEFAULT_FAULTS[name]
    log = _run(spec, duration=spec["t_start"] + 1.5)
    _check_commands(log)
    kinds = DETECTING_EVENTS[spec["kind"]]["apc"]
    hits = [e for e in log.events if e.kind in kinds and e.cable == spec["cable"] - 1]  # 1-based in the file
    assert hits and spec["t_start"] <= hits[0].t <= spec["t_start"] + 0.3
    assert any(e.kind == f"inject_{spec['kind']}" for e in log.events)
    r = score_fault_run(name, spec, log, "apc")
    assert r.detected and r.completed and r.within_limits_share > 0.95
    if spec["kind"] == "torque_saturation":
        assert any(e.kind == "force_limit_reduced" and e.cable == spec["cable"] - 1 for e in log.events)


def test_sensor_fault_leaves_the_force_loop():
    spec = DEFAULT_FAULTS["sensor_bias"]
    sc = SHORT.with_changes(faults=[spec])
    log = run_handling(None, sc, "apc", duration=spec["t_start"] + 1.0)
    c = spec["cable"] - 1
    after = log.t > spec["t_start"] + 0.01
    # the 80 N bias never reaches the force loop: the true force of that cable does not drop by the bias
    drop = log.forces_true[log.t < spec["t_start"], c][-1] - log.forces_true[after, c].min()
    assert drop < 40.0


def test_std_detects_dropout_without_nan():
    spec = DEFAULT_FAULTS["sensor_dropout_nan"]
    log = _run(spec, "std", duration=spec["t_start"] + 0.5)
    _check_commands(log)
    assert any(e.kind == "sensor_fault" and e.cable == spec["cable"] - 1 for e in log.events)


def test_long_jam_detected_and_clamped():
    spec = DEFAULT_FAULTS["jam_long"]
    log = _run(spec)
    _check_commands(log)
    kinds = [e.kind for e in log.events if e.t >= spec["t_start"]]
    assert "wrench_anomaly" in kinds and "infeasible" in kinds
    inside = log.forces_target[log.t >= spec["t_start"]]
    assert inside.min() >= 50.0 - 1e-9 and inside.max() <= 700.0 + 1e-9


def test_cable_loss_replans_and_keeps_remaining_forces_within_limits():
    spec = DEFAULT_FAULTS["cable_loss"]
    log = _run(spec)
    _check_commands(log)
    c, t0 = spec["cable"] - 1, spec["t_start"]
    loss = [e for e in log.events if e.kind == "cable_loss"]
    assert loss and loss[0].cable == c and loss[0].t - t0 < 0.1
    assert any(e.kind == "replan" for e in log.events)
    a, b = log.jam_window
    sel = (log.t > t0 + 0.2) & ((log.t < a) | (log.t > b + 0.1)) & log.feasible
    assert sel.mean() > 0.5
    rest = np.delete(log.forces_true[sel], c, axis=1)
    assert rest.min() >= 50.0 - TOL and rest.max() <= 700.0 + TOL
    assert np.all(log.forces_target[log.t > loss[0].t + 0.02, c] == 0.0)
    assert np.abs(log.forces_true[log.t > t0 + 0.01, c]).max() == 0.0


def test_controller_never_commands_nan_on_garbage():
    from cablerobot import cable_lengths, load_robot, motor_angles_from_lengths

    robot = load_robot("copacabana")
    y = np.array([0.0, 0.0, 1.2, 0.0, 0.0, 0.0])
    ref = SampledReference(0.0, 1e-3, y[None, :], np.array([0.5]))
    phi = motor_angles_from_lengths(robot, cable_lengths(robot, y))
    rng = np.random.default_rng(0)
    for ctl in (StdController(robot, ref), ApcController(robot, ref)):
        for k in range(200):
            f = rng.uniform(-1e4, 1e4, 8)
            f[rng.integers(8)] = np.nan
            p = phi + rng.normal(0, 1.0, 8)
            p[rng.integers(8)] = np.inf
            om = ctl.step(k * 1e-3, p, f)
            assert np.all(np.isfinite(om)) and np.all(np.abs(om) <= robot.motor_speed_max)
        assert ctl.events


@pytest.mark.parametrize(
    ("fault", "path"),
    [
        ({"kind": "sensor_bias", "t_start": 1.0}, r"faults\[0\]\.cable"),
        (
            {"kind": "torque_saturation", "cable": 1, "t_start": 1.0, "magnitude": 2.0},
            r"faults\[0\]\.magnitude",
        ),
        ({"kind": "jam", "t_start": 1.0, "duration": 0.5}, r"faults\[0\]\.t_start"),
        ({"kind": "cable_loss", "cable": 1, "t_start": 99.0}, r"faults\[0\]\.t_start"),
        ({"kind": "meteor", "cable": 1, "t_start": 1.0}, r"faults\[0\]\.kind"),
        ({"kind": "cable_loss", "cable": 1, "t_start": 1.0, "colour": 1}, r"faults\[0\]\.colour"),
    ],
)
def test_bad_faults_rejected_with_field_path(fault, path):
    with pytest.raises(ScenarioError, match=path):
        SHORT.with_changes(faults=[fault])


def test_fault_cable_index_checked_against_robot():
    sc = SHORT.with_changes(faults=[{"kind": "cable_loss", "cable": 9, "t_start": 1.0}])
    with pytest.raises(ScenarioError, match=r"faults\[0\]\.cable: the robot has 8 cables \(1\.\.8\), got 9"):
        run_handling(None, sc, "apc", duration=0.1)


def test_events_survive_npz_round_trip(tmp_path):
    from cablerobot.simulation import load_log

    log = _run(DEFAULT_FAULTS["sensor_dropout_nan"], duration=3.2)
    log.save_npz(tmp_path / "log.npz")
    back = load_log(tmp_path / "log.npz")
    assert back.events == log.events and len(back.events) >= 2


def test_cli_faults_writes_table(tmp_path, capsys):
    out = tmp_path / "f"
    assert main(["faults", "--quick", "--out", str(out)]) == 0
    md = (out / "faults.md").read_text()
    assert "| cable_loss | apc | yes |" in md and "sensor_dropout_nan" in md
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["results"]) == 4
    assert (out / "faults.csv").read_text().count("\n") == 5


def test_cli_faults_bad_scenario_writes_nothing(tmp_path, capsys):
    from cablerobot.cli.main import main

    out = tmp_path / "f"
    assert main(["faults", "--quick", "--no-progress", "--scenario", str(tmp_path / "nope.toml"),
                 "--out", str(out)]) == 2  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope.toml: no such file" in err[0]
    assert not out.exists()


@pytest.mark.parametrize("core_env", ["c", "python"])
def test_encoder_rereference_is_not_a_saturated_drive(monkeypatch, core_env):
    """An encoder that stays off by 1.5 rad is re-referenced after the timeout; the accepted offset
    is not motion: the drive check must not read it as a drive lagging its command (which capped
    the cable's f_max from 700 N to ~50 N before), on the C path and on the Python reference."""
    from cablerobot import _ccore
    from cablerobot.simulation.scenario import FaultSpec

    if core_env == "python":
        monkeypatch.setenv(_ccore.ENV_DISABLE, "1")
        monkeypatch.setattr(_ccore, "_STATE", {"warned": True})
    elif not _ccore.available():
        pytest.skip(f"compiled core not available: {_ccore.reason()}")
    spec = FaultSpec(kind="encoder_glitch", cable=8, t_start=7.0, magnitude=1.5)
    log = run_handling(None, SHORT.with_changes(faults=[spec]), "apc", duration=8.5)
    kinds = [(e.kind, e.cable) for e in log.events]
    assert ("encoder_glitch", 7) in kinds and ("encoder_rereferenced", 7) in kinds, kinds
    assert ("drive_saturation", 7) not in kinds and ("force_limit_reduced", 7) not in kinds, kinds
