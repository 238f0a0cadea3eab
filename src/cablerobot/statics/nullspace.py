"""Nullspace extension of the structure matrix (paper eq. 4-5, DESIGN.md 3.2).

``N`` (m x rho) is an orthonormal basis of ``ker A^T`` from the SVD; with it
``[A^T; N^T]^-1 = [A^{T+}, N]`` and every force distribution is
``f = A^{T+} w_c + N lam``. ``N`` is unique only up to an orthogonal factor:
:func:`align_nullspace` rotates a sequence of bases so that ``lam`` is
continuous along a path.

Robots without redundancy (``m = n``, rho = 0) are accepted everywhere here:
``N`` is an empty ``(m, 0)`` basis, ``A^{T+} = A^{-T}`` and the advanced
structure matrix is ``A^T`` itself. A rank-deficient square ``A^T`` (singular
pose) raises :class:`~cablerobot.errors.PoseError` as in the redundant case.
"""

from __future__ import annotations

import numpy as np

from cablerobot.errors import PoseError

__all__ = [
    "RANK_TOL",
    "advanced_structure_matrix",
    "align_nullspace",
    "inverse_advanced_structure_matrix",
    "nullspace",
    "pseudo_inverse_and_nullspace",
    "pseudo_inverse_and_nullspace_qr",
]

#: default relative rank tolerance: ``A^T`` counts as rank deficient when
#: ``sigma_min <= RANK_TOL * sigma_max``
RANK_TOL = 1e-10


def _check_AT(AT: np.ndarray, name: str = "AT") -> np.ndarray:
    arr = np.asarray(AT, dtype=float)
    if arr.ndim < 2:
        raise ValueError(f"Expected `{name}` with shape (..., n, m), got {arr.shape}")
    n, m = arr.shape[-2:]
    if m < n:
        raise ValueError(
            f"`{name}` with shape (..., n, m) needs m >= n (at least as many cables as degrees of freedom), "
            f"got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` has non-finite entries")
    return arr


def _svd_checked(AT: np.ndarray, rank_tol: float):
    if not rank_tol >= 0.0:
        raise ValueError(f"rank_tol must be >= 0, got {rank_tol!r}")
    U, s, Vt = np.linalg.svd(AT, full_matrices=True)
    smax = s[..., 0]
    bad = s[..., -1] <= rank_tol * smax
    if np.any(bad):
        idx = tuple(int(i) for i in np.argwhere(np.atleast_1d(bad))[0]) if bad.ndim else ()
        where = f" at batch index {idx}" if bad.ndim else ""
        ratio = (s[..., -1] / np.where(smax > 0, smax, 1.0))[idx] if bad.ndim else s[-1] / max(smax, 1e-300)
        raise PoseError(
            f"structure matrix A^T is rank deficient{where}: sigma_min / sigma_max = {ratio:.3g} "
            f"<= rank_tol = {rank_tol:g} (singular pose: the cables cannot balance every wrench)"
        )
    return U, s, Vt


def nullspace(AT: np.ndarray, rank_tol: float = RANK_TOL) -> np.ndarray:
    """Orthonormal basis of the nullspace of ``A^T`` (SVD).

    Parameters
    ----------
    AT : (..., n, m) array_like
        Structure matrices, ``m >= n``.
    rank_tol : float
        Relative rank tolerance: ``A^T`` is rank deficient if its smallest
        singular value is at most ``rank_tol`` times its largest.

    Returns
    -------
    N : (..., m, rho) ndarray
        ``A^T N = 0`` and ``N^T N = I``, ``rho = m - n`` (an empty ``(..., m, 0)``
        array when ``m = n``).

    Raises
    ------
    PoseError
        If some ``A^T`` is rank deficient (names the batch index and the tolerance).

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot, structure_matrix
    >>> AT = structure_matrix(load_robot("copacabana"), [0, 0, 1, 0, 0, 0])
    >>> N = nullspace(AT)
    >>> N.shape, bool(np.allclose(AT @ N, 0)), bool(np.allclose(N.T @ N, np.eye(2)))
    ((8, 2), True, True)
    """
    AT = _check_AT(AT)
    n = AT.shape[-2]
    _, _, Vt = _svd_checked(AT, rank_tol)
    return np.swapaxes(Vt[..., n:, :], -1, -2).copy()


def pseudo_inverse_and_nullspace(AT: np.ndarray, rank_tol: float = RANK_TOL) -> tuple[np.ndarray, np.ndarray]:
    """``A^{T+}`` ``(..., m, n)`` and ``N`` ``(..., m, rho)`` from one SVD.

    ``A^{T+} w_c`` is the minimum-norm particular solution of ``A^T f = w_c``.

    Parameters
    ----------
    AT : (..., n, m) array_like
        Structure matrices, ``m >= n`` (``m = n``: ``pinv`` is the inverse, ``N`` empty).
    rank_tol : float
        Relative rank tolerance (as in :func:`nullspace`).

    Returns
    -------
    pinv : (..., m, n) ndarray
        Moore-Penrose pseudo-inverse of ``A^T``.
    N : (..., m, rho) ndarray
        The same orthonormal basis as :func:`nullspace`.

    Raises
    ------
    PoseError
        If some ``A^T`` is rank deficient.
    """
    AT = _check_AT(AT)
    n = AT.shape[-2]
    U, s, Vt = _svd_checked(AT, rank_tol)
    V1 = np.swapaxes(Vt[..., :n, :], -1, -2)
    pinv = (V1 / s[..., None, :]) @ np.swapaxes(U, -1, -2)
    return pinv, np.swapaxes(Vt[..., n:, :], -1, -2).copy()


def pseudo_inverse_and_nullspace_qr(
    AT: np.ndarray, rank_tol: float = RANK_TOL, backend: str = "auto"
) -> tuple[np.ndarray, np.ndarray]:
    """``A^{T+}`` ``(..., m, n)`` and an orthonormal ``N`` ``(..., m, rho)`` from a Householder QR.

    Faster than the SVD for batches: the C core's batch kernel
    (``cr_batch_pinv_nullspace``, one call for the batch) or numpy's batched QR
    (``backend="numpy"``, or no C core); both use LAPACK's reflector signs. ``N``
    spans the same nullspace as :func:`nullspace` but is a different orthonormal basis.

    Parameters
    ----------
    AT : (..., n, m) array_like
        Structure matrices, ``m >= n``.
    rank_tol : float
        Relative rank tolerance (as in :func:`nullspace`).
    backend : {"auto", "c", "numpy"}
        ``"auto"``: the C core when available (``"numba"``: deprecated alias of ``"auto"``).

    Returns
    -------
    pinv : (..., m, n) ndarray
        ``A^{T+}``.
    N : (..., m, rho) ndarray
        Orthonormal basis of ``ker A^T``.

    Raises
    ------
    PoseError
        If some ``A^T`` is rank deficient: ``min |R_jj| <= rank_tol max |R_jj|``
        implies ``sigma_min <= rank_tol sigma_max``, so the SVD check reports it.
    """
    from cablerobot.kinematics.fast import resolve_backend

    AT = _check_AT(AT)
    if not rank_tol >= 0.0:
        raise ValueError(f"rank_tol must be >= 0, got {rank_tol!r}")
    n, m = AT.shape[-2:]
    batch = AT.shape[:-2]
    from cablerobot.statics import _cbatch

    if resolve_backend(backend) == "c" and _cbatch.supports(m, n):
        B = int(np.prod(batch))
        P, N, bad = _cbatch.pinv_nullspace(AT.reshape(B, n, m), rank_tol)
        bad = bad.reshape(batch)
        P, N = P.reshape(*batch, m, n), N.reshape(*batch, m, m - n)
    else:
        Q, R = np.linalg.qr(np.swapaxes(AT, -1, -2), mode="complete")
        R1 = R[..., :n, :]
        d = np.abs(np.diagonal(R1, axis1=-2, axis2=-1))
        bad = d.min(axis=-1) <= rank_tol * d.max(axis=-1)
        if not np.any(bad):
            P = np.swapaxes(np.linalg.solve(R1, np.swapaxes(Q[..., :n], -1, -2)), -1, -2)
        N = Q[..., n:].copy()
    if not np.any(bad):
        # |R_jj| without pivoting is not rank revealing: a matrix with sigma_min <= rank_tol sigma_max
        # can pass the diagonal test (found by fuzzing at poses 1e9 m away). 1 / (|P|_F |A^T|_F) is a
        # lower bound of sigma_min / sigma_max, so a pose failing it gets the exact SVD check.
        bound = 1.0 / (np.linalg.norm(P, axis=(-2, -1)) * np.linalg.norm(AT, axis=(-2, -1)))
        if np.any(bound <= rank_tol):
            _svd_checked(AT, rank_tol)
    if np.any(bad):
        sub = AT[bad] if batch else AT
        _svd_checked(AT, rank_tol)  # raises with the batch index
        raise PoseError(  # pragma: no cover - the SVD check above is the stricter one
            f"structure matrix A^T is rank deficient (QR diagonal, rank_tol = {rank_tol:g}); {sub.shape}"
        )
    return P, N


def advanced_structure_matrix(AT: np.ndarray, N: np.ndarray) -> np.ndarray:
    """The advanced structure matrix ``[A^T; N^T]`` ``(..., m, m)`` (paper eq. 4).

    Parameters
    ----------
    AT : (..., n, m) array_like
    N : (..., m, rho) array_like
        Nullspace basis with ``n + rho = m``.

    Returns
    -------
    (..., m, m) ndarray
        ``A^T`` stacked on ``N^T`` (batch axes broadcast).
    """
    AT = _check_AT(AT)
    N = np.asarray(N, dtype=float)
    n, m = AT.shape[-2:]
    if N.ndim < 2 or N.shape[-2:] != (m, m - n):
        raise ValueError(f"Expected `N` with shape (..., {m}, {m - n}), got {N.shape}")
    shape = np.broadcast_shapes(AT.shape[:-2], N.shape[:-2])
    return np.concatenate(
        [np.broadcast_to(AT, (*shape, n, m)), np.broadcast_to(np.swapaxes(N, -1, -2), (*shape, m - n, m))],
        axis=-2,
    )


def inverse_advanced_structure_matrix(AT: np.ndarray, N: np.ndarray) -> np.ndarray:
    """``[A^T; N^T]^-1`` ``(..., m, m)`` (paper eq. 5).

    For an orthonormal ``N`` of ``ker A^T`` it equals ``[A^{T+}, N]``; for any
    other complement basis the matrix inverse is returned.

    Raises
    ------
    PoseError
        If the advanced structure matrix is singular.

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot, structure_matrix
    >>> AT = structure_matrix(load_robot("copacabana"), [0.1, 0, 1, 0, 0, 0])
    >>> N = nullspace(AT)
    >>> bool(np.allclose(inverse_advanced_structure_matrix(AT, N), np.hstack([np.linalg.pinv(AT), N])))
    True
    """
    M = advanced_structure_matrix(AT, N)
    try:
        return np.linalg.inv(M)
    except np.linalg.LinAlgError:
        raise PoseError("advanced structure matrix [A^T; N^T] is singular") from None


def _polar(M: np.ndarray) -> np.ndarray:
    U, _, Vt = np.linalg.svd(M)
    return U @ Vt


def align_nullspace(N_seq: np.ndarray) -> np.ndarray:
    """Rotate each basis of a sequence onto its predecessor so ``lam`` is continuous.

    ``N_k <- N_k Q_k`` with ``Q_k`` the orthogonal polar factor of
    ``N_k^T N_{k-1}`` (already aligned), the orthogonal matrix that brings
    ``N_k`` closest to ``N_{k-1}`` in the Frobenius norm. The first basis is
    kept. Uses ``polar(M Q) = polar(M) Q`` so all polar factors come from one
    batched SVD.

    Parameters
    ----------
    N_seq : (k, m, rho) array_like
        Orthonormal bases along a path (first axis = path).

    Returns
    -------
    (k, m, rho) ndarray
        Aligned bases (span and orthonormality unchanged).

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot, structure_matrix
    >>> robot = load_robot("copacabana")
    >>> z = np.linspace(0.5, 1.5, 11)
    >>> poses = np.zeros((11, 6)); poses[:, 2] = z
    >>> N = align_nullspace(nullspace(structure_matrix(robot, poses)))
    >>> bool(np.abs(np.diff(N, axis=0)).max() < 0.1)
    True
    """
    N_seq = np.asarray(N_seq, dtype=float)
    if N_seq.ndim != 3:
        raise ValueError(f"Expected `N_seq` with shape (k, m, rho), got {N_seq.shape}")
    k = N_seq.shape[0]
    if k < 2 or N_seq.shape[-1] == 0:  # nothing to align (one basis, or rho = 0)
        return N_seq.copy()
    P = _polar(np.swapaxes(N_seq[1:], -1, -2) @ N_seq[:-1])  # (k-1, rho, rho)
    Q = np.empty((k, *P.shape[1:]))
    Q[0] = np.eye(P.shape[-1])
    for i in range(1, k):
        Q[i] = P[i - 1] @ Q[i - 1]
    return N_seq @ Q
