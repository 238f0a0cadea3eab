"""The supervisor's reactions in C (``cr_apc_react`` + the masks of ``cr_apc_step``) against Python.

The Python :class:`ApcController` (supervisor on) runs a closed loop on a trivial plant: the
encoders integrate its own speed commands (one drive stalls: saturation), the force readings
follow a balanced distribution along the path with noise, one sensor jumps off (sensor fault),
and two cables snap (the first loss leaves redundancy 1 and a re-plan on 7 cables, the second
forces the STD fallback). The recorded readings are then fed to the C chain
``cr_sup_measure -> cr_apc_react (when changed) -> cr_apc_step -> cr_sup_wrench``
(``tests/c/cr_react_harness.c``). Every cycle: the same motor speed commands and force targets
(1e-9 relative), the same planned-cable and force-loop masks, effective ``f_max``, STD mode,
feasibility flag and events. A sanitizer build (ASan + UBSan) of the driver reproduces it.
Skipped without a C compiler.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cablerobot as cr
from cablerobot.control.controllers import ApcController
from cablerobot.control.reference import SampledReference

ROOT = Path(__file__).resolve().parents[1]


def _module(name: str):
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, ROOT / "tests" / "c" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


cc = _module("cr_ctypes")
ctl_c = _module("cr_control_ctypes")
sup_c = _module("cr_supervise_ctypes")

pytestmark = pytest.mark.skipif(cc.compiler() is None, reason="no C compiler (cc/gcc) found")

RTOL = 1e-9
DT = 1e-3
#: the reaction harness and the supervisor harness it takes the options layout from
REACT_HARNESS = ("cr_react_harness.c", "cr_supervise_harness.c")
#: CR_REACT_EV_* of cr_core.h
REACT_BITS = {"force_limit_reduced": 1, "replan": 2, "fallback_std": 4}
_D = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
_I = np.ctypeslib.ndpointer(dtype=np.int32, flags="C_CONTIGUOUS")
OUT_D = ("omega", "ftar", "fmax_eff")
OUT_I_M = ("plan", "loop")
OUT_I = ("std_mode", "events", "findings", "feasible", "status")


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    import ctypes

    out = tmp_path_factory.mktemp("crreact")
    try:
        path = cc.build_harness(out, REACT_HARNESS, "cr_react_driver.c", "crreact")
    except subprocess.CalledProcessError as exc:  # a warning is an error: show it
        pytest.fail(f"reactions do not compile cleanly:\n{exc.stderr}")
    lib = ctypes.CDLL(str(path))
    lib.crr_run.argtypes = [ctypes.c_int, ctypes.c_int, *[_D] * 11, ctypes.c_int, *[_D] * 5, *[_D] * 3,
                            *[_I] * 7]  # fmt: skip
    lib.crr_run.restype = ctypes.c_int
    return lib


def _scenario(robot_name: str, faults: dict, cycles: int, y1: np.ndarray):
    """Run the Python controller in a closed loop; its readings and per-cycle outputs."""
    robot = cr.load_robot(robot_name)
    m = robot.m
    t = np.arange(cycles) * DT
    y0 = np.zeros(robot.pose_size)
    if robot.pose_size == 6:  # spatial: start 1 m up
        y0[2] = 1.0
    s = np.clip(t / (0.9 * t[-1]), 0.0, 1.0)[:, None]
    poses = y0 + (y1 - y0) * (3 * s**2 - 2 * s**3)
    eta = 0.3 + 0.4 * np.clip((t - 0.3) / 0.4, 0.0, 1.0)
    ref = SampledReference(0.0, DT, poses, eta)
    ctl = ApcController(robot, ref, force_margin=10.0, core="python")  # the numpy reference
    ends = []
    for y in (poses[0], poses[-1]):
        w = cr.gravity_wrench(robot, y)
        ends.append(np.asarray(cr.preload_forces(robot, y, w, 0.4).forces))
    rng = np.random.default_rng(7)
    phi = cr.motor_angles_from_lengths(robot, cr.cable_lengths(robot, poses[0]))
    rec = {k: np.empty((cycles, m)) for k in ("phi", "f", "omega", "ftar", "fmax_eff")}
    rec.update({k: np.empty((cycles, m), np.int32) for k in OUT_I_M})
    rec.update({k: np.zeros(cycles, np.int32) for k in ("std_mode", "feasible")})
    rec["y"] = np.empty((cycles, robot.pose_size))
    rec["eta"] = np.empty(cycles)
    for k in range(cycles):
        f = ends[0] + (ends[1] - ends[0]) * s[k, 0] + rng.normal(0.0, 0.5, m)
        for i, t0 in faults.get("sensor", ()):
            if t[k] >= t0:
                f[i] += 300.0
        for i, t0 in faults.get("loss", ()):
            if t[k] >= t0:
                f[i] = 1.0 + rng.normal(0.0, 0.2)
        rec["phi"][k], rec["f"][k] = phi, f
        rec["y"][k], rec["eta"][k] = ref.target(t[k])
        om = ctl.step(t[k], phi, f)
        rec["omega"][k] = om
        rec["ftar"][k] = ctl.forces_target
        rec["fmax_eff"][k] = ctl.f_max_effective
        rec["plan"][k] = ctl.active
        rec["loop"][k] = ctl.force_loop
        rec["std_mode"][k] = ctl.std_mode
        rec["feasible"][k] = ctl.feasible
        nxt = phi + om * DT
        for i, t0 in faults.get("stall", ()):
            if t[k] >= t0:
                nxt[i] = phi[i]
        phi = nxt
    react = np.zeros(cycles, np.int32)
    found = np.zeros(cycles, np.int32)
    for e in ctl.events:
        k = round(e.t / DT)
        if e.kind in REACT_BITS:
            react[k] |= REACT_BITS[e.kind]
        elif e.kind in sup_c.EVENT_BITS:
            found[k] |= sup_c.EVENT_BITS[e.kind]
    return robot, ctl, t, rec, react, found


def _inputs(robot, ctl, t, rec):
    par = ctl_c.params(ctl)
    m, pattern, a, b, rp, RA = cc.geometry(robot)
    opt = np.ascontiguousarray(sup_c.options_vector(ctl.supervisor.options))
    arrays = [a, b, rp, RA, par["prm"], par["l0"], par["scale"], par["smax"], par["fmin"], par["fmax"], opt]
    series = (t, rec["y"], rec["eta"], rec["phi"], rec["f"])
    stream = [np.ascontiguousarray(x, dtype=np.float64) for x in series]
    return m, pattern, arrays, stream


def _run_c(lib, robot, ctl, t, rec) -> dict[str, np.ndarray]:
    m, pattern, arrays, stream = _inputs(robot, ctl, t, rec)
    K = len(t)
    out = {k: np.empty((K, m)) for k in OUT_D}
    out.update({k: np.empty((K, m), np.int32) for k in OUT_I_M})
    out.update({k: np.empty(K, np.int32) for k in OUT_I})
    rc = lib.crr_run(m, pattern, *arrays, K, *stream, *(out[k] for k in (*OUT_D, *OUT_I_M, *OUT_I)))
    assert rc == 0, f"crr_run failed with {rc}"
    return out


def _compare(out, rec, react, found) -> None:
    K = len(react)
    for k in range(K):
        for key in ("omega", "ftar", "fmax_eff"):
            ref = rec[key][k]
            tol = RTOL * max(1.0, float(np.max(np.abs(ref))))
            err = float(np.max(np.abs(out[key][k] - ref)))
            assert err <= tol, f"cycle {k}: {key} differs by {err:.3g} (C {out[key][k]}, Python {ref})"
        for key in ("plan", "loop"):
            assert np.array_equal(out[key][k], rec[key][k]), (
                f"cycle {k}: {key} {out[key][k]} != {rec[key][k]}"
            )
        assert out["std_mode"][k] == rec["std_mode"][k], f"cycle {k}: std_mode"
        if not rec["std_mode"][k]:  # Python keeps its last flag in STD mode; C reports 0
            assert out["feasible"][k] == rec["feasible"][k], f"cycle {k}: feasible"
        else:
            assert out["feasible"][k] == 0
        assert out["events"][k] == react[k], f"cycle {k}: reactions {out['events'][k]} vs {react[k]}"
        assert out["findings"][k] == found[k], f"cycle {k}: findings {out['findings'][k]} vs {found[k]}"


COPA_FAULTS = {"sensor": [(2, 0.2)], "stall": [(1, 0.25)], "loss": [(0, 0.7), (6, 1.0)]}
COPA_END = np.array([0.25, -0.15, 1.15, 0.05, -0.03, 0.1])


@pytest.fixture(scope="module")
def copacabana_run():
    return _scenario("copacabana", COPA_FAULTS, 1300, COPA_END)


def test_reactions_match_python_cycle_by_cycle(lib, copacabana_run):
    robot, ctl, t, rec, react, found = copacabana_run
    # the scenario does what it is meant to: every reaction, in this order
    watch = ("sensor_fault", "cable_loss", "drive_saturation", *REACT_BITS)
    kinds = [e.kind for e in ctl.events if e.kind in watch]
    assert kinds == [
        "sensor_fault", "drive_saturation", "force_limit_reduced",
        "cable_loss", "replan", "cable_loss", "fallback_std",
    ]  # fmt: skip
    assert ctl.std_mode and ctl.f_max_effective[1] < ctl.f_max[1]
    out = _run_c(lib, robot, ctl, t, rec)
    _compare(out, rec, react, found)
    # the re-planned stretch really differs from an all-cable plan: the lost cable's target is 0
    k = int(np.flatnonzero(out["plan"][:, 0] == 0)[0])
    assert out["ftar"][k, 0] == 0.0 and np.all(out["ftar"][k, 1:] > 0.0)


def test_no_sensor_left_falls_back_to_std(lib):
    """planar4 (rho = 1): every force sensor fails, one after the other -> fallback, no plan change."""
    faults = {"sensor": [(0, 0.1), (1, 0.15), (2, 0.2), (3, 0.25)]}
    robot, ctl, t, rec, react, found = _scenario("planar4", faults, 400, np.array([0.1, 0.05, 0.05]))
    assert [e.kind for e in ctl.events if e.kind in REACT_BITS] == ["fallback_std"]
    assert "no plausible force sensor" in next(e for e in ctl.events if e.kind == "fallback_std").reason
    out = _run_c(lib, robot, ctl, t, rec)
    _compare(out, rec, react, found)


def test_reactions_under_sanitizers(tmp_path, lib, copacabana_run):
    if not cc.sanitizer_available(tmp_path):
        pytest.skip("compiler cannot build ASan + UBSan programs")
    robot, ctl, t, rec, react, found = copacabana_run
    exe = cc.build_harness(tmp_path, REACT_HARNESS, "cr_react_driver.c", "crreact", shared=False,
                           sanitize=True)  # fmt: skip
    m, pattern, arrays, stream = _inputs(robot, ctl, t, rec)
    K = len(t)
    src, dst = tmp_path / "in.bin", tmp_path / "out.bin"
    with open(src, "wb") as fh:
        fh.write(np.array([m, pattern, K, robot.pose_size], dtype=np.int32).tobytes())
        for x in (*arrays, *stream):
            fh.write(x.tobytes())
    res = subprocess.run([str(exe), str(src), str(dst)], capture_output=True, text=True)
    assert res.returncode == 0, f"driver failed ({res.returncode}):\n{res.stderr}"
    assert "runtime error" not in res.stderr and "AddressSanitizer" not in res.stderr
    raw = dst.read_bytes()
    out, pos = {}, 0
    for key in OUT_D:
        out[key] = np.frombuffer(raw, np.float64, K * m, pos).reshape(K, m)
        pos += 8 * K * m
    for key in OUT_I_M:
        out[key] = np.frombuffer(raw, np.int32, K * m, pos).reshape(K, m)
        pos += 4 * K * m
    for key in OUT_I:
        out[key] = np.frombuffer(raw, np.int32, K, pos)
        pos += 4 * K
    assert pos == len(raw)
    _compare(out, rec, react, found)
