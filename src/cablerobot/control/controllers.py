"""STD (position) and APC (adaptive preload) controllers with a per-cycle ``step`` API.

Both follow DESIGN.md section 1. Per cycle, for the target pose ``y_tar(t)``:

- pulley IK of ``y_tar`` in the controller's model gives the target motor
  angles ``phi_d = (l - l_0) i_G / R_D`` and ``A^T(y_tar)``;
- position loop (paper eq. 10): ``omega_q = Kv (phi_d - phi)`` (plus, if
  enabled, the velocity feed-forward ``dphi_d/dt``);
- wrench observer ``w_obs = A^T(y_tar) f_meas`` (both controllers log it).

APC adds:

- the exact preload distribution at the target pose for ``w_obs``, ``eta(t)``
  and the limits, ``f_tar = A^{T+} w_obs + N lam`` (via
  :func:`cablerobot.statics.exact.preload_exact`);
- a force PID per cable on ``f_tar - f_meas`` whose output reels in (motor
  angle decreases) when ``f_tar > f_meas``: ``omega_f = -PID(f_tar - f_meas)``;
- ``omega = omega_q + omega_f``.

Because ``A^T f_tar = w_obs = A^T f_meas``, the force error lies in the
nullspace of ``A^T``: the force loop only changes the internal preload. When
no feasible distribution exists, the best-effort forces (smallest largest
violation) are clipped into the limits, the cycle is flagged
(``feasible = False``) and the loop keeps running; a non-finite measurement is
replaced by the last finite one so that no NaN reaches the drives.
"""

from __future__ import annotations

import numpy as np

from cablerobot.control.force import ForcePID
from cablerobot.control.reference import SampledReference
from cablerobot.errors import ModelError
from cablerobot.kinematics.fast import FastRobot, fast_kinematics
from cablerobot.model.robot import Robot

__all__ = ["ApcController", "StdController"]


class StdController:
    """Plain position control through the pulley IK (paper eq. 10).

    Parameters
    ----------
    robot : Robot
        The controller's model (nominal, not the plant).
    reference : SampledReference
        Target poses and eta on the control grid.
    kv : float, 1/s
        Position gain ``Kv`` (default 16.7).
    velocity_feedforward : bool
        Add ``dphi_d/dt`` (finite difference of the target angles); off in the paper.
    dt : float, s
        Control period (default: the reference's sample period).

    Attributes (updated by every :meth:`step`, read-only for callers)
    ----------
    target_pose, phi_d, observed_wrench, eta
    forces_target : (m,) ndarray
        NaN for STD (no force target).
    feasible : bool
        Always True for STD.

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot, cable_lengths, motor_angles_from_lengths
    >>> robot = load_robot("copacabana")
    >>> y = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    >>> ref = SampledReference(0.0, 1e-3, y[None, :], np.array([0.2]))
    >>> ctl = StdController(robot, ref)
    >>> phi = motor_angles_from_lengths(robot, cable_lengths(robot, y))
    >>> bool(np.allclose(ctl.step(0.0, phi + 0.01, np.full(8, 100.0)), -0.167))
    True
    """

    name = "std"

    def __init__(
        self,
        robot: Robot,
        reference: SampledReference,
        *,
        kv: float = 16.7,
        velocity_feedforward: bool = False,
        dt: float | None = None,
    ) -> None:
        if not (np.isfinite(kv) and kv >= 0.0):
            raise ModelError(f"kv must be finite and >= 0, got {kv!r}")
        if reference.poses.shape[1] != robot.pose_size:
            raise ModelError(
                f"reference poses have {reference.poses.shape[1]} entries, "
                f"robot {robot.name!r} needs {robot.pose_size}"
            )
        self.robot = robot
        self.reference = reference
        self.kv = float(kv)
        self.velocity_feedforward = bool(velocity_feedforward)
        self.dt = float(reference.dt if dt is None else dt)
        m, n = robot.m, robot.n
        self.m, self.n = m, n
        self._fast = FastRobot.from_robot(robot)
        self._l0 = np.asarray(robot.length_offsets, dtype=float)
        self._scale = np.asarray(robot.gear_ratios / robot.drum_radii, dtype=float)
        self._lengths = np.empty(m)
        self._AT = np.empty((n, m))
        self.phi_d = np.zeros(m)
        self._phi_d_prev = np.zeros(m)
        self._have_prev = False
        self.omega = np.zeros(m)
        self.observed_wrench = np.zeros(n)
        self.forces_target = np.full(m, np.nan)
        self.target_pose = np.zeros(robot.pose_size)
        self.eta = 0.0
        self.feasible = True
        self._f_last = np.zeros(m)
        self._phi_last = np.zeros(m)

    def reset(self) -> None:
        """Forget the history (feed-forward and integrator states)."""
        self._have_prev = False

    @property
    def structure_matrix(self) -> np.ndarray:
        """``A^T(y_tar)`` (n, m) of the last step (read-only view)."""
        v = self._AT.view()
        v.setflags(write=False)
        return v

    def _sanitise(self, phi: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if not np.all(np.isfinite(phi)):
            phi = np.where(np.isfinite(phi), phi, self._phi_last)
        if not np.all(np.isfinite(f)):
            f = np.where(np.isfinite(f), f, self._f_last)
        self._phi_last[:] = phi
        self._f_last[:] = f
        return phi, f

    def _position_part(self, t: float, phi: np.ndarray, f: np.ndarray) -> None:
        pose, eta = self.reference.target(t)
        self.target_pose = pose
        self.eta = eta
        fast_kinematics(self._fast, pose, out=(self._lengths, self._AT))
        np.subtract(self._lengths, self._l0, out=self.phi_d)
        self.phi_d *= self._scale
        np.subtract(self.phi_d, phi, out=self.omega)
        self.omega *= self.kv
        if self.velocity_feedforward:
            if self._have_prev:
                self.omega += (self.phi_d - self._phi_d_prev) / self.dt
            self._phi_d_prev[:] = self.phi_d
            self._have_prev = True
        np.dot(self._AT, f, out=self.observed_wrench)

    def step(self, t: float, encoder_angles: np.ndarray, measured_forces: np.ndarray) -> np.ndarray:
        """One control cycle.

        Parameters
        ----------
        t : float, s
        encoder_angles : (m,) array_like, rad
        measured_forces : (m,) array_like, N

        Returns
        -------
        (m,) ndarray, rad/s
            Motor speed commands (an internal buffer, overwritten by the next step).
        """
        phi, f = self._sanitise(np.asarray(encoder_angles, float), np.asarray(measured_forces, float))
        self._position_part(t, phi, f)
        return self.omega


class ApcController(StdController):
    """Adaptive preload control: STD plus the nullspace force loop.

    Parameters
    ----------
    robot, reference, kv, velocity_feedforward, dt
        As :class:`StdController`.
    kp : float, (rad/s)/N
        Force PID proportional gain (motor speed per newton of error).
    ki : float, (rad/s)/(N s)
    kd : float, (rad/s) s/N
    output_limit : float, rad/s
        Limit of the force loop's motor speed.
    f_min, f_max : float or (m,) array_like, N, optional
        Force limits (default: the robot's).

    Attributes
    ----------
    forces_target : (m,) ndarray, N
        ``f_tar`` of the last step (inside the limits).
    feasible : bool
        False if the last step had no feasible distribution.
    violation : float, N
        Largest limit violation of the solver's (unclipped) distribution.
    infeasible_steps : int
        Count of flagged steps.

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot, cable_lengths, motor_angles_from_lengths
    >>> robot = load_robot("copacabana")
    >>> y = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    >>> ref = SampledReference(0.0, 1e-3, y[None, :], np.array([0.5]))
    >>> ctl = ApcController(robot, ref)
    >>> phi = motor_angles_from_lengths(robot, cable_lengths(robot, y))
    >>> omega = ctl.step(0.0, phi, np.full(8, 200.0))
    >>> bool(np.all(np.isfinite(omega))), ctl.feasible
    (True, True)
    >>> AT = ctl.structure_matrix
    >>> bool(np.allclose(AT @ ctl.forces_target, AT @ np.full(8, 200.0)))
    True
    """

    name = "apc"

    def __init__(
        self,
        robot: Robot,
        reference: SampledReference,
        *,
        kv: float = 16.7,
        kp: float = 0.02,
        ki: float = 1.0,
        kd: float = 0.0,
        output_limit: float = 60.0,
        f_min: float | np.ndarray | None = None,
        f_max: float | np.ndarray | None = None,
        velocity_feedforward: bool = False,
        dt: float | None = None,
    ) -> None:
        super().__init__(robot, reference, kv=kv, velocity_feedforward=velocity_feedforward, dt=dt)
        from cablerobot.statics.exact import preload_exact

        self._solve = preload_exact
        m = robot.m
        self.f_min = np.ascontiguousarray(
            np.broadcast_to(robot.f_min if f_min is None else f_min, (m,)), dtype=float
        )
        self.f_max = np.ascontiguousarray(
            np.broadcast_to(robot.f_max if f_max is None else f_max, (m,)), dtype=float
        )
        if (
            np.any(~np.isfinite(self.f_min))
            or np.any(~np.isfinite(self.f_max))
            or np.any(self.f_min >= self.f_max)
        ):
            raise ModelError("force limits must be finite with f_min < f_max for every cable")
        self.pid = ForcePID(m, kp, ki, kd, output_limit, self.dt)
        self.forces_target = np.zeros(m)
        self._fref = np.empty(m)
        self._err = np.empty(m)
        self.violation = 0.0
        self.infeasible_steps = 0

    def reset(self) -> None:
        """Clear the force PID and the history."""
        super().reset()
        self.pid.reset()

    def step(self, t: float, encoder_angles: np.ndarray, measured_forces: np.ndarray) -> np.ndarray:
        """One control cycle (see :meth:`StdController.step`)."""
        phi, f = self._sanitise(np.asarray(encoder_angles, float), np.asarray(measured_forces, float))
        self._position_part(t, phi, f)
        eta = self.eta
        fref = self._fref
        np.multiply(self.f_max, eta, out=fref)
        fref += (1.0 - eta) * self.f_min
        sol = self._solve(self._AT, self.observed_wrench, fref, self.f_min, self.f_max)
        self.feasible = bool(sol.status == 0)
        self.violation = float(sol.violation)
        ftar = self.forces_target
        if np.all(np.isfinite(sol.forces)):
            np.clip(sol.forces, self.f_min, self.f_max, out=ftar)
        else:  # never expected; keep the last target
            self.feasible = False
        if not self.feasible:
            self.infeasible_steps += 1
        np.subtract(ftar, f, out=self._err)
        u = self.pid.update(self._err)
        self.omega -= u
        return self.omega
