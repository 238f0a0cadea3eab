"""``cablerobot export-c``: the exported core builds and its host example reproduces Python runs.

The host example runs the whole cycle (``cr_apc_cycle`` / ``cr_std_cycle``: supervisor checks, APC's
reactions, the law) on the raw readings. Reproduced cycle by cycle (commands within 1e-9 relative,
the same feasible flags and the same findings and reactions as the Python event log):

- logged closed-loop runs of ``run_handling`` (copacabana, handling_short, APC and STD; the
  exported controller, supervisor on, ``core="auto"``, recorded by ``deploy.samples.simulate_samples``):
  the readings the controller got and its commands are recorded every cycle and the readings replayed
  through the host;
- a logged closed-loop fault run (the same with a frozen force sensor, an encoder glitch, an
  encoder that stays off and two snapped cables injected into the readings and the plant by the
  runner's ``[[faults]]``: every finding and reaction kind), also under AddressSanitizer + UBSan;
- box8 (APC and STD) and planar4 (APC, motion pattern 1R2T) on synthetic readings (noise, a lag,
  NaN readings, an infeasible stretch), exported without a scenario, against Python controllers
  built with the parameters the export's documented rules give, computed independently of the
  exporter (``tests/test_export_params.py``'s ``robot_rules``: the robot's limits, ``suggest_gains``).

copacabana is exported with ``--scenario handling_short``, the scenario of the runs it reproduces.

Build tests skip without a C compiler / make.
"""

from __future__ import annotations

import csv
import functools
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from tests.community_data import COMMUNITY as DATA
from tests.test_export_params import robot_rules

import cablerobot as cr
from cablerobot import _ccore
from cablerobot.cli.main import main
from cablerobot.control.controllers import ApcController, StdController
from cablerobot.control.reference import SampledReference
from cablerobot.control.supervision import SupervisorOptions
from cablerobot.deploy.samples import samples_csv_text
from cablerobot.simulation import load_scenario

ROOT = Path(__file__).resolve().parents[1]
CC = shutil.which("cc") or shutil.which("gcc")
MAKE = shutil.which("make")
needs_cc = pytest.mark.skipif(CC is None or MAKE is None, reason="no C compiler (cc/gcc) or make found")

RTOL = 1e-9
CYCLES = 3000
DT = 1e-3  # handling_short's control period
#: the event kinds of the supervisor and of APC's reactions (what the host logs; the Python-only
#: bookkeeping events "infeasible" / "feasible" are left out)
SUP_KINDS = {
    "encoder_glitch", "encoder_recovered", "encoder_rereferenced", "drive_saturation", "sensor_fault",
    "cable_loss", "wrench_anomaly", "wrench_normal", "force_limit_reduced", "replan", "fallback_std",
}  # fmt: skip

ROBOTS = {
    "copacabana": lambda: cr.load_robot("copacabana"),
    "box8": lambda: cr.load_robot(ROOT / "tests" / "data" / "box8.toml"),
    "planar4": lambda: cr.load_robot("planar4"),
}
ROBOT_ARGS = {
    "copacabana": "copacabana",
    "box8": str(ROOT / "tests" / "data" / "box8.toml"),
    "planar4": "planar4",
}


@functools.cache
def robot_named(name: str) -> cr.Robot:
    return ROBOTS[name]()


# ---- building the export (once per robot and controller) --------------------------------------


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("export")


_BUILT: dict[tuple[str, str, str], Path] = {}


#: the scenario a robot's export takes its controller section from (None: the robot's rules)
EXPORT_SCENARIO = {"copacabana": "handling_short", "box8": None, "planar4": None}


def _export(tmp: Path, name: str, kind: str) -> Path:
    out = tmp / f"{name}_{kind}"
    sc = EXPORT_SCENARIO[name]
    extra = [] if sc is None else ["--scenario", sc]
    assert main(["export-c", ROBOT_ARGS[name], "--controller", kind, *extra, "--out", str(out)]) == 0
    return out


def _make(out: Path, target: str = "all") -> None:
    res = subprocess.run([MAKE, "-C", str(out), target], capture_output=True, text=True)
    assert res.returncode == 0, f"make {target} failed (warnings are errors):\n{res.stdout}\n{res.stderr}"


def _built(tmp: Path, name: str, kind: str, target: str = "all") -> Path:
    """The export of ``name`` / ``kind`` in ``tmp``, built with ``make target`` (cached per module)."""
    key = (str(tmp), name, kind)
    if key not in _BUILT:
        _BUILT[key] = _export(tmp, name, kind)
    out = _BUILT[key]
    exe = out / ("cr_host_san" if target == "sanitize" else "cr_host")
    if not exe.is_file():
        _make(out, target)
    return out


# ---- readings --------------------------------------------------------------------------------


def _home(robot: cr.Robot) -> np.ndarray:
    if robot.name == "copacabana":
        return np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    a = robot.frame_anchors
    c = (a.min(0) + a.max(0)) / 2
    if robot.motion_pattern == "1R2T":
        return np.array([c[0], c[1], 0.0])
    return np.concatenate([c, np.zeros(3)])


@functools.cache
def readings(name: str) -> dict[str, np.ndarray]:
    """Target poses, eta and synthetic readings for CYCLES cycles.

    A smooth loop around the home pose; eta 0.1 -> 0.9 -> 0.3; forces = the exact preload of the
    gravity wrench (eta 0.4) + 3 N noise, cycles 1000..1299 add 0.9 f_max on cables 1 and 3 (an
    observed wrench with no distribution inside the limits); angles = targets delayed by 20
    cycles + 1 mrad noise; a few NaN readings.
    """
    robot = robot_named(name)
    rng = np.random.default_rng(11)
    t = np.arange(CYCLES) * DT
    s = 2 * np.pi * t / 2.5
    poses = np.repeat(_home(robot)[None, :], CYCLES, 0)
    span = 0.3 if robot.motion_pattern == "1R2T" else 1.0  # planar4 is a small robot
    poses[:, 0] += span * 0.15 * np.sin(s)
    poses[:, 1] += span * 0.1 * (1 - np.cos(s))
    if robot.motion_pattern == "3R3T":
        poses[:, 2] += 0.05 * np.sin(2 * s)
        poses[:, 3] += 0.05 * np.sin(s)
        poses[:, 5] += 0.05 * np.sin(3 * s)
    else:
        poses[:, 2] += 0.05 * np.sin(3 * s)
    eta = np.where(t < 0.9, 0.1, np.where(t < 1.8, 0.9, 0.3))
    phi_d = cr.motor_angles_from_lengths(robot, cr.cable_lengths(robot, poses))
    phi = np.vstack([np.repeat(phi_d[:1], 20, 0), phi_d[:-20]]) + rng.normal(0.0, 1e-3, phi_d.shape)
    w = cr.gravity_wrench(robot, poses)
    f = np.asarray(cr.preload_forces(robot, poses, w, 0.4).forces) + rng.normal(0.0, 3.0, (CYCLES, robot.m))
    f[1000:1300, [0, 2]] += 0.9 * np.asarray(robot.f_max)[[0, 2]]
    for k in (7, 444, 2100):
        f[k, k % robot.m] = np.nan
        phi[k + 1, (k + 3) % robot.m] = np.nan
    return {"t": t, "poses": poses, "eta": eta, "phi": phi, "f": f}


def _python_controller(kind: str, robot: cr.Robot, ref: SampledReference):
    """The controller the export of ``robot`` stands for (supervisor on, its defaults): the one
    ``run_handling`` builds for handling_short on copacabana, else one with the parameters of the
    export's rules for the robot (computed by ``robot_rules``, not by the exporter)."""
    if robot.name == "copacabana":  # run_handling's own controller (its rules, tested apart)
        from cablerobot.control.parameters import build_controller
        from cablerobot.simulation.controller_setup import scenario_controller_parameters

        p = scenario_controller_parameters(robot, load_scenario("handling_short"), kind, check=False)
        return build_controller(robot, ref, p)
    r = robot_rules(robot)
    vff = bool(r["velocity_feedforward"])
    if kind == "std":
        return StdController(robot, ref, kv=r["kv"], velocity_feedforward=vff)
    return ApcController(
        robot, ref, kv=r["kv"], kp=r["kp"], ki=r["ki"], kd=r["kd"], output_limit=r["output_limit"],
        f_min=r["f_min"], f_max=r["f_max"], velocity_feedforward=vff, force_margin=r["force_margin"],
        integral_leak_time=r["integral_leak_time"],
    )  # fmt: skip


def _events(ctl) -> list[tuple[float, str, int]]:
    """The controller's findings and reactions as ``(t, kind, 0-based cable or -1)``."""
    return [(e.t, e.kind, e.cable) for e in ctl.events if e.kind in SUP_KINDS]


def _step_all(ctl, r: dict[str, np.ndarray]) -> dict:
    """Step ``ctl`` over the readings ``r``: commands, feasible flags, STD mode, events."""
    n = r["t"].size
    m = r["phi"].shape[1]
    omega = np.empty((n, m))
    feas = np.empty(n, bool)
    std_mode = np.zeros(n, bool)
    for k in range(n):
        omega[k] = ctl.step(float(r["t"][k]), r["phi"][k], r["f"][k])
        feas[k] = ctl.feasible
        std_mode[k] = bool(getattr(ctl, "std_mode", False))
    return {"omega": omega, "feasible": feas, "std_mode": std_mode, "events": _events(ctl), "ctl": ctl}


def _header_value(text: str, name: str) -> float:
    m = re.search(rf"static const (?:double|int) crp_{name} = ([^;]+);", text)
    assert m, f"crp_{name} missing in cr_robot_params.h"
    return float(m.group(1))


def _sup_value(text: str, name: str) -> float:
    m = re.search(rf"o->{name} = ([^;]+);", text)
    assert m, f"o->{name} missing in crp_fill_sup"
    return float(m.group(1))


def _csv_text(r: dict[str, np.ndarray]) -> str:
    """The host's input CSV of the readings ``r`` (header + one row per cycle, exact doubles)."""
    return samples_csv_text(r["t"], r["poses"], r["eta"], r["phi"], r["f"])


def _replay(exe: Path, r: dict[str, np.ndarray], tmp: Path, tag: str) -> dict:
    """Write ``r`` as the host's CSV, run ``exe`` on it: its columns and its event rows."""
    m = r["phi"].shape[1]
    src = tmp / f"{tag}_samples.csv"
    src.write_text(_csv_text(r))
    dst = tmp / f"{tag}_{exe.name}_omega.csv"
    evf = tmp / f"{tag}_{exe.name}_events.csv"
    res = subprocess.run(
        [str(exe), str(src), str(dst), str(evf)], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    assert res.stderr == "", res.stderr  # no sanitizer report, no held cycle
    got = np.loadtxt(dst, delimiter=",", skiprows=1, ndmin=2)
    assert got.shape == (r["t"].size, 1 + m + 5)
    with evf.open(newline="") as fh:
        rd = csv.reader(fh)
        assert next(rd) == ["t", "event", "cable", "detail"]
        events = [(float(t), kind, int(cable) - 1) for t, kind, cable, _detail in rd]
    return {
        "t": got[:, 0], "omega": got[:, 1 : 1 + m], "status": got[:, 1 + m].astype(int),
        "feasible": got[:, 2 + m].astype(bool), "cycle": got[:, 3 + m].astype(int),
        "findings": got[:, 4 + m].astype(int), "reactions": got[:, 5 + m].astype(int), "events": events,
    }  # fmt: skip


def _relerr(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    return np.max(np.abs(got - want), axis=1) / np.maximum(1.0, np.max(np.abs(want), axis=1))


def _assert_same(got: dict, want: dict, kind: str, r: dict[str, np.ndarray]) -> None:
    """The host's run equals the Python one cycle by cycle: commands, flags, findings."""
    np.testing.assert_array_equal(got["t"], r["t"])
    err = _relerr(got["omega"], want["omega"])
    assert err.max() <= RTOL, f"omega differs at cycle {int(err.argmax())}: {err.max():.2e}"
    assert np.all(got["cycle"] >= 0), "every cycle committed"
    assert np.all(np.isin(got["status"], [0, 1])), np.unique(got["status"])
    std_mode = (got["cycle"] & 4) != 0
    np.testing.assert_array_equal(std_mode, want["std_mode"])
    # feasible: Python keeps its last value in STD mode (no preload); compare the other cycles
    np.testing.assert_array_equal(got["feasible"][~std_mode], want["feasible"][~std_mode])
    if kind == "apc":
        np.testing.assert_array_equal((got["cycle"][~std_mode] & 2) != 0, ~want["feasible"][~std_mode])
    assert got["events"] == want["events"]
    # the masks say the same as the event rows: a cycle has findings/reactions iff it logged events
    logged = sorted({t for t, _, _ in got["events"]})
    np.testing.assert_array_equal(got["t"][(got["findings"] != 0) | (got["reactions"] != 0)], logged)
    np.testing.assert_array_equal((got["cycle"] & 1) != 0, (got["findings"] != 0) | (got["reactions"] != 0))


# ---- a logged closed-loop run of the Python controller ------------------------------------------


#: the fault run's faults (cables numbered from 1, as in a scenario file)
FAULTS = (
    {"kind": "sensor_dropout", "cable": 3, "t_start": 3.0, "mode": "freeze"},
    {"kind": "encoder_glitch", "cable": 6, "t_start": 5.0, "duration": 0.04, "magnitude": 2.0},
    {"kind": "encoder_glitch", "cable": 8, "t_start": 7.0, "magnitude": 1.0},
    {"kind": "cable_loss", "cable": 5, "t_start": 10.0},
    {"kind": "cable_loss", "cable": 1, "t_start": 13.5},
)


@functools.cache
def logged_run(kind: str, faults: bool = False) -> dict:
    """run_handling(copacabana, handling_short (+ FAULTS), kind) with every control cycle recorded, the
    controller the export with ``--scenario handling_short`` writes (``deploy.samples.simulate_samples``,
    what ``export-c`` writes samples.csv with).

    The faults act on the plant and on the readings as the runner injects them: the recorded
    readings are what the controller got (frozen force reading, encoder offsets, a snapped cable).
    """
    from cablerobot.deploy.parameters import controller_parameters
    from cablerobot.deploy.samples import simulate_samples
    from cablerobot.simulation.scenario import FaultSpec

    sc = load_scenario("handling_short")
    if faults:
        sc = sc.with_changes(faults=[FaultSpec(**f) for f in FAULTS])
    robot = robot_named("copacabana")
    s = simulate_samples(robot, controller_parameters(robot, "handling_short", kind), sc, duration=None)
    ctl = s.final_controller
    assert ctl.core_active == _ccore.available()  # core="auto": the compiled cycle where built
    r = {"t": s.t, "poses": s.target_pose, "eta": s.eta, "phi": s.motor_angles, "f": s.forces_measured}
    want = {"omega": s.omega, "feasible": s.feasible, "std_mode": s.std_mode, "events": _events(ctl),
            "ctl": ctl}  # fmt: skip
    assert r["t"].size == round(14.5 / DT) and want["events"] == [
        (e.t, e.kind, e.cable) for e in s.log.events if e.kind in SUP_KINDS
    ]
    return {"readings": r, "want": want}


@needs_cc
@pytest.mark.parametrize("kind", ["apc", "std"])
def test_host_reproduces_a_logged_closed_loop_run(build_dir, tmp_path, kind):
    """copacabana, handling_short in closed loop (supervisor on, core auto): the host on the
    recorded readings gives the logged commands, flags and findings every cycle."""
    out = _built(build_dir, "copacabana", kind)
    for f in ("cr_core.h", "cr_control.c", "cr_supervise.c", "cr_cycle.c", "cr_robot_params.h", "main.c",
              "Makefile", "CMakeLists.txt", "INTEGRATION.md"):  # fmt: skip
        assert (out / f).is_file(), f
    run = logged_run(kind)
    got = _replay(out / "cr_host", run["readings"], tmp_path, f"logged_{kind}")
    _assert_same(got, run["want"], kind, run["readings"])
    kinds = {k for _, k, _ in run["want"]["events"]}
    assert {"wrench_anomaly", "wrench_normal"} <= kinds, "the run has findings to reproduce"
    if kind == "apc":
        assert got["feasible"].all() and np.all(got["status"] == 0)


@needs_cc
def test_host_reproduces_a_fault_run(build_dir, tmp_path):
    """A closed-loop run with faults (frozen force sensor, encoder glitch, an encoder left off,
    two snapped cables): the host finds what the Python supervisor found, reacts as APC did
    (sensor out of the force loop, re-plan on 7 cables, STD fallback on 6) and commands the same
    speeds, cycle by cycle."""
    out = _built(build_dir, "copacabana", "apc")
    run = logged_run("apc", True)
    r, want = run["readings"], run["want"]
    got = _replay(out / "cr_host", r, tmp_path, "fault")
    _assert_same(got, want, "apc", r)
    ev = want["events"]
    # what was injected is what was found (cables 0-based here), soon after the injection
    assert any(k == "sensor_fault" and c == 2 and 3.0 <= t < 3.1 for t, k, c in ev), ev
    assert any(k == "encoder_glitch" and c == 5 and t == 5.0 for t, k, c in ev), ev
    assert any(k == "encoder_recovered" and c == 5 and 5.04 <= t < 5.1 for t, k, c in ev), ev
    assert any(k == "encoder_rereferenced" and c == 7 and 7.5 <= t < 7.6 for t, k, c in ev), ev
    assert any(k == "cable_loss" and c == 4 and 10.0 <= t < 10.2 for t, k, c in ev), ev
    assert any(k == "replan" for t, k, c in ev if t >= 10.0), ev
    # the host's columns show them: the reaction bit at the re-plan, the sensor fault's finding bit
    k_replan = int(np.flatnonzero(got["reactions"] & 2)[0])
    assert got["t"][k_replan] == next(t for t, k, c in ev if k == "replan")
    k_sensor = int(np.flatnonzero(got["findings"] & 256)[0])
    assert got["t"][k_sensor] == next(t for t, k, c in ev if k == "sensor_fault")
    # the second loss leaves 6 cables for n = 6: APC falls back to STD (the host's cycle bit 4)
    t_fb = next(t for t, k, c in ev if k == "fallback_std")
    assert any(k == "cable_loss" and c == 0 and 13.5 <= t == t_fb for t, k, c in ev), ev
    np.testing.assert_array_equal((got["cycle"] & 4) != 0, got["t"] >= t_fb)
    ctl = want["ctl"]
    assert list(ctl.active) == [0, 1, 1, 1, 0, 1, 1, 1] and ctl.std_mode


@needs_cc
@pytest.mark.parametrize(("name", "kind"), [("box8", "apc"), ("box8", "std"), ("planar4", "apc")])
def test_host_reproduces_python_on_other_robots(build_dir, tmp_path, name, kind):
    out = _built(build_dir, name, kind)
    robot = robot_named(name)
    r = readings(name)
    want = _step_all(_python_controller(kind, robot, SampledReference(0.0, DT, r["poses"], r["eta"])), r)
    ctl = want["ctl"]
    # the header carries the gains and the supervisor's thresholds the Python controller uses
    # (derived independently here)
    head = (out / "cr_robot_params.h").read_text()
    assert _header_value(head, "kv") == ctl.kv and _header_value(head, "dt") == ctl.dt
    if kind == "apc":
        for key, val in (("kp", ctl.pid.kp), ("ki", ctl.pid.ki), ("kd", ctl.pid.kd),
                         ("output_limit", ctl.pid.output_limit), ("force_margin", ctl.force_margin),
                         ("integral_leak_time", ctl.integral_leak_time)):  # fmt: skip
            assert _header_value(head, key) == val, key
    o = ctl.supervisor.options
    for key in ("enabled", "freeze_cycles", "force_low", "force_high", "max_force_step", "loss_force",
                "loss_time", "encoder_speed_factor", "encoder_tolerance", "encoder_timeout",
                "drive_speed_error", "drive_time", "drive_force_margin", "wrench_time_constant",
                "wrench_threshold"):  # fmt: skip
        assert _sup_value(head, key) == float(getattr(o, key)), key
    assert f"#define CRP_DETECT_LOSS {int(ctl.supervisor.detect_loss)}" in head
    got = _replay(out / "cr_host", r, tmp_path, name)
    _assert_same(got, want, kind, r)
    assert np.all(np.abs(got["omega"]) <= np.asarray(robot.motor_speed_max))
    assert want["events"], "the NaN readings are findings"
    if kind == "apc":
        feas = want["feasible"]
        assert feas.sum() > 100 and (~feas).sum() > 100, "the samples must have both kinds of cycles"
        assert np.any(got["status"] == 1)


@needs_cc
def test_export_sanitizers_and_cmake(build_dir, tmp_path):
    """The fault run under AddressSanitizer + UBSan (no report on stderr), the default event lines
    on stderr, a bad row, and the CMake build."""
    out = _built(build_dir, "copacabana", "apc", "sanitize")
    run = logged_run("apc", True)
    r = run["readings"]
    got = _replay(out / "cr_host_san", r, tmp_path, "fault_san")
    _assert_same(got, run["want"], "apc", r)
    # without EVENTS.csv the events go to stderr, one line each, cables numbered from 1
    src = tmp_path / "fault_san_samples.csv"
    res = subprocess.run([str(out / "cr_host_san"), str(src), str(tmp_path / "o2.csv")], capture_output=True,
                         text=True, timeout=120)  # fmt: skip
    assert res.returncode == 0
    lines = res.stderr.strip().splitlines()
    assert len(lines) == len(got["events"])
    assert any(ln.startswith("cr_host: t = 3.") and "cable 3: sensor_fault: " in ln for ln in lines), lines
    assert any("cable 5: cable_loss: " in ln for ln in lines) and any(": replan: " in ln for ln in lines)
    # an invalid target pose (cable 2's platform anchor at its frame anchor) in the middle of three
    # cycles: the host commands the safe response (zero speed) and names the cable, as the Python
    # controller's PoseError (whose controller commands the same hold)
    robot = robot_named("copacabana")
    three = {k: v[:3].copy() for k, v in r.items()}
    three["poses"][1, :3] = robot.frame_anchors[1] - robot.platform_anchors[1]
    three["poses"][1, 3:] = 0.0
    exe = str(out / "cr_host_san")
    held = subprocess.run([exe, "-", "-"], input=_csv_text(three), capture_output=True, text=True, timeout=60)
    assert held.returncode == 0
    rows = np.loadtxt(held.stdout.splitlines(), delimiter=",", skiprows=1, ndmin=2)
    assert np.any(rows[0, 1:9] != 0.0)
    np.testing.assert_array_equal(rows[1, 1:9], 0.0)  # the safe response
    assert 11 <= rows[1, 9] <= 13 and rows[1, 11] in (-2, -3) and rows[2, 11] >= 0
    ctl = _python_controller("apc", robot, SampledReference(0.0, DT, three["poses"], three["eta"]))
    ctl.step(0.0, three["phi"][0], three["f"][0])
    with pytest.raises(cr.PoseError) as exc:
        ctl.step(DT, three["phi"][1], three["f"][1])
    assert ctl.holding and np.all(ctl.omega == 0.0)
    cable = re.search(r"cable (\d+)", held.stderr)
    assert cable and f"cable {cable.group(1)}:" in str(exc.value), (held.stderr, str(exc.value))
    assert len(held.stderr.strip().splitlines()) == 1 and "safe response (hold)" in held.stderr
    # a bad row: one line on stderr, exit 1
    bad = tmp_path / "bad.csv"
    bad.write_text("header\n0.0,1.0,2.0\n")
    res = subprocess.run([str(out / "cr_host_san"), str(bad), str(tmp_path / "o.csv")], capture_output=True,
                         text=True, timeout=30)  # fmt: skip
    assert res.returncode == 1 and len(res.stderr.strip().splitlines()) == 1 and "line 2" in res.stderr
    cmake = shutil.which("cmake")
    if cmake is None:
        pytest.skip("no cmake: CMakeLists.txt not built")
    build = tmp_path / "cmake-build"
    for cmd in ([cmake, "-S", str(out), "-B", str(build)], [cmake, "--build", str(build)]):
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stdout + res.stderr
    assert (build / "cr_host").is_file()


def test_export_writes_exact_parameters(tmp_path):
    """The generated arrays read back to the robot's doubles (no compiler needed)."""
    robot = robot_named("box8")
    out = _export(tmp_path, "box8", "apc")
    head = (out / "cr_robot_params.h").read_text()

    def arr(name: str) -> np.ndarray:
        m = re.search(rf"static const double crp_{name}\[[^\]]+\] = \{{([^}}]*)\}};", head)
        assert m, name
        return np.array(
            [float(v.replace("HUGE_VAL", "inf")) for v in m.group(1).replace("\n", " ").split(",")]
        )

    np.testing.assert_array_equal(arr("frame_anchors"), robot.frame_anchors.ravel())
    np.testing.assert_array_equal(arr("platform_anchors"), robot.platform_anchors.ravel())
    np.testing.assert_array_equal(arr("pulley_rotations"), robot.pulley_rotations.ravel())
    np.testing.assert_array_equal(arr("pulley_radii"), robot.pulley_radii)
    np.testing.assert_array_equal(arr("length_offsets"), robot.length_offsets)
    np.testing.assert_array_equal(arr("scale"), robot.gear_ratios / robot.drum_radii)
    # without a scenario: the robot's own limits (box8: 40 .. 800 N, not handling_short's 50 .. 700 N)
    np.testing.assert_array_equal(arr("f_min"), robot.f_min)
    np.testing.assert_array_equal(arr("f_max"), robot.f_max)
    assert "#define CRP_M 8" in head and "#define CRP_CONTROLLER_APC 1" in head
    # the supervisor's thresholds: the defaults scaled to box8's f_max = 800 N (not round numbers),
    # loss_force from the f_min APC plans with (SupervisorOptions.for_robot, computed here by hand)
    sc = max(1.0, float(np.max(robot.f_max)) / 700.0)
    f_min = robot.f_min
    d = SupervisorOptions()
    assert sc > 1.0
    expected = {
        "force_high": d.force_high * sc,
        "force_low": d.force_low * sc,
        "max_force_step": d.max_force_step * sc,
        "wrench_threshold": d.wrench_threshold * sc,
        "loss_force": min(d.loss_force, 0.3 * float(np.min(f_min))),
        "encoder_timeout": d.encoder_timeout,
        "freeze_cycles": d.freeze_cycles,
    }
    for key, want in expected.items():
        assert _sup_value(head, key) == want, key
    assert "#define CRP_DETECT_LOSS 1" in head and "#define CRP_SUP_MEM_DOUBLES" in head


def _one_error_line(capsys) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    err = [ln for ln in lines if not ln.startswith("cablerobot: warning: ")]  # e.g. CASPR defaults
    assert len(err) == 1, lines
    assert err[0].startswith("cablerobot: error: ")
    return err[0]


def test_cli_refuses_non_empty_out_and_bad_input(tmp_path, capsys):
    out = tmp_path / "x"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["export-c", "copacabana", "--out", str(out)]) == 2
    assert "--force" in _one_error_line(capsys)
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    assert main(["export-c", "copacabana", "--out", str(out), "--force"]) == 0
    assert (out / "cr_robot_params.h").is_file() and (out / "keep.txt").is_file()
    capsys.readouterr()

    fresh = tmp_path / "fresh"
    assert main(["export-c", "copacabana", "--scenario", "no_such_scenario", "--out", str(fresh)]) == 2
    assert "no_such_scenario" in _one_error_line(capsys)
    assert main(["export-c", str(tmp_path / "nope.toml"), "--out", str(fresh)]) == 2
    _one_error_line(capsys)
    crane = DATA / "caspr" / "NIST_ROBOCRANE"
    assert not fresh.exists()
    # m = n: APC refused, STD exported
    assert main(["export-c", str(crane), "--out", str(fresh)]) == 2
    assert "APC needs redundant cables" in _one_error_line(capsys)
    assert main(["export-c", str(crane), "--controller", "std", "--out", str(fresh)]) == 0
    assert "#define CRP_CONTROLLER_APC 0" in (fresh / "cr_robot_params.h").read_text()


def test_cli_help(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["export-c", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "--controller" in text and "--scenario" in text and "--out" in text


@needs_cc
def test_names_from_the_users_file_cannot_break_out_of_comments(tmp_path):
    # a robot or cable name with "*/" ended the generated comment and pasted code into the build
    evil = cr.load_robot("copacabana").replace(
        name="evil */ #error injected /*", cable_names=("a*/b", *[str(i) for i in range(2, 9)])
    )
    path = tmp_path / "evil.toml"
    cr.save_robot(evil, path)
    out = tmp_path / "evil_export"
    assert main(["export-c", str(path), "--out", str(out)]) == 0
    header = (out / "cr_robot_params.h").read_text()
    assert "#error injected" in header  # the name is kept, as text inside the comment
    _make(out)  # would stop at the "#error" (or a syntax error) if the comment had been broken


def test_exported_files_are_the_bound_core_and_memory_bound_holds():
    """The export ships exactly the controller sources the binding compiles, and the header's
    memory bounds cover cr_apc_size / cr_std_size / cr_sup_size for every supported m and n."""
    import runpy

    from cablerobot import _ccore
    from cablerobot import deploy as ex

    core = Path(cr.__file__).parent / "core_c"
    build = runpy.run_path(str(core / "build_cffi.py"), run_name="not_main")
    exported_c = tuple(name for name in ex.controller_files() if name.endswith(".c"))
    assert exported_c == tuple(build["CORE_SOURCES"])
    for name in ex.controller_files():
        assert (core / name).is_file(), name
    mod = _ccore.load()
    if mod is None:
        pytest.skip(f"compiled core not available: {_ccore.reason()}")
    for n in (2, 3, 6):
        for m in range(n, 33):
            doubles = eval(ex.MEMORY_BOUND_DOUBLES.replace("CRP_M", str(m)))  # our own constant expression
            assert 8 * doubles >= mod.lib.cr_apc_size(m, n), (m, n)
            assert 8 * doubles >= mod.lib.cr_std_size(m, n), (m, n)
    lib = mod.lib
    words = lib.CR_SUP_DOUBLES_PER_CABLE + lib.CR_SUP_LONGS_PER_CABLE + lib.CR_SUP_INTS_PER_CABLE
    for m in range(1, 33):  # the supervisor's bound, also for a target with 8-byte long and int
        doubles = eval(ex.SUP_MEMORY_BOUND_DOUBLES.replace("CR_SUP_WORDS_PER_CABLE", str(words))
                       .replace("CRP_M", str(m)))  # fmt: skip
        assert 8 * doubles >= lib.cr_sup_size(m) and 8 * doubles >= m * words * 8 + 8, m
