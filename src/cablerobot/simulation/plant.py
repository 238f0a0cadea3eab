"""The simulated robot ("plant"): rigid platform, elastic cables, servo drives, sensors.

Model (DESIGN.md section 3.7):

- Platform: one rigid body, Newton-Euler about the platform origin with the
  centre of gravity offset, gravity; orientation as a unit quaternion.
- Payload: either rigidly attached (``hook_length = 0``: mass, centre of
  gravity and inertia of the body change while attached) or hanging on an
  elastic hook rope of length ``hook_length`` (a spherical pendulum with the
  object as a point mass). While it is being lifted off its support (load ramp)
  the hook carries the share ``s(t)`` of its weight; the support carries the
  rest and holds it with ``table_damping``.
- Cable ``i``: ``f_i = max(0, k_i e_i + d_i de_i/dt)`` if ``e_i > 0`` else 0,
  ``e_i = l_geo,i - l_u,i``, ``k_i = EA_i / l_u,i``, ``l_geo`` from the pulley
  kinematics at the true pose, ``l_u = l_0 + R_D phi / i_G`` from the winch.
  A slack cable (``e_i <= 0``) pulls nothing, whatever its rate.
- Guidance friction (optional): the winch feels ``f_w = f (1 - mu tanh(v / v_eps))``,
  ``v`` the pay-out speed of the winch (paying out lowers the winch-side force).
- Drive: PI velocity loop on the motor speed with torque limit and conditional
  integration, motor inertia ``J_m``, cable force acting back:
  ``J_m domega/dt = tau + f_w R_D / i_G``; commands limited to the speed limit.
- Sensors: quantised motor encoders, winch force sensors with a seeded constant
  bias and white noise (drawn by the caller, see
  :func:`cablerobot.simulation.run_handling`).

Implementation: the compiled core (``core_c/cr_sim.c``: ``cr_sim_evaluate``,
``cr_sim_rk4_advance``, one call per :meth:`Plant.advance`) when it is available
(:func:`cablerobot._ccore.available`) and takes the robot (``m <= CR_MAX_CABLES`` = 32 cables),
else the numpy reference in :mod:`cablerobot.simulation._plant_kernel` (same formulas, same
results to rounding; far slower; a robot with more cables gets one ``UserWarning`` saying so).
The compiled integrator works on the plant's own arrays, bound once when the plant is built: the
state :attr:`Plant.x` and the outputs are properties over those buffers (a new state assigned to
``plant.x`` is checked and copied into it).

A long :meth:`Plant.advance` is refused above :data:`MAX_SUBSTEPS` RK4 sub-steps per call (the
core's ``CR_SIM_MAX_SUBSTEPS``: 50 s of simulated time at the default 0.5 ms sub-step): call it
repeatedly (e.g. once per control cycle) instead.

Integration: classical RK4 with a fixed sub-step (default 0.5 ms, two per 1 ms control cycle;
:attr:`PlantOptions.substep` takes 1 us to 1 ms). RK4 is stable only while ``h |lambda| <~ 2.6`` for
every mode ``lambda`` of the linearised plant: :func:`cablerobot.simulation.stability.plant_stability`
estimates the fastest mode of a robot (platform on its cables, cables against the motor inertia, the
drives' velocity loop, the cable damping, a hanging payload) and the sub-step ``2.0 / |lambda|_max``
that keeps it inside; the closed-loop runner derives the sub-step from it. On the bundled robot the
fastest mode is the drives' velocity loop with the cable damping (~850 rad/s with the robot's
100 N s/m, ~1650 1/s with the scenarios' 1000 N s/m; the platform's highest natural frequency ~570
rad/s), so 0.5 ms gives ``h |lambda| <= 0.83``; energy drift is negligible and the closed loop
agrees with 0.25 ms sub-steps to ~0.01 N and ~1e-7 m over the handling task (see the tests). A stiff
or light platform needs far shorter sub-steps (cost: the plant's time grows as ``1 / h``; 1 us is
500 times the default). A state that becomes non-finite raises :class:`PlantDivergedError`, one line
naming the time, the sub-step and the stable bound.

Faults (see :mod:`cablerobot.studies.faults`): :meth:`Plant.set_torque_limit`
(a weakened drive) and :meth:`Plant.cut_cable` (a broken cable pulls nothing
from then on).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cablerobot import _ccore
from cablerobot.errors import ModelError, PlantDivergedError, PoseError
from cablerobot.kinematics.inverse import cable_geometry, structure_matrix_from_geometry
from cablerobot.kinematics.poses import rotation_matrix
from cablerobot.model.robot import Robot
from cablerobot.simulation._plant_kernel import N_SP, SP, workspace
from cablerobot.simulation._plant_kernel import kernels as _plant_kernels
from cablerobot.simulation.stability import MAX_SUBSTEP, MIN_SUBSTEP, plant_stability

__all__ = ["MAX_SUBSTEPS", "Payload", "Plant", "PlantDivergedError", "PlantOptions", "static_distribution"]

#: most RK4 sub-steps one :meth:`Plant.advance` call integrates (``CR_SIM_MAX_SUBSTEPS`` of the
#: compiled core; 50 s of simulated time at the default 0.5 ms sub-step)
MAX_SUBSTEPS = 100_000
#: allowed deviation of the norm of a state's quaternion from 1 (assigned to :attr:`Plant.x`)
_QUAT_TOL = 1e-6


@dataclass(frozen=True)
class Payload:
    """An object the platform picks up.

    Attributes
    ----------
    mass : float, kg
    hook_point : (3,) tuple, m
        Hook (or, for a rigid payload, attachment point) in platform coordinates.
    hook_length : float, m
        Rope length from the hook to the object's centre of gravity; 0 attaches
        the object rigidly with its centre of gravity at ``hook_point``.
    hook_stiffness : float, N/m
        Axial stiffness of the hook rope (pendulum mode).
    hook_damping : float, N s/m
        Axial damping of the hook rope.
    swing_damping : float, N s/m
        Damping of the object's motion across the rope (air, hook friction).
    inertia : (3, 3) tuple or None, kg m^2
        Rigid mode only: the object's own inertia about its centre of gravity
        (platform coordinates); None treats it as a point mass.
    table_damping : float, N s/m
        How firmly the support holds the object while not all its weight hangs
        on the hook (pendulum mode).
    """

    mass: float = 15.2
    hook_point: tuple[float, float, float] = (0.0, 0.0, -0.55)
    hook_length: float = 0.3
    hook_stiffness: float = 5.0e4
    hook_damping: float = 500.0
    swing_damping: float = 1.0
    inertia: tuple[tuple[float, float, float], ...] | None = None
    table_damping: float = 2000.0

    def __post_init__(self) -> None:
        for name in (
            "mass",
            "hook_length",
            "hook_stiffness",
            "hook_damping",
            "swing_damping",
            "table_damping",
        ):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0.0):
                raise ModelError(f"Payload.{name} must be finite and >= 0, got {v!r}")
        if self.mass <= 0.0:
            raise ModelError(f"Payload.mass must be > 0, got {self.mass!r}")
        if self.hook_length > 0.0 and self.hook_stiffness <= 0.0:
            raise ModelError("Payload.hook_stiffness must be > 0 for a hanging payload")


@dataclass(frozen=True)
class PlantOptions:
    """Numerical and physical options of the plant.

    Attributes
    ----------
    substep : float, s
        Longest RK4 step, in [1e-6, 1e-3] s (default 0.5 ms); each :meth:`Plant.advance` is split
        into equal sub-steps no longer than this. It must be below the robot's stable bound
        (:func:`cablerobot.simulation.stability.plant_stability`, ``substep_max``); the cost of a
        simulation grows as ``1 / substep`` (1e-6 s: 1000 RK4 steps per millisecond, 500 times the
        default).
    cable_damping : float or None, N s/m
        Overrides the robot's per-cable damping ``d_i`` (None keeps it).
    kp_velocity : float, N m s/rad
        Proportional gain of the drives' velocity loop (motor side).
    ki_velocity : float, N m/rad
        Integral gain of the velocity loop.
    locked_drives : bool
        Hold every motor angle fixed (drives off and braked), for tests.
    friction : float
        Relative cable guidance friction ``mu`` (0 = none; e.g. 0.02).
    friction_speed : float, m/s
        Regularisation speed ``v_eps`` of the friction's sign.
    """

    substep: float = 5e-4
    cable_damping: float | None = None
    kp_velocity: float = 0.3
    ki_velocity: float = 30.0
    locked_drives: bool = False
    friction: float = 0.0
    friction_speed: float = 0.01

    def __post_init__(self) -> None:
        if not (MIN_SUBSTEP <= self.substep <= MAX_SUBSTEP):
            raise ModelError(
                f"PlantOptions.substep must be in [{MIN_SUBSTEP:g}, {MAX_SUBSTEP:g}] s, got {self.substep!r}"
            )
        for name in ("kp_velocity", "ki_velocity", "friction", "friction_speed"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0.0):
                raise ModelError(f"PlantOptions.{name} must be finite and >= 0, got {v!r}")
        if self.cable_damping is not None and not (self.cable_damping >= 0.0):
            raise ModelError(f"PlantOptions.cable_damping must be >= 0, got {self.cable_damping!r}")
        if self.friction >= 0.5:
            raise ModelError(f"PlantOptions.friction must be below 0.5, got {self.friction!r}")
        if self.friction > 0.0 and self.friction_speed <= 0.0:
            raise ModelError("PlantOptions.friction_speed must be > 0 when friction is on")


def _gravity_wrench_c(robot: Robot, pose: np.ndarray, mass: float, cog: np.ndarray) -> np.ndarray:
    """``w_c`` the cables must exert to hold ``mass`` at ``cog`` (platform coordinates) at rest."""
    R = rotation_matrix(pose[3:])
    fg = mass * robot.gravity
    return -np.concatenate([fg, np.cross(R @ cog, fg)])


def static_distribution(
    robot: Robot, pose: np.ndarray, eta: float, w_c: np.ndarray | None = None
) -> np.ndarray:
    """An equilibrium force distribution for initialising the plant at rest.

    ``f = f_ref - A^{T+}(A^T f_ref - w_c)`` with ``f_ref = eta f_max + (1 - eta) f_min``
    (the minimum-norm correction of the reference forces; for eta = 0.5 the
    closed-form method); where that leaves a cable slack, the exact preload at ``eta``
    within the robot's limits. This is an initial condition, not the controller's
    preload optimisation.

    Parameters
    ----------
    robot : Robot
    pose : (6,) array_like
    eta : float
    w_c : (6,) array_like, optional
        Default: the platform's own weight.

    Returns
    -------
    (m,) ndarray, N

    Raises
    ------
    ModelError
        If some force is not positive (the pose cannot be held this way).
    """
    pose = np.asarray(pose, dtype=float)
    geo = cable_geometry(robot, pose)
    AT = structure_matrix_from_geometry(robot, geo)
    if w_c is None:
        w_c = _gravity_wrench_c(robot, pose, robot.platform_mass, robot.platform_cog)
    f_ref = eta * robot.f_max + (1.0 - eta) * robot.f_min
    f = f_ref - np.linalg.pinv(AT) @ (AT @ f_ref - w_c)
    if np.any(f <= 0.0):  # the correction leaves a cable slack: the exact preload, if one exists
        from cablerobot.statics.preload import preload_forces

        res = preload_forces(robot, None, w_c, eta, AT=AT)
        if bool(res.feasible) and np.all(np.asarray(res.forces) > 0.0):
            return np.asarray(res.forces, dtype=float)
    if np.any(f <= 0.0):
        i = int(np.argmin(f))
        raise ModelError(
            f"no positive initial force distribution at pose {pose}: {robot.cable_label(i)} gets {f[i]:.1f} N"
        )
    return f


class Plant:
    """State and integrator of the simulated robot.

    Parameters
    ----------
    robot : Robot
        The true robot (for a model mismatch build it with
        :func:`cablerobot.simulation.perturbed_robot`); spatial (3R3T) only.
    options : PlantOptions, optional
    payload : Payload, optional
        The object that :meth:`attach_payload` picks up.

    Attributes
    ----------
    x : (19 + 3 m,) ndarray
        The state vector, world frame, SI units (layout in :mod:`cablerobot.simulation._plant_kernel`:
        position, unit quaternion (w, x, y, z), velocity, angular velocity, motor angles, motor
        speeds, the drives' PI integral states, the hanging object's position and velocity).
        Read it through :meth:`pose`, :attr:`motor_angles`, :attr:`motor_speeds` and
        :attr:`payload_position`; set a rest state with :meth:`set_rest`. Entries may be written
        in place (``plant.x[7:10] = v``); a whole new state may be assigned (``plant.x = x_new``):
        it is checked (shape ``(19 + 3 m,)``, real, finite, unit quaternion to 1e-6) and copied
        into the plant's buffer (the one the compiled integrator reads), and the forces are
        evaluated at it (a :class:`~cablerobot.errors.ModelError` for a wrong state, a
        :class:`~cablerobot.errors.PoseError` for an invalid geometry; the old state is then kept).
    f_plat : (m,) ndarray, N
        Cable forces at the platform anchors (what a force sensor at the platform reads).
    f_winch : (m,) ndarray, N
        Cable forces at the winch, after the guidance friction (what a force sensor at the
        winch reads; the handling study's force readings).
    tau : (m,) ndarray, N m
        Motor torques of the drives' velocity loops (after their torque limits).
    ldot : (m,) ndarray, m/s
        Rates of the free cable lengths.
    payload_attached : bool
        True between :meth:`attach_payload` and :meth:`detach_payload`.
    options : PlantOptions
    payload : Payload or None
    m : int
        Number of cables.

    ``f_plat``, ``f_winch``, ``tau`` and ``ldot`` are read-only attributes over buffers updated in
    place by :meth:`advance`, :meth:`set_rest`, :meth:`attach_payload` and :meth:`detach_payload`
    (the values at the end of the call): keep a copy to log them.

    Warns
    -----
    UserWarning
        Once per process for a robot with more cables than the compiled core takes (``m > 32``):
        the plant runs the numpy reference.

    Notes
    -----
    **Not safe to share between threads**: a plant is one simulated robot whose calls write its
    state and buffers. Plants are independent of each other: run one plant per thread (each owns
    its state, parameters and work memory; the compiled integrator releases the GIL while it runs).

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot
    >>> plant = Plant(load_robot("copacabana"), PlantOptions(locked_drives=True))
    >>> pose = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    >>> plant.set_rest(pose, static_distribution(plant.robot, pose, 0.2))
    >>> plant.advance(np.zeros(8), 0.1)
    >>> bool(np.abs(plant.pose() - pose).max() < 1e-6)
    True
    """

    def __init__(
        self, robot: Robot, options: PlantOptions | None = None, payload: Payload | None = None
    ) -> None:
        if robot.motion_pattern != "3R3T":
            raise ModelError(
                f"the plant simulates spatial robots (3R3T) only; {robot.name!r} is {robot.motion_pattern}"
            )
        self.options = options if options is not None else PlantOptions()
        self.payload = payload
        self.m = robot.m
        self._m_shape = (robot.m,)
        self._robot = robot
        self._rebuild_cables(robot)
        self._RA = np.array(robot.pulley_rotations, dtype=np.float64, order="C")
        self._sp = np.zeros(N_SP)
        self.sp[SP["gravity"] : SP["gravity"] + 3] = robot.gravity
        self.sp[SP["kp_velocity"]] = self.options.kp_velocity
        self.sp[SP["ki_velocity"]] = self.options.ki_velocity
        self.sp[SP["locked"]] = 1.0 if self.options.locked_drives else 0.0
        self.sp[SP["friction"]] = self.options.friction
        self.sp[SP["friction_speed"]] = max(self.options.friction_speed, 1e-9)
        self.sp[SP["m_platform"]] = robot.platform_mass
        self.sp[SP["c_platform"] : SP["c_platform"] + 3] = robot.platform_cog
        self.payload_attached = False
        self._set_body()
        # the buffers the compiled integrator is bound to (never replaced: see the properties)
        self._x = np.zeros(19 + 3 * self.m)
        self._x[3] = 1.0
        self._f_plat = np.zeros(self.m)
        self._f_winch = np.zeros(self.m)
        self._tau = np.zeros(self.m)
        self._ldot = np.zeros(self.m)
        self._omc = np.zeros(self.m)
        self._jam0 = np.zeros(3)
        self._jam1 = np.zeros(3)
        self._cjam0 = np.zeros(3)
        self._dx = np.zeros_like(self._x)
        compiled = use_compiled() and _ccore.serves("Plant", robot.m, robot.name)
        self._c = _CPlant(self) if compiled else None
        self._pk = _plant_kernels() if self._c is None else self._c.kernels
        self._advance = self._pk["rk4_advance"]
        self._last_duration, self._last_n_sub = -1.0, 1
        self._time = 0.0  # s of simulated time since set_rest (for the divergence message)
        self._rest_pose = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])

    # ---- the bound buffers -----------------------------------------------------
    @property
    def x(self) -> np.ndarray:
        """(19 + 3 m,) ndarray: the state vector (the plant's buffer; see the class docstring)."""
        return self._x

    @x.setter
    def x(self, value: np.ndarray) -> None:
        arr = np.asarray(value)
        nx = self._x.shape[0]
        if arr.dtype.kind not in "fiu":
            raise ModelError(f"Plant.x must be real numbers (float64), got an array of dtype {arr.dtype}")
        if arr.shape != (nx,):
            raise ModelError(f"Plant.x must have shape ({nx},) (19 + 3 m, m = {self.m}), got {arr.shape}")
        arr = arr.astype(np.float64, copy=False)
        finite = np.isfinite(arr)
        if not finite.all():
            i = int(np.argmin(finite))
            raise ModelError(f"Plant.x must be finite: entry {i} is {float(arr[i])!r}")
        qn = math.sqrt(float(arr[3:7] @ arr[3:7]))
        if abs(qn - 1.0) > _QUAT_TOL:
            raise ModelError(
                f"Plant.x[3:7] must be a unit quaternion (w, x, y, z) (norm 1 within {_QUAT_TOL:g}), "
                f"got norm {qn!r}"
            )
        if arr is self._x:  # e.g. ``plant.x += dx``: already in the buffer
            self._evaluate()
            return
        old = self._x.copy()
        self._x[:] = arr
        try:
            self._evaluate()
        except PoseError:
            self._x[:] = old
            self._evaluate()
            raise

    @property
    def f_plat(self) -> np.ndarray:
        """(m,) ndarray, N: cable forces at the platform anchors (read-only attribute; see the class)."""
        return self._f_plat

    @property
    def f_winch(self) -> np.ndarray:
        """(m,) ndarray, N: cable forces at the winch after the guidance friction (read-only attribute)."""
        return self._f_winch

    @property
    def tau(self) -> np.ndarray:
        """(m,) ndarray, N m: motor torques of the drives' velocity loops (read-only attribute)."""
        return self._tau

    @property
    def ldot(self) -> np.ndarray:
        """(m,) ndarray, m/s: rates of the free cable lengths (read-only attribute)."""
        return self._ldot

    @property
    def cp(self) -> np.ndarray:
        """(m, 15) ndarray: per-cable parameters of the kernels (layout in ``_plant_kernel``)."""
        return self._cp

    @property
    def RA(self) -> np.ndarray:
        """(m, 3, 3) ndarray: pulley frames."""
        return self._RA

    @property
    def sp(self) -> np.ndarray:
        """(38,) ndarray: scalar parameters of the kernels (``_plant_kernel.SP``)."""
        return self._sp

    @property
    def compiled(self) -> bool:
        """True if the plant runs on the compiled core (``cr_sim.c``), False: the numpy reference."""
        return self._c is not None

    # ---- set-up --------------------------------------------------------------
    @property
    def robot(self) -> Robot:
        """The true robot (with the length offsets set by :meth:`set_rest`)."""
        return self._robot

    def _rebuild_cables(self, robot: Robot) -> None:
        damping = (
            robot.damping
            if self.options.cable_damping is None
            else np.full(robot.m, self.options.cable_damping)
        )
        self._cp = np.ascontiguousarray(
            np.column_stack(
                [
                    robot.frame_anchors,
                    robot.platform_anchors,
                    robot.pulley_radii,
                    robot.drum_radii,
                    robot.gear_ratios,
                    robot.length_offsets,
                    robot.EA,
                    damping,
                    robot.motor_inertias,
                    robot.motor_torque_max,
                    robot.motor_speed_max,
                ]
            ),
            dtype=float,
        )
        if np.any(self.cp[:, 12] <= 0.0):
            raise ModelError("the plant needs positive motor inertias for every cable")
        self._ws, self._rk = workspace(self.cp, 19 + 3 * robot.m)
        c = getattr(self, "_c", None)
        if c is not None:
            c.bind_cables(self)

    def _set_body(self) -> None:
        r = self._robot
        mp, cp_, Ip = r.platform_mass, np.asarray(r.platform_cog), np.asarray(r.platform_inertia)
        mode, m_b, c_b, I_b = 0, mp, cp_, Ip
        pl = self.payload
        if pl is not None and self.payload_attached:
            self.sp[SP["m_obj"]] = pl.mass
            self.sp[SP["hook_point"] : SP["hook_point"] + 3] = pl.hook_point
            self.sp[SP["hook_length"]] = pl.hook_length
            self.sp[SP["hook_stiffness"]] = pl.hook_stiffness
            self.sp[SP["hook_damping"]] = pl.hook_damping
            self.sp[SP["swing_damping"]] = pl.swing_damping
            self.sp[SP["table_damping"]] = pl.table_damping
            if pl.hook_length > 0.0:
                mode = 2
            else:
                mode = 1
                co = np.asarray(pl.hook_point, dtype=float)
                Io = np.zeros((3, 3)) if pl.inertia is None else np.asarray(pl.inertia, dtype=float)
                m_b = mp + pl.mass
                c_b = (mp * cp_ + pl.mass * co) / m_b
                dp, do = cp_ - c_b, co - c_b
                I_b = (
                    Ip
                    + Io
                    + mp * (dp @ dp * np.eye(3) - np.outer(dp, dp))
                    + pl.mass * (do @ do * np.eye(3) - np.outer(do, do))
                )
                self.sp[SP["c_obj"] : SP["c_obj"] + 3] = co
        self.sp[SP["mode"]] = mode
        self.sp[SP["m_body"]] = m_b
        self.sp[SP["c_body"] : SP["c_body"] + 3] = c_b
        self.sp[SP["I_body"] : SP["I_body"] + 9] = np.asarray(I_b, dtype=float).ravel()

    def set_rest(self, pose: np.ndarray, forces: np.ndarray, motor_angles: np.ndarray | None = None) -> None:
        """Put the platform at rest at ``pose`` with cable forces ``forces``.

        Sets the unstretched lengths ``l_u = EA l_geo / (EA + f)`` and the motor
        angles. If ``motor_angles`` is given, the encoders are referenced
        (homed) so that they read these angles here: the length offsets ``l_0``
        of the true robot are adjusted, as a real robot is referenced at its
        home pose.

        Parameters
        ----------
        pose : (6,) array_like
        forces : (m,) array_like, N, positive
        motor_angles : (m,) array_like, rad, optional
        """
        pose = np.asarray(pose, dtype=float)
        forces = np.asarray(forces, dtype=float)
        if forces.shape != (self.m,) or np.any(~np.isfinite(forces)) or np.any(forces < 0.0):
            raise ModelError(f"`forces` must be {self.m} finite non-negative values, got {forces}")
        geo = cable_geometry(self._robot, pose)
        EA = self._robot.EA
        lu = EA * geo.lengths / (EA + forces)
        r = self._robot
        if motor_angles is not None:
            motor_angles = np.asarray(motor_angles, dtype=float)
            l0 = lu - r.drum_radii * motor_angles / r.gear_ratios
            self._robot = r.replace(length_offsets=l0)
            self._rebuild_cables(self._robot)
            phi = motor_angles.copy()
        else:
            phi = (lu - r.length_offsets) * r.gear_ratios / r.drum_radii
        m = self.m
        self.x[:] = 0.0
        self.x[0:3] = pose[:3]
        self.x[3:7] = _quat_from_matrix(rotation_matrix(pose[3:]))
        self.x[13 : 13 + m] = phi
        # integral state of the velocity loop balances the cable torque
        self.x[13 + 2 * m : 13 + 3 * m] = -forces * r.drum_radii / r.gear_ratios
        self._time = 0.0
        self._rest_pose = pose.copy()
        self._evaluate()

    def attach_payload(self) -> None:
        """Hook the payload on (it then loads with the share passed to :meth:`advance`)."""
        if self.payload is None:
            raise ModelError("the plant has no payload to attach")
        self.payload_attached = True
        self._set_body()
        if self.payload.hook_length > 0.0:
            R = self.rotation()
            h = R @ np.asarray(self.payload.hook_point, dtype=float)
            k0 = 13 + 3 * self.m
            self.x[k0 : k0 + 3] = self.x[0:3] + h + np.array([0.0, 0.0, -self.payload.hook_length])
            self.x[k0 + 3 : k0 + 6] = self.x[7:10] + np.cross(self.x[10:13], h)
        self._evaluate()

    def detach_payload(self) -> None:
        """Take the payload off (after its weight share went to zero)."""
        self.payload_attached = False
        self._set_body()
        self.x[13 + 3 * self.m :] = 0.0
        self._evaluate()

    # ---- stepping ------------------------------------------------------------
    def _evaluate(self, s: float = 0.0) -> None:
        if self._c is not None:
            bad = self._c.evaluate(s)
        else:
            bad = self._pk["evaluate"](
                self.x, self._omc, s, self._jam1, self.cp, self.RA, self.sp, self._dx,
                self.f_plat, self.f_winch, self.tau, self.ldot, self._ws,
            )  # fmt: skip
        if bad >= 0:
            raise PoseError(f"plant: {self._robot.cable_label(bad)} geometry invalid at pose {self.pose()}")

    def advance(
        self,
        omega_cmd: np.ndarray,
        duration: float,
        load_share: tuple[float, float] = (0.0, 0.0),
        jam: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        """Integrate over ``duration`` seconds holding the motor speed commands.

        Parameters
        ----------
        omega_cmd : (m,) array_like, rad/s
            Limited to the motor speed limits; a non-finite entry counts as 0.
        duration : float, s
            Split into equal RK4 sub-steps no longer than ``options.substep``; at most
            :data:`MAX_SUBSTEPS` of them per call (50 s at the default sub-step: integrate longer
            spans in several calls).
        load_share : (float, float)
            Share of the payload's weight on the hook at the start and end
            (linear in between).
        jam : ((3,), (3,)) arrays, N, optional
            Extra force on the payload (world) at the start and end.

        Raises
        ------
        ModelError
            If ``duration`` is not a finite number of seconds > 0 or needs more than
            :data:`MAX_SUBSTEPS` sub-steps, ``omega_cmd`` does not hold ``m`` numbers, ``jam`` is
            not two 3-vectors (nothing is integrated then).
        PoseError
            If the platform reached a pose where the pulley geometry is undefined.
        PlantDivergedError
            (a PoseError) If the state became non-finite, or the geometry broke while the sub-step
            is above the robot's stable bound: one line naming the time since :meth:`set_rest`, the
            sub-step and the bound.
        """
        n_sub = self._substeps(duration)  # checks the duration (then held as a float in _last_duration)
        dt = self._last_duration / n_sub
        omc = self._omc
        if type(omega_cmd) is np.ndarray and omega_cmd.shape == self._m_shape:
            omc[:] = omega_cmd  # clipped to the speed limits (NaN -> 0) inside the kernel
        else:
            self._set_command(omega_cmd)
        c = self._c
        if c is not None:
            if jam is None:
                self._cjam0[:] = 0.0
                self._jam1[:] = 0.0
            else:
                j0, j1 = self._jam_pair(jam)
                self._cjam0[:] = j0
                self._jam1[:] = j1
            bad = c.advance(float(load_share[0]), float(load_share[1]), dt, n_sub)
            if bad >= 0:
                self._raise_advance(bad, self._time + self._last_duration)
            self._time += self._last_duration
            return
        if jam is None:
            j0 = j1 = self._jam0
            self._jam1[:] = 0.0
        else:
            j0, j1 = self._jam_pair(jam)
            self._jam1[:] = j1
        # a diverging state overflows on its way to inf/NaN: the typed error below reports it, not
        # numpy's RuntimeWarnings (as on the compiled path)
        with np.errstate(over="ignore", invalid="ignore"):
            bad = self._advance(
                self.x,
                omc,
                float(load_share[0]),
                float(load_share[1]),
                j0,
                j1,
                self.cp,
                self.RA,
                self.sp,
                dt,
                n_sub,
                self.f_plat,
                self.f_winch,
                self.tau,
                self.ldot,
                self._ws,
                self._rk,
            )
        if bad >= 0:
            self._raise_advance(bad, self._time + self._last_duration)
        self._time += self._last_duration

    def _substeps(self, duration: float) -> int:
        """Number of equal RK4 sub-steps (none longer than ``options.substep``) for ``duration``.

        Raises
        ------
        ModelError
            ``duration`` not a finite number > 0, or more than :data:`MAX_SUBSTEPS` sub-steps.
        """
        if type(duration) is not float:
            duration = _as_seconds(duration)
        if duration == self._last_duration:
            return self._last_n_sub
        d = float(duration)
        if not (math.isfinite(d) and d > 0.0):
            raise ModelError(
                f"Plant.advance: duration must be a finite number of seconds > 0, got {duration!r}"
            )
        h = self.options.substep
        ratio = d / h
        if not ratio <= MAX_SUBSTEPS + 1e-9:
            raise ModelError(
                f"Plant.advance: duration {d:g} s needs {ratio:.4g} RK4 sub-steps of {h:g} s; one call "
                f"integrates at most {MAX_SUBSTEPS} ({MAX_SUBSTEPS * h:g} s): advance in several calls"
            )
        n_sub = max(1, math.ceil(ratio - 1e-9))
        self._last_duration, self._last_n_sub = duration, n_sub
        return n_sub

    def _set_command(self, omega_cmd: object) -> None:
        """Copy the speed commands into their buffer, or a ModelError naming the shape."""
        try:
            v = np.asarray(omega_cmd, dtype=np.float64)
        except (TypeError, ValueError):
            raise ModelError(
                f"Plant.advance: omega_cmd must be {self.m} motor speeds (rad/s), got {omega_cmd!r:.80}"
            ) from None
        if v.shape != self._m_shape:
            raise ModelError(f"Plant.advance: omega_cmd must have shape ({self.m},) (rad/s), got {v.shape}")
        self._omc[:] = v

    @staticmethod
    def _jam_pair(jam: object) -> tuple[np.ndarray, np.ndarray]:
        """``jam`` as two float64 (3,) arrays (as given if they are), or a ModelError naming it."""
        if type(jam) is tuple and len(jam) == 2:
            a, b = jam
            if type(a) is np.ndarray and type(b) is np.ndarray and a.shape == b.shape == (3,):
                return a, b
        try:
            a, b = (np.asarray(v, dtype=np.float64) for v in jam)  # type: ignore[union-attr]
        except (TypeError, ValueError):
            raise ModelError(
                f"Plant.advance: jam must be two force vectors (start, end) of shape (3,) in N, "
                f"got {jam!r:.80}"
            ) from None
        if a.shape != (3,) or b.shape != (3,):
            raise ModelError(
                f"Plant.advance: jam must be two force vectors of shape (3,) (N), got {a.shape}, {b.shape}"
            )
        return a, b

    def _raise_advance(self, bad: int, t: float | None = None) -> None:
        """The error of an integration that returned ``bad`` (a cable row, or ``m``: non-finite).

        ``t`` is the simulated time (s) at the end of the failed integration (default: the time
        since :meth:`set_rest`). A non-finite state raises :class:`PlantDivergedError` naming the
        sub-step and the stable bound of the robot at its rest pose; an invalid geometry raises it
        too when the sub-step is above that bound (the likely cause), else a
        :class:`~cablerobot.errors.PoseError` naming the cable and the pose.
        """
        t = self._time if t is None else float(t)
        n_sub = self._last_n_sub if self._last_duration > 0.0 else 1
        h = self._last_duration / n_sub if self._last_duration > 0.0 else self.options.substep
        try:
            st = plant_stability(
                self._robot,
                self._rest_pose,
                payload=self.payload if self.payload_attached else None,
                options=self.options,
            )
        except (ValueError, np.linalg.LinAlgError):  # no estimate: say what is known
            st = None
        too_long = st is not None and h > st.substep_max
        if bad < self.m and not too_long:
            raise PoseError(f"plant: {self._robot.cable_label(bad)} geometry invalid at pose {self.pose()}")
        what = "state diverged"
        if bad < self.m:
            what = f"{self._robot.cable_label(bad)} geometry invalid (the state ran off: it diverged)"
        if st is None:
            why = f"sub-step {1e3 * h:.3g} ms; no stability estimate at the rest pose {self._rest_pose}"
        elif too_long:
            why = (
                f"sub-step {1e3 * h:.3g} ms, but the robot needs <= {1e3 * st.substep_max:.3g} ms "
                f"({st.cause()}); set [plant] substep (PlantOptions.substep) below that or leave it out to "
                f"derive it"
            )
        else:
            why = (
                f"sub-step {1e3 * h:.3g} ms, inside the stable bound {1e3 * st.substep_max:.3g} ms "
                f"({st.cause()}): not the step size"
            )
        raise PlantDivergedError(f"plant: {what} at t = {t:.4g} s: {why}")

    # ---- faults --------------------------------------------------------------
    def set_torque_limit(self, cable: int, torque: float | None) -> None:
        """Limit drive ``cable``'s torque to ``torque`` (N m); None restores the robot's limit."""
        tmax = float(self._robot.motor_torque_max[cable]) if torque is None else float(torque)
        if not (np.isfinite(tmax) and tmax >= 0.0):
            raise ModelError(f"torque limit of {self._robot.cable_label(cable)} must be >= 0, got {torque!r}")
        self.cp[cable, 13] = tmax

    def cut_cable(self, cable: int) -> None:
        """Break cable ``cable``: from now on it pulls nothing (stiffness and damping zero).

        The cut survives later :meth:`attach_payload`/:meth:`detach_payload` calls,
        not :meth:`set_rest` (which rebuilds the cables).
        """
        self.cp[cable, 10] = 0.0
        self.cp[cable, 11] = 0.0
        self._evaluate()

    # ---- read-out ------------------------------------------------------------
    def rotation(self) -> np.ndarray:
        """Orientation matrix (3, 3) of the platform."""
        w, x, y, z = self.x[3:7]
        return np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )

    def pose(self) -> np.ndarray:
        """True pose ``[x, y, z, alpha, beta, gamma]`` (6,)."""
        out = np.empty(6)
        out[:3] = self.x[0:3]
        R = self.rotation()
        out[4] = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
        out[3] = math.atan2(R[2, 1], R[2, 2])
        out[5] = math.atan2(R[1, 0], R[0, 0])
        return out

    @property
    def motor_angles(self) -> np.ndarray:
        """Motor angles (m,) in rad (a view of the state)."""
        return self.x[13 : 13 + self.m]

    @property
    def motor_speeds(self) -> np.ndarray:
        """Motor speeds (m,) in rad/s (a view of the state)."""
        return self.x[13 + self.m : 13 + 2 * self.m]

    @property
    def payload_position(self) -> np.ndarray:
        """Position (3,) of the hanging payload (zeros if not hanging)."""
        return self.x[13 + 3 * self.m : 16 + 3 * self.m]

    def energy(self) -> float:
        """Mechanical energy (J): platform kinetic + potential, cable elastic, motor kinetic, payload.

        The cable term is ``EA e^2 / (2 l_u)`` for ``e > 0``; it is a potential of
        the cable force while the motor angles stay fixed.
        """
        m = self.m
        R = self.rotation()
        mb = self.sp[SP["m_body"]]
        c = self.sp[SP["c_body"] : SP["c_body"] + 3]
        Ic = self.sp[SP["I_body"] : SP["I_body"] + 9].reshape(3, 3)
        rho = R @ c
        w = self.x[10:13]
        vc = self.x[7:10] + np.cross(w, rho)
        Iw = R @ Ic @ R.T
        g = self._robot.gravity
        E = 0.5 * mb * vc @ vc + 0.5 * w @ Iw @ w - mb * g @ (self.x[0:3] + rho)
        geo = cable_geometry(self._robot, self.pose())
        lu = self.cp[:, 9] + self.cp[:, 7] * self.motor_angles / self.cp[:, 8]
        e = np.maximum(geo.lengths - lu, 0.0)
        E += float(np.sum(self.cp[:, 10] * e**2 / (2.0 * lu)))
        E += float(0.5 * np.sum(self.cp[:, 12] * self.x[13 + m : 13 + 2 * m] ** 2))
        return float(E)


def use_compiled() -> bool:
    """True if new plants run on the compiled core (it is available and not switched off).

    Tests compare both implementations by patching this function.
    """
    return _ccore.available()


def _quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` of a rotation matrix (Shepperd's method)."""
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = np.empty(4)
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    return q / np.linalg.norm(q)


def _as_seconds(duration: object) -> float:
    """A duration given as an int, a numpy scalar or a 0-d array as a float (ModelError otherwise)."""
    kind = getattr(duration, "dtype", None)
    if (
        isinstance(duration, bool)
        or not isinstance(duration, (int, float, np.integer, np.floating, np.ndarray))
        or (kind is not None and (kind.kind not in "fiu" or np.ndim(duration) != 0))
    ):
        raise ModelError(
            f"Plant.advance: duration must be a finite number of seconds > 0, got {duration!r:.60}"
        )
    return float(duration)  # type: ignore[arg-type]


def _check_buffer(arr: np.ndarray, shape: tuple[int, ...], name: str) -> None:
    """A buffer the compiled core writes or reads through a pointer: float64, C-contiguous, ``shape``."""
    ok = type(arr) is np.ndarray and arr.dtype == np.float64 and arr.flags.c_contiguous
    if not ok or arr.shape != shape:
        got = f"{arr.dtype} array of shape {arr.shape}" if isinstance(arr, np.ndarray) else type(arr).__name__
        raise ModelError(
            f"plant buffer `{name}` must be a C-contiguous float64 array of shape {shape}, got {got}"
        )


class _CPlant:
    """The plant's arrays bound to the compiled core (``cr_plant`` of ``cr_sim.h``).

    Holds a ``cr_plant`` struct whose pointers reference the plant's own numpy buffers (state,
    commands, jam forces, parameters, outputs), so that :meth:`advance` is one call with four
    scalars. ``kernels`` are C twins of the reference kernels with the same signatures.
    """

    def __init__(self, plant: Plant) -> None:
        mod = _ccore.load()
        assert mod is not None
        self.ffi, self.lib = mod.ffi, mod.lib
        ffi = self.ffi
        self._keep: list[object] = []
        self.s = ffi.new("cr_plant *")
        m = self.s.m = plant.m
        nx = 19 + 3 * m
        for name, arr, shape in (
            ("x", plant._x, (nx,)),
            ("omc", plant._omc, (m,)),
            ("jam0", plant._cjam0, (3,)),
            ("jam1", plant._jam1, (3,)),
            ("RA", plant._RA, (m, 3, 3)),
            ("sp", plant._sp, (N_SP,)),
            ("f_plat", plant._f_plat, (m,)),
            ("f_winch", plant._f_winch, (m,)),
            ("tau", plant._tau, (m,)),
            ("ldot", plant._ldot, (m,)),
            ("dx", plant._dx, (nx,)),
        ):
            setattr(self.s, name, self._ptr(arr, shape, name))
        self.bind_cables(plant)
        self.kernels = {"evaluate": self._evaluate_k, "rk4_advance": self._advance_k}

    def _ptr(self, arr: np.ndarray, shape: tuple[int, ...], name: str) -> object:
        """The ``double *`` of one of the plant's buffers, checked once here (kept alive)."""
        _check_buffer(arr, shape, name)
        p = self.ffi.cast("double *", self.ffi.from_buffer(arr))
        self._keep.append(arr)
        return p

    def bind_cables(self, plant: Plant) -> None:
        """(Re)bind ``cp`` and the work memory (``_rebuild_cables`` replaces them)."""
        m = plant.m
        _check_buffer(plant._cp, (m, 15), "cp")
        _check_buffer(plant._ws, plant._ws.shape, "work")
        if plant._ws.nbytes < int(self.lib.cr_sim_work_size(m)):
            raise ModelError(f"plant work memory of {plant._ws.nbytes} bytes is too small for {m} cables")
        self._cp, self._work = plant._cp, plant._ws  # kept alive while bound
        self.s.cp = self.ffi.cast("double *", self.ffi.from_buffer(plant._cp))
        self.s.work = self.ffi.cast("void *", self.ffi.from_buffer(plant._ws))

    def advance(self, s0: float, s1: float, dt: float, n_sub: int) -> int:
        """``cr_plant_advance``: -1, a cable row, m (diverged)."""
        r = self.lib.cr_plant_advance(self.s, s0, s1, dt, n_sub)
        if r == -2:
            raise ModelError(
                f"plant: invalid arguments to the compiled integrator (dt={dt!r}, n_sub={n_sub})"
            )
        return int(r)

    def evaluate(self, s_load: float) -> int:
        """``cr_plant_evaluate`` (jam = the plant's ``_jam1``)."""
        return int(self.lib.cr_plant_evaluate(self.s, s_load))

    # C twins of the reference kernels (same signatures; used by tests and code that calls
    # ``plant._pk`` directly)
    def _d(self, arr: np.ndarray) -> object:
        a = np.ascontiguousarray(arr, dtype=np.float64)
        return self.ffi.cast("double *", self.ffi.from_buffer(a)), a

    def _evaluate_k(self, x, omc, s_load, jam, cp, RA, sp, dx, f_plat, f_winch, tau, ldot, ws=None) -> int:
        m = cp.shape[0]
        ws = np.zeros(int(self.lib.cr_sim_work_size(m)) // 8) if ws is None else ws
        outs = (dx, f_plat, f_winch, tau, ldot)
        for o, name in zip(outs, ("dx", "f_plat", "f_winch", "tau", "ldot"), strict=True):
            _check_buffer(o, np.shape(o), name)
        keep = [self._d(v) for v in (x, omc, jam, cp, RA, sp)]
        ptr = [k[0] for k in keep] + [self.ffi.from_buffer("double[]", o) for o in outs]
        r = self.lib.cr_sim_evaluate(
            m,
            ptr[0],
            ptr[1],
            float(s_load),
            ptr[2],
            ptr[3],
            ptr[4],
            ptr[5],
            *ptr[6:],
            self.ffi.from_buffer(ws),
        )
        return int(r)

    def _advance_k(
        self, x, omc, s0, s1, jam0, jam1, cp, RA, sp, dt, n_sub, f_plat, f_winch, tau, ldot, ws=None, rk=None
    ) -> int:
        m = cp.shape[0]
        ws = np.zeros(int(self.lib.cr_sim_work_size(m)) // 8) if ws is None else ws
        names = ("x", "omc", "f_plat", "f_winch", "tau", "ldot")
        for o, name in zip((x, omc, f_plat, f_winch, tau, ldot), names, strict=True):
            _check_buffer(o, np.shape(o), name)
        keep = [self._d(v) for v in (jam0, jam1, cp, RA, sp)]
        fb = self.ffi.from_buffer
        r = self.lib.cr_sim_rk4_advance(
            m,
            fb("double[]", x),
            fb("double[]", omc),
            float(s0),
            float(s1),
            keep[0][0],
            keep[1][0],
            keep[2][0],
            keep[3][0],
            keep[4][0],
            float(dt),
            int(n_sub),
            fb("double[]", f_plat),
            fb("double[]", f_winch),
            fb("double[]", tau),
            fb("double[]", ldot),
            fb(ws),
        )
        return int(r)
