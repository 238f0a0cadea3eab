"""Per-cable force controller: PID with output limit and anti-windup."""

from __future__ import annotations

import numpy as np

from cablerobot.control._kernels import kernels as _kernels
from cablerobot.errors import ModelError

__all__ = ["ForcePID"]


class ForcePID:
    """Discrete PID on the force error of each cable.

    ``u = Kp e + Ki integral(e) + Kd de_f/dt``, limited to ``|u| <= output_limit``.
    The integral is frozen for a cable whose output is saturated in the
    direction of its error (conditional integration), so it does not wind up.
    The derivative acts on the error through a first-order filter of time
    constant ``derivative_filter``.

    The output is in the units of the gains times newtons (here rad/s of the
    motor); the caller maps it to the drive command with its sign convention.

    Parameters
    ----------
    m : int
        Number of cables.
    kp : float, (rad/s)/N
    ki : float, (rad/s)/(N s)
    kd : float, (rad/s) s/N
    output_limit : float, rad/s
    dt : float, s
        Controller period.
    derivative_filter : float, s

    Examples
    --------
    >>> import numpy as np
    >>> pid = ForcePID(2, kp=0.01, ki=1.0, output_limit=5.0, dt=1e-3)
    >>> pid.update(np.array([100.0, -1000.0])).round(3).tolist()
    [1.1, -5.0]
    """

    def __init__(
        self,
        m: int,
        kp: float,
        ki: float,
        kd: float = 0.0,
        output_limit: float = 20.0,
        dt: float = 1e-3,
        derivative_filter: float = 5e-3,
    ) -> None:
        for name, v in (("kp", kp), ("ki", ki), ("kd", kd), ("derivative_filter", derivative_filter)):
            if not (np.isfinite(v) and v >= 0.0):
                raise ModelError(f"ForcePID: {name} must be finite and >= 0, got {v!r}")
        if not (np.isfinite(output_limit) and output_limit > 0.0):
            raise ModelError(f"ForcePID: output_limit must be > 0, got {output_limit!r}")
        if not dt > 0.0:
            raise ModelError(f"ForcePID: dt must be > 0, got {dt!r}")
        self.m = int(m)
        self.kp, self.ki, self.kd = float(kp), float(ki), float(kd)
        self.output_limit = float(output_limit)
        self.dt = float(dt)
        self._alpha = dt / (dt + derivative_filter)
        self.integral = np.zeros(self.m)
        self._ef = np.zeros(self.m)
        self._started = False
        self._u = np.zeros(self.m)
        self._all = np.ones(self.m, dtype=np.uint8)
        self._kernel = _kernels()["pid_update"]

    def reset(self) -> None:
        """Clear the integral and derivative states."""
        self.integral[:] = 0.0
        self._ef[:] = 0.0
        self._started = False

    def update(self, error: np.ndarray, active: np.ndarray | None = None) -> np.ndarray:
        """One cycle: the limited output ``(m,)`` for the error ``(m,)`` (N).

        Parameters
        ----------
        error : (m,) ndarray, N
        active : (m,) ndarray of uint8, optional
            Cables with 0 are left out of the loop (output 0, states frozen).

        The returned array is reused by the next call.
        """
        if active is None:
            active = self._all
        err = error if type(error) is np.ndarray and error.dtype == np.float64 else np.asarray(error, float)
        self._kernel(
            err,
            self.kp,
            self.ki,
            self.kd,
            self.dt,
            self._alpha,
            self.output_limit,
            self.integral,
            self._ef,
            self._started,
            active,
            self._u,
        )
        self._started = True
        return self._u
