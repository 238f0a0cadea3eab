"""Point-to-point trajectories in pose space and the preload-parameter schedule.

A :class:`Trajectory` is a sequence of phases: moves from one pose to the
next along a straight line in pose space (position and Euler angles) with a
quintic time law ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` (zero velocity and
acceleration at both ends; peak rate ``1.875 / T``), and dwell phases at rest.
A move's duration follows from the path speed: ``T = 1.875 |dr| / v`` (peak
speed ``v``), at least ``1.875 max|d angle| / omega`` and ``min_duration``.

An :class:`EtaSchedule` gives ``eta(t)`` through knots ``(t_k, eta_k)``:
between two knots eta moves from one value to the next along a smoothstep
``3 x^2 - 2 x^3`` (constant where the values are equal), constant before the
first and after the last knot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cablerobot.errors import ScenarioError

__all__ = ["EtaSchedule", "Phase", "Trajectory", "quintic"]

_PEAK = 1.875  # peak of ds/dtau for the quintic law


def quintic(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quintic time law ``s`` and ``ds/dtau`` for ``tau`` clipped to [0, 1].

    Examples
    --------
    >>> s, ds = quintic(np.array([0.0, 0.5, 1.0]))
    >>> s.tolist(), ds.tolist()
    ([0.0, 0.5, 1.0], [0.0, 1.875, 0.0])
    """
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2
    return s, ds


@dataclass(frozen=True)
class Phase:
    """One phase of a trajectory: a move (``start != end``) or a dwell.

    Attributes
    ----------
    t_start, duration : float, s
    start, end : (6,) ndarray
        Poses ``[x, y, z, alpha, beta, gamma]`` (m, rad).
    """

    t_start: float
    duration: float
    start: np.ndarray
    end: np.ndarray

    @property
    def t_end(self) -> float:
        """End time (s)."""
        return self.t_start + self.duration

    @property
    def is_dwell(self) -> bool:
        """True if the platform rests during the phase."""
        return bool(np.array_equal(self.start, self.end))


class Trajectory:
    """Moves and dwells starting from ``start`` at time 0.

    Parameters
    ----------
    start : (6,) array_like
        Initial pose (m, rad).
    steps : sequence of (pose (6,), duration or None, dwell)
        Each step moves to ``pose`` (in ``duration`` seconds, or from the speeds
        if None), then rests ``dwell`` seconds there. A pose equal to the
        previous one gives a pure dwell.
    path_speed : float, m/s
        Peak translational speed of a move (default 0.34).
    angular_speed : float, rad/s
        Peak Euler-angle rate of a move.
    min_duration : float, s
        Shortest move.
    initial_dwell : float, s
        Rest at ``start`` before the first move.

    Examples
    --------
    >>> traj = Trajectory([0, 0, 1, 0, 0, 0], [([0.34, 0, 1, 0, 0, 0], None, 1.0)], initial_dwell=1.0)
    >>> round(traj.duration, 4)
    3.875
    >>> traj.poses(np.array([0.0, 3.875]))[:, 0].tolist()
    [0.0, 0.34]
    """

    def __init__(
        self,
        start: np.ndarray,
        steps: list[tuple[np.ndarray, float | None, float]],
        *,
        path_speed: float = 0.34,
        angular_speed: float = 0.5,
        min_duration: float = 0.5,
        initial_dwell: float = 0.0,
    ) -> None:
        if not (path_speed > 0.0 and angular_speed > 0.0 and min_duration > 0.0 and initial_dwell >= 0.0):
            raise ScenarioError("trajectory: speeds and min_duration must be > 0, initial_dwell >= 0")
        cur = np.asarray(start, dtype=float).copy()
        if cur.shape != (6,) or not np.all(np.isfinite(cur)):
            raise ScenarioError(f"trajectory: start must be 6 finite values, got {cur}")
        phases: list[Phase] = []
        t = 0.0
        if initial_dwell > 0.0:
            phases.append(Phase(0.0, float(initial_dwell), cur.copy(), cur.copy()))
            t = float(initial_dwell)
        for k, (pose, duration, dwell) in enumerate(steps):
            target = np.asarray(pose, dtype=float)
            if target.shape != (6,) or not np.all(np.isfinite(target)):
                raise ScenarioError(f"trajectory: step {k}: pose must be 6 finite values, got {target}")
            if dwell < 0.0:
                raise ScenarioError(f"trajectory: step {k}: dwell must be >= 0, got {dwell}")
            if not np.array_equal(target, cur):
                if duration is None:
                    dr = float(np.linalg.norm(target[:3] - cur[:3]))
                    da = float(np.max(np.abs(target[3:] - cur[3:])))
                    duration = max(_PEAK * dr / path_speed, _PEAK * da / angular_speed, min_duration)
                elif not duration > 0.0:
                    raise ScenarioError(f"trajectory: step {k}: duration must be > 0, got {duration}")
                phases.append(Phase(t, float(duration), cur.copy(), target.copy()))
                t += float(duration)
                cur = target
            if dwell > 0.0:
                phases.append(Phase(t, float(dwell), cur.copy(), cur.copy()))
                t += float(dwell)
        self.start = np.asarray(start, dtype=float).copy()
        self.phases: tuple[Phase, ...] = tuple(phases)
        self.duration = t
        self.end = cur.copy()
        self._t0 = np.array([p.t_start for p in phases])
        self._T = np.array([p.duration for p in phases])
        self._a = np.array([p.start for p in phases]).reshape(-1, 6)
        self._b = np.array([p.end for p in phases]).reshape(-1, 6)

    def _locate(self, t: np.ndarray) -> np.ndarray:
        idx = np.searchsorted(self._t0, t, side="right") - 1
        return np.clip(idx, 0, max(len(self.phases) - 1, 0))

    def poses(self, t: np.ndarray) -> np.ndarray:
        """Target poses ``(K, 6)`` at times ``t`` (K,) (held at the ends)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if not self.phases:
            return np.broadcast_to(self.start, (t.size, 6)).copy()
        i = self._locate(t)
        s, _ = quintic((t - self._t0[i]) / self._T[i])
        return self._a[i] + s[:, None] * (self._b[i] - self._a[i])

    def velocities(self, t: np.ndarray) -> np.ndarray:
        """Pose rates ``(K, 6)`` (m/s, rad/s of the Euler angles) at times ``t``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if not self.phases:
            return np.zeros((t.size, 6))
        i = self._locate(t)
        tau = (t - self._t0[i]) / self._T[i]
        _, ds = quintic(tau)
        ds = np.where((tau >= 0.0) & (tau <= 1.0), ds, 0.0)
        return ds[:, None] / self._T[i][:, None] * (self._b[i] - self._a[i])

    def at_rest(self, t_from: float, t_to: float) -> bool:
        """True if ``[t_from, t_to]`` lies inside dwell phases (or after the end)."""
        for p in self.phases:
            if p.is_dwell:
                continue
            if p.t_start < t_to and p.t_end > t_from:
                return False
        return True


class EtaSchedule:
    """Piecewise preload parameter with smooth ramps between knots.

    Parameters
    ----------
    times : (K,) array_like, s, strictly increasing
    values : (K,) array_like, each in [0, 1]

    Examples
    --------
    >>> sch = EtaSchedule([0.0, 10.0, 12.0], [0.2, 0.2, 0.8])
    >>> sch(np.array([5.0, 11.0, 20.0])).tolist()
    [0.2, 0.5, 0.8]
    """

    def __init__(self, times: np.ndarray, values: np.ndarray) -> None:
        times = np.asarray(times, dtype=float).ravel()
        values = np.asarray(values, dtype=float).ravel()
        if times.size == 0 or times.shape != values.shape:
            raise ScenarioError("eta schedule: need as many times as values, at least one")
        if np.any(np.diff(times) <= 0.0):
            raise ScenarioError("eta schedule: times must be strictly increasing")
        if np.any(~np.isfinite(values)) or np.any((values < 0.0) | (values > 1.0)):
            raise ScenarioError("eta schedule: values must lie in [0, 1]")
        self.times = times
        self.values = values

    def __call__(self, t: np.ndarray) -> np.ndarray:
        """``eta`` at times ``t`` (any shape)."""
        t = np.asarray(t, dtype=float)
        if self.times.size == 1:
            return np.full(t.shape, self.values[0])
        i = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.times.size - 2)
        x = np.clip((t - self.times[i]) / (self.times[i + 1] - self.times[i]), 0.0, 1.0)
        w = x * x * (3.0 - 2.0 * x)
        return self.values[i] + w * (self.values[i + 1] - self.values[i])
