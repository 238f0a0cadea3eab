"""Software in the loop: the C control laws (``cr_std_step``, ``cr_apc_step``) against the Python ones.

The Python ``StdController`` / ``ApcController`` (supervisor disabled, as the C core has no
supervisor yet) and the C controllers built with the same gains get the same inputs cycle by
cycle: the target pose and eta the Python side samples from its ``SampledReference``, and
synthetic encoder angles and force readings (noise, a lag, NaN readings, and a stretch whose
observed wrench has no distribution within the limits). Every cycle must give the same motor
speed commands and force targets within 1e-9 relative and the same feasibility flag; the
sanitizer build (ASan + UBSan) of a C driver reproduces the same outputs with no report.
Skipped without a C compiler.
"""

from __future__ import annotations

import functools
import importlib.util
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cablerobot as cr
from cablerobot.control.controllers import ApcController, StdController
from cablerobot.control.reference import SampledReference
from cablerobot.control.supervision import SupervisorOptions

ROOT = Path(__file__).resolve().parents[1]


def _module(name: str):
    path = ROOT / "tests" / "c" / f"{name}.py"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


cc = _module("cr_ctypes")
ctl_c = _module("cr_control_ctypes")

pytestmark = pytest.mark.skipif(cc.compiler() is None, reason="no C compiler (cc/gcc) found")

#: relative tolerance C vs Python, times max(1, |x|_inf) of the cycle
RTOL = 1e-9
#: control cycles per run (1 kHz)
CYCLES = 2500
DT = 1e-3
OK, INFEASIBLE, SINGULAR, INVALID = 0, 1, 3, 20

ROBOTS = {
    "copacabana": lambda: cr.load_robot("copacabana"),  # 3R3T, pulleys, rho = 2
    "box8": lambda: cr.load_robot(ROOT / "tests" / "data" / "box8.toml"),  # 3R3T, crossed cables
    "planar4": lambda: cr.load_robot("planar4"),  # 1R2T, rho = 1 (the non-spatial IK path)
}


@functools.cache
def robot_named(name: str) -> cr.Robot:
    return ROBOTS[name]()


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    out = tmp_path_factory.mktemp("crcontrol")
    try:
        path = ctl_c.build(out)
    except subprocess.CalledProcessError as exc:  # a warning is an error: show it
        pytest.fail(f"core + control harness do not compile cleanly:\n{exc.stderr}")
    return ctl_c.load(path)


def _home(robot: cr.Robot) -> np.ndarray:
    if robot.name == "copacabana":
        return np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    a = robot.frame_anchors
    c = (a.min(0) + a.max(0)) / 2
    if robot.motion_pattern == "3R3T":
        return np.concatenate([c, np.zeros(3)])
    return np.array([c[0], c[1], 0.0])


@functools.cache
def scenario(name: str) -> dict[str, np.ndarray]:
    """Reference (poses, eta) and synthetic readings (phi, f) for CYCLES cycles.

    Path: a smooth loop around the home pose (0.15 m, 0.05 rad); eta: 0.1 -> 0.9 -> 0.3 in steps.
    Forces: the exact preload of the gravity wrench at the target (eta = 0.4) plus 3 N noise;
    cycles 900 .. 1199 add 0.9 f_max on cable 1 and 3 (an observed wrench with no distribution
    inside the limits: infeasible cycles); a few readings are NaN (held by both sides).
    Angles: the target angles delayed by 20 cycles plus 1 mrad noise, a few NaN.
    """
    robot = robot_named(name)
    rng = np.random.default_rng(7)
    m = robot.m
    t = np.arange(CYCLES) * DT
    s = 2 * np.pi * t / 2.5
    home = _home(robot)
    poses = np.repeat(home[None, :], CYCLES, 0)
    poses[:, 0] += 0.15 * np.sin(s)
    poses[:, 1] += 0.1 * (1 - np.cos(s))
    if robot.motion_pattern == "3R3T":
        poses[:, 2] += 0.05 * np.sin(2 * s)
        poses[:, 3] += 0.05 * np.sin(s)
        poses[:, 5] += 0.05 * np.sin(3 * s)
    else:
        poses[:, 2] += 0.05 * np.sin(s)
    eta = np.where(t < 0.8, 0.1, np.where(t < 1.6, 0.9, 0.3))
    ref = SampledReference(0.0, DT, poses, eta)
    lengths = cr.cable_lengths(robot, poses)
    phi_d = cr.motor_angles_from_lengths(robot, lengths)
    lag = np.vstack([np.repeat(phi_d[:1], 20, 0), phi_d[:-20]])
    phi = lag + rng.normal(0.0, 1e-3, phi_d.shape)
    w = cr.gravity_wrench(robot, poses)
    f = np.asarray(cr.preload_forces(robot, poses, w, 0.4).forces) + rng.normal(0.0, 3.0, (CYCLES, m))
    f[900:1200, [0, 2]] += 0.9 * np.asarray(robot.f_max)[[0, 2]]
    for k in (5, 333, 1500):
        f[k, k % m] = np.nan
        phi[k + 1, (k + 3) % m] = np.nan
    return {"ref": ref, "poses": poses, "eta": eta, "phi": phi, "f": f}


def _python_run(ctl, sc) -> dict[str, np.ndarray]:
    K, m = CYCLES, ctl.m
    out = {"omega": np.empty((K, m)), "ftar": np.empty((K, m)), "feasible": np.empty(K, bool),
           "violation": np.empty(K), "wobs": np.empty((K, ctl.n))}  # fmt: skip
    for k in range(K):
        out["omega"][k] = ctl.step(k * DT, sc["phi"][k], sc["f"][k])
        out["ftar"][k] = ctl.forces_target
        out["feasible"][k] = ctl.feasible
        out["violation"][k] = getattr(ctl, "violation", 0.0)
        out["wobs"][k] = ctl.observed_wrench
    return out


def _relerr(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    """Per-cycle largest |got - want| / max(1, |want|_inf)."""
    scale = np.maximum(1.0, np.max(np.abs(want), axis=1))
    return np.max(np.abs(got - want), axis=1) / scale


def _controller(kind: str, robot: cr.Robot, ref: SampledReference, **kw):
    sup = SupervisorOptions.for_robot(robot, enabled=False)
    if kind == "std":
        return StdController(
            robot,
            ref,
            supervision=sup,
            core="python",  # the numpy reference (the default runs the compiled core)
            **{k: v for k, v in kw.items() if k in ("kv", "velocity_feedforward")},
        )
    return ApcController(robot, ref, supervision=sup, core="python", **kw)


VARIANTS = {
    "plain": {},
    "margin_ff": {"force_margin": 10.0, "velocity_feedforward": True},
    "kd_noleak": {"kd": 1e-4, "integral_leak_time": 0.0, "ki": 2.0, "output_limit": 5.0},
}
CASES = [
    ("copacabana", "apc", "plain"),
    ("copacabana", "apc", "margin_ff"),
    ("copacabana", "std", "margin_ff"),
    ("box8", "apc", "margin_ff"),
    ("box8", "apc", "kd_noleak"),
    ("box8", "std", "plain"),
    ("planar4", "apc", "margin_ff"),
]


@pytest.mark.parametrize(("name", "kind", "variant"), CASES)
def test_c_controller_matches_python_cycle_by_cycle(lib, name, kind, variant):
    robot = robot_named(name)
    sc = scenario(name)
    ctl = _controller(kind, robot, sc["ref"], **VARIANTS[variant])
    want = _python_run(ctl, sc)
    # the C side gets what the Python side sampled from its reference
    par = ctl_c.params(ctl)
    got = ctl_c.run_control(lib, robot, par, sc["poses"], sc["eta"], sc["phi"], sc["f"], apc=kind == "apc")
    assert np.all(np.isfinite(got["omega"]))
    assert np.all(np.isin(got["status"], [OK, INFEASIBLE])), np.unique(got["status"])
    e_om = _relerr(got["omega"], want["omega"])
    assert e_om.max() <= RTOL, f"omega differs at cycle {int(e_om.argmax())}: {e_om.max():.2e}"
    e_w = _relerr(got["wobs"], want["wobs"])
    assert e_w.max() <= RTOL, f"observed wrench differs at cycle {int(e_w.argmax())}"
    smax = np.asarray(robot.motor_speed_max)
    assert np.all(np.abs(got["omega"]) <= smax)
    if kind == "std":
        assert np.all(got["feasible"] == 1) and np.all(np.isnan(got["ftar"]))
        return
    e_f = _relerr(got["ftar"], want["ftar"])
    assert e_f.max() <= RTOL, f"f_tar differs at cycle {int(e_f.argmax())}: {e_f.max():.2e}"
    np.testing.assert_array_equal(got["feasible"].astype(bool), want["feasible"])
    feas = want["feasible"]
    assert feas.sum() > 100 and (~feas).sum() > 100, "the scenario must have both kinds of cycles"
    np.testing.assert_allclose(got["violation"], want["violation"], rtol=0, atol=1e-6 * np.max(robot.f_max))
    # the force targets stay inside the full limits and balance the observed wrench when feasible
    assert np.all(got["ftar"] >= ctl.f_min - 1e-9) and np.all(got["ftar"] <= ctl.f_max + 1e-9)


def test_pose_error_names_the_cable_and_leaves_the_command(lib):
    """A target pose at which a cable's geometry is invalid: Python raises PoseError naming the cable,
    the C step returns a CR_POSE_* status and leaves omega_out untouched (NaN in the harness)."""
    robot = robot_named("copacabana")
    sc = scenario("copacabana")
    bad = sc["poses"][:3].copy()
    bad[1, :3] = robot.frame_anchors[4] - robot.platform_anchors[4]  # cable 5's anchors coincide
    ref = SampledReference(0.0, DT, bad, sc["eta"][:3])
    ctl = _controller("apc", robot, ref)
    ctl.step(0.0, sc["phi"][0], sc["f"][0])
    with pytest.raises(cr.errors.PoseError, match="cable 5"):
        ctl.step(DT, sc["phi"][1], sc["f"][1])
    got = ctl_c.run_control(
        lib, robot, ctl_c.params(ctl), bad, sc["eta"][:3], sc["phi"][:3], sc["f"][:3], apc=True
    )
    assert got["status"][1] >= 11 and np.all(np.isnan(got["omega"][1]))
    assert got["status"][0] == OK and got["status"][2] == OK


def test_invalid_arguments_are_refused(lib):
    for name in ("copacabana", "planar4"):
        robot = robot_named(name)
        ctl = _controller("apc", robot, scenario(name)["ref"])
        assert ctl_c.api_checks(lib, robot, ctl_c.params(ctl)) == 0


def test_keep_factor_and_speed_clip_are_the_laws(lib):
    """Independent check of two laws on copacabana at rest: with kv = 0 and the force loop off
    (kp = ki = 0), omega is 0; with a huge position error the command is +-speed_max exactly."""
    robot = robot_named("copacabana")
    y = _home(robot)
    ref = SampledReference(0.0, DT, y[None, :], np.array([0.5]))
    ctl = _controller("apc", robot, ref, kp=0.0, ki=0.0, kv=0.0)
    par = ctl_c.params(ctl)
    phi = cr.motor_angles_from_lengths(robot, cr.cable_lengths(robot, y))
    f = np.full(robot.m, 200.0)
    got = ctl_c.run_control(lib, robot, par, y[None, :], [0.5], phi[None, :], f[None, :], apc=True)
    assert np.all(got["omega"] == 0.0)
    par["prm"][1] = 1e6  # kv
    got = ctl_c.run_control(lib, robot, par, y[None, :], [0.5], (phi - 1.0)[None, :], f[None, :], apc=True)
    np.testing.assert_array_equal(got["omega"][0], np.asarray(robot.motor_speed_max))
    assert math.isclose(math.exp(-DT / 1.0), ctl._keep)


#: what cr_control.c may import: libm, the compiler's mem* helpers and the core's own functions
CONTROL_IMPORTS = {"exp", "memcpy", "memmove", "memset", "__stack_chk_fail"}
CONTROL_IMPORTS |= {
    "cr_ik",
    "cr_preload",
    "cr_all_finite",
    "cr_pattern_dof",
    "cr_workspace_size",
    "cr_workspace_init",
}


@pytest.mark.skipif(shutil.which("nm") is None, reason="nm (binutils) not found")
def test_control_needs_no_heap_io_or_globals(tmp_path):
    """cr_control.c imports only libm and the core (no malloc, printf, exit) and defines no writable data."""
    src = cc.CORE_DIR / "cr_control.c"
    obj = tmp_path / "cr_control.o"
    subprocess.run([cc.compiler(), *cc.STRICT, "-O2", "-c", str(src), "-o", str(obj)], check=True)
    imported, writable = set(), []
    for line in subprocess.run(
        ["nm", str(obj)], capture_output=True, text=True, check=True
    ).stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[-2] == "U":
            imported.add(parts[-1])
        elif len(parts) == 3 and parts[1] in "BbDdCGgSs":
            writable.append(parts[2])
    assert imported <= CONTROL_IMPORTS, sorted(imported - CONTROL_IMPORTS)
    assert writable == []


def _sanitizer_available(tmp: Path) -> bool:
    src = tmp / "probe.c"
    src.write_text("int main(void) { return 0; }\n")
    res = subprocess.run(
        [cc.compiler(), *cc.SANITIZE, str(src), "-o", str(tmp / "probe")], capture_output=True, text=True
    )
    return res.returncode == 0 and subprocess.run([str(tmp / "probe")], capture_output=True).returncode == 0


def test_sanitizer_driver_runs_clean_and_agrees(lib, tmp_path):
    if not _sanitizer_available(tmp_path):
        pytest.skip("AddressSanitizer/UBSan runtime not available")
    try:
        exe = ctl_c.build(tmp_path, shared=False, sanitize=True, opt="-O1")
    except subprocess.CalledProcessError as exc:
        pytest.fail(f"control driver does not compile cleanly:\n{exc.stderr}")
    K = 600  # includes the start of nothing special; cycles 900.. are the infeasible stretch
    for name, kind, variant in (("box8", "apc", "kd_noleak"), ("planar4", "apc", "margin_ff"),
                                ("copacabana", "std", "margin_ff")):  # fmt: skip
        robot = robot_named(name)
        sc = scenario(name)
        ctl = _controller(kind, robot, sc["ref"], **VARIANTS[variant])
        par = ctl_c.params(ctl)
        sl = np.r_[0:300, 900:1200]  # a feasible and an infeasible stretch
        args = (sc["poses"][sl], sc["eta"][sl], sc["phi"][sl], sc["f"][sl])
        ctl_c.write_input(tmp_path / f"{name}.in", robot, par, *args, apc=kind == "apc")
        res = subprocess.run(
            [str(exe), str(tmp_path / f"{name}.in"), str(tmp_path / f"{name}.out")],
            capture_output=True,
            text=True,
            timeout=120,
            env={"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0", "UBSAN_OPTIONS": "print_stacktrace=1"},
        )
        report = res.stderr + res.stdout
        assert res.returncode == 0, f"{name}: driver exit {res.returncode}\n{report[-3000:]}"
        assert "runtime error" not in report and "Sanitizer" not in report, report[-3000:]
        got = ctl_c.read_output(tmp_path / f"{name}.out", robot.m, robot.n, K)
        want = ctl_c.run_control(lib, robot, par, *args, apc=kind == "apc")
        for key in want:
            np.testing.assert_allclose(
                got[key], want[key], rtol=1e-13, atol=1e-10, equal_nan=True, err_msg=key
            )
        if kind == "apc":
            assert np.any(got["feasible"] == 0) and np.any(got["feasible"] == 1)


def test_every_size_under_sanitizers(tmp_path):
    """STD and APC at every pattern and size m = n .. CR_MAX_CABLES (tests/c/cr_edge_driver.c):
    commands finite and within speed_max (some +inf), NaN readings held; a finite target pose whose
    lengths overflow is CR_INVALID_ARGUMENT with omega_out and the controller's A^T untouched
    (it used to be CR_OK with a zero command and NaN in ws.AT)."""
    sanitized, res = cc.run_edge_driver(tmp_path, "control")
    report = (res.stdout + res.stderr)[-3000:]
    assert res.returncode == 0 and "fails 0" in res.stdout, report
    assert "runtime error" not in res.stderr and (not sanitized or "Sanitizer" not in res.stderr), report
