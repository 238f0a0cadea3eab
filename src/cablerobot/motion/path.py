"""Geometric paths: poses as a function of a length-like path parameter ``s``.

A :class:`Path` is a chain of *spans*: straight lines and circular (or helical)
arcs in position, with the orientation interpolated along with the position,
and corner *blends* between them. Every span maps ``s`` (m) to the pose ``y(s)``
in the robot's convention and gives ``dy/ds`` and ``d2y/ds2`` in closed form.

The path parameter
    On a line or an arc, ``s`` is the arc length of the combined curve
    ``(position, rotation_length * rotation angle)``: ``ds^2 = |dr|^2 + (rho dtheta)^2``
    with ``rho`` = ``rotation_length`` (m/rad, default 1: one radian of
    rotation counts as one metre of path). Position and orientation progress
    uniformly in ``s`` (the rotation angle ``theta`` is the slerp angle for
    ``"3R3T"``, ``|d phi|`` for ``"1R2T"``). A pure translation has ``s`` = the
    distance travelled.
Orientation
    ``"3R3T"``: spherical linear interpolation (scipy ``Rotation``, the shortest
    rotation between the two orientations, so below pi) converted to the
    angles ``[alpha, beta, gamma]`` of ``R = Rz Ry Rx``. The angles along a
    span are continuous (no 2 pi jumps): a waypoint's alpha or gamma may be
    reached plus a multiple of 2 pi, and the next span continues from there.
    Waypoints must keep ``|beta| < pi / 2`` (the angles are singular there).
    ``"1R2T"``: ``phi`` linear (several turns allowed). ``"3T"``, ``"2T"``: none.
Blends
    A blend replaces the last ``b`` and the first ``b`` of path parameter of
    the two spans meeting at a corner by the quintic polynomial in ``s`` that
    matches ``y``, ``dy/ds`` and ``d2y/ds2`` of both spans at the cut points
    (a quintic Bezier curve in pose space), so the path is twice continuously
    differentiable there. ``b`` is the requested blend radius, reduced to at
    most half of either span's length and at most either arc's radius. Every
    point of a blend is within ``b`` of the corner in position: its Bezier
    control points are (``|dr/ds| <= 1``). A blend is parameterised linearly over the ``2 b`` it replaces, so
    the path length is that of the unblended path and ``|dr/ds|`` dips below 1
    inside a blend.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.spatial.transform import Rotation

from cablerobot.kinematics.poses import euler_rate_matrix
from cablerobot.model.robot import MOTION_PATTERNS
from cablerobot.motion._errors import MotionError

__all__ = ["ORIENTATION_MODE", "ArcPiece", "BlendPiece", "LinePiece", "Path", "PathPoint", "Span"]

#: how orientation is interpolated per motion pattern
ORIENTATION_MODE = {"3R3T": "slerp", "1R2T": "linear", "3T": "none", "2T": "none"}

_TWO_PI = 2.0 * np.pi


class PathPoint(NamedTuple):
    """Pose and its derivatives along the path at some ``s``.

    Attributes
    ----------
    pose : (K, p) ndarray
        m, rad.
    d_ds : (K, p) ndarray
        ``dy/ds`` (m/m, rad/m).
    d2_ds2 : (K, p) ndarray
        ``d2y/ds2`` (1/m, rad/m^2).
    """

    pose: np.ndarray
    d_ds: np.ndarray
    d2_ds2: np.ndarray


# -- orientation along a line or an arc ------------------------------------------------------------

class _Orientation:
    """Orientation part of a primitive, as a function of sigma in [0, 1] (uniform in s)."""

    def __init__(self, mode: str, ea: np.ndarray, eb: np.ndarray) -> None:
        self.mode = mode
        self.ea = np.asarray(ea, dtype=float).copy()
        if mode == "slerp":
            ra = Rotation.from_euler("xyz", self.ea)
            rb = Rotation.from_euler("xyz", np.asarray(eb, dtype=float))
            self._ra = ra
            self.rvec = (ra.inv() * rb).as_rotvec()  # body-frame rotation vector, |rvec| <= pi
            self.angle = float(np.linalg.norm(self.rvec))
            n = max(8, int(np.ceil(self.angle / 0.05)))
            sig = np.linspace(0.0, 1.0, n + 1)
            tab = np.unwrap(self._raw(sig), axis=0)
            tab += _TWO_PI * np.round((self.ea - tab[0]) / _TWO_PI)
            self._sig, self._tab = sig, tab
            self.eb = tab[-1].copy()
        elif mode == "linear":
            self.eb = np.asarray(eb, dtype=float).copy()
            self.angle = float(np.linalg.norm(self.eb - self.ea))
        else:
            self.eb = self.ea.copy()
            self.angle = 0.0

    def _raw(self, sig: np.ndarray) -> np.ndarray:
        rot = self._ra * Rotation.from_rotvec(sig[:, None] * self.rvec[None, :])
        return rot.as_euler("xyz")

    def eval(self, sig: np.ndarray, length: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Angles (K, 3), d/ds, d2/ds2 for sigma (K,) on a primitive of ``length`` (m)."""
        k = sig.size
        if self.mode == "linear":
            d = (self.eb - self.ea) / length
            return self.ea + sig[:, None] * (self.eb - self.ea), np.tile(d, (k, 1)), np.zeros((k, 3))
        if self.mode == "none" or self.angle == 0.0:
            return np.tile(self.ea, (k, 1)), np.zeros((k, 3)), np.zeros((k, 3))
        e = self._raw(sig)
        ref = np.column_stack([np.interp(sig, self._sig, self._tab[:, i]) for i in range(3)])
        e += _TWO_PI * np.round((ref - e) / _TWO_PI)
        # world angular rate per unit sigma: omega = R(sigma) rvec; E(e) de/dsigma = omega; d omega = 0
        R = Rotation.from_euler("xyz", e).as_matrix()
        omega = R @ self.rvec
        E = euler_rate_matrix(e)
        de = np.linalg.solve(E, omega[..., None])[..., 0]
        b, c = e[:, 1], e[:, 2]
        db, dc = de[:, 1], de[:, 2]
        dE0 = np.column_stack([
            -np.sin(c) * np.cos(b) * dc - np.cos(c) * np.sin(b) * db,
            np.cos(c) * np.cos(b) * dc - np.sin(c) * np.sin(b) * db,
            -np.cos(b) * db,
        ])  # fmt: skip
        dE1 = np.column_stack([-np.cos(c) * dc, -np.sin(c) * dc, np.zeros(k)])
        rhs = dE0 * de[:, :1] + dE1 * de[:, 1:2]
        dde = -np.linalg.solve(E, rhs[..., None])[..., 0]
        return e, de / length, dde / (length * length)


# -- pieces ----------------------------------------------------------------------------------------

class _Piece:
    """A path piece in full 6-D poses over ``s`` in ``[0, length]``."""

    kind = ""
    length = 0.0

    def eval6(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError


class _Primitive(_Piece):
    """Line or arc: position ``p(sigma)`` plus orientation, ``sigma = s / length``."""

    def __init__(self, orientation: _Orientation, pos_length: float, rotation_length: float) -> None:
        self.orient = orientation
        self.pos_length = float(pos_length)
        self.length = float(np.hypot(pos_length, rotation_length * orientation.angle))

    def _pos(self, sig: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def eval6(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        L = self.length
        sig = np.clip(s / L, 0.0, 1.0)
        p, dp, ddp = self._pos(sig)
        e, de, dde = self.orient.eval(sig, L)
        return (np.hstack([p, e]), np.hstack([dp / L, de]), np.hstack([ddp / (L * L), dde]))

    @property
    def start6(self) -> np.ndarray:
        return self.eval6(np.zeros(1))[0][0]

    @property
    def end6(self) -> np.ndarray:
        return self.eval6(np.full(1, self.length))[0][0]


class LinePiece(_Primitive):
    """Straight line from ``pa`` to ``pb`` (m) with the orientation interpolated.

    Parameters
    ----------
    pa, pb : (3,) array_like, m
    orientation : _Orientation
    rotation_length : float, m/rad
    """

    kind = "line"

    def __init__(self, pa: np.ndarray, pb: np.ndarray, orientation: _Orientation,
                 rotation_length: float) -> None:  # fmt: skip
        self.pa = np.asarray(pa, dtype=float).copy()
        self.pb = np.asarray(pb, dtype=float).copy()
        super().__init__(orientation, float(np.linalg.norm(self.pb - self.pa)), rotation_length)

    def _pos(self, sig):
        d = self.pb - self.pa
        k = sig.size
        return self.pa + sig[:, None] * d, np.tile(d, (k, 1)), np.zeros((k, 3))


class ArcPiece(_Primitive):
    """Circular arc (helix or, within the radius tolerance, spiral) about ``centre`` and ``normal``.

    ``p(sigma) = c + r(sigma) (cos(phi) e1 + sin(phi) e2) + h(sigma) n`` with
    ``phi = sigma dphi`` (positive: right-handed about ``n``), ``r`` and ``h``
    linear in sigma from the start to the end point.

    Parameters
    ----------
    pa, pb : (3,) array_like, m
        Start and end points.
    centre : (3,) array_like, m
        A point on the axis.
    normal : (3,) array_like
        Axis direction (normalised here).
    dphi : float, rad
        Swept angle, signed about ``normal`` (``|dphi|`` up to several turns).
    orientation : _Orientation
    rotation_length : float, m/rad
    """

    kind = "arc"

    def __init__(self, pa, pb, centre, normal, dphi: float, orientation: _Orientation,
                 rotation_length: float) -> None:  # fmt: skip
        pa, pb, c = (np.asarray(v, dtype=float) for v in (pa, pb, centre))
        n = np.asarray(normal, dtype=float)
        n = n / np.linalg.norm(n)
        ha, hb = float((pa - c) @ n), float((pb - c) @ n)
        ua = (pa - c) - ha * n
        ub = (pb - c) - hb * n
        ra, rb = float(np.linalg.norm(ua)), float(np.linalg.norm(ub))
        if ra <= 0.0 or rb <= 0.0:
            raise MotionError("arc: start or end point lies on the arc's axis (radius 0)")
        self.centre, self.n = c.copy(), n
        self.e1 = ua / ra
        self.e2 = np.cross(n, self.e1)
        self.ra, self.rb, self.ha, self.hb = ra, rb, ha, hb
        self.dphi = float(dphi)
        self.radius = 0.5 * (ra + rb)
        pos_len = float(np.sqrt((self.radius * self.dphi) ** 2 + (hb - ha) ** 2 + (rb - ra) ** 2))
        super().__init__(orientation, pos_len, rotation_length)
        self.pa, self.pb = pa.copy(), self._pos(np.ones(1))[0][0]

    def _pos(self, sig):
        phi = sig * self.dphi
        r = self.ra + sig * (self.rb - self.ra)
        h = self.ha + sig * (self.hb - self.ha)
        dr, dh, w = self.rb - self.ra, self.hb - self.ha, self.dphi
        cs, sn = np.cos(phi)[:, None], np.sin(phi)[:, None]
        radial = cs * self.e1 + sn * self.e2
        tangent = -sn * self.e1 + cs * self.e2
        p = self.centre + r[:, None] * radial + h[:, None] * self.n
        dp = dr * radial + (r * w)[:, None] * tangent + dh * self.n
        ddp = 2.0 * dr * w * tangent - (r * w * w)[:, None] * radial
        return p, dp, ddp


class BlendPiece(_Piece):
    """Quintic polynomial in ``s`` over ``[0, length]`` with given end values and derivatives.

    Parameters
    ----------
    y0, d0, dd0, y1, d1, dd1 : (6,) array_like
        Pose, ``dy/ds`` and ``d2y/ds2`` at both ends.
    length : float, m
    """

    kind = "blend"

    def __init__(self, y0, d0, dd0, y1, d1, dd1, length: float) -> None:
        S = float(length)
        self.length = S
        y0, y1 = np.asarray(y0, float), np.asarray(y1, float)
        D0, D1 = np.asarray(d0, float) * S, np.asarray(d1, float) * S
        E0, E1 = np.asarray(dd0, float) * S * S, np.asarray(dd1, float) * S * S
        dy = y1 - y0
        self.c = np.array([
            y0, D0, 0.5 * E0,
            10.0 * dy - 6.0 * D0 - 4.0 * D1 - 1.5 * E0 + 0.5 * E1,
            -15.0 * dy + 8.0 * D0 + 7.0 * D1 + 1.5 * E0 - E1,
            6.0 * dy - 3.0 * D0 - 3.0 * D1 - 0.5 * E0 + 0.5 * E1,
        ])  # fmt: skip
        # quintic Bezier control points (for the deviation bound)
        self.control_points = np.array([y0, y0 + D0 / 5, y0 + 2 * D0 / 5 + E0 / 20,
                                        y1 - 2 * D1 / 5 + E1 / 20, y1 - D1 / 5, y1])  # fmt: skip

    def eval6(self, s):
        S = self.length
        u = np.clip(s / S, 0.0, 1.0)[:, None]
        c = self.c
        y = c[0] + u * (c[1] + u * (c[2] + u * (c[3] + u * (c[4] + u * c[5]))))
        d = c[1] + u * (2 * c[2] + u * (3 * c[3] + u * (4 * c[4] + u * 5 * c[5])))
        dd = 2 * c[2] + u * (6 * c[3] + u * (12 * c[4] + u * 20 * c[5]))
        return y, d / S, dd / (S * S)


# -- spans and the path ----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Span:
    """A window ``[lo, lo + length]`` of a piece, traversed at most at ``speed``.

    Attributes
    ----------
    piece : LinePiece, ArcPiece or BlendPiece
    lo, length : float, m
        Start of the window on the piece and its length in ``s``.
    speed : float or None, m/s
        Programmed path speed (None: the planner's limit).
    eta0, eta1 : float or None
        Preload parameter at the start and end (linear in between; equal except in blends).
    source : str
        Where the span came from (``"file:line"``, ``"waypoint 3"``) for messages.
    """

    piece: _Piece
    lo: float
    length: float
    speed: float | None = None
    eta0: float | None = None
    eta1: float | None = None
    source: str = ""

    @property
    def kind(self) -> str:
        """``"line"``, ``"arc"`` or ``"blend"``."""
        return self.piece.kind

    def eval6(self, s_local: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Full poses (K, 6) and derivatives at local ``s`` in ``[0, length]``."""
        return self.piece.eval6(self.lo + np.clip(s_local, 0.0, self.length))


class Path:
    """A chain of spans from ``start``, with stops and dwells at joints.

    Parameters
    ----------
    motion_pattern : {"3R3T", "1R2T", "3T", "2T"}
    start : (6,) array_like
        Full start pose ``[x, y, z, alpha, beta, gamma]`` (m, rad).
    spans : sequence of Span
        Contiguous: each starts where the previous ends.
    stop_after : sequence of bool
        Per joint (``len(spans) - 1``): the motion stops there (a corner
        without a blend, or a dwell).
    dwell_after : sequence of float, s
        Rest per joint.
    dwell_start, dwell_end : float, s
        Rest before the first and after the last span.

    Notes
    -----
    Build paths with :func:`cablerobot.motion.waypoints.build_path` (or the G-code
    and waypoint-file readers) rather than by hand.
    """

    def __init__(self, motion_pattern: str, start: np.ndarray, spans: list[Span], stop_after: list[bool],
                 dwell_after: list[float], dwell_start: float = 0.0,
                 dwell_end: float = 0.0) -> None:  # fmt: skip
        if motion_pattern not in MOTION_PATTERNS:
            raise MotionError(f"path: unknown motion pattern {motion_pattern!r}")
        if len(stop_after) != max(len(spans) - 1, 0) or len(dwell_after) != len(stop_after):
            raise MotionError("path: need one stop flag and one dwell per joint between spans")
        self.motion_pattern = motion_pattern
        self.indices = list(MOTION_PATTERNS[motion_pattern][1])
        self.start6 = np.asarray(start, dtype=float).copy()
        self.spans: tuple[Span, ...] = tuple(spans)
        self.stop_after = tuple(bool(v) for v in stop_after)
        self.dwell_after = tuple(float(v) for v in dwell_after)
        self.dwell_start = float(dwell_start)
        self.dwell_end = float(dwell_end)
        lengths = np.array([sp.length for sp in self.spans])
        self.s_start = np.concatenate([[0.0], np.cumsum(lengths)])  # (n + 1,)
        self.length = float(self.s_start[-1])
        self.has_eta = any(sp.eta0 is not None for sp in self.spans)

    @property
    def pose_size(self) -> int:
        """Entries of a pose."""
        return len(self.indices)

    @property
    def start(self) -> np.ndarray:
        """Start pose (p,) in the robot's convention."""
        return self.start6[self.indices].copy()

    def span_index(self, s: np.ndarray) -> np.ndarray:
        """Index of the span holding each ``s`` (K,) (a joint belongs to the span after it)."""
        n = len(self.spans)
        return np.clip(np.searchsorted(self.s_start, s, side="right") - 1, 0, max(n - 1, 0))

    def evaluate_full(self, s: np.ndarray | float) -> PathPoint:
        """Full poses (K, 6) ``[x, y, z, alpha, beta, gamma]`` and their ``s``-derivatives.

        Parameters
        ----------
        s : (K,) array_like or float, m
            Clipped to ``[0, length]``.

        Returns
        -------
        PathPoint
        """
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)).ravel(), 0.0, self.length)
        k = s.size
        y = np.tile(self.start6, (k, 1))
        d, dd = np.zeros((k, 6)), np.zeros((k, 6))
        if not self.spans:
            return PathPoint(y, d, dd)
        idx = self.span_index(s)
        for i in np.unique(idx):
            m = idx == i
            y[m], d[m], dd[m] = self.spans[i].eval6(s[m] - self.s_start[i])
        return PathPoint(y, d, dd)

    def evaluate(self, s: np.ndarray | float) -> PathPoint:
        """Poses (K, p) in the robot's convention and their ``s``-derivatives.

        Parameters
        ----------
        s : (K,) array_like or float, m
            Path parameter, clipped to ``[0, length]``.

        Returns
        -------
        PathPoint
            ``pose``, ``d_ds`` and ``d2_ds2``, each (K, p).

        Examples
        --------
        >>> from cablerobot.motion.waypoints import LineTo, build_path
        >>> path = build_path([0.0, 0.0], [LineTo([3.0, 4.0])], "2T")
        >>> path.length, path.evaluate(2.5).pose.tolist(), path.evaluate(2.5).d_ds.tolist()
        (5.0, [[1.5, 2.0]], [[0.6, 0.8]])
        """
        pt = self.evaluate_full(s)
        return PathPoint(pt.pose[:, self.indices], pt.d_ds[:, self.indices], pt.d2_ds2[:, self.indices])

    def eta(self, s: np.ndarray | float) -> np.ndarray | None:
        """Preload parameter (K,) at ``s`` (None if no span has one)."""
        if not self.has_eta:
            return None
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)).ravel(), 0.0, self.length)
        idx = self.span_index(s)
        e0 = np.array([sp.eta0 for sp in self.spans], dtype=float)[idx]
        e1 = np.array([sp.eta1 for sp in self.spans], dtype=float)[idx]
        lengths = np.array([sp.length for sp in self.spans])[idx]
        x = np.clip((s - self.s_start[idx]) / lengths, 0.0, 1.0)
        return e0 + x * (e1 - e0)

    @property
    def end(self) -> np.ndarray:
        """End pose (p,)."""
        return self.evaluate(self.length).pose[0]

    def joints(self) -> np.ndarray:
        """``s`` of the joints between spans ``(n - 1,)`` (m)."""
        return self.s_start[1:-1].copy()

    def __repr__(self) -> str:
        kinds = [sp.kind for sp in self.spans]
        return (f"Path({self.motion_pattern}, length={self.length:.6g} m, spans={len(kinds)} "
                f"({kinds.count('line')} lines, {kinds.count('arc')} arcs, {kinds.count('blend')} blends), "
                f"stops={sum(self.stop_after)})")  # fmt: skip
