"""Cable interference checks: cable-cable, cable-platform and cable-obstacle.

Every cable is modelled as the straight free span from its pulley leaving point
``C_i`` (the frame anchor ``a_i`` without a pulley) to its platform anchor
``r + R b_i``, in world coordinates (:func:`cable_segments`). Planar (``"1R2T"``)
and point-mass robots use the same code: their segments lie in the world x-y
plane (``z = 0``) or are plain 3-D segments.

- cable-cable: minimum segment-segment distance (:func:`segment_distance`) for
  every pair of cables that do not share an anchor point;
- cable-platform: the platform is the convex hull of its anchors; a cable whose
  free span passes through the hull's interior (its own anchor end excluded)
  intersects the platform;
- cable-obstacle: axis-aligned boxes ``(lo, hi)`` in world coordinates.

:func:`check_interference` combines the three per pose.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from cablerobot.errors import ScenarioError
from cablerobot.kinematics.inverse import cable_geometry
from cablerobot.model.robot import Robot

__all__ = [
    "InterferenceResult",
    "cable_segments",
    "check_interference",
    "segment_distance",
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
            parts += [
                f"{self.labels[i]} meets obstacle {j + 1}"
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


def _check_obstacles(obstacles: Iterable[Sequence[Sequence[float]]]) -> list[tuple[np.ndarray, np.ndarray]]:
    boxes = []
    for j, ob in enumerate(obstacles):
        field = f"obstacles[{j}]"
        try:
            lo, hi = (np.asarray(x, dtype=float) for x in ob)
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
        boxes.append((lo, hi))
    return boxes


def check_interference(
    robot: Robot,
    poses: np.ndarray,
    *,
    clearance: float = 0.0,
    platform: bool = True,
    obstacles: Iterable[Sequence[Sequence[float]]] = (),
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
        corners). The platform test ignores it.
    platform : bool
        Check cables against the platform (convex hull of its anchors).
    obstacles : iterable of (lo, hi)
        Axis-aligned boxes in world coordinates, ``lo, hi`` 3-vectors in m
        (2-vectors for planar robots: the box spans every z).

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
        ``obstacles[j]``).

    Notes
    -----
    - Pairs of cables that share an anchor point (same frame anchor or same
      platform anchor, within ``1e-9`` times the robot size) touch by
      construction and are skipped for the distance test (e.g. every pair of a
      point-mass robot); they are listed in ``skipped_pairs``. Cables with
      anchors that are close but distinct are checked, so with ``clearance > 0``
      they are reported near their anchors.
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
    boxes = _check_obstacles(obstacles)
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
        platform_hits = _platform_hits(robot, R, r, start, end, tol)
    else:
        platform_hits = np.zeros((*batch, m), dtype=bool)

    # cable-obstacle
    if boxes:
        obstacle_hits = np.stack(
            [_box_hits(start, end, lo - clearance, hi + clearance) for lo, hi in boxes], axis=-1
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
    )
