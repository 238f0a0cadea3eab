"""Build the core with the supervisor harness and run ``cr_sup_*`` through ctypes (tests only).

Used by ``tests/test_c_supervise.py``; not part of the package (the pip-installed binding is a
later step of issue 10). Options travel as 19 float64 values in the order of ``cr_sup_options``
(:data:`OPTION_FIELDS`, the fields of :class:`cablerobot.control.SupervisorOptions`).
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

#: cr_sup_options fields, in order (names of SupervisorOptions)
OPTION_FIELDS = (
    "enabled", "force_low", "force_high", "max_force_step", "freeze_cycles", "loss_force", "loss_time",
    "encoder_speed_factor", "encoder_tolerance", "encoder_timeout", "drive_speed_error", "drive_time",
    "drive_force_margin", "wrench_time_constant", "wrench_threshold", "encoder_low", "encoder_high",
    "encoder_trust_tolerance", "hold_deceleration",
)  # fmt: skip
#: finding / flag bits of cr_core.h
F_NONFINITE, F_RANGE, F_JUMP, F_FROZEN, E_JUMP = 1, 2, 4, 8, 16
EVENT_BITS = {
    "sensor_fault": 256,
    "cable_loss": 512,
    "encoder_glitch": 1024,
    "encoder_recovered": 2048,
    "encoder_rereferenced": 4096,
    "drive_saturation": 8192,
    "wrench_anomaly": 16384,
    "wrench_normal": 32768,
}
N_STATE, N_GLOB = 5, 4
_D = ctypes.POINTER(ctypes.c_double)
_I = ctypes.POINTER(ctypes.c_int)
_L = ctypes.POINTER(ctypes.c_longlong)


def build(out: Path, *, shared: bool = True, sanitize: bool = False) -> Path:
    """The core with ``cr_supervise_harness.c`` (library or driver); see ``cr_ctypes.build_harness``."""
    return cc.build_harness(out, "cr_supervise_harness.c", "cr_supervise_driver.c", "crsupervise",
                            shared=shared, sanitize=sanitize)


def load(path: Path) -> ctypes.CDLL:
    """Load the shared library and declare the signatures."""
    lib = ctypes.CDLL(str(path))
    lib.crs_options.argtypes = [ctypes.c_int, ctypes.c_double, ctypes.c_double, _D]
    lib.crs_options.restype = None
    lib.crs_derived.argtypes = [ctypes.c_int, ctypes.c_double, _D, _D, ctypes.c_int, _D]
    lib.crs_derived.restype = ctypes.c_int
    lib.crs_run.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_double, _D, _D, ctypes.c_int, ctypes.c_int,
                            _D, _D, _D, _D, _D, _I, _D, _D, _I, _I, _I, _L, _L, _D, _D, _I, _I]  # fmt: skip
    lib.crs_run.restype = ctypes.c_int
    lib.cr_finding_text.argtypes = [ctypes.c_int]
    lib.cr_finding_text.restype = ctypes.c_char_p
    return lib


def _p(a: np.ndarray, t: Any) -> Any:
    return a.ctypes.data_as(t)


def options_vector(opts: Any) -> np.ndarray:
    """A SupervisorOptions as the doubles of the harness (OPTION_FIELDS)."""
    return np.array([float(getattr(opts, k)) for k in OPTION_FIELDS])


def run(lib: ctypes.CDLL, dt: float, speed_max, opts, detect_loss: bool, inp: dict) -> dict[str, np.ndarray]:
    """Run the C supervisor over ``inp`` (t (k,), phi/omega/f (k, m), w (k, nw), armed (k,))."""
    k, m = inp["phi"].shape
    nw = inp["w"].shape[1]
    c = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
    sp, ov = c(speed_max), options_vector(opts)
    t, phi, om, f, w = c(inp["t"]), c(inp["phi"]), c(inp["omega"]), c(inp["f"]), c(inp["w"])
    armed = np.ascontiguousarray(inp["armed"], dtype=np.intc)
    out = {
        "phi_out": np.zeros((k, m)), "f_out": np.zeros((k, m)), "flags": np.zeros((k, m), np.intc),
        "find_m": np.zeros(k, np.intc), "find_w": np.zeros(k, np.intc), "same": np.zeros((k, m), np.longlong),
        "low": np.zeros((k, m), np.longlong), "speed_err": np.zeros((k, m)), "w_ref": np.zeros((k, 3)),
        "state": np.zeros((k, m, N_STATE), np.intc), "glob": np.zeros((k, N_GLOB), np.intc),
    }  # fmt: skip
    st = lib.crs_run(
        m, k, dt, _p(sp, _D), _p(ov, _D), int(detect_loss), nw, _p(t, _D), _p(phi, _D), _p(om, _D), _p(f, _D),
        _p(w, _D), _p(armed, _I), _p(out["phi_out"], _D), _p(out["f_out"], _D), _p(out["flags"], _I),
        _p(out["find_m"], _I), _p(out["find_w"], _I), _p(out["same"], _L), _p(out["low"], _L),
        _p(out["speed_err"], _D), _p(out["w_ref"], _D), _p(out["state"], _I), _p(out["glob"], _I),
    )  # fmt: skip
    out["status"] = np.array(st)
    return out


def driver_input(dt: float, speed_max, opts, detect_loss: bool, inp: dict) -> np.ndarray:
    """The float64 input file of ``cr_supervise_driver`` (layout in its header comment)."""
    k, m = inp["phi"].shape
    nw = inp["w"].shape[1]
    parts = [[m, k, int(detect_loss), nw, dt], speed_max, options_vector(opts), inp["t"], inp["phi"].ravel(),
             inp["omega"].ravel(), inp["f"].ravel(), inp["w"].ravel(), inp["armed"]]  # fmt: skip
    return np.concatenate([np.asarray(p, dtype=np.float64).ravel() for p in parts])


def driver_output(raw: np.ndarray, k: int, m: int) -> dict[str, np.ndarray]:
    """Split the driver's output file into the arrays of :func:`run` (as float64)."""
    km = k * m
    sizes = [("status", 1), ("phi_out", km), ("f_out", km), ("flags", km), ("find_m", k), ("find_w", k),
             ("same", km), ("low", km), ("speed_err", km), ("w_ref", k * 3), ("state", km * N_STATE),
             ("glob", k * N_GLOB)]  # fmt: skip
    out, pos = {}, 0
    for name, n in sizes:
        out[name] = raw[pos : pos + n]
        pos += n
    assert pos == raw.size, (pos, raw.size)
    return out
