"""The paper's solvers (SLSQP, COBYLA via :func:`scipy.optimize.minimize`), for comparison.

Variables ``lam`` (rho), objective ``1/2 |f_p + N lam - f_ref|^2`` (its
Hessian ``N^T N = I``), constraints ``f_max - f >= 0`` and ``f - f_min >= 0``.
The solvers' own success flags are returned as they are; the caller checks
the limits.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.optimize import minimize

__all__ = ["solve_scipy", "solve_scipy_one"]


def solve_scipy_one(
    method: str,
    N: np.ndarray,
    fp: np.ndarray,
    fref: np.ndarray,
    fmin: np.ndarray,
    fmax: np.ndarray,
    lam0: np.ndarray,
) -> tuple[np.ndarray, bool, int, str]:
    """One problem; returns ``lam``, scipy's success flag, iterations and message."""
    c = N.T @ (fref - fp)  # objective = 1/2 |lam - c|^2 + const

    def fun(lam: np.ndarray) -> float:
        d = fp + N @ lam - fref
        return 0.5 * float(d @ d)

    def jac(lam: np.ndarray) -> np.ndarray:
        return N.T @ (fp + N @ lam - fref)

    def cons(lam: np.ndarray) -> np.ndarray:
        f = fp + N @ lam
        return np.concatenate([fmax - f, f - fmin])

    G = np.vstack([-N, N])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        if method == "slsqp":
            res = minimize(
                fun,
                lam0,
                jac=jac,
                method="SLSQP",
                constraints=[{"type": "ineq", "fun": cons, "jac": lambda _lam: G}],
                options={"ftol": 1e-12, "maxiter": 200},
            )
        else:
            res = minimize(
                fun,
                lam0,
                method="COBYLA",
                constraints=[{"type": "ineq", "fun": cons}],
                options={"tol": 1e-10, "maxiter": 5000, "rhobeg": max(1.0, 0.1 * float(np.abs(c).max()))},
            )
    lam = np.asarray(res.x, dtype=float)
    if not np.all(np.isfinite(lam)):
        lam = np.asarray(lam0, dtype=float).copy()
        return lam, False, int(getattr(res, "nit", 0) or 0), f"non-finite result ({res.message})"
    it = getattr(res, "nit", None)
    if it is None:
        it = getattr(res, "nfev", 0)
    return lam, bool(res.success), int(it), str(res.message)


def solve_scipy(
    method: str,
    N: np.ndarray,
    fp: np.ndarray,
    fref: np.ndarray,
    fmin: np.ndarray,
    fmax: np.ndarray,
    lam0: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """Loop :func:`solve_scipy_one` over a batch ``(...)``.

    Returns forces ``(..., m)``, ``lam (..., rho)``, success ``(...)``,
    iterations ``(...)`` and the flat list of messages.
    """
    batch = fp.shape[:-1]
    m, r = N.shape[-2:]
    B = int(np.prod(batch))
    Nf = np.broadcast_to(N, (*batch, m, r)).reshape(B, m, r)
    fpf, frf, lof, hif = (np.broadcast_to(a, (*batch, m)).reshape(B, m) for a in (fp, fref, fmin, fmax))
    l0 = np.broadcast_to(lam0, (*batch, r)).reshape(B, r)
    lam = np.empty((B, r))
    success = np.empty(B, dtype=bool)
    iters = np.empty(B, dtype=np.int64)
    messages = []
    for b in range(B):
        lam[b], success[b], iters[b], msg = solve_scipy_one(
            method, Nf[b], fpf[b], frf[b], lof[b], hif[b], l0[b]
        )
        messages.append(msg)
    forces = fpf + np.einsum("bmr,br->bm", Nf, lam)
    return (
        forces.reshape(*batch, m),
        lam.reshape(*batch, r),
        success.reshape(batch),
        iters.reshape(batch),
        messages,
    )
