"""Multi-waypoint paths: lines, circular arcs and corner blends, built into a :class:`~.path.Path`.

A program is a start pose and a list of moves, each from where the previous
one ended:

* :class:`LineTo`: a straight line to a pose;
* :class:`ArcTo`: a circular arc to a pose about an axis (``centre``, ``normal``;
  the motion is right-handed about ``normal``; :func:`arc_centre` finds the
  centre from a radius); a change along the axis makes a helix;
* :class:`Dwell`: a rest of some seconds (the motion stops there).

Poses are in the robot's convention (m, rad; :mod:`cablerobot.kinematics.poses`),
the orientation moves along with the position (slerp for ``"3R3T"``, linear
``phi`` for ``"1R2T"``, see :mod:`cablerobot.motion.path`).

At each joint between two moves the path gets a blend of radius ``b`` (the
move's ``blend``, else the ``blend`` of :func:`build_path`) if ``b > 0``; a
joint without a blend is passed at speed if the two directions agree (within
``tangent_tolerance``; the acceleration may jump there, e.g. from a line into a
tangent arc), and is a stop otherwise. A move's ``speed`` (m/s of ``s``) and
``eta`` apply to the move; blends take the lower of the two speeds and ramp
``eta`` linearly. ``eta`` is modal: a move without one keeps the previous
value (moves before the first value take the first value).

Timing is :func:`cablerobot.motion.timing.time_path`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from cablerobot.model.robot import MOTION_PATTERNS, Robot
from cablerobot.motion._errors import MotionError
from cablerobot.motion.path import ORIENTATION_MODE, ArcPiece, BlendPiece, LinePiece, Path, Span, _Orientation
from cablerobot.motion.timed import POSE_NAMES, resolve_pattern

__all__ = ["ArcTo", "Dwell", "LineTo", "Move", "arc_centre", "build_path"]

#: shortest move kept (m of s); shorter ones are dropped
MIN_LENGTH = 1e-12


@dataclass(frozen=True)
class LineTo:
    """A straight-line move to ``pose``.

    Attributes
    ----------
    pose : (p,) array_like
        Target pose (m, rad).
    speed : float or None, m/s
        Path speed (None: the planner's ``v_max``).
    blend : float or None, m
        Blend radius at this move's end (None: the path's default).
    eta : float or None
        Preload parameter during the move (None: modal).
    source : str
        Origin for messages (``"prog.nc:12"``).
    """

    pose: Sequence[float] | np.ndarray
    speed: float | None = None
    blend: float | None = None
    eta: float | None = None
    source: str = ""


@dataclass(frozen=True)
class ArcTo:
    """A circular (or helical) move to ``pose`` about the axis through ``centre`` along ``normal``.

    Attributes
    ----------
    pose : (p,) array_like
        Target pose (m, rad).
    centre : (3,) array_like, m
        A point of the axis (the circle's centre in the start point's plane).
    normal : (3,) array_like
        Axis direction; the motion turns right-handed about it (counter-clockwise seen
        from its tip). Planar robots: ``[0, 0, 1]`` or ``[0, 0, -1]``.
    turns : int
        Extra full turns (0: the arc of less than one turn; an end point equal to the
        start point gives one full turn).
    speed, blend, eta, source
        As :class:`LineTo`.
    """

    pose: Sequence[float] | np.ndarray
    centre: Sequence[float] | np.ndarray
    normal: Sequence[float] | np.ndarray = (0.0, 0.0, 1.0)
    turns: int = 0
    speed: float | None = None
    blend: float | None = None
    eta: float | None = None
    source: str = ""


@dataclass(frozen=True)
class Dwell:
    """Rest for ``duration`` seconds (the motion stops before it).

    Attributes
    ----------
    duration : float, s
    source : str
    """

    duration: float
    source: str = field(default="")


Move = LineTo | ArcTo | Dwell


def arc_centre(start: Sequence[float], end: Sequence[float], radius: float,
               normal: Sequence[float] = (0.0, 0.0, 1.0), *,
               tolerance: float = 2e-6) -> np.ndarray:  # fmt: skip
    """Centre of the arc of ``radius`` from ``start`` to ``end`` turning right-handed about ``normal``.

    Parameters
    ----------
    start, end : (3,) array_like, m
        Positions (their components along ``normal`` are ignored: helix).
    radius : float, m
        ``> 0``: the arc of at most half a turn; ``< 0``: the arc of more than half a turn
        (the G-code ``R`` convention).
    normal : (3,) array_like
    tolerance : float, m
        A chord longer than the diameter by at most this is accepted (centre at its midpoint).

    Returns
    -------
    (3,) ndarray

    Raises
    ------
    MotionError
        If the chord is longer than the diameter (beyond ``tolerance``) or zero.

    Examples
    --------
    >>> arc_centre([1, 0, 0], [0, 1, 0], 1.0).round(12).tolist()
    [0.0, 0.0, 0.0]
    """
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    chord = (b - a) - ((b - a) @ n) * n
    d = float(np.linalg.norm(chord))
    r = abs(float(radius))
    if d <= 0.0 or r <= 0.0:
        raise MotionError("arc: radius form needs distinct start and end points and a radius != 0")
    if d > 2.0 * r + tolerance:
        raise MotionError(f"arc: radius {r:.9g} m is smaller than half the chord {0.5 * d:.9g} m")
    h = float(np.sqrt(max(r * r - 0.25 * d * d, 0.0)))
    mid = a + 0.5 * chord
    side = np.cross(n, chord / d)
    return mid + (h if radius > 0 else -h) * side


def _full(pattern: str, pose: object, what: str) -> np.ndarray:
    idx = MOTION_PATTERNS[pattern][1]
    names = POSE_NAMES[pattern]
    try:
        arr = np.asarray(pose, dtype=float).ravel()
    except (TypeError, ValueError):
        raise MotionError(f"{what}: pose is not a list of numbers") from None
    if arr.size != len(idx):
        raise MotionError(f"{what}: pose has {arr.size} values, expected {len(idx)} {list(names)}")
    if not np.all(np.isfinite(arr)):
        raise MotionError(f"{what}: pose has non-finite values {arr.tolist()}")
    out = np.zeros(6)
    out[list(idx)] = arr
    if pattern == "3R3T" and not abs(out[4]) < 0.5 * np.pi - 1e-6:
        raise MotionError(f"{what}: beta = {out[4]:.9g} rad must lie inside (-pi/2, pi/2) (Euler singular)")
    return out


def _positive_or_none(value: float | None, name: str, what: str, *, zero_ok: bool) -> float | None:
    if value is None:
        return None
    v = float(value)
    if not np.isfinite(v) or v < 0.0 or (v == 0.0 and not zero_ok):
        raise MotionError(f"{what}: {name} must be {'>= 0' if zero_ok else '> 0'}, got {value!r}")
    return v


def build_path(
    start: Sequence[float] | np.ndarray,
    moves: Sequence[Move],
    robot_or_pattern: Robot | str,
    *,
    blend: float = 0.0,
    rotation_length: float = 1.0,
    tangent_tolerance: float = 1e-6,
    arc_tolerance: float = 2e-6,
) -> Path:
    """Build the geometric path of a start pose and moves.

    Parameters
    ----------
    start : (p,) array_like
        Start pose (m, rad).
    moves : sequence of LineTo, ArcTo, Dwell
    robot_or_pattern : Robot or {"3R3T", "1R2T", "3T", "2T"}
    blend : float, m
        Default blend radius at joints (0: none).
    rotation_length : float, m/rad
        Path length counted per radian of rotation (see :mod:`cablerobot.motion.path`).
    tangent_tolerance : float, rad
        Joints without a blend whose directions differ by less are passed at speed.
    arc_tolerance : float, m
        Largest difference between an arc's start and end radius.

    Returns
    -------
    Path

    Raises
    ------
    MotionError
        One line naming the move's ``source`` (or index) and the problem.
    """
    pattern = resolve_pattern(robot_or_pattern)
    mode = ORIENTATION_MODE[pattern]
    if not (np.isfinite(rotation_length) and rotation_length > 0.0):
        raise MotionError(f"path: rotation_length must be > 0, got {rotation_length!r}")
    default_blend = _positive_or_none(blend, "blend", "path", zero_ok=True) or 0.0
    cur = _full(pattern, start, "path start")

    prims: list[tuple[object, object]] = []  # (primitive, move)
    dwell_before: list[float] = []  # dwell accumulated before each primitive
    pending_dwell = 0.0
    for k, mv in enumerate(moves):
        what = mv.source or f"move {k}"
        if isinstance(mv, Dwell):
            d = float(mv.duration)
            if not (np.isfinite(d) and d >= 0.0):
                raise MotionError(f"{what}: dwell must be >= 0 s, got {mv.duration!r}")
            pending_dwell += d
            continue
        if not isinstance(mv, LineTo | ArcTo):
            raise MotionError(f"{what}: not a move: {type(mv).__name__}")
        _positive_or_none(mv.speed, "speed", what, zero_ok=False)
        _positive_or_none(mv.blend, "blend", what, zero_ok=True)
        if mv.eta is not None and not (np.isfinite(mv.eta) and 0.0 <= mv.eta <= 1.0):
            raise MotionError(f"{what}: eta must lie in [0, 1], got {mv.eta!r}")
        target = _full(pattern, mv.pose, what)
        orient = _Orientation(mode, cur[3:], target[3:])
        if isinstance(mv, LineTo):
            prim = LinePiece(cur[:3], target[:3], orient, rotation_length)
        else:
            prim = _arc(cur[:3], target[:3], mv, orient, rotation_length, pattern, arc_tolerance, what)
        cur = np.concatenate([target[:3], orient.eb])
        if prim.length <= MIN_LENGTH:
            continue
        prims.append((prim, mv))
        dwell_before.append(pending_dwell)
        pending_dwell = 0.0

    start6 = _full(pattern, start, "path start")
    if not prims:
        return Path(pattern, start6, [], [], [], dwell_start=pending_dwell)

    etas = _modal_eta([mv.eta for _, mv in prims])
    n = len(prims)
    # blend radius and kind per joint j (between primitive j and j + 1)
    cut = np.zeros(n + 1)  # cut at joint j measured on both sides; index j + 1 -> joint after primitive j
    stop = [False] * (n - 1)
    for j in range(n - 1):
        pa, mva = prims[j]
        pb, _ = prims[j + 1]
        if dwell_before[j + 1] > 0.0:
            stop[j] = True
            continue
        b = mva.blend if mva.blend is not None else default_blend
        if b > 0.0:
            lim = [b, 0.5 * pa.length, 0.5 * pb.length]
            lim += [p.radius for p in (pa, pb) if isinstance(p, ArcPiece)]
            cut[j + 1] = min(lim)
            continue
        _, da, _ = pa.eval6(np.array([pa.length]))
        _, db, _ = pb.eval6(np.array([0.0]))
        ua, ub = da[0] / np.linalg.norm(da[0]), db[0] / np.linalg.norm(db[0])
        ang = 2.0 * np.arcsin(min(1.0, 0.5 * float(np.linalg.norm(ua - ub))))
        stop[j] = not ang <= tangent_tolerance

    spans: list[Span] = []
    stop_after: list[bool] = []
    dwell_after: list[float] = []
    for j, (prim, mv) in enumerate(prims):
        src = mv.source or f"move {j}"
        lo, hi = cut[j], prim.length - cut[j + 1]
        if j > 0:  # joint before this primitive
            if cut[j] > 0.0:
                pa, mva = prims[j - 1]
                ya, da, dda = pa.eval6(np.array([pa.length - cut[j]]))
                yb, db, ddb = prim.eval6(np.array([cut[j]]))
                piece = BlendPiece(ya[0], da[0], dda[0], yb[0], db[0], ddb[0], 2.0 * cut[j])
                speeds = [v for v in (mva.speed, mv.speed) if v is not None]
                spans.append(Span(piece, 0.0, piece.length, min(speeds) if speeds else None,
                                  etas[j - 1], etas[j], f"blend {mva.source or j - 1}/{src}"))  # fmt: skip
                stop_after.append(False)
                dwell_after.append(0.0)
            stop_after.append(stop[j - 1])
            dwell_after.append(dwell_before[j])
        spans.append(Span(prim, lo, hi - lo, mv.speed, etas[j], etas[j], src))
    return Path(pattern, start6, spans, stop_after, dwell_after, dwell_start=dwell_before[0],
                dwell_end=pending_dwell)  # fmt: skip


def _modal_eta(values: list[float | None]) -> list[float | None]:
    known = [v for v in values if v is not None]
    if not known:
        return [None] * len(values)
    out, cur = [], float(known[0])
    for v in values:
        cur = float(v) if v is not None else cur
        out.append(cur)
    return out


def _arc(pa, pb, mv: ArcTo, orient, rotation_length, pattern, tol, what) -> ArcPiece:
    c = np.asarray(mv.centre, dtype=float).ravel()
    nrm = np.asarray(mv.normal, dtype=float).ravel()
    if c.shape != (3,) or nrm.shape != (3,) or not (np.all(np.isfinite(c)) and np.all(np.isfinite(nrm))):
        raise MotionError(f"{what}: arc centre and normal must be 3 finite numbers each")
    nn = float(np.linalg.norm(nrm))
    if nn == 0.0:
        raise MotionError(f"{what}: arc normal is zero")
    nrm = nrm / nn
    if pattern in ("1R2T", "2T") and abs(abs(nrm[2]) - 1.0) > 1e-12:
        raise MotionError(f"{what}: a planar robot's arc needs normal [0, 0, +-1], got {nrm.tolist()}")
    ua = (pa - c) - ((pa - c) @ nrm) * nrm
    ub = (pb - c) - ((pb - c) @ nrm) * nrm
    ra, rb = float(np.linalg.norm(ua)), float(np.linalg.norm(ub))
    if ra == 0.0:
        raise MotionError(f"{what}: arc start point lies on the axis (radius 0)")
    if abs(ra - rb) > tol:
        raise MotionError(
            f"{what}: arc start radius {ra:.9g} m and end radius {rb:.9g} m differ by {abs(ra - rb):.3g} m "
            f"(tolerance {tol:.3g} m)"
        )
    if rb == 0.0:
        raise MotionError(f"{what}: arc end point lies on the axis (radius 0)")
    ang = float(np.arctan2(np.cross(ua, ub) @ nrm, ua @ ub))  # (-pi, pi], right-handed about nrm
    if ang < 0.0:
        ang += 2.0 * np.pi
    if float(np.linalg.norm(ub - ua)) <= tol:  # end = start (in the plane): a full turn
        ang = 2.0 * np.pi
    turns = int(mv.turns)
    if turns < 0:
        raise MotionError(f"{what}: arc turns must be >= 0, got {mv.turns!r}")
    return ArcPiece(pa, pb, c, nrm, ang + 2.0 * np.pi * turns, orient, rotation_length)
