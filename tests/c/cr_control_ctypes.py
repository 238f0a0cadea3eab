"""Build the core with the controller harness and call ``cr_std_step`` / ``cr_apc_step`` through ctypes.

Shared by ``tests/test_c_control.py`` and ``benchmarks/c_core.py``. Not part of the package (the
pip-installed binding is a later step of issue 10). The parameters are taken from a Python
``StdController`` / ``ApcController`` so that both sides run with the same gains and limits.
"""

from __future__ import annotations

import ctypes
import importlib.util
import sys
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
if "cr_ctypes" in sys.modules:
    cc = sys.modules["cr_ctypes"]
else:
    _spec = importlib.util.spec_from_file_location("cr_ctypes", HERE / "cr_ctypes.py")
    cc = importlib.util.module_from_spec(_spec)
    sys.modules["cr_ctypes"] = cc
    _spec.loader.exec_module(cc)

MAGIC = 0x43524332
#: ForcePID's default derivative filter time constant (s); ApcController does not change it
DERIVATIVE_FILTER = 5e-3
_D = ctypes.POINTER(ctypes.c_double)
_I = ctypes.POINTER(ctypes.c_int)


def build(out: Path, *, shared: bool = True, sanitize: bool = False, opt: str = "-O2") -> Path:
    """The core with ``cr_control_harness.c`` (library or driver); see ``cr_ctypes.build_harness``."""
    return cc.build_harness(out, "cr_control_harness.c", "cr_control_driver.c", "crcontrol",
                            shared=shared, sanitize=sanitize, opt=opt)


def load(path: Path) -> ctypes.CDLL:
    """Load the shared library and declare the harness signatures."""
    lib = ctypes.CDLL(str(path))
    head = [ctypes.c_int, ctypes.c_int, ctypes.c_int, _D, _D, _D, _D, _D, _D, _D, _D, _D, _D]
    lib.crh_run_control.argtypes = [*head, ctypes.c_int, _D, _D, _D, _D, _D, _D, _D, _D, _I, _I, _I]
    lib.crh_time_control.argtypes = [*head, ctypes.c_int, _D, _D, _D, _D, ctypes.c_int, _D]
    lib.crh_control_api_checks.argtypes = head[1:]
    for name in ("crh_run_control", "crh_time_control", "crh_control_api_checks"):
        getattr(lib, name).restype = ctypes.c_int
    return lib


def params(ctl: Any) -> dict[str, np.ndarray]:
    """Gains, drive data and limits of a Python controller as the harness's arrays.

    ``prm`` = ``[dt, kv, velocity_feedforward, kp, ki, kd, output_limit, derivative_filter,
    force_margin, integral_leak_time]`` (see ``cr_control_harness.h``).
    """
    robot = ctl.robot
    apc = ctl.name == "apc"
    pid = getattr(ctl, "pid", None)
    prm = [
        ctl.dt,
        ctl.kv,
        float(ctl.velocity_feedforward),
        pid.kp if apc else 0.0,
        pid.ki if apc else 0.0,
        pid.kd if apc else 0.0,
        pid.output_limit if apc else 1.0,
        DERIVATIVE_FILTER,
        ctl.force_margin if apc else 0.0,
        ctl.integral_leak_time if apc else 1.0,
    ]
    m = robot.m
    return {
        "prm": np.array(prm, dtype=np.float64),
        "l0": np.ascontiguousarray(robot.length_offsets, dtype=np.float64),
        "scale": np.ascontiguousarray(robot.gear_ratios / robot.drum_radii, dtype=np.float64),
        "smax": np.ascontiguousarray(robot.motor_speed_max, dtype=np.float64),
        "fmin": np.ascontiguousarray(ctl.f_min if apc else np.zeros(m), dtype=np.float64),
        "fmax": np.ascontiguousarray(ctl.f_max if apc else np.ones(m), dtype=np.float64),
    }


def _head(apc: bool, robot: Any, par: dict) -> list:
    geo = cc.geometry(robot)
    m, pattern, a, b, rp, RA = geo
    arrs = (a, b, rp, RA, par["prm"], par["l0"], par["scale"], par["smax"], par["fmin"], par["fmax"])
    return [int(apc), m, pattern, *(x.ctypes.data_as(_D) for x in arrs)]


def _c(x: Any, dtype: Any = np.float64) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=dtype)


def run_control(lib, robot, par, poses, eta, phi, f, *, apc: bool) -> dict[str, np.ndarray]:
    """Run ``cr_apc_step`` / ``cr_std_step`` once per row on one controller; the per-cycle outputs."""
    poses, eta, phi, f = map(_c, (poses, eta, phi, f))
    K, m, n = len(eta), robot.m, robot.n
    out = {
        "omega": np.empty((K, m)),
        "ftar": np.empty((K, m)),
        "wobs": np.empty((K, n)),
        "violation": np.empty(K),
        "status": np.empty(K, np.int32),
        "feasible": np.empty(K, np.int32),
        "iterations": np.empty(K, np.int32),
    }
    ptr = [x.ctypes.data_as(_I if x.dtype == np.int32 else _D) for x in (poses, eta, phi, f, *out.values())]
    rc = lib.crh_run_control(*_head(apc, robot, par), K, *ptr)
    if rc != 0:
        raise RuntimeError(f"crh_run_control failed with status {rc}")
    return out


def time_control(lib, robot, par, poses, eta, phi, f, repeats: int, *, apc: bool) -> np.ndarray:
    """Per-step durations in ns, ``(repeats * K,)``, timed inside C."""
    poses, eta, phi, f = map(_c, (poses, eta, phi, f))
    ns = np.empty(repeats * len(eta))
    ptr = [x.ctypes.data_as(_D) for x in (poses, eta, phi, f)]
    rc = lib.crh_time_control(*_head(apc, robot, par), len(eta), *ptr, repeats, ns.ctypes.data_as(_D))
    if rc != 0:
        raise RuntimeError(f"crh_time_control failed with status {rc}")
    return ns


def api_checks(lib, robot, par) -> int:
    """``crh_control_api_checks`` (0 if every refusal behaves)."""
    return int(lib.crh_control_api_checks(*_head(True, robot, par)[1:]))


def write_input(path: Path, robot, par, poses, eta, phi, f, *, apc: bool) -> None:
    """The driver's input file (layout in ``cr_control_driver.c``)."""
    m, pattern, a, b, rp, RA = cc.geometry(robot)
    hdr = np.array([MAGIC, m, pattern, len(eta), int(apc), 0, 0, 0], dtype=np.int32)
    with open(path, "wb") as fh:
        fh.write(hdr.tobytes())
        for x in (a, b, rp, RA, *(par[k] for k in ("prm", "l0", "scale", "smax", "fmin", "fmax")),
                  poses, eta, phi, f):  # fmt: skip
            fh.write(_c(x).tobytes())


def read_output(path: Path, m: int, n: int, K: int) -> dict[str, np.ndarray]:
    """The driver's output file, keys as :func:`run_control`."""
    take = cc.BinaryReader(path.read_bytes())

    out = {
        "omega": take((K, m), np.float64),
        "ftar": take((K, m), np.float64),
        "wobs": take((K, n), np.float64),
        "violation": take((K,), np.float64),
        "status": take((K,), np.int32),
        "feasible": take((K,), np.int32),
        "iterations": take((K,), np.int32),
    }
    take.check_end()
    return out
