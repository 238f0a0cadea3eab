"""The typed result of every force-distribution method."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

__all__ = ["STATUS_CODES", "PreloadResult", "make_result"]

#: status codes of :class:`PreloadResult`
STATUS_CODES = {
    "optimal": "feasible and optimal (exact solver, or a scipy solver that converged with limits holding)",
    "feasible": "limits hold but optimality is not certified (closed forms; scipy solver reported failure)",
    "infeasible": "proven: no force distribution within the limits exists (exact solver)",
    "violated": "the method returned forces outside the limits; infeasibility not proven",
}

Status = Literal["optimal", "feasible", "infeasible", "violated"]


@dataclass(frozen=True, eq=False)
class PreloadResult:
    """A force distribution over a batch (batch shape ``...``; a single pose gives scalars).

    Attributes
    ----------
    forces : (..., m) ndarray, N
        Cable forces. ``A^T f = w_c`` holds for the exact solver and the closed
        forms in every case (also when infeasible); never NaN.
    lam : (..., rho) ndarray, N
        Nullspace coordinates ``N^T (f - f_p)`` in the basis :attr:`basis`
        (the one passed as ``N``, else a Householder-QR basis; use
        :func:`cablerobot.align_nullspace` and pass ``N`` for a basis that is
        continuous along a path). Shape ``(..., 0)`` for a robot without
        redundancy (``m = n``): its distribution is unique and the message
        says that ``eta`` and the method had no effect.
    feasible : bool or (...) ndarray of bool
        All forces within ``[f_min - tol, f_max + tol]``.
    status : str or (...) ndarray of str
        One of :data:`STATUS_CODES`.
    message : str
        Human-readable summary (states the violation and where, if any).
    margin : float or (...) ndarray, N
        Smallest distance of any force to its limits; negative = violation.
    violation : float or (...) ndarray, N
        Largest limit violation, 0 if feasible within the tolerance.
    iterations : int or (...) ndarray of int
        Solver iterations (exact: 0 interior, otherwise active-set steps).
    method : str
        ``"exact"``, ``"slsqp"``, ``"cobyla"``, ``"cf"`` or ``"icf"``.
    tol : float, N
        Absolute feasibility tolerance used.
    basis : (..., m, rho) ndarray or None
        Orthonormal nullspace basis of ``lam`` (broadcastable to the batch).
    """

    forces: np.ndarray
    lam: np.ndarray
    feasible: bool | np.ndarray
    status: str | np.ndarray
    message: str
    margin: float | np.ndarray
    violation: float | np.ndarray
    iterations: int | np.ndarray
    method: str
    tol: float
    basis: np.ndarray | None = None

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """Batch shape ``...`` (empty for a single pose)."""
        return tuple(np.shape(self.forces)[:-1])


def _scalar(x: np.ndarray):
    return x.item() if x.ndim == 0 else x


def make_result(
    forces: np.ndarray,
    lam: np.ndarray,
    status: np.ndarray,
    iterations: np.ndarray,
    f_min: np.ndarray,
    f_max: np.ndarray,
    *,
    method: str,
    tol: float,
    labels: tuple[str, ...] | None = None,
    note: str = "",
    basis: np.ndarray | None = None,
) -> PreloadResult:
    """Build a :class:`PreloadResult`: margins, violations and the summary message.

    Parameters
    ----------
    forces : (..., m) ndarray
    lam : (..., rho) ndarray
    status : (...) ndarray of str
    iterations : (...) ndarray of int
    f_min, f_max : broadcastable to ``forces``
    method : str
    tol : float
        Absolute feasibility tolerance (N).
    labels : tuple of str, optional
        Cable labels for the message.
    note : str
        Extra text appended to the message.
    basis : ndarray, optional
        Nullspace basis of ``lam``.
    """
    forces = np.asarray(forces, dtype=float)
    if not np.all(np.isfinite(forces)):
        raise RuntimeError(f"{method}: non-finite forces computed (internal error)")
    dist = np.minimum(forces - f_min, f_max - forces)
    margin = dist.min(axis=-1)
    viol_raw = np.maximum(-margin, 0.0)
    status = np.asarray(status, dtype="<U10")
    feasible = np.isin(status, ("optimal", "feasible"))
    violation = np.where(feasible, 0.0, viol_raw)
    batch = status.shape
    total = int(np.prod(batch)) if batch else 1
    n_bad = int(total - np.count_nonzero(feasible))
    if n_bad == 0:
        msg = f"{method}: feasible" if not batch else f"{method}: all {total} distributions feasible"
        if total:  # an empty batch has no margin to report
            msg += f" (smallest margin {margin.min():.6g} N)"
    else:
        flat = np.argmax(np.where(feasible, -np.inf, viol_raw).reshape(-1))
        idx = np.unravel_index(flat, batch) if batch else ()
        cable = int(np.argmin(dist[idx] if batch else dist))
        who = labels[cable] if labels else f"cable {cable + 1}"
        worst = float(viol_raw[idx] if batch else viol_raw)
        kinds = sorted(set(status[~feasible].reshape(-1).tolist())) if batch else [str(status)]
        where = f" at batch index {tuple(int(i) for i in idx)}" if batch else ""
        head = f"{method}: {n_bad} of {total} distributions " if batch else f"{method}: "
        msg = f"{head}{'/'.join(kinds)}; largest limit violation {worst:.6g} N ({who}){where}"
    if note:
        msg += f"; {note}"
    return PreloadResult(
        forces=forces,
        lam=np.asarray(lam, dtype=float),
        feasible=_scalar(feasible),
        status=_scalar(status) if not batch else status,
        message=msg,
        margin=_scalar(margin),
        violation=_scalar(violation),
        iterations=_scalar(np.asarray(iterations, dtype=np.int64)),
        method=method,
        tol=float(tol),
        basis=basis,
    )
