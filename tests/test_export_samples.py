"""``export-c``'s samples and ``--check`` (issue 19 item 5), and the motor angles of the handling logs.

- ``export-c`` writes ``samples.csv`` (every control cycle of a closed-loop run of the exported
  controller: raw encoder angles and force readings, target pose, eta, t) and ``samples_expected.csv``
  (its commands) for copacabana (handling_short) and robots with a generated handling task;
- ``--check`` builds the folder, replays the samples through ``cr_host`` and finds the host's commands
  equal to Python's within 1e-9 (read back here, independently of the check's own comparison);
- the samples' controller is the exported one: its gains, limits and supervisor thresholds are the
  header's (not run_handling's scenario controller), and the pure-Python controller built from the
  export's parameters gives the same commands on the samples;
- robots without a handling task are exported without samples, with one line saying why;
- a tampered ``samples_expected.csv`` or a changed parameter makes ``--check`` exit 2 with one line;
- ``cablerobot handling`` logs carry the motor angles (CSV ``phi_1..phi_m`` at the end, npz
  ``motor_angles``); files without them still load.

Build tests skip without a C compiler / make.
"""

from __future__ import annotations

import dataclasses
import re
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
from tests.community_data import CASPR_DIR, WIREX_DIR
from tests.test_export_params import header_array, header_value, sup_value

import cablerobot as cr
from cablerobot.cli.main import main
from cablerobot.control.parameters import build_controller
from cablerobot.control.reference import SampledReference
from cablerobot.deploy import check as chk
from cablerobot.deploy.export import export_c, export_c_with_samples
from cablerobot.deploy.samples import EXPECTED_FILE, SAMPLE_DURATION, SAMPLES_FILE, sample_scenario
from cablerobot.simulation import load_scenario, run_handling

ROOT = Path(__file__).resolve().parents[1]
CC = shutil.which("cc") or shutil.which("gcc")
MAKE = shutil.which("make")
needs_cc = pytest.mark.skipif(CC is None or MAKE is None, reason="no C compiler (cc/gcc) or make found")

#: robots with a handling task: copacabana (bundled handling_short), box8 and every community robot with a
#: generated one (tests/test_robot_scenario.py's GENERATED)
ROBOTS = {
    "copacabana": "copacabana",
    "box8": str(ROOT / "tests" / "data" / "box8.toml"),
    "COPacabana_Handling_2016": str(WIREX_DIR / "COPacabana_Handling_2016.wcrfx"),
    "IPAnema2": str(WIREX_DIR / "IPAnema2.wcrfx"),
    "ACROBOT": str(CASPR_DIR / "ACROBOT"),
    "CAROCA": str(CASPR_DIR / "CAROCA"),
    "Example_spatial": str(CASPR_DIR / "Example_spatial"),
    "IPAnema_1": str(CASPR_DIR / "IPAnema_1"),
    "IPAnema_2": str(CASPR_DIR / "IPAnema_2"),
    "MACARM": str(CASPR_DIR / "MACARM"),
    "The_Cable_Robot_Simulator": str(CASPR_DIR / "The_Cable_Robot_Simulator"),
    "FAST": str(CASPR_DIR / "FAST"),
}
#: the controller each robot's export is checked with: APC where the robot has redundant cables
KINDS = [("copacabana", "apc"), ("copacabana", "std"), ("IPAnema_2", "std"),
         *((name, "std" if name == "FAST" else "apc") for name in ROBOTS if name != "copacabana")]
CYCLES = round(SAMPLE_DURATION / 1e-3)


def _robot(spec: str) -> cr.Robot:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # CASPR's documented defaults
        return cr.load_robot(spec)


def _errors(capsys) -> tuple[str, list[str]]:
    cap = capsys.readouterr()
    return cap.out, [ln for ln in cap.err.strip().splitlines() if not ln.startswith("cablerobot: warning: ")]


def _one_error_line(capsys) -> str:
    _out, err = _errors(capsys)
    assert len(err) == 1, err
    assert err[0].startswith("cablerobot: error: ")
    return err[0]


def _host_vs_python(out: Path, m: int) -> float:
    """The largest relative difference of omega.csv (the host) against samples_expected.csv (Python)."""
    host = np.loadtxt(out / "omega.csv", delimiter=",", skiprows=1, ndmin=2)
    want = np.loadtxt(out / EXPECTED_FILE, delimiter=",", skiprows=1, ndmin=2)
    assert host.shape[0] == want.shape[0] == CYCLES and want.shape[1] == 1 + m
    np.testing.assert_array_equal(host[:, 0], want[:, 0])
    scale = np.maximum(1.0, np.max(np.abs(want[:, 1:]), axis=1, keepdims=True))
    return float(np.max(np.abs(host[:, 1 : 1 + m] - want[:, 1:]) / scale))


# ---- export-c writes the samples, --check replays them ---------------------------------------------


@needs_cc
@pytest.mark.parametrize(("name", "kind"), KINDS)
def test_export_writes_samples_and_the_check_passes(tmp_path, capsys, name, kind):
    out = tmp_path / "x"
    assert main(["export-c", ROBOTS[name], "--controller", kind, "--out", str(out), "--check"]) == 0
    stdout, err = _errors(capsys)
    assert err == [], err
    robot = _robot(ROBOTS[name])
    m, p = robot.m, robot.pose_size
    lines = (out / SAMPLES_FILE).read_text().splitlines()
    assert len(lines) == 1 + CYCLES
    cables = range(1, m + 1)
    assert lines[0].split(",") == ["t", "x", "y", "z", "alpha", "beta", "gamma", "eta",
                                   *(f"phi_{i}" for i in cables), *(f"f_{i}" for i in cables)]  # fmt: skip
    rows = np.loadtxt(out / SAMPLES_FILE, delimiter=",", skiprows=1)
    assert rows.shape == (CYCLES, 1 + p + 1 + 2 * m) and np.all(np.isfinite(rows))
    np.testing.assert_allclose(np.diff(rows[:, 0]), 1e-3, rtol=1e-9)
    # the first move of the task (it starts at 1 s) is in the samples: the target pose moves
    assert np.ptp(rows[:, 1:4], axis=0).max() > 0.01
    # the check's summary line, and the host's commands read back here: within 1e-9 of Python's
    found = re.search(r"largest difference (\S+) \(relative, tolerance 1e-09\): check passed", stdout)
    assert found, stdout
    assert float(found.group(1)) <= 1e-9
    assert _host_vs_python(out, m) <= 1e-9
    assert f"{SAMPLES_FILE}: {CYCLES} control cycles" in stdout and "made in " in stdout
    text = (out / "INTEGRATION.md").read_text()
    assert f"This export has `{SAMPLES_FILE}`: {CYCLES} control cycles" in text and "@SAMPLES@" not in text


def test_samples_controller_is_the_exported_one(tmp_path):
    """The run's controller has the header's gains, limits and thresholds (copacabana without a scenario:
    the robot's rules, not handling_short's [controller] section that run_handling would take), and the
    pure-Python controller of the export's parameters gives the recorded commands on the samples."""
    robot = cr.load_robot("copacabana")
    res = export_c_with_samples(robot, tmp_path / "x")
    s, p = res.samples, res.parameters
    assert s is not None and s.cycles == CYCLES and s.scenario == "handling_short"
    assert [f.name for f in res.files[-6:]] == [SAMPLES_FILE, EXPECTED_FILE, "main.c", "Makefile",
                                                 "CMakeLists.txt", "INTEGRATION.md"]  # fmt: skip
    ctl = s.final_controller
    head = (tmp_path / "x" / "cr_robot_params.h").read_text()
    pairs = (("kv", ctl.kv), ("dt", ctl.dt), ("kp", ctl.pid.kp), ("ki", ctl.pid.ki), ("kd", ctl.pid.kd),
             ("output_limit", ctl.pid.output_limit), ("force_margin", ctl.force_margin),
             ("integral_leak_time", ctl.integral_leak_time))  # fmt: skip
    for key, val in pairs:
        assert header_value(head, key) == val, key
    np.testing.assert_array_equal(header_array(head, "f_min"), ctl.f_min)
    np.testing.assert_array_equal(header_array(head, "f_max"), ctl.f_max)
    for key in ("force_low", "force_high", "max_force_step", "loss_force", "wrench_threshold",
                "encoder_timeout"):  # fmt: skip
        assert sup_value(head, key) == float(getattr(ctl.supervisor.options, key)), key
    # not run_handling's own controller: handling_short sets kp = 0.02, force_margin = 10 N
    sc = load_scenario("handling_short")
    assert ctl.pid.kp != sc.controller.kp and ctl.force_margin != sc.controller.force_margin
    # the recorded readings are the run's (the log keeps every 10th cycle of them)
    every = round(s.log.log_interval / s.log.control_period)
    np.testing.assert_array_equal(s.motor_angles[::every], s.log.motor_angles)
    np.testing.assert_array_equal(s.forces_measured[::every], s.log.forces_measured)
    np.testing.assert_array_equal(s.omega[::every], s.log.omega_cmd)
    # the Python path (no compiled core) of the export's parameters, stepped over the samples
    py = build_controller(robot, SampledReference(0.0, p.dt, s.target_pose, s.eta), p, core="python")
    omega = np.array([py.step(float(t), phi, f).copy()
                      for t, phi, f in zip(s.t, s.motor_angles, s.forces_measured, strict=True)])  # fmt: skip
    scale = np.maximum(1.0, np.max(np.abs(s.omega), axis=1, keepdims=True))
    assert np.max(np.abs(omega - s.omega) / scale) <= 1e-9
    # the files hold exactly these numbers
    rows = np.loadtxt(tmp_path / "x" / EXPECTED_FILE, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(rows[:, 1:], s.omega)
    rows = np.loadtxt(tmp_path / "x" / SAMPLES_FILE, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(rows[:, 8:16], s.motor_angles)
    np.testing.assert_array_equal(rows[:, 16:], s.forces_measured)


def test_samples_use_the_export_scenario(tmp_path):
    """With --scenario the samples are simulated in that scenario, with the controller it exports."""
    robot = cr.load_robot("copacabana")
    res = export_c_with_samples(robot, tmp_path / "x", scenario="handling_default", duration=0.5)
    assert res.samples.scenario == "handling_default" and res.samples.cycles == 500
    kp = load_scenario("handling_default").controller.kp
    assert res.samples.final_controller.pid.kp == res.parameters.kp == kp
    assert sample_scenario(robot).name == load_scenario("handling_short").name


# ---- robots without a handling task ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("spec", "kind", "why"),
    [
        ("planar4", "apc", "robot 'planar4' is 1R2T: the closed-loop simulation (run_handling) needs"),
        (str(CASPR_DIR / "Example_point_XZ"), "apc", "is 2T: the closed-loop simulation (run_handling)"),
        (str(CASPR_DIR / "NIST_ROBOCRANE"), "std", "hold the platform within its force limits"),
    ],
    ids=["planar4", "point_XZ", "NIST_ROBOCRANE"],
)
def test_robot_without_a_task_exports_without_samples(tmp_path, capsys, spec, kind, why):
    out = tmp_path / "x"
    assert main(["export-c", spec, "--controller", kind, "--out", str(out)]) == 0
    stdout, err = _errors(capsys)
    assert err == []
    said = [ln for ln in stdout.splitlines() if ln.startswith(f"no {SAMPLES_FILE}: ")]
    assert len(said) == 1 and why in said[0], stdout
    assert not (out / SAMPLES_FILE).exists() and not (out / EXPECTED_FILE).exists()
    assert (out / "cr_robot_params.h").is_file()
    text = (out / "INTEGRATION.md").read_text()
    assert f"This export has no `{SAMPLES_FILE}`: " in text and why in text
    if spec == "planar4":
        assert main(["export-c", spec, "--out", str(out), "--force", "--check"]) == 2
        line = _one_error_line(capsys)
        assert "--check: nothing to replay" in line and "1R2T" in line


def test_library_export_writes_no_samples_by_default(tmp_path):
    res = export_c(cr.load_robot("copacabana"), tmp_path / "x")
    assert res.samples is None and res.samples_time == 0.0 and not (tmp_path / "x" / SAMPLES_FILE).exists()
    assert "exported without samples" in res.samples_note
    assert "This export has no `samples.csv`" in (tmp_path / "x" / "INTEGRATION.md").read_text()


# ---- --check fails with one line -------------------------------------------------------------------


@needs_cc
def test_check_fails_on_tampered_expected_commands(tmp_path, capsys, monkeypatch):
    import cablerobot.deploy.export as export_mod

    orig = export_mod.write_expected_csv

    def tampered(path, samples):
        omega = samples.omega.copy()
        omega[1234, 4] += 1e-6
        return orig(path, dataclasses.replace(samples, omega=omega))

    monkeypatch.setattr(export_mod, "write_expected_csv", tampered)
    out = tmp_path / "x"
    assert main(["export-c", "copacabana", "--out", str(out), "--check"]) == 2
    line = _one_error_line(capsys)
    assert "check failed: cycle 1234 (t = 1.234 s), cable 5: host omega = " in line, line
    monkeypatch.undo()
    # the library check on the folder: the file edited by hand gives the same answer
    res = chk.check_export(out)
    assert not res.passed and (res.first_cycle, res.first_cable) == (1234, 4)
    host_row = np.loadtxt(out / "omega.csv", delimiter=",", skiprows=1)[1234, 1:9]
    assert res.first_error == pytest.approx(1e-6 / max(1.0, np.max(np.abs(host_row))), rel=1e-3)
    exp = (out / EXPECTED_FILE).read_text().splitlines()
    host = (out / "omega.csv").read_text().splitlines()
    exp[1 + 1234] = ",".join(host[1 + 1234].split(",")[:9])  # repair it: the check passes again
    (out / EXPECTED_FILE).write_text("\n".join(exp) + "\n")
    assert chk.check_export(out).passed


@needs_cc
def test_check_fails_on_a_changed_parameter(tmp_path, capsys, monkeypatch):
    """A header written with another kp than the samples' controller: the host commands differ."""
    import cablerobot.deploy.export as export_mod

    orig = export_mod.params_header
    monkeypatch.setattr(export_mod, "params_header",
                        lambda robot, p: orig(robot, dataclasses.replace(p, kp=1.01 * p.kp)))  # fmt: skip
    assert main(["export-c", ROBOTS["box8"], "--out", str(tmp_path / "x"), "--check"]) == 2
    line = _one_error_line(capsys)
    assert re.search(r"check failed: cycle \d+ \(t = [^)]+ s\), cable \d: host omega = ", line), line


def test_check_without_a_compiler_says_so(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("CC", "no-such-cc-4711")
    out = tmp_path / "x"
    assert main(["export-c", "copacabana", "--out", str(out), "--check"]) == 2
    line = _one_error_line(capsys)
    assert "'no-such-cc-4711'" in line and "not found on PATH" in line
    assert not out.exists()  # refused before anything is written
    with pytest.raises(chk.ExportCheckError, match=r"no samples\.csv to replay"):
        chk.check_export(tmp_path)


def test_compare_commands_names_the_first_difference():
    t = np.arange(4) * 1e-3
    want = np.array([[1.0, -2.0], [0.5, 0.1], [3.0, 0.0], [0.0, 0.0]])
    assert chk.compare_commands(t, want, t, want).passed
    got = want.copy()
    got[2, 1] += 1e-8  # 1e-8 / 3 relative: above 1e-9
    got[3, 0] = np.nan
    res = chk.compare_commands(t, got, t, want)
    assert (res.first_cycle, res.first_cable) == (2, 1) and res.max_error == np.inf
    assert res.line().startswith("check failed: cycle 2 (t = 0.002 s), cable 2: ")
    short = chk.compare_commands(t[:3], got[:3], t, want)
    assert not short.passed and "3 cycles" in short.line()


def test_cli_help_names_check(capsys):
    with pytest.raises(SystemExit):
        main(["export-c", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--check" in text and "samples.csv" in text and "samples_expected.csv" in text


# ---- the handling logs carry the motor angles ------------------------------------------------------


def test_handling_logs_carry_the_motor_angles(tmp_path):
    from cablerobot.studies.handling import trace_from_log
    from cablerobot.studies.handling_io import load_trace_npz, save_trace_npz, trace_table

    out = tmp_path / "h"
    assert main(["handling", "--controller", "apc", "--duration", "0.3", "--no-progress", "--csv-rate", "100",
                 "--out", str(out)]) == 0  # fmt: skip
    tr = load_trace_npz(out / "handling_apc.npz")
    assert tr.motor_angles is not None and tr.motor_angles.shape == (30, 8)
    lines = (out / "handling_apc.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert header[-8:] == [f"phi_{i}" for i in range(1, 9)]
    # the columns before them are the old ones, in their order
    old, _ = trace_table(dataclasses.replace(tr, motor_angles=None))
    assert header[:-8] == old and header[-9] == "feasible"
    phi = np.array([[float(v) for v in ln.split(",")[-8:]] for ln in lines[1:]])
    np.testing.assert_allclose(phi, tr.motor_angles, rtol=1e-8)
    # the trace's angles are the log's (what the controller got at the logged cycles)
    log = run_handling("copacabana", "handling_short", "std", duration=0.2)
    t2 = trace_from_log(log)
    np.testing.assert_array_equal(t2.motor_angles, log.motor_angles)
    assert trace_table(t2)[0][-8:] == [f"phi_{i}" for i in range(1, 9)]
    # an old file (without motor_angles) still loads
    save_trace_npz(tmp_path / "new.npz", t2)
    with np.load(tmp_path / "new.npz") as z:
        arrays = {k: z[k] for k in z.files if k != "motor_angles"}
    np.savez_compressed(tmp_path / "old.npz", **arrays)
    back = load_trace_npz(tmp_path / "old.npz")
    assert back.motor_angles is None
    np.testing.assert_array_equal(back.forces_measured, t2.forces_measured)
    assert "phi_1" not in trace_table(back)[0]
    with pytest.raises(ValueError, match="motor_angles"):
        dataclasses.replace(t2, motor_angles=t2.motor_angles[:, :7])
