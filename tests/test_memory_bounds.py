"""Memory of the long commands: estimated up front, refused above ``--max-memory``, cut by ``--log-every``.

The measured cases run the CLI in a subprocess and read its peak resident memory (``/usr/bin/time -v``,
else ``getrusage(RUSAGE_CHILDREN)``): it must lie within 1.5x of the printed estimate, either way.
"""

from __future__ import annotations

import os
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import cablerobot
from cablerobot import load_robot
from cablerobot.simulation import load_scenario
from cablerobot.simulation import runner as runner_mod
from cablerobot.simulation.runner import run_handling, run_memory
from cablerobot.studies.handling import estimate_handling, run_handling_study
from cablerobot.studies.handling_summary import summarize_handling

DATA = Path(cablerobot.__file__).parent / "data"
ROBOT = load_robot("copacabana")
TIME = "/usr/bin/time" if Path("/usr/bin/time").exists() else None
#: measured peak within this factor of the estimate, both ways
FACTOR = 1.5


def _scenario(tmp_path: Path, bundled: str, duration: float) -> Path:
    """The bundled scenario with another ``duration`` (the trajectory holds its end pose after it ends)."""
    text = (DATA / f"{bundled}.toml").read_text(encoding="utf-8")
    text, n = re.subn(r"(?m)^duration = .*$", f"duration = {duration!r}", text)
    assert n == 1
    path = tmp_path / f"{bundled}_{duration:g}.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _cli(*args: str, timeout: float = 600) -> tuple[int, str, str, float | None, float]:
    """Run ``cablerobot ARGS`` in a subprocess: exit code, stdout, stderr, peak RSS (bytes) and wall time."""
    cmd = [sys.executable, "-c", "import sys; from cablerobot.cli.main import main; sys.exit(main())", *args]
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    use_time = TIME is not None and Path(TIME).exists()
    if use_time:
        cmd = [TIME, "-v", *cmd]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    wall = time.perf_counter() - t0
    err = p.stderr
    peak = None
    if use_time:
        m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", err)
        peak = int(m.group(1)) * 1024 if m else None
        err = err[: err.find("\tCommand being timed")] if "\tCommand being timed" in err else err
        err = "\n".join(x for x in err.splitlines() if not x.startswith("Command exited with non-zero"))
    else:  # the largest child so far: this one is the largest of the file's
        peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024
    return p.returncode, p.stdout, err, peak, wall


def _estimate(stdout: str) -> float:
    """The peak memory of the printed estimate line, bytes."""
    line = next(x for x in stdout.splitlines() if x.startswith("estimate:"))
    m = re.search(r"peak memory about ([\d.e+]+) (GB|MB|kB|B)\b", line)
    assert m, line
    return float(m.group(1)) * {"GB": 1e9, "MB": 1e6, "kB": 1e3, "B": 1.0}[m.group(2)]


def _assert_within(stdout: str, peak: float | None, what: str) -> None:
    est = _estimate(stdout)
    assert peak is not None
    text = f"{what}: measured {peak / 1e6:.0f} MB, estimate {est / 1e6:.0f} MB"
    assert est / FACTOR <= peak <= FACTOR * est, text


# --------------------------------------------------------------------------- the runner


def test_chunked_loop_gives_the_same_numbers(monkeypatch):
    """Noise, reference and load/jam profiles made a chunk at a time: the same log, bit for bit."""
    sc = load_scenario("handling_short").with_changes(faults=[
        {"kind": "sensor_dropout", "cable": 3, "t_start": 0.3, "duration": 0.2, "mode": "freeze"}])
    ref = {c: run_handling(ROBOT, sc, c, duration=1.5) for c in ("std", "apc")}
    monkeypatch.setattr(runner_mod, "CYCLE_CHUNK", 97)
    monkeypatch.setattr(runner_mod, "_POSE_CHUNK", 13)
    for c, a in ref.items():
        b = run_handling(ROBOT, sc, c, duration=1.5)
        for name in ("t", "true_pose", "encoder_pose", "forces_true", "forces_measured", "motor_angles",
                     "omega_cmd", "motor_torques", "load_share", "jam_force", "feasible", "eta"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=f"{c} {name}")
        assert a.events == b.events and a.step_times.shape == b.step_times.shape


def test_run_memory_counts_the_log_arrays():
    log = run_handling(ROBOT, "handling_short", "std", duration=0.5, log_every=2)
    mem = run_memory(load_scenario("handling_short"), ROBOT.m, duration=0.5, log_every=2)
    arrays = [v for k, v in vars(log).items() if isinstance(v, np.ndarray) and v.shape[:1] == log.t.shape]
    assert mem.rows == log.t.size == 25 and mem.steps == log.step_times.size == 500
    assert mem.log_bytes == sum(a.nbytes for a in arrays) + log.step_times.nbytes
    with pytest.raises(cablerobot.ScenarioError, match="log_every"):
        run_handling(ROBOT, "handling_short", "std", duration=0.1, log_every=0)


# --------------------------------------------------------------------------- --log-every


def test_log_every_keeps_every_nth_sample_and_the_summary():
    """--log-every 10: a tenth of the samples (the same ones), the step times of every cycle, and the
    summary within the documented tolerance (docs/scenario-format.md, "Memory")."""
    full = run_handling_study(ROBOT, "handling_short", "both")
    thin = run_handling_study(ROBOT, "handling_short", "both", log_every=10)
    a, b = summarize_handling(full)["controllers"], summarize_handling(thin)["controllers"]
    for c in ("std", "apc"):
        tf, tt = full.traces[c], thin.traces[c]
        assert tt.t.size * 10 == tf.t.size
        np.testing.assert_array_equal(tt.t, tf.t[::10])
        np.testing.assert_array_equal(tt.forces_true, tf.forces_true[::10])
        assert tt.step_times.size == tf.step_times.size  # every control cycle
        assert b[c]["step_time"]["steps"] == a[c]["step_time"]["steps"]
        for block in ("pose_error_fk", "pose_error_true"):
            for key in ("position_rms_m", "position_max_m", "rotation_rms_rad", "rotation_max_rad"):
                assert b[c][block][key] == pytest.approx(a[c][block][key], rel=0.02), (c, block, key)
        assert b[c]["energy_J"] == pytest.approx(a[c]["energy_J"], rel=0.02)
        assert b[c]["forces"]["share_any_below_f_min"] == pytest.approx(
            a[c]["forces"]["share_any_below_f_min"], abs=0.02)
    assert thin.options["log_every"] == 10 and "log_every" not in full.options


def test_cli_log_every_writes_a_tenth_of_the_samples(tmp_path):
    from cablerobot.cli.main import main
    from cablerobot.studies.handling_io import load_trace_npz

    out = tmp_path / "h"
    assert main(["handling", "--scenario", "handling_short", "--controller", "std", "--duration", "2",
                 "--log-every", "10", "--no-progress", "--out", str(out)]) == 0
    tr = load_trace_npz(out / "handling_std.npz")
    assert tr.t.size == 20 and tr.step_times.size == 2000
    assert len((out / "handling_std.csv").read_text().splitlines()) == 1 + 20


# --------------------------------------------------------------------------- refusal


@pytest.mark.parametrize(("command", "bundled"),
                         [("handling", "handling_default"), ("faults", "handling_short")])
def test_absurd_duration_is_refused_before_any_allocation(tmp_path, command, bundled):
    """1e9 s simulated: one line naming the estimate and --log-every, exit 2, within seconds, no folder."""
    sc = _scenario(tmp_path, bundled, 1e9)
    out = tmp_path / "out"
    rc, stdout, err, peak, wall = _cli(command, "--scenario", str(sc), "--no-progress", "--out", str(out))
    lines = [x for x in err.strip().splitlines() if x]
    assert rc == 2, err
    assert len(lines) == 1 and lines[0].startswith("cablerobot: error:"), err
    assert "--log-every" in lines[0] and "--max-memory" in lines[0]
    assert re.search(r"about [\d.e+]+ GB", lines[0])
    assert "Traceback" not in err and not out.exists()
    assert stdout.startswith("estimate:") and wall < 30
    assert peak is None or peak < 1e9  # nothing of the run's size was allocated


def test_max_memory_names_the_log_every_that_fits():
    """Above --max-memory with logs that --log-every can shrink: the line names the N that fits."""
    from cablerobot.studies.handling import HandlingEstimate

    est = estimate_handling(ROBOT, "handling_short", "both")
    assert isinstance(est, HandlingEstimate) and est.runs == 2 and est.rows == 1450
    assert est.sim_bytes > est.plan_bytes  # 14.5 s: the figure and the tables outweigh the plan check
    budget = est.base_bytes + est.sim_bytes - 1
    n = est.fitting_log_every(budget)
    assert n is not None and n >= 2
    assert est.rebuild(n).peak_bytes <= budget < est.rebuild(n - 1).peak_bytes
    with pytest.raises(cablerobot.ScenarioError, match=rf"--log-every {n} or more.*--max-memory"):
        est.check(budget, "a shorter --duration")
    with pytest.raises(cablerobot.ScenarioError, match=r"--log-every N cannot bring it below"):
        est.check(est.base_bytes, "a shorter --duration")


# --------------------------------------------------------------------------- measured peaks


def test_handling_peak_within_the_estimate_short_times_ten(tmp_path):
    """10 x handling_short (145 s; 800 s of the default: the slow case): peak within 1.5x of the estimate."""
    sc = _scenario(tmp_path, "handling_short", 145.0)
    rc, stdout, err, peak, _ = _cli("handling", "--scenario", str(sc), "--controller", "std", "--log-every",
                                    "10", "--no-progress", "--out", str(tmp_path / "h"))
    assert rc == 0, err
    _assert_within(stdout, peak, "handling 145 s")


@pytest.mark.slow
def test_handling_peak_within_the_estimate_default_times_ten(tmp_path):
    """10 x the default duration (handling_default, 80 s -> 800 s): peak within 1.5x of the estimate."""
    sc = _scenario(tmp_path, "handling_default", 800.0)
    rc, stdout, err, peak, _ = _cli("handling", "--scenario", str(sc), "--controller", "std", "--log-every",
                                    "10", "--no-progress", "--out", str(tmp_path / "h"))
    assert rc == 0, err
    _assert_within(stdout, peak, "handling 800 s")


def test_faults_peak_within_the_estimate(tmp_path):
    rc, stdout, err, peak, _ = _cli("faults", "--quick", "--no-progress", "--out", str(tmp_path / "f"))
    assert rc == 0, err
    _assert_within(stdout, peak, "faults --quick")


def test_workspace_peak_with_the_mesh_within_the_estimate(tmp_path):
    """216,000 poses (60^3, one eta) with the hull mesh and the figures: peak within 1.5x of the estimate."""
    pytest.importorskip("skimage")
    pytest.importorskip("trimesh")
    rc, stdout, err, peak, _ = _cli("workspace", "copacabana", "--grid", "-0.6", "0.6", "60", "-0.6", "0.6",
                                    "60", "0.2", "1.6", "60", "--eta", "0.5", "--no-progress", "--out",
                                    str(tmp_path / "w"))
    assert rc == 0, err
    assert "mesh" in next(x for x in stdout.splitlines() if x.startswith("estimate:"))
    assert (tmp_path / "w" / "workspace.stl").stat().st_size > 0
    _assert_within(stdout, peak, "workspace with mesh")


def test_a_long_plan_is_checked_at_a_stride_and_the_estimate_follows(monkeypatch):
    import cablerobot.simulation.precheck as precheck
    from cablerobot.studies.handling import plan_check_bytes

    sc = load_scenario("handling_short")  # 14.5 s: 14501 cycles
    cycles = round(sc.total_duration() / sc.control_period) + 1
    assert precheck.plan_stride(sc) == 1 and precheck.check_plan(ROBOT, sc).poses_checked == cycles
    monkeypatch.setattr(precheck, "PLAN_MAX_POSES", 1000)
    stride = precheck.plan_stride(sc)
    assert stride == -(-cycles // 1000)
    chk = precheck.check_plan(ROBOT, sc)
    assert chk.poses_checked == len(range(0, cycles, stride)) <= 1000 and chk.ok
    _, poses = plan_check_bytes(ROBOT, sc)
    assert poses == chk.poses_checked
