"""Timing a geometric path with velocity, acceleration and jerk limits (ruckig along ``s``).

The path parameter ``s(t)`` is planned span by span (:class:`~.path.Span`) with
`ruckig <https://github.com/pantor/ruckig>`_ (one degree of freedom, time-optimal,
jerk-limited): span ``i`` goes from ``s = 0`` at speed ``u_i`` to ``s = L_i`` at
speed ``u_{i+1}``, with zero path acceleration at both ends, under

* ``|ds/dt| <= v_i``: the lowest of the span's programmed ``speed``, ``v_max``,
  the per-axis pose-rate limits mapped to the path, ``v_axis[j] / max |dy_j/ds|``,
  and the normal-acceleration limits of curved spans, ``sqrt(a_normal / max |d2r/ds2|)``
  (position part, m/s^2) and ``sqrt(a_axis[j] / max |d2y_j/ds2|)``, each maximum
  taken over 33 points of the span;
* ``|d2s/dt2| <= a_max`` and ``|d3s/dt3| <= j_max``, ``ds/dt >= 0``.

The joint speeds ``u`` are zero at the ends, at stops and dwells, at most the
lower of the two spans' ``v`` elsewhere, and reduced by a backward and a forward
pass so that each span can change speed within 90 % of its length (the
distance of the fastest jerk-limited speed change, which is its shortest).

The poses follow by the chain rule: ``dy/dt = y'(s) s_dot``,
``d2y/dt2 = y''(s) s_dot^2 + y'(s) s_ddot``. The path acceleration and jerk
limits bound the tangential part; the normal part is bounded through the speed
limit above; a pose-axis jerk is not bounded separately.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cablerobot.motion._errors import MotionError
from cablerobot.motion.path import Path
from cablerobot.motion.timed import TimedTrajectory

__all__ = ["PathLimits", "PathTiming", "plan_timing", "time_path"]

_SAMPLES = 33


@dataclass(frozen=True)
class PathLimits:
    """Limits of the path motion.

    Attributes
    ----------
    v_max : float, m/s
        Path speed ``ds/dt``.
    a_max : float, m/s^2
        Path acceleration ``d2s/dt2``.
    j_max : float, m/s^3
        Path jerk ``d3s/dt3``.
    v_axis : (p,) array_like or None
        Per pose entry, the largest ``|dy_j/dt|`` (m/s, rad/s).
    a_axis : (p,) array_like or None
        Per pose entry, the largest normal part ``|d2y_j/ds2| s_dot^2`` (m/s^2, rad/s^2).
    a_normal : float or None, m/s^2
        Largest normal (centripetal) acceleration of the position (default ``a_max``).
    """

    v_max: float
    a_max: float
    j_max: float
    v_axis: tuple[float, ...] | None = None
    a_axis: tuple[float, ...] | None = None
    a_normal: float | None = None

    def __post_init__(self) -> None:
        for name in ("v_max", "a_max", "j_max"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0.0):
                raise MotionError(f"limits: {name} must be a number > 0, got {v!r}")
        if self.a_normal is not None and not (math.isfinite(self.a_normal) and self.a_normal > 0.0):
            raise MotionError(f"limits: a_normal must be > 0, got {self.a_normal!r}")
        for name in ("v_axis", "a_axis"):
            v = getattr(self, name)
            if v is None:
                continue
            arr = np.asarray(v, dtype=float).ravel()
            if not np.all(np.isfinite(arr) & (arr > 0.0)):
                raise MotionError(f"limits: {name} must be numbers > 0, got {v!r}")
            object.__setattr__(self, name, tuple(float(x) for x in arr))


class PathTiming:
    """``s(t)`` of a path: a chain of constant-jerk phases.

    Attributes
    ----------
    path : Path
    duration : float, s
    span_start : (n,) ndarray, s
        Time each span starts.
    span_duration : (n,) ndarray, s
    speed_limit : (n,) ndarray, m/s
        ``ds/dt`` limit per span.
    joint_speed : (n + 1,) ndarray, m/s
        Path speed at the span boundaries.
    """

    def __init__(self, path: Path, phases: np.ndarray, duration: float, span_start, span_duration,
                 speed_limit, joint_speed) -> None:  # fmt: skip
        self.path = path
        self._ph = phases  # columns: t0, s0, v0, a0, j
        self.duration = float(duration)
        self.span_start = np.asarray(span_start, dtype=float)
        self.span_duration = np.asarray(span_duration, dtype=float)
        self.speed_limit = np.asarray(speed_limit, dtype=float)
        self.joint_speed = np.asarray(joint_speed, dtype=float)

    def state(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``s``, ``ds/dt``, ``d2s/dt2``, ``d3s/dt3`` at times ``t`` (K,) (held before 0 and after the end).

        Returns
        -------
        tuple of four (K,) ndarray
            m, m/s, m/s^2, m/s^3.
        """
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)).ravel(), 0.0, self.duration)
        ph = self._ph
        i = np.clip(np.searchsorted(ph[:, 0], t, side="right") - 1, 0, len(ph) - 1)
        tau = t - ph[i, 0]
        s0, v0, a0, j = ph[i, 1], ph[i, 2], ph[i, 3], ph[i, 4]
        s = s0 + tau * (v0 + tau * (a0 / 2.0 + tau * j / 6.0))
        v = v0 + tau * (a0 + tau * j / 2.0)
        a = a0 + tau * j
        return np.clip(s, 0.0, self.path.length), v, a, j.copy()


def _change_time(dv: float, a: float, j: float) -> float:
    """Duration of the fastest speed change by ``dv`` starting and ending at zero acceleration."""
    dv = abs(dv)
    return dv / a + a / j if dv >= a * a / j else 2.0 * math.sqrt(dv / j)


def _reach(v_from: float, dist: float, a: float, j: float, cap: float) -> float:
    """Largest speed (<= cap) reachable from ``v_from`` within ``dist`` (the change being the fastest)."""
    if 0.5 * (v_from + cap) * _change_time(cap - v_from, a, j) <= dist:
        return cap
    lo, hi = v_from, cap
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if 0.5 * (v_from + mid) * _change_time(mid - v_from, a, j) <= dist:
            lo = mid
        else:
            hi = mid
    return lo


def _speed_limits(path: Path, limits: PathLimits) -> np.ndarray:
    pos = [k for k, i in enumerate(path.indices) if i < 3]
    a_normal = limits.a_normal if limits.a_normal is not None else limits.a_max
    out = np.empty(len(path.spans))
    for k, sp in enumerate(path.spans):
        s = np.linspace(0.0, sp.length, _SAMPLES)
        _, d6, dd6 = sp.eval6(s)
        d, dd = d6[:, path.indices], dd6[:, path.indices]
        v = min(limits.v_max, sp.speed if sp.speed is not None else math.inf)
        curv = float(np.max(np.linalg.norm(dd[:, pos], axis=1))) if pos else 0.0
        if curv > 1e-12:
            v = min(v, math.sqrt(a_normal / curv))
        if limits.v_axis is not None:
            for jx, lim in enumerate(_axis(limits.v_axis, path, "v_axis")):
                m = float(np.max(np.abs(d[:, jx])))
                if m > 1e-12:
                    v = min(v, lim / m)
        if limits.a_axis is not None:
            for jx, lim in enumerate(_axis(limits.a_axis, path, "a_axis")):
                m = float(np.max(np.abs(dd[:, jx])))
                if m > 1e-12:
                    v = min(v, math.sqrt(lim / m))
        out[k] = v
    return out


def _axis(values: tuple[float, ...], path: Path, name: str) -> tuple[float, ...]:
    if len(values) != path.pose_size:
        raise MotionError(f"limits: {name} has {len(values)} values, the poses have {path.pose_size}")
    return values


def _ruckig_span(length: float, u0: float, u1: float, vcap: float, limits: PathLimits):
    """Phases (t, s0, v0, a0, j) of one span, or None if ruckig fails or leaves [0, length]."""
    try:
        from ruckig import InputParameter, Result, Ruckig, Trajectory
    except ImportError:
        raise ImportError("timing a path needs ruckig: pip install 'cablerobot[motion]'") from None

    inp = InputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [u0], [0.0]
    inp.target_position, inp.target_velocity, inp.target_acceleration = [length], [u1], [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [vcap], [limits.a_max], [limits.j_max]
    inp.min_velocity = [0.0]
    traj = Trajectory(1)
    res = Ruckig(1).calculate(inp, traj)
    if res not in (Result.Working, Result.Finished):
        return None
    ext = traj.position_extrema[0]
    tol = 1e-9 * max(1.0, length)
    if ext.min < -tol or ext.max > length + tol:
        return None
    prof = traj.profiles[0][0]
    if prof.brake.duration > 0.0 or prof.accel.duration > 0.0:
        return None
    rows = []
    t0 = 0.0
    for k in range(7):
        if prof.t[k] > 0.0:
            rows.append((t0, prof.p[k], prof.v[k], prof.a[k], prof.j[k]))
            t0 += prof.t[k]
    if not rows:
        rows.append((0.0, 0.0, u0, 0.0, 0.0))
    return np.array(rows), float(traj.duration)


def plan_timing(path: Path, limits: PathLimits) -> PathTiming:
    """The jerk-limited timing ``s(t)`` of ``path`` (see the module notes).

    Parameters
    ----------
    path : Path
    limits : PathLimits

    Returns
    -------
    PathTiming

    Raises
    ------
    MotionError
        If ruckig finds no profile for a span even at rest-to-rest (should not happen).
    """
    n = len(path.spans)
    vcap = _speed_limits(path, limits)
    a, j = limits.a_max, limits.j_max
    u = np.zeros(n + 1)
    for k in range(1, n):
        u[k] = 0.0 if path.stop_after[k - 1] else min(vcap[k - 1], vcap[k])
    lengths = np.array([sp.length for sp in path.spans])
    for k in range(n - 1, -1, -1):  # backward: decelerate in time
        u[k] = min(u[k], _reach(u[k + 1], 0.9 * lengths[k], a, j, u[k]))
    for k in range(n):  # forward: accelerate in time
        u[k + 1] = min(u[k + 1], _reach(u[k], 0.9 * lengths[k], a, j, u[k + 1]))
    results: list = [None] * n
    for _ in range(200):
        for k in range(n):
            if results[k] is None:
                results[k] = _ruckig_span(lengths[k], u[k], u[k + 1], vcap[k], limits)
        failed = [k for k in range(n) if results[k] is None]
        if not failed:
            break
        stuck = [k for k in failed if u[k] == 0.0 and u[k + 1] == 0.0]
        if stuck:
            bad = path.spans[stuck[0]]
            msg = f"timing: ruckig finds no profile for span {bad.source!r} (length {bad.length:.6g} m)"
            raise MotionError(msg)
        for k in failed:  # lower the joint speeds of a failed span and re-plan its neighbours
            for q in (k, k + 1):
                if u[q] > 0.0:
                    u[q] = 0.0 if u[q] < 1e-9 else 0.5 * u[q]
                    for r in (q - 1, q):
                        if 0 <= r < n:
                            results[r] = None
    else:
        raise MotionError("timing: joint speeds did not settle")

    phases = []
    t = path.dwell_start
    if t > 0.0:
        phases.append((0.0, 0.0, 0.0, 0.0, 0.0))
    span_start, span_dur = np.zeros(n), np.zeros(n)
    for k in range(n):
        rows, dur = results[k]
        span_start[k], span_dur[k] = t, dur
        rows = rows.copy()
        rows[:, 0] += t
        rows[:, 1] += path.s_start[k]
        phases.extend(map(tuple, rows))
        t += dur
        dwell = path.dwell_after[k] if k < n - 1 else path.dwell_end
        if dwell > 0.0:
            phases.append((t, path.s_start[k + 1], 0.0, 0.0, 0.0))
            t += dwell
    phases.append((t, path.length, 0.0, 0.0, 0.0))  # at rest at the end
    return PathTiming(path, np.array(phases, dtype=float), t, span_start, span_dur, vcap, u)


def time_path(path: Path, limits: PathLimits, rate_hz: float) -> TimedTrajectory:
    """Time ``path`` and sample it at the control rate.

    Parameters
    ----------
    path : Path
    limits : PathLimits
    rate_hz : float, Hz

    Returns
    -------
    TimedTrajectory
        Samples at ``n / rate_hz`` from 0 to at or just after the end (at rest),
        with ``eta`` if the path has one.

    Examples
    --------
    >>> from cablerobot.motion.waypoints import LineTo, build_path
    >>> path = build_path([0.0, 0.0, 1.0], [LineTo([0.5, 0.0, 1.0])], "3T")
    >>> tr = time_path(path, PathLimits(v_max=0.5, a_max=1.0, j_max=10.0), rate_hz=100.0)
    >>> tr.poses[-1].tolist(), bool(np.all(np.abs(tr.velocities[:, 0]) <= 0.5 + 1e-12))
    ([0.5, 0.0, 1.0], True)
    """
    if not (np.isfinite(rate_hz) and rate_hz > 0.0):
        raise MotionError(f"timing: rate_hz must be > 0, got {rate_hz!r}")
    timing = plan_timing(path, limits)
    n = math.ceil(timing.duration * rate_hz * (1.0 - 1e-12))
    t = np.arange(n + 1) / rate_hz
    s, sd, sdd, _ = timing.state(t)
    pt = path.evaluate(s)
    v = pt.d_ds * sd[:, None]
    acc = pt.d2_ds2 * (sd * sd)[:, None] + pt.d_ds * sdd[:, None]
    return TimedTrajectory(t, pt.pose, v, acc, path.eta(s), path.motion_pattern)
