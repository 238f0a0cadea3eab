"""Cable interference checks: cable-cable, cable-platform and cable-obstacle.

Every cable is modelled as the straight free span from its pulley leaving point
``C_i`` (the frame anchor ``a_i`` without a pulley) to its platform anchor
``r + R b_i``, in world coordinates (:func:`cable_segments`). Planar (``"1R2T"``)
and point-mass robots use the same code: their segments lie in the world x-y
plane (``z = 0``) or are plain 3-D segments.

- cable-cable: minimum segment-segment distance (:func:`segment_distance`) for
  every pair of cables that do not share an anchor point;
- cable-platform: the platform is the robot's ``platform_mesh`` (a triangle mesh
  in platform coordinates) or, without one, the convex hull of its anchors; a
  cable whose free span passes through it (its own anchor end excluded)
  intersects the platform;
- cable-obstacle: the robot's ``obstacles`` (or ones passed in): axis-aligned
  boxes in world coordinates and triangle meshes (segment-triangle intersection,
  Moeller and Trumbore 1997, and the exact segment-triangle distance for a
  clearance; :func:`segment_triangle_distance`).

:func:`check_interference` combines the three per pose.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import ConvexHull

from cablerobot.errors import ScenarioError
from cablerobot.kinematics.inverse import cable_geometry
from cablerobot.model.obstacles import BoxObstacle, MeshObstacle, TriangleMesh, obstacle_label
from cablerobot.model.robot import Robot

__all__ = [
    "InterferenceResult",
    "cable_segments",
    "check_interference",
    "interference_reasons",
    "segment_distance",
    "segment_triangle_distance",
    "segment_triangle_intersection",
]

#: Relative tolerance (times the robot's size) for "same point", "touching" and "inside".
GEOMETRY_RTOL = 1e-9


def segment_distance(
    p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum distance between segments ``[p0, p1]`` and ``[q0, q1]``, batched.

    Closed form of Ericson (*Real-Time Collision Detection*, 2005, sec. 5.1.9):
    the unconstrained closest points of the two lines, clamped to the segments
    with one re-projection each way. The line parameter is computed from cross
    products (``|d1 x d2|^2`` instead of ``|d1|^2 |d2|^2 - (d1.d2)^2``), so nearly
    parallel segments keep full accuracy (distance error of the order of machine
    epsilon times the configuration's size). Degenerate segments (length below
    ``1e-12`` times that size) are treated as points, and parallel segments
    (``|d1 x d2| <= 1e-12 |d1| |d2|``) start from the first one's start point,
    which gives the exact distance for parallel segments.

    Parameters
    ----------
    p0, p1, q0, q1 : (..., d) array_like, m
        End points (``d`` = 2 or 3; the batch shapes broadcast).

    Returns
    -------
    distance : (...,) ndarray, m
        Minimum distance between the segments.
    cp : (..., d) ndarray, m
        Closest point on ``[p0, p1]``.
    cq : (..., d) ndarray, m
        Closest point on ``[q0, q1]``.

    Examples
    --------
    >>> d, cp, cq = segment_distance([0, 0, 0], [1, 0, 0], [0.5, -1, 1], [0.5, 1, 1])
    >>> float(d), cp.tolist(), cq.tolist()
    (1.0, [0.5, 0.0, 0.0], [0.5, 0.0, 1.0])
    """
    p0, p1, q0, q1 = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (p0, p1, q0, q1)))
    d1 = p1 - p0
    d2 = q1 - q0
    r = p0 - q0
    a = np.einsum("...k,...k->...", d1, d1)
    e = np.einsum("...k,...k->...", d2, d2)
    f = np.einsum("...k,...k->...", d2, r)
    c = np.einsum("...k,...k->...", d1, r)
    b = np.einsum("...k,...k->...", d1, d2)
    scale2 = a + e + np.einsum("...k,...k->...", r, r)
    tiny = 1e-24 * scale2 + np.finfo(float).tiny
    pa = a <= tiny  # first segment is a point
    pe = e <= tiny  # second segment is a point
    # a e - b^2 = |d1 x d2|^2 and b f - c e = (d1 x d2) . (d2 x r) (Lagrange's identity): the
    # cross products avoid the cancellation of a e - b^2 for nearly parallel segments
    n = _cross(d1, d2)
    denom = np.einsum("...k,...k->...", n, n)
    numer = np.einsum("...k,...k->...", n, _cross(d2, r))
    parallel = denom <= 1e-24 * a * e
    with np.errstate(divide="ignore", invalid="ignore"):
        s_line = numer / np.where(parallel, 1.0, denom)
        s = np.where(parallel | pa | pe, 0.0, np.clip(s_line, 0.0, 1.0))
        a_safe = np.where(pa, 1.0, a)
        s = np.where(pe & ~pa, np.clip(-c / a_safe, 0.0, 1.0), s)
        t = np.where(pe, 0.0, (b * s + f) / np.where(pe, 1.0, e))
        # clamp t and recompute s where needed (both segments proper)
        low = ~pe & (t < 0.0)
        high = ~pe & (t > 1.0)
        s = np.where(low & ~pa, np.clip(-c / a_safe, 0.0, 1.0), s)
        s = np.where(high & ~pa, np.clip((b - c) / a_safe, 0.0, 1.0), s)
        t = np.clip(t, 0.0, 1.0)
    cp = p0 + s[..., None] * d1
    cq = q0 + t[..., None] * d2
    return np.linalg.norm(cp - cq, axis=-1), cp, cq


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Cross product, ``(..., 3)`` for 3-D input, ``(..., 1)`` (the z component) for 2-D."""
    if u.shape[-1] == 2:
        return (u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0])[..., None]
    return np.cross(u, v)


def cable_segments(robot: Robot, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Free span of every cable in world coordinates, batched over poses.

    Parameters
    ----------
    robot : Robot
    poses : (..., robot.pose_size) array_like
        Poses in the robot's convention (planar ``[x, y, phi]``, point mass
        ``[x, y, z]`` or ``[x, y]``).

    Returns
    -------
    start : (..., m, 3) ndarray, m
        Where the cable leaves its pulley (pulley model of
        :func:`cablerobot.kinematics.inverse.cable_geometry`; the frame anchor
        ``a_i`` for cables without a pulley).
    end : (..., m, 3) ndarray, m
        Platform anchor ``r + R b_i``.

    Raises
    ------
    PoseError
        As :func:`~cablerobot.kinematics.inverse.cable_geometry` (bad pose,
        platform anchor inside a pulley or on its swivel axis).
    """
    geo = cable_geometry(robot, poses)
    return geo.leaving_points, geo.platform_points


@dataclass(frozen=True)
class InterferenceResult:
    """Interference of one robot at a batch of poses (batch shape ``...``).

    Cable rows are 0-based in the arrays; every text (``pair_labels``,
    :meth:`messages`) numbers cables from 1 through :meth:`Robot.cable_label`.

    Attributes
    ----------
    free : (...,) ndarray of bool
        No cable-cable, cable-platform or cable-obstacle interference.
    distances : (..., m, m) ndarray, m
        Pairwise minimum cable distances (symmetric; ``inf`` on the diagonal and
        for skipped pairs that share an anchor point).
    min_distance : (...,) ndarray, m
        Smallest distance over the checked pairs (``inf`` if none is checked).
    closest_pair : (..., 2) ndarray of int
        0-based rows of the pair with ``min_distance`` (``-1`` if none).
    pair_labels : (..., 2) ndarray of object
        1-based labels of that pair (``"cable 3"``; ``""`` if none).
    cable_cable : (..., m, m) ndarray of bool
        Pairs closer than ``clearance`` (or touching).
    platform_hits : (..., m) ndarray of bool
        Cables passing through the platform hull's interior.
    obstacle_hits : (..., m, k) ndarray of bool
        Cable ``i`` meets obstacle box ``j`` (inflated by ``clearance``).
    skipped_pairs : list of (int, int)
        0-based pairs not checked for distance because they share an anchor.
    labels : tuple of str
        ``robot.cable_label(i)`` for every cable.
    obstacle_labels : tuple of str
        Label of every obstacle column of ``obstacle_hits`` (``"obstacle 2 ('shelf')"``,
        numbered from 1, with the obstacle's name).
    """

    free: np.ndarray
    distances: np.ndarray
    min_distance: np.ndarray
    closest_pair: np.ndarray
    pair_labels: np.ndarray
    cable_cable: np.ndarray
    platform_hits: np.ndarray
    obstacle_hits: np.ndarray
    skipped_pairs: list[tuple[int, int]]
    labels: tuple[str, ...]
    obstacle_labels: tuple[str, ...] = ()

    def messages(self) -> list[str]:
        """One line per pose (flattened batch order) with interference, naming cables from 1.

        Returns
        -------
        list of str
            E.g. ``"pose 3: cable 1 and cable 2 at 0 m; cable 4 passes through the platform"``.
        """
        out: list[str] = []
        shape = self.free.shape
        m = len(self.labels)
        npose = self.free.size
        cc = self.cable_cable.reshape(npose, m, m)
        dist = self.distances.reshape(npose, m, m)
        ph = self.platform_hits.reshape(npose, m)
        oh = self.obstacle_hits.reshape(npose, m, self.obstacle_hits.shape[-1])
        for k, fr in enumerate(self.free.reshape(-1)):
            if fr:
                continue
            parts = [
                f"{self.labels[i]} and {self.labels[j]} at {dist[k, i, j]:.3g} m"
                for i in range(m)
                for j in range(i + 1, m)
                if cc[k, i, j]
            ]
            parts += [f"{self.labels[i]} passes through the platform" for i in range(m) if ph[k, i]]
            ob_labels = self.obstacle_labels or tuple(f"obstacle {j + 1}" for j in range(oh.shape[-1]))
            parts += [
                f"{self.labels[i]} meets {ob_labels[j]}"
                for i in range(m)
                for j in range(oh.shape[-1])
                if oh[k, i, j]
            ]
            if not shape:
                where = "pose"
            elif len(shape) == 1:
                where = f"pose {k}"
            else:
                where = f"pose {tuple(int(x) for x in np.unravel_index(k, shape))}"
            out.append(f"{where}: " + "; ".join(parts))
        return out


def _robot_scale(robot: Robot) -> float:
    pts = np.vstack([robot.frame_anchors, robot.platform_anchors])
    return float(max(np.ptp(pts, axis=0).max(), np.abs(pts).max(), np.finfo(float).tiny))


def _platform_hull(robot: Robot, tol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Hull of the platform anchors in its affine hull (platform frame), or None (dimension < 2).

    Returns ``(origin (3,), basis (3, k), normal_or_empty (3, 3-k), equations (nf, k+1))``.
    """
    b = robot.platform_anchors
    c = b.mean(axis=0)
    _, sv, vt = np.linalg.svd(b - c)
    k = int(np.sum(sv > tol))
    if k < 2:
        return None
    basis = vt[:k].T
    normal = vt[k:].T
    hull = ConvexHull((b - c) @ basis)
    return c, basis, normal, hull.equations


def _platform_hits(
    robot: Robot, geo_R: np.ndarray, r: np.ndarray, start: np.ndarray, end: np.ndarray, tol: float
) -> np.ndarray:
    hull = _platform_hull(robot, tol)
    batch = start.shape[:-1]
    if hull is None:
        return np.zeros(batch, dtype=bool)
    c, basis, normal, eq = hull

    # world -> platform frame: x_p = R^T (x - r)
    def to_local(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xp = np.einsum("...ji,...mj->...mi", geo_R, x - r[..., None, :]) - c
        return xp @ basis, xp @ normal

    y0, h0 = to_local(start)
    y1, h1 = to_local(end)
    in_plane = np.all(np.abs(h0) <= tol, axis=-1) & np.all(np.abs(h1) <= tol, axis=-1)
    nrm, off = eq[:, :-1], eq[:, -1] + tol  # hull shrunk by tol: strictly interior points only
    g0 = y0 @ nrm.T + off  # (..., m, nf); inside where all < 0
    g1 = y1 @ nrm.T + off
    slope = g1 - g0
    with np.errstate(divide="ignore", invalid="ignore"):
        root = -g0 / slope
    lower = np.where(slope < 0, root, -np.inf)
    upper = np.where(slope > 0, root, np.inf)
    blocked = (slope == 0) & (g0 >= 0)
    length = np.linalg.norm(end - start, axis=-1)
    s_lo = np.maximum(0.0, lower.max(axis=-1))
    s_hi = np.minimum(1.0 - tol / np.maximum(length, tol), upper.min(axis=-1))
    through = (s_lo < s_hi) & ~blocked.any(axis=-1) & in_plane
    # anchors strictly inside the hull leave it by construction: not an interference
    b_local = (robot.platform_anchors - c) @ basis
    on_boundary = (b_local @ nrm.T + eq[:, -1]).max(axis=-1) >= -tol
    return through & on_boundary


def _box_hits(start: np.ndarray, end: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Slab test: does segment ``[start, end]`` (..., 3) meet the closed box ``[lo, hi]``?"""
    d = end - start
    flat = d == 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - start) / d
        t2 = (hi - start) / d
    tmin = np.where(flat, -np.inf, np.minimum(t1, t2))
    tmax = np.where(flat, np.inf, np.maximum(t1, t2))
    outside = flat & ((start < lo) | (start > hi))
    t_in = np.maximum(tmin.max(axis=-1), 0.0)
    t_out = np.minimum(tmax.min(axis=-1), 1.0)
    return (t_in <= t_out) & ~outside.any(axis=-1)


#: barycentric tolerance of the segment-triangle test (closed triangles: edges and corners count)
BARY_EPS = 1e-12
#: segments and triangles with ``|D . (e1 x e2)| <= PARALLEL_EPS |D| |e1| |e2|`` are treated as parallel
PARALLEL_EPS = 1e-12
#: pairs (segment, triangle) handled per block (bounds the memory of the vectorised tests)
_BLOCK = 1 << 17


def segment_triangle_intersection(
    p0: np.ndarray, p1: np.ndarray, tri: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where segment ``[p0, p1]`` crosses triangle ``tri``, batched (Moeller and Trumbore, 1997).

    Parameters
    ----------
    p0, p1 : (..., 3) array_like, m
        Segment end points.
    tri : (..., 3, 3) array_like, m
        Triangle corners (the batch shapes broadcast).

    Returns
    -------
    hit : (...,) ndarray of bool
        The segment meets the closed triangle (edges and corners included, within
        ``BARY_EPS`` in barycentric coordinates); a segment parallel to the triangle's
        plane (see ``parallel``) never counts as a hit here.
    t : (...,) ndarray
        Segment parameter of the crossing (``p0 + t (p1 - p0)``, in ``[0, 1]`` where
        ``hit``; NaN where parallel).
    parallel : (...,) ndarray of bool
        Segment parallel to the triangle's plane, or degenerate triangle or segment
        (``|det| <= PARALLEL_EPS |d| |e1| |e2|``): use :func:`segment_triangle_distance`.

    Examples
    --------
    >>> tri = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    >>> hit, t, _ = segment_triangle_intersection([0.2, 0.2, -1], [0.2, 0.2, 1], tri)
    >>> bool(hit), float(t)
    (True, 0.5)
    """
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    tri = np.asarray(tri, dtype=float)
    v0, v1, v2 = tri[..., 0, :], tri[..., 1, :], tri[..., 2, :]
    d = p1 - p0
    e1 = v1 - v0
    e2 = v2 - v0
    pvec = np.cross(d, e2)
    det = np.einsum("...k,...k->...", e1, pvec)
    size = (
        np.linalg.norm(d, axis=-1) * np.linalg.norm(e1, axis=-1) * np.linalg.norm(e2, axis=-1)
    )
    parallel = np.abs(det) <= PARALLEL_EPS * size
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / np.where(parallel, np.nan, det)
        tvec = p0 - v0
        u = np.einsum("...k,...k->...", tvec, pvec) * inv
        qvec = np.cross(tvec, e1)
        v = np.einsum("...k,...k->...", d, qvec) * inv
        t = np.einsum("...k,...k->...", e2, qvec) * inv
    hit = (u >= -BARY_EPS) & (v >= -BARY_EPS) & (u + v <= 1.0 + BARY_EPS) & (t >= 0.0) & (t <= 1.0)
    return hit & ~parallel, t, parallel


def _point_triangle_interior(q: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Distance from ``q`` to the triangle's plane where ``q`` projects inside the triangle, else inf."""
    v0 = tri[..., 0, :]
    e1 = tri[..., 1, :] - v0
    e2 = tri[..., 2, :] - v0
    n = np.cross(e1, e2)
    nn = np.einsum("...k,...k->...", n, n)
    w = q - v0
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.einsum("...k,...k->...", np.cross(w, e2), n) / nn
        b = np.einsum("...k,...k->...", np.cross(e1, w), n) / nn
        dist = np.abs(np.einsum("...k,...k->...", w, n)) / np.sqrt(nn)
    inside = (nn > 0) & (a >= 0) & (b >= 0) & (a + b <= 1)
    return np.where(inside, dist, np.inf)


def segment_triangle_distance(p0: np.ndarray, p1: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Minimum distance between segment ``[p0, p1]`` and the (filled) triangle ``tri``, batched.

    Exact: zero where they intersect (:func:`segment_triangle_intersection`),
    otherwise the smallest of the distances from the segment to the triangle's three
    edges (:func:`segment_distance`) and from the segment's end points to the
    triangle's interior (a closest pair of points of a segment and a triangle that do
    not meet always has one of these forms). Degenerate triangles reduce to their
    edges.

    Parameters
    ----------
    p0, p1 : (..., 3) array_like, m
        Segment end points.
    tri : (..., 3, 3) array_like, m
        Triangle corners (the batch shapes broadcast).

    Returns
    -------
    (...,) ndarray, m

    Examples
    --------
    >>> tri = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    >>> float(segment_triangle_distance([0.2, 0.2, 0.5], [0.2, 0.2, 2.0], tri))
    0.5
    """
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    tri = np.asarray(tri, dtype=float)
    hit, _, _ = segment_triangle_intersection(p0, p1, tri)
    out = np.minimum(_point_triangle_interior(p0, tri), _point_triangle_interior(p1, tri))
    for a, b in ((0, 1), (1, 2), (2, 0)):
        out = np.minimum(out, segment_distance(p0, p1, tri[..., a, :], tri[..., b, :])[0])
    return np.where(hit, 0.0, out)


def _winding_number(q: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Generalised winding number of points ``q`` (N, 3) about triangles ``tri`` (T, 3, 3): (N,).

    Sum of the triangles' signed solid angles (van Oosterom and Strackee, 1983) over
    ``4 pi``: +-1 inside a closed, consistently oriented mesh, 0 outside.
    """
    out = np.zeros(len(q))
    step = max(1, _BLOCK // max(len(tri), 1))
    for k in range(0, len(q), step):
        rel = tri[None, :, :, :] - q[k : k + step, None, None, :]  # (n, T, 3, 3)
        a, b, c = rel[..., 0, :], rel[..., 1, :], rel[..., 2, :]
        la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
        num = np.einsum("...k,...k->...", a, np.cross(b, c))
        den = (
            la * lb * lc
            + np.einsum("...k,...k->...", a, b) * lc
            + np.einsum("...k,...k->...", a, c) * lb
            + np.einsum("...k,...k->...", b, c) * la
        )
        out[k : k + step] = 2.0 * np.arctan2(num, den).sum(axis=-1) / (4.0 * np.pi)
    return out


def _mesh_crossings(s0: np.ndarray, s1: np.ndarray, tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Crossing parameters of segments (N, 3) with triangles (T, 3, 3): ``t`` (N, T) (NaN: none), parallel."""
    t_all = np.full((len(s0), len(tri)), np.nan)
    par = np.zeros((len(s0), len(tri)), dtype=bool)
    step = max(1, _BLOCK // max(len(tri), 1))
    for k in range(0, len(s0), step):
        hit, t, p = segment_triangle_intersection(s0[k : k + step, None, :], s1[k : k + step, None, :], tri)
        t_all[k : k + step] = np.where(hit, t, np.nan)
        par[k : k + step] = p
    return t_all, par


def _mesh_distance(s0: np.ndarray, s1: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Distance of segments (N, 3) to a triangle mesh (T, 3, 3): (N,)."""
    out = np.full(len(s0), np.inf)
    step = max(1, _BLOCK // max(len(tri), 1))
    for k in range(0, len(s0), step):
        d = segment_triangle_distance(s0[k : k + step, None, :], s1[k : k + step, None, :], tri)
        out[k : k + step] = d.min(axis=-1)
    return out


def _mesh_obstacle_hits(
    start: np.ndarray, end: np.ndarray, tri: np.ndarray, clearance: float, tol: float
) -> np.ndarray:
    """Segments ``(..., m, 3)`` that meet, come within ``clearance`` of, or lie inside a mesh."""
    batch = start.shape[:-1]
    s0 = start.reshape(-1, 3)
    s1 = end.reshape(-1, 3)
    limit = max(clearance, tol)
    # bounding boxes: only segments whose box meets the mesh's box (grown by the limit) can hit
    lo = tri.min(axis=(0, 1)) - limit
    hi = tri.max(axis=(0, 1)) + limit
    cand = np.flatnonzero(
        np.all(np.maximum(s0, s1) >= lo, axis=-1) & np.all(np.minimum(s0, s1) <= hi, axis=-1)
    )
    hits = np.zeros(len(s0), dtype=bool)
    if cand.size:
        c0, c1 = s0[cand], s1[cand]
        t, par = _mesh_crossings(c0, c1, tri)
        h = ~np.all(np.isnan(t), axis=-1)
        # a segment wholly inside a closed mesh crosses no triangle: test one end point
        if (~h).any():
            h[~h] = np.abs(_winding_number(c0[~h], tri)) > 0.5
        # parallel pairs (segment in a face's plane) and the clearance: the exact distance
        need = ~h & (par.any(axis=-1) | (clearance > 0.0))
        if need.any():
            h[need] = _mesh_distance(c0[need], c1[need], tri) <= limit
        hits[cand] = h
    return hits.reshape(batch)


def _platform_mesh_hits(
    robot: Robot,
    mesh: TriangleMesh,
    geo_R: np.ndarray,
    r: np.ndarray,
    start: np.ndarray,
    end: np.ndarray,
    tol: float,
) -> np.ndarray:
    """Cables whose free span passes through the platform mesh, their own anchor end excluded."""
    tri = mesh.triangles
    batch = start.shape[:-1]
    m = robot.m

    def to_local(x: np.ndarray) -> np.ndarray:  # world -> platform frame: x_p = R^T (x - r)
        return np.einsum("...ji,...mj->...mi", geo_R, x - r[..., None, :])

    s0 = to_local(start).reshape(-1, 3)
    s1 = np.broadcast_to(robot.platform_anchors, (*batch[:-1], m, 3)).reshape(-1, 3)  # = to_local(end)
    t, _ = _mesh_crossings(s0, s1, tri)
    length = np.linalg.norm(s1 - s0, axis=-1)
    eps = tol / np.maximum(length, tol)
    # an anchor strictly inside a closed mesh: the last crossing is where the cable leaves the platform
    b = robot.platform_anchors
    inside = (np.abs(_winding_number(b, tri)) > 0.5) & (_mesh_distance(b, b, tri) > tol)
    inside_rows = np.broadcast_to(inside, (*batch[:-1], m)).reshape(-1)
    last = np.where(np.isnan(t), -np.inf, t).max(axis=-1)
    cut = np.where(inside_rows & np.isfinite(last), last, 1.0) - eps
    with np.errstate(invalid="ignore"):
        through = np.any(t < cut[:, None], axis=-1)  # NaN (no crossing) compares False
    return through.reshape(batch)


def _check_obstacles(
    obstacles: Iterable[object],
) -> list[tuple[str, str, np.ndarray, np.ndarray | None]]:
    """Obstacles as ``(label, kind, a, b)``: ``("box", lo, hi)`` in 3-D or ``("mesh", triangles, None)``."""
    out: list[tuple[str, str, np.ndarray, np.ndarray | None]] = []
    for j, ob in enumerate(obstacles):
        field = f"obstacles[{j}]"
        if isinstance(ob, MeshObstacle | TriangleMesh):
            mesh = ob.mesh if isinstance(ob, MeshObstacle) else ob
            name = ob.name if isinstance(ob, MeshObstacle) else ""
            if not len(mesh.faces) or not np.isfinite(mesh.vertices).all():
                raise ScenarioError(
                    f"{field}: expected a mesh with triangles and finite vertices, got {mesh!r}"
                )
            out.append((obstacle_label(j, name), "mesh", mesh.triangles, None))
            continue
        name = ob.name if isinstance(ob, BoxObstacle) else ""
        pair = (ob.lo, ob.hi) if isinstance(ob, BoxObstacle) else ob
        try:
            lo, hi = (np.asarray(x, dtype=float) for x in pair)  # type: ignore[union-attr]
        except (TypeError, ValueError) as exc:
            raise ScenarioError(f"{field}: expected a pair (lo, hi) of 3-vectors in m, got {ob!r}") from exc
        if lo.shape != hi.shape or lo.shape not in ((2,), (3,)):
            raise ScenarioError(
                f"{field}: expected lo and hi of length 3 (or 2 for planar robots), "
                f"got shapes {lo.shape} and {hi.shape}"
            )
        if np.isnan(lo).any() or np.isnan(hi).any():
            raise ScenarioError(f"{field}: lo and hi must not be NaN, got {lo.tolist()} and {hi.tolist()}")
        if np.any(lo > hi):
            raise ScenarioError(
                f"{field}: expected lo <= hi in every axis, got lo={lo.tolist()}, hi={hi.tolist()}"
            )
        if lo.shape == (2,):  # planar: the box spans every z
            lo, hi = np.append(lo, -np.inf), np.append(hi, np.inf)
        out.append((obstacle_label(j, name), "box", lo, hi))
    return out


def check_interference(
    robot: Robot,
    poses: np.ndarray,
    *,
    clearance: float = 0.0,
    platform: bool = True,
    obstacles: Iterable[BoxObstacle | MeshObstacle | TriangleMesh | Sequence[Sequence[float]]] | None = None,
) -> InterferenceResult:
    """Check cable-cable, cable-platform and cable-obstacle interference per pose.

    Parameters
    ----------
    robot : Robot
    poses : (..., robot.pose_size) array_like
        One pose or a batch.
    clearance : float, m
        Smallest allowed distance between two cables and between a cable and an
        obstacle. A pair counts as interfering if its distance is
        ``<= max(clearance, 1e-9 * robot size)`` (so with ``clearance=0``
        crossing and touching cables are reported). Obstacle boxes are inflated
        by ``clearance`` along each axis (conservative near their edges and
        corners); mesh obstacles use the exact segment-triangle distance. The
        platform test ignores it.
    platform : bool
        Check cables against the platform: ``robot.platform_mesh`` if the robot
        has one, else the convex hull of its anchors.
    obstacles : iterable, optional
        None (default): the robot's own ``robot.obstacles``. Otherwise these
        instead (``()``: none), each a
        :class:`~cablerobot.model.obstacles.BoxObstacle`,
        :class:`~cablerobot.model.obstacles.MeshObstacle`, a bare
        :class:`~cablerobot.model.obstacles.TriangleMesh` (world coordinates) or
        a pair ``(lo, hi)``: an axis-aligned box in world coordinates, ``lo, hi``
        3-vectors in m (2-vectors for planar robots: the box spans every z).

    Returns
    -------
    InterferenceResult
        Batch shape of ``poses``.

    Raises
    ------
    PoseError
        Bad pose (as :func:`cable_segments`).
    ScenarioError
        Negative or non-finite ``clearance``, malformed obstacle (named
        ``obstacles[j]``, 0-based position in ``obstacles``).

    Notes
    -----
    - Pairs of cables that share an anchor point (same frame anchor or same
      platform anchor, within ``1e-9`` times the robot size) touch by
      construction and are skipped for the distance test (e.g. every pair of a
      point-mass robot); they are listed in ``skipped_pairs``. Cables with
      anchors that are close but distinct are checked, so with ``clearance > 0``
      they are reported near their anchors.
    - Mesh obstacles: a cable meets the mesh if its span crosses a triangle
      (closed triangles, Moeller-Trumbore), comes within ``clearance`` of it
      (exact distance, :func:`segment_triangle_distance`), or lies inside it
      (generalised winding number of its pulley end above 1/2, for closed
      meshes). Spans in a triangle's plane are tested by distance. Only spans
      whose bounding box meets the mesh's (grown by the clearance) are tested.
    - Platform mesh (``robot.platform_mesh``, platform coordinates): a cable
      intersects it if its span crosses a triangle before its own anchor end
      (crossings within ``1e-9`` times the robot size of the anchor ignored);
      for an anchor strictly inside a closed mesh the last crossing, where the
      cable leaves the platform, is ignored too. Spans lying in a triangle's
      plane are not tested (for flat platforms keep the anchors' hull).
    - Platform: a cable intersects the platform if its free span passes through
      the interior of the anchors' convex hull (hull shrunk by the tolerance,
      the cable's own anchor end excluded). A flat platform (coplanar anchors,
      e.g. planar robots) is a polygon: only cables lying in its plane can pass
      through it (a straight span ending on the plate cannot cross it
      elsewhere). Cables whose anchor lies strictly inside the hull leave it by
      construction and are not reported. Platforms with anchors on a line or a
      point (point-mass robots) have no interior: nothing is reported.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> res = check_interference(load_robot("copacabana"), [0, 0, 1.2, 0, 0, 0])
    >>> bool(res.free), res.pair_labels.tolist()[0].startswith("cable")
    (True, True)
    """
    try:
        clearance = float(clearance)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"clearance: expected a number in m, got {clearance!r}") from exc
    if not np.isfinite(clearance) or clearance < 0.0:
        raise ScenarioError(f"clearance: expected a finite distance >= 0 in m, got {clearance!r}")
    obs = _check_obstacles(robot.obstacles if obstacles is None else obstacles)
    geo = cable_geometry(robot, poses)
    start, end = geo.leaving_points, geo.platform_points
    batch = start.shape[:-2]
    m = robot.m
    tol = GEOMETRY_RTOL * _robot_scale(robot)

    # cable-cable
    iu, ju = np.triu_indices(m, k=1)
    same = (np.linalg.norm(robot.frame_anchors[iu] - robot.frame_anchors[ju], axis=-1) <= tol) | (
        np.linalg.norm(robot.platform_anchors[iu] - robot.platform_anchors[ju], axis=-1) <= tol
    )
    skipped = [(int(i), int(j)) for i, j, s in zip(iu, ju, same, strict=True) if s]
    dpair, _, _ = segment_distance(start[..., iu, :], end[..., iu, :], start[..., ju, :], end[..., ju, :])
    dpair = np.where(same, np.inf, dpair)
    distances = np.full((*batch, m, m), np.inf)
    distances[..., iu, ju] = dpair
    distances[..., ju, iu] = dpair
    limit = max(clearance, tol)
    cable_cable = distances <= limit
    if dpair.shape[-1]:
        kmin = np.argmin(dpair, axis=-1)
        min_distance = np.take_along_axis(dpair, kmin[..., None], axis=-1)[..., 0]
        none = ~np.isfinite(min_distance)
        closest = np.stack([np.where(none, -1, iu[kmin]), np.where(none, -1, ju[kmin])], axis=-1)
    else:
        min_distance = np.full(batch, np.inf)
        closest = np.full((*batch, 2), -1)
    labels = tuple(robot.cable_label(i) for i in range(m))
    lab_arr = np.array([*labels, ""], dtype=object)
    pair_labels = lab_arr[closest]  # -1 picks ""

    # cable-platform
    if platform:
        R = geo.rotation
        r = geo.platform_points[..., 0, :] - geo.rb[..., 0, :]
        if robot.platform_mesh is not None:
            platform_hits = _platform_mesh_hits(robot, robot.platform_mesh, R, r, start, end, tol)
        else:
            platform_hits = _platform_hits(robot, R, r, start, end, tol)
    else:
        platform_hits = np.zeros((*batch, m), dtype=bool)

    # cable-obstacle
    if obs:
        obstacle_hits = np.stack(
            [
                _box_hits(start, end, a - clearance, b + clearance)
                if kind == "box"
                else _mesh_obstacle_hits(start, end, a, clearance, tol)
                for _, kind, a, b in obs
            ],
            axis=-1,
        )
    else:
        obstacle_hits = np.zeros((*batch, m, 0), dtype=bool)

    free = ~(cable_cable.any(axis=(-1, -2)) | platform_hits.any(axis=-1) | obstacle_hits.any(axis=(-1, -2)))
    return InterferenceResult(
        free=free,
        distances=distances,
        min_distance=min_distance,
        closest_pair=closest,
        pair_labels=pair_labels,
        cable_cable=cable_cable,
        platform_hits=platform_hits,
        obstacle_hits=obstacle_hits,
        skipped_pairs=skipped,
        labels=labels,
        obstacle_labels=tuple(label for label, _, _, _ in obs),
    )


def interference_reasons(
    robot: Robot,
    poses: np.ndarray,
    *,
    clearance: float = 0.0,
    platform: bool = True,
    obstacles: Iterable[Any] | None = None,
) -> list[tuple[str, int]]:
    """What interferes how often over a batch of poses, most frequent first.

    Parameters
    ----------
    robot : Robot
    poses : (N, robot.pose_size) array_like
    clearance, platform, obstacles
        As :func:`check_interference`.

    Returns
    -------
    list of (str, int)
        ``("cable 1 and cable 5", 58)``, ``("cable 4 passes through the platform", 3)``,
        ``("cable 3 meets obstacle 1 ('shelf')", 2)``: each cause with the number of
        poses where it occurs (a pose can have several causes); ties in the order
        pairs, platform, obstacles.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> interference_reasons(load_robot("copacabana"), [[0, 0, 1.2, 0, 0, 0]])
    []
    """
    res = check_interference(robot, np.atleast_2d(np.asarray(poses, dtype=float)), clearance=clearance,
                             platform=platform, obstacles=obstacles)
    labels = res.labels
    m = len(labels)
    iu, ju = np.triu_indices(m, k=1)
    counts: list[tuple[str, int]] = []
    pair_counts = res.cable_cable[..., iu, ju].reshape(-1, iu.size).sum(axis=0)
    counts += [(f"{labels[i]} and {labels[j]}", int(c))
               for i, j, c in zip(iu, ju, pair_counts, strict=True) if c]
    plat = res.platform_hits.reshape(-1, m).sum(axis=0)
    counts += [(f"{labels[i]} passes through the platform", int(c)) for i, c in enumerate(plat) if c]
    k = res.obstacle_hits.shape[-1]
    if k:
        ob_labels = res.obstacle_labels or tuple(f"obstacle {j + 1}" for j in range(k))
        obs = res.obstacle_hits.reshape(-1, m, k).sum(axis=0)
        counts += [(f"{labels[i]} meets {ob_labels[j]}", int(obs[i, j])) for i in range(m) for j in range(k)
                   if obs[i, j]]
    order = sorted(range(len(counts)), key=lambda q: (-counts[q][1], q))
    return [counts[q] for q in order]

