"""The statics batch kernels of the compiled C core (``core_c/cr_batch.c``) on numpy arrays.

One call loops over a flat batch inside C (the GIL is released meanwhile): Householder QR
pseudo-inverse and nullspace (``cr_batch_pinv_nullspace``), the exact projection for rho >= 1
(``cr_batch_project``), the least-violation distribution (``cr_batch_minimax``), the
relaxed projection (``cr_batch_relaxed``) and the one-pose chain (``cr_preload``). They are the
compiled implementations of the readable references in :mod:`cablerobot.statics._loops` and
:mod:`cablerobot.statics._numpy_kernels` (same candidates in the same order: the same numbers to
rounding, the same statuses and iteration counts).

Every function takes contiguous float64 arrays with a leading batch axis ``B`` and allocates its
outputs. The C workspace (scratch memory sized for ``m`` cables and ``n = m - rho`` degrees of
freedom) is kept per thread, so concurrent calls from several threads (Dask) do not share one.
:func:`supports` tells whether the core takes a problem size (``n`` in 2, 3, 6 and ``m <=
CR_MAX_CABLES``, :func:`cablerobot._ccore.max_cables`); callers use the Python reference otherwise.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from cablerobot import _ccore

__all__ = ["minimax", "pinv_nullspace", "preload_one", "project", "relaxed", "supports"]

#: degrees of freedom -> a motion pattern code with that n (the statics kernels use only m and n)
_PATTERN_OF_N = {6: 0, 3: 2, 2: 3}
_LOCAL = threading.local()


def supports(m: int, n: int, max_iter: int | None = None) -> bool:
    """True if the compiled core is loaded and takes ``m`` cables, ``n`` DOF (and ``max_iter`` steps)."""
    core = _ccore.load()
    if core is None or n not in _PATTERN_OF_N or not n <= m <= _ccore.max_cables():
        return False
    return max_iter is None or 1 <= max_iter <= core.lib.CR_MAX_DUAL_ITER


def _ws(m: int, n: int) -> Any:
    """This thread's workspace for ``(m, n)`` (created on first use)."""
    cache = getattr(_LOCAL, "ws", None)
    if cache is None:
        cache = _LOCAL.ws = {}
    ws = cache.get((m, n))
    if ws is None:
        from cablerobot.kinematics.fast import c_workspace

        ws = cache[(m, n)] = c_workspace(m, _PATTERN_OF_N[n])
    return ws


def _lib() -> tuple[Any, Any]:
    core = _ccore.load()
    return core.ffi, core.lib


def _d(ffi: Any, x: np.ndarray) -> Any:
    return ffi.from_buffer("double[]", x)


def _i(ffi: Any, x: np.ndarray) -> Any:
    return ffi.from_buffer("int[]", x)


def _c(x: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float64)


def pinv_nullspace(AT: np.ndarray, rank_tol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``P = A^{T+}`` (B, m, n), ``N`` (B, m, rho) and ``bad`` (B,) bool from ``AT`` (B, n, m)."""
    ffi, lib = _lib()
    AT = _c(AT)
    B, n, m = AT.shape
    P, N = np.empty((B, m, n)), np.empty((B, m, m - n))
    bad = np.empty(B, dtype=np.intc)
    rc = lib.cr_batch_pinv_nullspace(_ws(m, n), B, _d(ffi, AT), float(rank_tol), _d(ffi, P), _d(ffi, N),
                                     _i(ffi, bad))
    if rc < 0:  # pragma: no cover - sizes are the workspace's by construction
        raise RuntimeError("cr_batch_pinv_nullspace refused its arguments")
    return P, N, bad.astype(bool)


def project(N, fp, fref, fmin, fmax, tol: float, max_iter: int):
    """Exact projection (rho >= 1): ``lam (B, r)``, ``f (B, m)``, ``status``, ``iters`` (B,) int64."""
    ffi, lib = _lib()
    N, fp, fref, fmin, fmax = map(_c, (N, fp, fref, fmin, fmax))
    B, m, r = N.shape
    lam, f = np.empty((B, r)), np.empty((B, m))
    status, iters = np.empty(B, dtype=np.intc), np.empty(B, dtype=np.intc)
    rc = lib.cr_batch_project(_ws(m, m - r), B, _d(ffi, N), _d(ffi, fp), _d(ffi, fref), _d(ffi, fmin),
                              _d(ffi, fmax), float(tol), int(max_iter), _d(ffi, lam), _d(ffi, f),
                              _i(ffi, status), _i(ffi, iters))
    if rc < 0:  # pragma: no cover
        raise RuntimeError("cr_batch_project refused its arguments")
    return lam, f, status.astype(np.int64), iters.astype(np.int64)


def minimax(N, fp, fmin, fmax):
    """Least largest violation: ``lam (B, r)``, ``f (B, m)`` and ``tstar (B,)`` (rho <= 2 vertex
    enumeration; rho >= 3 the core's simplex, ``tstar = inf`` where it failed)."""
    ffi, lib = _lib()
    N, fp, fmin, fmax = map(_c, (N, fp, fmin, fmax))
    B, m, r = N.shape
    lam, f, t = np.empty((B, r)), np.empty((B, m)), np.empty(B)
    rc = lib.cr_batch_minimax(_ws(m, m - r), B, _d(ffi, N), _d(ffi, fp), _d(ffi, fmin), _d(ffi, fmax),
                              _d(ffi, lam), _d(ffi, f), _d(ffi, t))
    if rc < 0:  # pragma: no cover
        raise RuntimeError("cr_batch_minimax refused its arguments")
    return lam, f, t


def relaxed(N, fp, fref, fmin, fmax, tstar, tol: float, max_iter: int, lam):
    """Nearest-``f_ref`` distribution among those violating by ``tstar``: ``lam``, ``f``, ``viol``."""
    ffi, lib = _lib()
    N, fp, fref, fmin, fmax, tstar = map(_c, (N, fp, fref, fmin, fmax, tstar))
    lam = np.array(lam, dtype=np.float64, order="C")
    B, m, r = N.shape
    f, viol = np.empty((B, m)), np.empty(B)
    rc = lib.cr_batch_relaxed(_ws(m, m - r), B, _d(ffi, N), _d(ffi, fp), _d(ffi, fref), _d(ffi, fmin),
                              _d(ffi, fmax), _d(ffi, tstar), float(tol), int(max_iter), _d(ffi, lam),
                              _d(ffi, f), _d(ffi, viol))
    if rc < 0:  # pragma: no cover
        raise RuntimeError("cr_batch_relaxed refused its arguments")
    return lam, f, viol


def preload_one(AT: np.ndarray, w: np.ndarray, fref: np.ndarray, fmin: np.ndarray, fmax: np.ndarray,
                rank_tol: float, rtol: float, balance_rtol: float):
    """``cr_preload`` at one pose (C-contiguous float64 inputs): ``(status, iterations, violation,
    f (m,), lam (rho,))``."""
    n, m = AT.shape
    key = (m, n)
    one = getattr(_LOCAL, "one", None)
    if one is None or one[0] != key:
        ffi, lib = _lib()
        one = _LOCAL.one = (key, _ws(m, n), ffi.new("cr_info *"), ffi, lib.cr_preload)
    _, ws, info, ffi, call = one
    s = ws.settings
    s.rank_tol, s.feas_rtol, s.balance_rtol, s.max_dual_iter = rank_tol, rtol, balance_rtol, 20 * m
    f = np.empty(m)
    fb = ffi.from_buffer
    st = call(ws, fb("double[]", AT), fb("double[]", w), fb("double[]", fref), fb("double[]", fmin),
              fb("double[]", fmax), fb("double[]", f), info)
    r = m - n
    lam = np.frombuffer(ffi.buffer(ws.lam, 8 * r), dtype=np.float64).copy() if r else np.empty(0)
    return st, info.iterations, info.violation, f, lam
