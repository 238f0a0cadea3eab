"""Wrench sets, capacity margin and wrench closure (issue 12, item 2), batched over poses.

Sign convention (``DESIGN.md``): ``A^T f = w_c`` with ``w_c = -(w_gravity + w_external)``,
the wrench the cables exert on the platform. A :class:`WrenchSet` holds *applied
external* wrenches ``v`` on the platform (process forces, N and N m, in the
robot's wrench space of size ``n``). At a pose with nominal cable wrench
``w_c_nominal`` (e.g. :func:`cablerobot.gravity_wrench`, gravity of platform and
payload) the cables must exert every ``w_c_nominal - v``, ``v`` in the set.

- :func:`wrench_set_feasible`: every required wrench has a force distribution
  inside ``[f_min, f_max]``. The set is convex and the feasible wrenches form a
  convex set (the zonotope ``A^T [f_min, f_max]``), so checking the vertices
  suffices.
- :func:`capacity_margin`: the capacity margin of Guay, Cardou, Cruz-Ruiz and
  Caro (2014), "Measuring how well a structure supports varying external
  wrenches" (*New Advances in Mechanisms, Transmissions and Applications*),
  computed with the hyperplane-shifting method of Bouchard, Gosselin and Moore
  (2010), "On the ability of a cable-driven robot to generate a prescribed set
  of wrenches" (*J. Mechanisms Robotics* 2(1)).
- :func:`wrench_closure`: ``A^T`` has rank ``n`` and a strictly positive ``f``
  with ``A^T f = 0`` exists (the cables can balance any wrench with unbounded
  forces).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations, product
from math import comb
from typing import Any

import numpy as np

from cablerobot.errors import ScenarioError

__all__ = [
    "CLOSURE_TOL",
    "MAX_FACET_SUBSETS",
    "SET_FEASIBILITY_RTOL",
    "WrenchSet",
    "capacity_margin",
    "set_feasible_from_margin",
    "wrench_closure",
    "wrench_set_feasible",
]

#: relative tolerance of :func:`wrench_set_feasible` (times ``max(1, |f_min|, |f_max|)``, N)
SET_FEASIBILITY_RTOL = 1e-6
#: :func:`wrench_closure`: closed iff the closure measure exceeds this (dimensionless)
CLOSURE_TOL = 1e-7
#: relative tolerance below which an ``(n-1)``-subset of columns counts as degenerate
DEGENERATE_RTOL = 1e-9
#: cap on the column subsets ``C(m, n-1)`` of :func:`capacity_margin`
MAX_FACET_SUBSETS = 20_000
#: :func:`capacity_margin` works on sub-batches of poses with temporaries of about this many float64
CM_BATCH_ENTRIES = 2_000_000


@dataclass(frozen=True, eq=False)
class WrenchSet:
    """A convex polytope of applied external wrenches, given by its vertices.

    Attributes
    ----------
    vertices : (k, n) ndarray, N and N m
        Applied wrenches on the platform (not the cables' wrench: the cables
        must exert ``w_c_nominal - v``); duplicates removed.
    """

    vertices: np.ndarray

    @property
    def n(self) -> int:
        """Size of the wrench space."""
        return int(self.vertices.shape[1])

    @property
    def is_zero(self) -> bool:
        """True if the set is the single wrench 0."""
        return bool(np.all(self.vertices == 0.0))

    @classmethod
    def from_vertices(cls, vertices: Any, n: int | None = None, source: str = "wrench set") -> WrenchSet:
        """A set from its vertices (one per row).

        Parameters
        ----------
        vertices : (k, n) array_like, N and N m
        n : int, optional
            The robot's wrench size (``robot.n``): checked if given.
        source : str
            Named in error messages (e.g. a file name).

        Raises
        ------
        ScenarioError
            Not a non-empty 2-D table of finite numbers, or rows of the wrong length.
        """
        try:
            v = np.array(vertices, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ScenarioError(f"{source}: expected rows of numbers (N, N m), got {vertices!r}") from exc
        if v.ndim == 1 and n is not None and v.size == n:
            v = v[None]
        if v.ndim != 2 or v.shape[0] == 0:
            raise ScenarioError(f"{source}: expected a (k, n) table of wrench vertices, got shape {v.shape}")
        if n is not None and v.shape[1] != int(n):
            raise ScenarioError(f"{source}: each vertex needs {int(n)} values (the robot's n), "
                                f"got {v.shape[1]}")
        bad = ~np.isfinite(v)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise ScenarioError(
                f"{source}: vertex {i + 1}, value {j + 1} is {v[i, j]}; expected a finite number")
        _, first = np.unique(v, axis=0, return_index=True)
        return cls(np.ascontiguousarray(v[np.sort(first)]))

    @classmethod
    def box(cls, half_widths: Any, centre: Any = 0.0, n: int | None = None) -> WrenchSet:
        """The box ``centre +- half_widths`` (``2^n`` vertices; zero half-widths collapse duplicates).

        Parameters
        ----------
        half_widths : (n,) array_like, N and N m, >= 0
        centre : float or (n,) array_like, N and N m
        n : int, optional
            The robot's wrench size: checked if given.

        Raises
        ------
        ScenarioError
            Wrong length, negative or non-finite values.

        Examples
        --------
        >>> WrenchSet.box([10.0, 0.0, 5.0]).vertices.shape
        (4, 3)
        """
        h = np.atleast_1d(np.asarray(half_widths, dtype=float))
        if h.ndim != 1 or h.size == 0:
            raise ScenarioError(f"wrench box: expected a list of half-widths, got shape {h.shape}")
        if n is not None and h.size != int(n):
            raise ScenarioError(f"wrench box: expected {int(n)} half-widths (the robot's n), got {h.size}")
        if not np.all(np.isfinite(h)) or np.any(h < 0):
            raise ScenarioError(f"wrench box: half-widths must be finite and >= 0 (N, N m), got {h.tolist()}")
        c = np.broadcast_to(np.asarray(centre, dtype=float), h.shape)
        if not np.all(np.isfinite(c)):
            raise ScenarioError(f"wrench box: centre must be finite, got {c.tolist()}")
        signs = np.array(list(product((-1.0, 1.0), repeat=h.size)))
        return cls.from_vertices(c + signs * h, n=h.size, source="wrench box")

    def check(self, n: int) -> WrenchSet:
        """Raise :class:`ScenarioError` unless the vertices have ``n`` values each (the robot's n)."""
        if self.n != int(n):
            raise ScenarioError(
                f"wrench set: each vertex needs {int(n)} values (the robot's n), got {self.n}")
        return self


def _flat_inputs(AT: Any, w: Any, f_min: Any, f_max: Any):
    AT = np.asarray(AT, dtype=float)
    if AT.ndim < 2:
        raise ValueError(f"Expected `AT` with shape (..., n, m), got {AT.shape}")
    n, m = AT.shape[-2:]
    w = np.asarray(w, dtype=float)
    if w.ndim == 0 or w.shape[-1] != n:
        raise ValueError(f"Expected `w_c_nominal` with shape (..., {n}), got {w.shape}")
    lo = np.broadcast_to(np.asarray(f_min, dtype=float), (m,)) if np.ndim(f_min) <= 1 else np.asarray(f_min)
    hi = np.broadcast_to(np.asarray(f_max, dtype=float), (m,)) if np.ndim(f_max) <= 1 else np.asarray(f_max)
    batch = np.broadcast_shapes(AT.shape[:-2], w.shape[:-1], lo.shape[:-1], hi.shape[:-1])
    B = int(np.prod(batch))
    return (batch, np.broadcast_to(AT, (*batch, n, m)).reshape(B, n, m),
            np.broadcast_to(w, (*batch, n)).reshape(B, n),
            np.broadcast_to(lo, (*batch, m)).reshape(B, m), np.broadcast_to(hi, (*batch, m)).reshape(B, m))


def _vertices(wrench_set: WrenchSet | Any, n: int) -> np.ndarray:
    ws = wrench_set if isinstance(wrench_set, WrenchSet) else WrenchSet.from_vertices(wrench_set, n)
    return ws.check(n).vertices


def wrench_set_feasible(
    AT: Any, w_c_nominal: Any, wrench_set: WrenchSet | Any, f_min: Any, f_max: Any
) -> tuple[np.ndarray, np.ndarray]:
    """Whether every wrench of an applied set can be balanced within the force limits.

    For each pose and each vertex ``v`` of the set, the minimax distribution
    (:func:`cablerobot.minimax_forces`, the C core's batch kernel) of
    ``A^T f = w_c_nominal - v`` gives the smallest achievable largest limit
    violation ``t``; the vertex is feasible iff ``t <= SET_FEASIBILITY_RTOL *
    max(1, |f_min|, |f_max|)``. By convexity the whole set is then feasible.

    Parameters
    ----------
    AT : (..., n, m) array_like
        Structure matrices (full rank ``n``).
    w_c_nominal : (..., n) array_like, N and N m
        Cable wrench without the applied set (e.g. gravity, :func:`cablerobot.gravity_wrench`).
    wrench_set : WrenchSet or (k, n) array_like
        Applied external wrenches (vertices).
    f_min, f_max : float or (..., m) array_like, N

    Returns
    -------
    feasible : (...) ndarray of bool
    first_failing : (...) ndarray of int
        0-based index of the first infeasible vertex (``-1`` where all are feasible).

    Raises
    ------
    PoseError
        If some ``A^T`` is rank deficient.
    """
    from cablerobot.statics.exact import minimax_forces
    from cablerobot.statics.nullspace import RANK_TOL, pseudo_inverse_and_nullspace_qr

    batch, AT, w, lo, hi = _flat_inputs(AT, w_c_nominal, f_min, f_max)
    B, n, m = AT.shape
    V = _vertices(wrench_set, n)
    k = V.shape[0]
    if B == 0:
        return np.zeros(batch, dtype=bool), np.full(batch, -1)
    pinv, N = pseudo_inverse_and_nullspace_qr(AT, RANK_TOL, "auto")
    req = w[:, None, :] - V[None]  # (B, k, n)
    fp = np.einsum("bmn,bkn->bkm", pinv, req).reshape(B * k, m)
    Nk = np.ascontiguousarray(np.repeat(N, k, axis=0))
    _, _, t = minimax_forces(Nk, fp, np.repeat(lo, k, axis=0), np.repeat(hi, k, axis=0))
    scale = np.maximum(1.0, np.maximum(np.abs(lo).max(-1), np.abs(hi).max(-1)))
    ok = (t.reshape(B, k) <= SET_FEASIBILITY_RTOL * scale[:, None])
    feas = ok.all(axis=1)
    first = np.where(feas, -1, np.argmin(ok, axis=1))
    return feas.reshape(batch), first.reshape(batch)


def set_feasible_from_margin(
    AT: np.ndarray, w_c_nominal: np.ndarray, wrench_set: WrenchSet, f_min: np.ndarray, f_max: np.ndarray,
    margin: np.ndarray,
) -> np.ndarray:
    """:func:`wrench_set_feasible`'s flag, decided by the capacity margin where it is clear.

    A required wrench at distance ``d`` outside the available set needs a limit
    violation of at least ``d / (sqrt(n) m max|A^T|)``; so where ``|margin|`` exceeds
    ``band = 2 SET_FEASIBILITY_RTOL max(1, |f_min|, |f_max|) sqrt(n) m max|A^T|`` its
    sign decides exactly as the minimax check would, and only the poses inside the
    band run :func:`wrench_set_feasible` (about half the time of the workspace kind).

    Parameters
    ----------
    AT : (B, n, m) ndarray
    w_c_nominal : (B, n) ndarray, N and N m
    wrench_set : WrenchSet
    f_min, f_max : (m,) ndarray, N
    margin : (B,) ndarray
        :func:`capacity_margin` of the same arguments.

    Returns
    -------
    (B,) ndarray of bool
    """
    _, n, m = AT.shape
    scale = max(1.0, float(np.abs(f_min).max()), float(np.abs(f_max).max()))
    band = 2.0 * SET_FEASIBILITY_RTOL * scale * np.sqrt(n) * m * np.abs(AT).max((-1, -2))
    ok = margin > band
    todo = np.flatnonzero(np.abs(margin) <= band)
    if todo.size:
        ok[todo] = wrench_set_feasible(AT[todo], w_c_nominal[todo], wrench_set, f_min, f_max)[0]
    return ok


def _facet_normals(AT: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals ``(B, S, n)`` of the spans of every ``(n-1)``-subset of columns and a mask of
    the non-degenerate ones ``(B, S)``."""
    B, n, m = AT.shape
    S = comb(m, n - 1)
    if S > MAX_FACET_SUBSETS:
        raise ScenarioError(f"capacity margin: C({m}, {n - 1}) = {S} column subsets, more than "
                            f"{MAX_FACET_SUBSETS}; use a smaller robot or wrench_set_feasible")
    subsets = np.array(list(combinations(range(m), n - 1)), dtype=np.intp).reshape(S, n - 1)
    if n == 1:  # the facets of a segment are its end points: normal +-1
        return np.ones((B, 1, 1)), np.ones((B, 1), dtype=bool)
    W = np.moveaxis(AT[:, :, subsets], 1, 2)  # (B, S, n, n-1)
    Q, R = np.linalg.qr(W, mode="complete")  # batched Householder QR (faster than the SVD)
    e = Q[..., :, -1]  # (B, S, n): orthogonal to the subset's span
    colnorm = np.linalg.norm(W, axis=-2).max(-1)
    good = np.abs(np.diagonal(R, axis1=-2, axis2=-1)).min(-1) > DEGENERATE_RTOL * np.maximum(colnorm, 1e-300)
    return e, good


def capacity_margin(
    AT: Any, w_c_nominal: Any, wrench_set: WrenchSet | Any, f_min: Any, f_max: Any
) -> np.ndarray:
    """Capacity margin: signed distance of the required wrench set to the boundary of the available one.

    The available wrench set is the zonotope ``{A^T f : f_min <= f <= f_max}``.
    Hyperplane shifting (Bouchard, Gosselin, Moore 2010): every subset of
    ``n - 1`` columns of ``A^T`` that spans an ``(n-1)``-dimensional subspace
    gives a unit normal ``e`` (orthogonal to the subset) and two facet
    hyperplanes ``e^T w = h(e)``, ``-e^T w = h(-e)`` with the support function
    ``h(e) = sum_i max(e^T a_i f_min_i, e^T a_i f_max_i)`` (``a_i`` column ``i``).
    The capacity margin (Guay, Cardou, Cruz-Ruiz, Caro 2014) is

    ``s = min over facets j and required vertices r of  h(e_j) - e_j^T r``,

    ``r = w_c_nominal - v`` for the vertices ``v`` of the applied set. ``s >= 0``
    iff every required wrench lies inside the available set (then ``s`` is the
    smallest Euclidean distance of a required vertex to the zonotope's
    boundary); ``s < 0``: some required wrench is outside, ``-s`` is its largest
    facet violation (a lower bound of its distance to the set).

    Units: the distance is taken in the robot's wrench space as it is, mixing N
    and N m in 6-D (as CASPR and WireX do); it is in N for point-mass robots.
    Cost: ``C(m, n-1)`` subsets, ``2 C(m, n-1)`` facets per pose (one batched
    QR of ``n x (n-1)`` matrices); above :data:`MAX_FACET_SUBSETS` subsets
    :class:`ScenarioError`. Degenerate subsets (linearly dependent columns, e.g.
    parallel cables; smallest ``|R_jj|`` of their QR below ``DEGENERATE_RTOL``
    times their largest column norm) do not define a facet and are skipped; a pose
    where every subset is degenerate (``A^T`` of rank below ``n - 1``) gets
    ``-inf`` (no volume: no wrench set fits).

    Parameters
    ----------
    AT : (..., n, m) array_like
    w_c_nominal : (..., n) array_like, N and N m
    wrench_set : WrenchSet or (k, n) array_like
        Applied external wrenches.
    f_min, f_max : float or (..., m) array_like, N

    Returns
    -------
    (...) ndarray, N (mixed N / N m for spatial robots)

    Examples
    --------
    >>> import numpy as np
    >>> AT = np.array([[1.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, -1.0]])  # four cables, a point in the plane
    >>> float(capacity_margin(AT, [0.0, 0.0], WrenchSet.box([1.0, 1.0]), 1.0, 5.0))
    3.0
    """
    batch, AT, w, lo, hi = _flat_inputs(AT, w_c_nominal, f_min, f_max)
    B, n, _ = AT.shape
    V = _vertices(wrench_set, n)
    out = np.empty(B)
    # sub-batches bound the working memory (about CM_BATCH_ENTRIES float64 per temporary)
    step = max(1, CM_BATCH_ENTRIES // (comb(AT.shape[2], n - 1) * max(n * n, V.shape[0])))
    for a in range(0, B, step):
        b = min(B, a + step)
        out[a:b] = _capacity_margin(AT[a:b], w[a:b], V, lo[a:b], hi[a:b])
    return out.reshape(batch)


def _capacity_margin(AT: np.ndarray, w: np.ndarray, V: np.ndarray, lo: np.ndarray, hi: np.ndarray
                     ) -> np.ndarray:
    e, good = _facet_normals(AT)  # (B, S, n)
    p = np.einsum("bsn,bnm->bsm", e, AT)  # e^T a_i
    h_pos = np.maximum(p * lo[:, None], p * hi[:, None]).sum(-1)  # h(e)
    h_neg = np.maximum(-p * lo[:, None], -p * hi[:, None]).sum(-1)  # h(-e)
    # e^T (w - v) over the vertices v: only its extremes matter, h - max and h + min
    ev = e @ V.T  # (B, S, k)
    ew = np.einsum("bsn,bn->bs", e, w)
    d = np.minimum(h_pos - (ew - ev.min(-1)), h_neg + (ew - ev.max(-1)))  # (B, S)
    s = np.where(good, d, np.inf).min(-1)
    return np.where(good.any(-1), s, -np.inf)


def wrench_closure(AT: Any, tol: float = CLOSURE_TOL) -> tuple[np.ndarray, np.ndarray]:
    """Wrench closure: rank ``n`` and a strictly positive ``f`` with ``A^T f = 0``.

    The closure measure ``s* = max { min_i f_i : A^T f = 0, f_i <= 1 }`` (the
    largest ratio ``min f / max f`` of a nullspace vector, dimensionless, in
    ``[0, 1]``) comes from the batched minimax distribution
    (:func:`cablerobot.minimax_forces`) of ``A^T f = 0`` with limits ``[0, 2]``:
    its best margin ``t*`` relates as ``s* = t* / (2 - t*)``. The pose is closed
    iff the rank is ``n`` (QR, relative tolerance ``RANK_TOL``) and ``s* > tol``.
    Robots with ``m = n`` are never closed; rank-deficient poses get measure 0.

    Parameters
    ----------
    AT : (..., n, m) array_like
    tol : float
        Closure threshold on the measure (default :data:`CLOSURE_TOL`).

    Returns
    -------
    closed : (...) ndarray of bool
    measure : (...) ndarray, dimensionless in ``[0, 1]``
    """
    from cablerobot.errors import PoseError
    from cablerobot.statics.exact import minimax_forces
    from cablerobot.statics.nullspace import RANK_TOL, pseudo_inverse_and_nullspace_qr

    AT = np.asarray(AT, dtype=float)
    if AT.ndim < 2:
        raise ValueError(f"Expected `AT` with shape (..., n, m), got {AT.shape}")
    n, m = AT.shape[-2:]
    batch = AT.shape[:-2]
    B = int(np.prod(batch))
    ATf = AT.reshape(B, n, m)
    measure = np.zeros(B)
    if m <= n or B == 0:
        return np.zeros(batch, dtype=bool), measure.reshape(batch)
    sv = np.linalg.svd(ATf, compute_uv=False)
    full = sv[:, -1] > RANK_TOL * np.maximum(sv[:, 0], 1e-300)
    idx = np.flatnonzero(full)
    if idx.size:
        try:
            _, N = pseudo_inverse_and_nullspace_qr(ATf[idx], RANK_TOL, "auto")
            ok = np.ones(idx.size, dtype=bool)
        except PoseError:  # borderline rank by QR: per pose
            ok = np.zeros(idx.size, dtype=bool)
            N = np.zeros((idx.size, m, m - n))
            for j, b in enumerate(idx):
                try:
                    N[j] = pseudo_inverse_and_nullspace_qr(ATf[b], RANK_TOL, "auto")[1]
                    ok[j] = True
                except PoseError:
                    pass
        z = np.zeros((idx.size, m))
        _, _, t = minimax_forces(np.ascontiguousarray(N), z, z, np.full((idx.size, m), 2.0))
        best = np.clip(-t, 0.0, 1.0) + 0.0  # largest margin
        measure[idx] = np.where(ok, best / (2.0 - best), 0.0)
        full[idx] &= ok
    closed = full & (measure > tol)
    return closed.reshape(batch), measure.reshape(batch)
