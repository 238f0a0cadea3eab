"""Existence of a force distribution: an LP oracle independent of the projection code.

For each pose, the largest margin ``s`` such that some ``f`` with ``A^T f = w_c``
satisfies ``f_min + s <= f <= f_max - s`` (HiGHS via
:func:`scipy.optimize.linprog`). A distribution exists iff ``s >= 0``; ``-s`` is
the smallest achievable largest limit violation. Works directly on ``f``
(no nullspace, no pseudo-inverse). Many poses are solved as one block-diagonal
sparse LP: the blocks are independent, so maximising the sum of the margins
maximises each one.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.optimize import linprog

__all__ = ["force_distribution_exists"]


def _block_lp(AT: np.ndarray, w: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    B, n, m = AT.shape
    k = m + 1  # variables per block: f (m), s
    eye = sparse.identity(B, format="csr")
    blk_eq = sparse.block_diag(
        [sparse.csr_matrix(np.hstack([a, np.zeros((n, 1))])) for a in AT], format="csr"
    )
    up = sparse.csr_matrix(np.hstack([np.eye(m), np.ones((m, 1))]))  # f + s <= f_max
    dn = sparse.csr_matrix(np.hstack([-np.eye(m), np.ones((m, 1))]))  # -f + s <= -f_min
    A_ub = sparse.vstack([sparse.kron(eye, up), sparse.kron(eye, dn)], format="csr")
    b_ub = np.concatenate([hi.reshape(-1), -lo.reshape(-1)])
    c = np.zeros(B * k)
    c[m::k] = -1.0
    res = linprog(
        c, A_ub=A_ub, b_ub=b_ub, A_eq=blk_eq, b_eq=w.reshape(-1), bounds=(None, None), method="highs"
    )
    if res.status != 0:
        raise RuntimeError(f"feasibility LP failed: {res.message}")
    return res.x[m::k].copy()


def force_distribution_exists(
    AT: np.ndarray,
    w_c: np.ndarray,
    f_min: float | np.ndarray,
    f_max: float | np.ndarray,
    *,
    tol: float = 1e-7,
    chunk: int = 1000,
) -> tuple[bool | np.ndarray, float | np.ndarray]:
    """Whether forces within the limits can exert ``w_c`` (LP oracle).

    Parameters
    ----------
    AT : (..., n, m) array_like
        Structure matrices.
    w_c : (..., n) array_like
        Wrenches the cables must exert.
    f_min, f_max : float or (..., m) array_like, N
    tol : float
        Relative tolerance: feasible iff ``margin >= -tol * max(1, |f_min|, |f_max|)``
        (HiGHS solves to about 1e-7 relative).
    chunk : int
        Poses per block-diagonal LP.

    Returns
    -------
    feasible : bool or (...) ndarray of bool
    margin : float or (...) ndarray, N
        Largest achievable smallest distance of the forces to their limits
        (negative: minus the smallest achievable largest violation).

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot, structure_matrix, gravity_wrench
    >>> robot = load_robot("copacabana")
    >>> pose = [0, 0, 1, 0, 0, 0]
    >>> AT, w = structure_matrix(robot, pose), gravity_wrench(robot, pose)
    >>> ok, margin = force_distribution_exists(AT, w, 50, 700)
    >>> bool(ok), margin > 0
    (True, True)
    """
    if isinstance(chunk, bool) or int(chunk) != chunk or chunk < 1:
        raise ValueError(f"chunk must be a positive integer (poses per LP), got {chunk!r}")
    chunk = int(chunk)
    AT = np.asarray(AT, dtype=float)
    if AT.ndim < 2:
        raise ValueError(f"Expected `AT` with shape (..., n, m), got {AT.shape}")
    n, m = AT.shape[-2:]
    w = np.asarray(w_c, dtype=float)
    if w.ndim == 0 or w.shape[-1] != n:
        raise ValueError(f"Expected `w_c` with shape (..., {n}), got {w.shape}")
    lo = np.asarray(f_min, dtype=float)
    hi = np.asarray(f_max, dtype=float)
    lo = lo if lo.ndim else np.full(m, float(lo))
    hi = hi if hi.ndim else np.full(m, float(hi))
    if np.any(np.broadcast_to(lo, np.broadcast_shapes(lo.shape, hi.shape)) >= hi):
        raise ValueError("f_min must be < f_max for every cable")
    batch = np.broadcast_shapes(AT.shape[:-2], w.shape[:-1], lo.shape[:-1], hi.shape[:-1])
    B = int(np.prod(batch))
    ATf = np.broadcast_to(AT, (*batch, n, m)).reshape(B, n, m)
    wf = np.broadcast_to(w, (*batch, n)).reshape(B, n)
    lof = np.broadcast_to(lo, (*batch, m)).reshape(B, m)
    hif = np.broadcast_to(hi, (*batch, m)).reshape(B, m)
    margin = np.empty(B)
    for s in range(0, B, chunk):
        e = min(B, s + chunk)
        margin[s:e] = _block_lp(ATf[s:e], wf[s:e], lof[s:e], hif[s:e])
    scale = max(1.0, float(np.abs(lof).max(initial=0.0)), float(np.abs(hif).max(initial=0.0)))
    ok = margin >= -tol * scale
    margin = margin.reshape(batch)
    ok = ok.reshape(batch)
    if not batch:
        return bool(ok), float(margin)
    return ok, margin
