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
replaced by the last plausible one so that no NaN reaches the drives, and the
speed commands are limited to the motors' speed limits.

Safety contract (issue 18; ``core_c/cr_core.h`` states the same for C): for every input, every
command is finite and within ``+-motor_speed_max``. A cycle whose inputs cannot be trusted
commands the SAFE RESPONSE instead of the law (``holding`` is True after it; the hold is zero
speed, or with ``SupervisorOptions.hold_deceleration`` a bounded deceleration from the last
command): a cycle time that is not finite or runs backwards (``clock_fault``), encoders not yet
validated (first cycle, after :meth:`StdController.reset`, after a glitch that outlasted its
timeout with an implausible reading: every reading must be finite, in range and near the target
angle; ``encoder_untrusted`` names each cable), and an invalid target pose (the hold is
commanded, then :class:`~cablerobot.errors.PoseError` is raised). The law's state does not advance
while holding.

Thread safety: a controller (and its supervisor) is one robot's state: not safe to share between
threads; build one per thread (the robot and the reference are read-only and may be shared).

Faults (issue 6): a :class:`~cablerobot.control.supervision.Supervisor` checks
the encoders and force sensors every cycle and records its reactions in
``controller.events`` (see that module): excluded sensors leave APC's force
loop, a lost cable leaves the preload plan (re-planned on the remaining
``m - 1`` cables; without redundancy APC runs as STD), a saturated drive caps
its cable's ``f_max``.

Where it runs (issue 10): by default (``core="auto"``) each ``step`` is ONE call into the compiled
C core (``core_c/cr_cycle.c``: supervisor checks, reactions, control law, wrench check; one state
struct per controller), with the same commands, force targets and events as the Python path
within 1e-9 relative, every cycle, faults and infeasible or singular cycles included. Without
the compiled core (no C compiler at install, or ``CABLEROBOT_DISABLE_CCORE=1``) the controllers
run the Python path written here (numpy; the readable reference), with one ``UserWarning``.
``core="python"`` forces the reference, ``core="c"`` requires the core.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from cablerobot.control._kernels import kernels as _kernels
from cablerobot.control.force import ForcePID
from cablerobot.control.reference import SampledReference
from cablerobot.control.supervision import ControlEvent, Supervisor, SupervisorOptions
from cablerobot.errors import ModelError, PoseError
from cablerobot.kinematics.fast import FastRobot, fast_kinematics
from cablerobot.model.robot import Robot

if TYPE_CHECKING:  # pragma: no cover
    from cablerobot.control._cstep import CStep as _CStep

__all__ = ["ApcController", "StdController", "apc_redundancy_message"]


def apc_redundancy_message(robot: Robot) -> str:
    """The one-line refusal of APC on a robot without redundant cables (``m <= n``).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> r6 = load_robot("copacabana").select_cables(range(6), name="six")
    >>> apc_redundancy_message(r6)
    "APC needs redundant cables: robot 'six' has m = n = 6 (redundancy 0); use STD (position control)"
    """
    m, n = robot.m, robot.n
    sizes = f"m = n = {m}" if m == n else f"m = {m} < n = {n}"
    return (
        f"APC needs redundant cables: robot {robot.name!r} has {sizes} (redundancy {m - n}); "
        "use STD (position control)"
    )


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
    supervision : SupervisorOptions, optional
        Thresholds of the measurement checks (default:
        :meth:`SupervisorOptions.for_robot`, the defaults scaled to the robot's force limits).
    core : {"auto", "c", "python"}
        ``"auto"`` (default): run each cycle as ONE call into the compiled core
        (``cr_std_cycle`` / ``cr_apc_cycle``: supervisor checks, APC's reactions, control law,
        wrench check; same commands, force targets and events as the Python path) when it is
        built, else the Python path with one ``UserWarning``
        (:func:`cablerobot._ccore.warn_fallback`). ``"c"``: the compiled core, a
        :class:`~cablerobot.errors.ModelError` if it is not available. ``"python"``: the
        numpy reference. ``core_active`` tells which path runs.

    Attributes
    ----------
    target_pose, phi_d, observed_wrench, eta
        Updated by every :meth:`step`, as every attribute below; read-only for callers.
    events : list of ControlEvent
        Reactions to implausible measurements and faults (see
        :mod:`cablerobot.control.supervision`).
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
        supervision: SupervisorOptions | None = None,
        core: str = "auto",
    ) -> None:
        if core not in ("auto", "c", "python"):
            raise ModelError(f"core must be 'auto', 'c' or 'python', got {core!r}")
        self._cstep: _CStep | None = None
        if not (np.isfinite(kv) and kv >= 0.0):
            raise ModelError(f"kv must be finite and >= 0, got {kv!r}")
        self.robot = robot
        self.reference = reference  # checked by the setter
        self.kv = float(kv)
        self.velocity_feedforward = bool(velocity_feedforward)
        self.dt = float(reference.dt if dt is None else dt)
        if not (math.isfinite(self.dt) and self.dt > 0.0):
            raise ModelError(f"dt (the control period) must be a finite time > 0 s, got {dt!r}")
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
        self._speed_max = np.ascontiguousarray(robot.motor_speed_max, dtype=float)
        self._omega_prev = np.zeros(m)
        self._target_angles = np.zeros(m)
        self.holding = False
        #: the ControllerParameters it was built from (control.parameters.build_controller), else None
        self.parameters = None
        if supervision is None:
            supervision = SupervisorOptions.for_robot(robot)
        self.supervisor = Supervisor(m, self.dt, self._speed_max, supervision, detect_loss=self.name == "apc")
        self._guard = _kernels()["guard_command"]
        self._spatial = robot.motion_pattern == "3R3T"
        if self._spatial:
            self._ik = _kernels()["ik_structure_np"]
            self._a = np.ascontiguousarray(robot.frame_anchors, dtype=float)
            self._b = np.ascontiguousarray(robot.platform_anchors, dtype=float)
            self._RA = np.ascontiguousarray(robot.pulley_rotations, dtype=float)
            self._rp = np.ascontiguousarray(robot.pulley_radii, dtype=float)
        if self.name == "std":
            self._use_core(core)

    def _use_core(self, core: str) -> None:
        """Set up the compiled cycle for ``core="auto"`` / ``"c"`` (at the end of the constructor).

        ``"auto"`` runs the Python path, with one ``UserWarning`` naming the reason
        (:func:`cablerobot._ccore.serves`), where the core is not built or the robot has more
        cables than it takes (``m > CR_MAX_CABLES``); ``"c"`` raises a ``ModelError`` there.
        """
        if core == "python":
            return
        from cablerobot import _ccore

        name = type(self).__name__
        if core == "c":
            if not _ccore.available():
                raise ModelError(
                    f"{name}(core='c'): the compiled C core is not available ({_ccore.reason()}); "
                    "use core='auto' or core='python'"
                )
            cap = _ccore.max_cables()
            if self.m > cap:
                raise ModelError(
                    f"{name}(core='c'): robot {self.robot.name!r} has m = {self.m} cables, more than the "
                    f"compiled C core takes (m <= CR_MAX_CABLES = {cap}); use core='auto' or core='python'"
                )
        elif not _ccore.serves(name, self.m, self.robot.name, stacklevel=4):
            return
        from cablerobot.control._cstep import CStep

        self._cstep = CStep(self)

    @property
    def reference(self) -> SampledReference:
        """Target poses and eta per cycle; a new one is checked (kind, pose width) when assigned."""
        return self._reference

    @reference.setter
    def reference(self, value: SampledReference) -> None:
        if not isinstance(value, SampledReference):
            raise ModelError(f"reference must be a SampledReference, got {type(value).__name__}")
        width = value.poses.shape[1]
        if width != self.robot.pose_size:
            raise ModelError(
                f"reference poses have {width} entries, robot {self.robot.name!r} "
                f"({self.robot.motion_pattern}) needs {self.robot.pose_size}"
            )
        self._reference = value
        cs = self._cstep
        if cs is not None:
            cs.bind(value)

    @property
    def target_pose(self) -> np.ndarray:
        """Target pose of the last step (``pose_size``,), the reference sample (read-only view)."""
        cs = self._cstep
        if cs is not None:
            last = cs.target()
            if last is not None:
                return last[0]
        return self._target_pose

    @target_pose.setter
    def target_pose(self, value: np.ndarray) -> None:
        self._target_pose = value

    @property
    def eta(self) -> float:
        """Preload parameter of the last step (the reference sample)."""
        cs = self._cstep
        if cs is not None:
            last = cs.target()
            if last is not None:
                return last[1]
        return self._eta

    @eta.setter
    def eta(self, value: float) -> None:
        self._eta = float(value)

    @property
    def core_active(self) -> bool:
        """True while the cycles run in the compiled core (``core="auto"`` with the core built, or
        ``"c"``); False on the Python path (``core="python"``, or no core)."""
        return self._cstep is not None

    @property
    def events(self) -> list[ControlEvent]:
        """Reactions recorded so far (the supervisor's list)."""
        return self.supervisor.events

    def reset(self) -> None:
        """Forget the history (feed-forward and integrator states); the encoders are validated again
        before the next command (as on the first cycle)."""
        self._have_prev = False
        self.supervisor.revalidate()
        if self._cstep is not None:
            self._cstep.reset()

    @property
    def structure_matrix(self) -> np.ndarray:
        """``A^T(y_tar)`` (n, m) of the last step (read-only view)."""
        v = self._AT.view()
        v.setflags(write=False)
        return v

    def _readings(self, x: object, what: str) -> np.ndarray:
        """``x`` as a float64 (m,) array, or a ModelError naming ``what`` and the shape."""
        try:
            a = x if type(x) is np.ndarray and x.dtype == np.float64 else np.asarray(x, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ModelError(f"{what}: expected {self.m} numbers (one per cable): {exc}") from None
        if a.shape != (self.m,):
            raise ModelError(f"{what}: expected {self.m} values (one per cable), got shape {a.shape}")
        return a

    def _sanitise(
        self, t: float, phi: np.ndarray, f: np.ndarray, target: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        phi_in = self._readings(phi, "encoder_angles")
        f_in = self._readings(f, "measured_forces")
        f_min = getattr(self, "f_min", None)
        return self.supervisor.measure(t, phi_in, self._omega_prev, f_in, f_min, target)

    def _hold(self) -> np.ndarray:
        """Command the safe response (:meth:`Supervisor.hold`) and remember it as the last command."""
        self.holding = True
        om = self.supervisor.hold(self._omega_prev, self.omega)
        self._omega_prev[:] = om
        return om

    def _begin(self, t: float, phi: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Clock, reference sample, measurement checks; None when the cycle holds (safe response)."""
        sup = self.supervisor
        self.holding = False
        if not sup.clock(t):
            self._hold()
            return None
        pose, eta = self.reference.target(t)
        self.target_pose = pose
        self.eta = eta
        target = None
        if sup.needs_target:  # the encoders are compared with the target angles of this cycle's pose
            self._kinematics_at(pose)
            target = self._target_angles
            np.subtract(self._lengths, self._l0, out=target)
            target *= self._scale
        phi, f = self._sanitise(t, phi, f, target)
        if sup.holding:
            self._hold()
            return None
        return phi, f

    def _kinematics_at(self, pose: np.ndarray) -> None:
        """Lengths and ``A^T`` at ``pose`` into the controller's buffers; a PoseError holds first."""
        if self._spatial:  # the vectorised pulley IK (numpy); its thresholds as pulley_geometry
            bad = self._ik(pose, self._a, self._b, self._RA, self._rp, self._lengths, self._AT) >= 0
        else:
            bad = False
        if bad or not self._spatial:
            try:
                fast_kinematics(self._fast, pose, "numpy", out=(self._lengths, self._AT))
            except PoseError as exc:
                self._hold()
                raise PoseError(f"controller: target pose invalid: {exc}") from None
            if bad:
                self._hold()
                raise PoseError(f"controller: target pose invalid: geometry undefined at pose {pose}")

    def _position_part(self, t: float, phi: np.ndarray, f: np.ndarray) -> None:
        self._kinematics_at(self.target_pose)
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
        self.supervisor.wrench(t, self.observed_wrench)

    def _finish(self, t: float) -> np.ndarray:
        """Guard the command: no NaN, within the speed limits; remember it for the checks."""
        om = self.omega
        if self._guard(om, self._speed_max, self._omega_prev):  # NaN -> 0, clipped, copied
            self.supervisor.log(t, "command_guard", -1, "non-finite speed command replaced by 0")
        return om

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
            Motor speed commands (an internal buffer, overwritten by the next step): finite and
            within the speed limits for every input; the safe response where ``holding``.

        Raises
        ------
        PoseError
            The target pose is invalid for the kinematic model (the safe response was commanded:
            ``omega`` holds it).
        ModelError
            Readings of the wrong size.
        """
        cs = self._cstep
        if cs is not None:
            om = cs.run(self, t, encoder_angles, measured_forces)
            if om is not None:
                return om
        got = self._begin(t, encoder_angles, measured_forces)
        if got is None:
            return self.omega
        self._position_part(t, *got)
        return self._finish(t)


class ApcController(StdController):
    """Adaptive preload control: STD plus the nullspace force loop.

    Parameters
    ----------
    robot, reference, kv, velocity_feedforward, dt, core
        As :class:`StdController` (compiled cycle ``cr_apc_cycle``, reactions in C).
    kp : float, (rad/s)/N
        Force PID proportional gain (motor speed per newton of error).
    ki : float, (rad/s)/(N s)
    kd : float, (rad/s) s/N
    output_limit : float, rad/s
        Limit of the force loop's motor speed.
    f_min, f_max : float or (m,) array_like, N, optional
        Force limits (default: the robot's).
    supervision : SupervisorOptions, optional
        Default: :meth:`SupervisorOptions.for_robot` with ``loss_force`` from the
        ``f_min`` given here (the floor APC plans with), not the robot file's.
    force_margin : float, N
        The preload is planned inside ``[f_min + margin, f_max - margin]`` so that
        force tracking errors while moving stay inside the limits (default 0;
        the bundled scenarios use 10 N). Infeasible problems are clamped into
        the full limits.
    integral_leak_time : float, s
        Time constant with which the force integral's part outside the nullspace
        of ``A^T(y_tar)`` decays (see :func:`~cablerobot.control._kernels.project_nullspace`):
        at rest it would hold the platform off its pose after an infeasible
        stretch; while moving it helps tracking (default 1 s; 0 projects it away
        every cycle).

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
    active : (m,) uint8 ndarray
        1 for cables in the preload plan (0 after a cable loss).
    force_loop : (m,) uint8 ndarray
        1 for cables in the force loop (in the plan and with a plausible sensor).
    f_max_effective : (m,) ndarray, N
        Upper limits in use (lowered for a saturated drive).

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
        supervision: SupervisorOptions | None = None,
        force_margin: float = 0.0,
        integral_leak_time: float = 1.0,
        core: str = "auto",
    ) -> None:
        if robot.m <= robot.n:
            raise ModelError(apc_redundancy_message(robot))
        m = robot.m
        f_min_used = np.ascontiguousarray(
            np.broadcast_to(robot.f_min if f_min is None else f_min, (m,)), dtype=float
        )
        if supervision is None:  # a cable planned at f_min that reads far below it is lost
            supervision = SupervisorOptions.for_robot(robot, planned_f_min=f_min_used)
        super().__init__(
            robot, reference, kv=kv, velocity_feedforward=velocity_feedforward, dt=dt, supervision=supervision
        )
        self._project = _kernels()["project_nullspace"]
        if not (np.isfinite(integral_leak_time) and integral_leak_time >= 0.0):
            raise ModelError(f"integral_leak_time must be a finite time >= 0 s, got {integral_leak_time!r}")
        self.integral_leak_time = float(integral_leak_time)
        self._keep = math.exp(-self.dt / integral_leak_time) if integral_leak_time > 0.0 else 0.0
        self.f_min = f_min_used
        self.f_max = np.ascontiguousarray(
            np.broadcast_to(robot.f_max if f_max is None else f_max, (m,)), dtype=float
        )
        if (
            np.any(~np.isfinite(self.f_min))
            or np.any(~np.isfinite(self.f_max))
            or np.any(self.f_min >= self.f_max)
        ):
            raise ModelError("force limits must be finite with f_min < f_max for every cable")
        if not (np.isfinite(force_margin) and 0.0 <= 2.0 * force_margin < np.min(self.f_max - self.f_min)):
            raise ModelError(f"force_margin must lie in [0, (f_max - f_min) / 2), got {force_margin!r}")
        self.force_margin = float(force_margin)
        self.pid = ForcePID(m, kp, ki, kd, output_limit, self.dt)
        self.forces_target = np.zeros(m)
        self._fref = np.empty(m)
        self._err = np.empty(m)
        self.violation = 0.0
        self.infeasible_steps = 0
        self._feasible_run = 0
        self._infeasible_logged = False
        self.active = np.ones(m, dtype=np.uint8)
        self.force_loop = np.ones(m, dtype=np.uint8)
        self.f_max_effective = self.f_max.copy()
        self.std_mode = False
        self._plan(list(range(m)))
        self._use_core(core)

    def _plan(self, idx: list[int]) -> None:
        """Buffers of the preload solver for the planned cables ``idx``."""
        n = self.n
        k = len(idx)
        self._idx = np.asarray(idx, dtype=np.int64)
        self._full = k == self.m
        self._ATa = np.empty((n, k))
        self._fref_a = np.empty(k)
        mg = self.force_margin
        self._fmin_a = np.ascontiguousarray(self.f_min[self._idx] + mg)
        fmax_a = np.maximum(self.f_max_effective[self._idx] - mg, self._fmin_a + 1.0)
        self._fmax_a = np.ascontiguousarray(fmax_a)
        self._lo_a = np.ascontiguousarray(self.f_min[self._idx])
        self._hi_a = np.ascontiguousarray(self.f_max_effective[self._idx])
        self._N = np.empty((k, max(k - n, 0)))
        self._fp, self._lam, self._fa = np.empty(k), np.empty(max(k - n, 0)), np.empty(k)
        self._ptmp = np.empty(max(k - n, 0))
        self._balance_scale = 1.0 + float(np.abs(self._fmax_a).max())
        self._max_iter = 20 * k  # active-set steps for rho >= 3 (as the C core's max_dual_iter)
        from cablerobot.statics.exact import FEAS_RTOL

        bound = max(1.0, float(np.abs(self._fmin_a).max()), float(np.abs(self._fmax_a).max()))
        self._tol = FEAS_RTOL * bound  # the feasibility tolerance of project_preload

    def _solve(self, AT: np.ndarray, w: np.ndarray, fref: np.ndarray) -> tuple[np.ndarray | None, int, float]:
        """Exact preload for the planned cables: ``(forces or None, status, violation)``.

        The numpy reference of the core's ``cr_preload``: one Householder QR per cycle
        (:func:`~cablerobot.statics.nullspace.pseudo_inverse_and_nullspace_qr`; its nullspace
        basis stays in ``self._N`` for the integral's projection), then
        :func:`~cablerobot.statics.exact.project_preload` (an infeasible or capped ``rho >= 3``
        gets the least-violation distribution nearest ``f_ref``), with one check the C core makes
        too: a distribution that misses ``A^T f = w`` by more than
        ``BALANCE_RTOL (1 + |w|_inf + |f_max|_inf)`` counts as a singular pose (status 3, no
        forces; :func:`~cablerobot.statics.exact.preload_exact` would retry with an SVD), and the
        controller keeps its last target.
        """
        from cablerobot.statics._numpy_kernels import project_batch_numpy
        from cablerobot.statics.exact import FEAS_RTOL, project_preload
        from cablerobot.statics.nullspace import RANK_TOL

        n = self.n
        Q, R = np.linalg.qr(AT.T, mode="complete")  # A = Q R (LAPACK, as pseudo_inverse_and_nullspace_qr)
        d = np.abs(np.diagonal(R))
        if not np.isfinite(d).all() or d.min() <= RANK_TOL * d.max():
            return None, 3, math.inf
        self._N[...] = Q[:, n:]
        np.dot(Q[:, :n], np.linalg.solve(R[:n].T, w), out=self._fp)  # f_p = Q_1 R^-T w = A^{T+} w
        lo, hi = self._fmin_a, self._fmax_a
        if self._N.shape[1] <= 2:  # project_preload's own kernel, without its batch handling
            _lam, fb, stb, _it = project_batch_numpy(
                self._N[None], self._fp[None], fref[None], lo[None], hi[None], self._tol
            )
            if int(stb[0]) == 0:
                forces = fb[0]
                v = float(np.maximum(forces - hi, lo - forces).max())
                return self._checked(AT, w, forces, 0, v)
        sol = project_preload(
            self._N, self._fp, fref, lo, hi, rtol=FEAS_RTOL, backend="numpy", max_iter=self._max_iter
        )  # infeasible (least violation nearest f_ref), or rho >= 3 (dual active set)
        return self._checked(AT, w, np.asarray(sol.forces), int(sol.status), float(sol.violation))

    def _checked(
        self, AT: np.ndarray, w: np.ndarray, forces: np.ndarray, st: int, v: float
    ) -> tuple[np.ndarray | None, int, float]:
        """``_solve``'s result, or the singular status where it misses ``A^T f = w`` (as ``cr_preload``)."""
        from cablerobot.statics.exact import BALANCE_RTOL

        if not np.isfinite(forces).all():
            return None, 3, math.inf
        res = float(np.abs(AT @ forces - w).max())
        if res > BALANCE_RTOL and res > BALANCE_RTOL * (self._balance_scale + float(np.abs(w).max())):
            return None, 3, math.inf
        return forces, st, v

    def _react(self, t: float) -> None:
        """Apply the supervisor's findings: plan cables, force loop, limits."""
        sup = self.supervisor
        sup.changed = False
        o = sup.options
        for i in np.flatnonzero(sup.drive_saturated & (self.f_max_effective == self.f_max)):
            i = int(i)
            cap = max(self.f_min[i] + 1.0, min(self.f_max[i], o.drive_force_margin * sup._f_good[i]))
            if cap >= self.f_max[i]:  # the drive held more than f_max: nothing to reduce (no event)
                continue
            self.f_max_effective[i] = cap
            sup.log(t, "force_limit_reduced", i, f"f_max {self.f_max[i]:.0f} -> {cap:.0f} N")
        active = sup.cable_ok.copy()
        idx = [int(i) for i in np.flatnonzero(active)]
        if not np.array_equal(active, self.active) or len(idx) != self._fa.size:
            lost = np.flatnonzero((self.active == 1) & (active == 0))
            self.active[:] = active
            if len(idx) <= self.n:
                if not self.std_mode:
                    self.std_mode = True
                    sup.log(t, "fallback_std", -1, f"{len(idx)} cables left for n = {self.n}: no redundancy")
            else:
                names = ", ".join(self.robot.cable_label(int(j)) for j in lost)
                why = f"preload on {len(idx)} cables (without {names}), redundancy {len(idx) - self.n}"
                sup.log(t, "replan", -1, why)
        if not self.std_mode:
            self._plan(idx)
            self.forces_target[self.active == 0] = 0.0
        self.force_loop[:] = self.active & sup.sensor_ok
        if not self.std_mode and int(self.force_loop.sum()) == 0:
            self.std_mode = True
            sup.log(t, "fallback_std", -1, "no plausible force sensor left")
        if self.std_mode:
            self.force_loop[:] = 0

    def _note_infeasible(self, t: float, viol: float) -> None:
        """Bookkeeping of a flagged cycle (count, the ``infeasible`` event once per stretch)."""
        self.infeasible_steps += 1
        self._feasible_run = 0
        if not self._infeasible_logged:
            self._infeasible_logged = True
            self.supervisor.log(
                t, "infeasible", -1, f"largest limit violation {viol:.1f} N; clamped into the limits"
            )

    def _note_feasible(self, t: float) -> None:
        """A feasible cycle after a flagged stretch (the ``feasible`` event after 50 of them)."""
        self._feasible_run += 1
        if self._feasible_run >= 50:
            self._infeasible_logged = False
            self.supervisor.log(t, "feasible", -1, "feasible for 50 cycles")

    def reset(self) -> None:
        """Clear the force PID and the history."""
        super().reset()
        self.pid.reset()

    def step(self, t: float, encoder_angles: np.ndarray, measured_forces: np.ndarray) -> np.ndarray:
        """One control cycle (see :meth:`StdController.step`)."""
        cs = self._cstep
        if cs is not None:
            om = cs.run(self, t, encoder_angles, measured_forces)
            if om is not None:
                return om
        got = self._begin(t, encoder_angles, measured_forces)
        if got is None:
            return self.omega
        phi, f = got
        sup = self.supervisor
        try:
            self._position_part(t, phi, f)
        except PoseError:  # cr_apc_cycle reacts before its law: the reaction is done in that cycle too
            if sup.changed:
                self._react(t)
            raise
        if sup.changed:  # logged after the wrench check, as the C cycle's log
            self._react(t)
        if self.std_mode:  # plain position control of every winch (a falsely flagged cable keeps its drive)
            sup.loss_armed = False
            return self._finish(t)
        eta = self.eta
        fref = self._fref
        np.multiply(self.f_max_effective, eta, out=fref)
        fref += (1.0 - eta) * self.f_min
        ftar = self.forces_target
        lo, hi = self._lo_a, self._hi_a
        if self._full:
            forces, st, viol = self._solve(self._AT, self.observed_wrench, fref)
        else:
            np.take(self._AT, self._idx, axis=1, out=self._ATa)
            np.take(fref, self._idx, out=self._fref_a)
            forces, st, viol = self._solve(self._ATa, self.observed_wrench, self._fref_a)
        # inside the planning limits, or outside them by no more than the margin
        viol -= self.force_margin
        self.feasible = st == 0 or (st == 1 and viol <= 1e-9 * self.f_max.max())
        self.violation = viol
        sup.loss_armed = self.feasible  # a slack cable is a lost one only where the plan says it must pull
        if forces is not None and np.isfinite(forces).all():
            if self._full:  # np.maximum/np.minimum: np.clip costs microseconds on 8 numbers
                np.minimum(np.maximum(forces, lo, out=ftar), hi, out=ftar)
            else:
                ftar[self._idx] = np.minimum(np.maximum(forces, lo), hi)
        else:  # rank-deficient A^T or a non-finite result: keep the last target
            self.feasible = False
        if not self.feasible:
            self._note_infeasible(t, viol)
        elif self._infeasible_logged:
            self._note_feasible(t)
        np.subtract(ftar, f, out=self._err)
        u = self.pid.update(self._err, self.force_loop)
        if st != 3:  # keep the integral in ker A^T(y_tar): no wind-up outside it (see project_nullspace)
            self._project(
                self._N, self._idx, self._full, self.force_loop, self.pid.integral, self._ptmp, self._keep
            )
        self.omega -= u  # a cable out of the plan has no force part (u = 0): its winch follows its length
        return self._finish(t)
