"""A controller's gains, limits and supervisor options for a robot, and where each comes from.

One set of rules for every place that builds a controller: the closed-loop simulation
(:func:`cablerobot.simulation.run_handling`), the C export (``cablerobot export-c``,
:mod:`cablerobot.deploy`) and user code (:func:`build_controller`). Every value a caller gives (a
scenario's ``[controller]`` section) is used; the rest is the robot's or derived from it:

========================  =====================================================================  =======
parameter                 rule                                                                   source
========================  =====================================================================  =======
``f_min``                 the robot's own limits per cable (``robot.f_min``)                     robot
``f_max``                 the robot's ``f_max``, where a drive cannot pull it at most            robot
                          :data:`DRIVE_SHARE` of what it can (``motor_torque_max i_G / R_D``;
                          :func:`usable_f_max`)
``kp``, ``ki`` (APC)      :func:`cablerobot.control.tuning.suggest_gains` with ``kv`` at the      tuning
                          gain pose (a scenario's home; the export without a scenario: the
                          middle of the path study's default path)
``kv``                    :data:`cablerobot.control.tuning.KV_DEFAULT`, 16.7 1/s (paper eq. 10)  default
``output_limit``          :data:`OUTPUT_LIMIT_SHARE` (0.1) x the smallest motor speed limit      robot
                          (62.8 rad/s on copacabana, whose tuned scenarios use 60; inside
                          ``check_gains``' bound of 0.2 x that limit)
``force_margin`` (APC)    :data:`FORCE_MARGIN_SHARE` (1.5 %) of the smallest force range         robot
                          ``min_i (f_max,i - f_min,i)`` (9.75 N on copacabana, whose tuned
                          scenarios use 10 N; docs/controller-tuning.md: 1-3 % is typical)
``kd``                    0 (a PI force loop, as ``suggest_gains`` tunes it)                     default
``velocity_feedforward``  off (the paper's setting)                                              default
``integral_leak_time``    1 s (docs/controller-tuning.md)                                        default
``dt``                    1 ms (a scenario's default ``control_period``)                         default
supervisor                :meth:`~cablerobot.control.supervision.SupervisorOptions.for_robot`    robot
                          (APC: with ``planned_f_min = f_min``)
========================  =====================================================================  =======

Given force limits outside the robot's rating (``f_max`` above a cable's ``f_max``, ``f_min`` below its
``f_min``) are refused (:class:`~cablerobot.errors.ScenarioError` naming the cable): a controller never
commands more than the robot can take. The values are checked with
:func:`cablerobot.control.tuning.check_gains` (one ``UserWarning`` per finding, naming it). STD has no
force loop: its ``kp``, ``ki``, ``kd`` and ``force_margin`` are 0 and marked unused.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from cablerobot.control.supervision import SupervisorOptions
from cablerobot.errors import ModelError, ScenarioError
from cablerobot.model.robot import Robot

__all__ = [
    "DEFAULTS",
    "DEFAULT_DT",
    "DERIVATIVE_FILTER",
    "DRIVE_SHARE",
    "FORCE_LOOP_ONLY",
    "FORCE_MARGIN_SHARE",
    "F_MIN_SHARE",
    "OUTPUT_LIMIT_SHARE",
    "PARAMETERS",
    "ControllerParameters",
    "build_controller",
    "check_ratings",
    "derive_parameters",
    "f_min_floor",
    "source_text",
    "usable_f_max",
]

#: a derived upper force limit keeps at most this share of the drive's pull ``motor_torque_max i_G / R_D``
#: (the supervisor's ``drive_force_margin``: APC caps a saturated drive's cable to it as well)
DRIVE_SHARE = 0.9
#: a derived lower force limit is at least this share of the smallest usable f_max (the paper: 50 N of
#: 700 N): a robot file's f_min of 0 (CASPR's default) would let APC plan cables at the sensors' noise
#: level and leave the supervisor no force to tell a lost cable by
F_MIN_SHARE = 0.05
#: derived force margin: this share of the smallest force range ``min_i (f_max,i - f_min,i)``
FORCE_MARGIN_SHARE = 0.015
#: derived output limit of the force PID: this share of the smallest motor speed limit
OUTPUT_LIMIT_SHARE = 0.1
#: ForcePID's derivative filter time constant (s); ApcController does not change it
DERIVATIVE_FILTER = 5e-3
#: control period without a given one (s): a scenario's default ``control_period``
DEFAULT_DT = 1e-3
#: the values of the rules marked "default"
DEFAULTS: dict[str, Any] = {"kd": 0.0, "velocity_feedforward": False, "integral_leak_time": 1.0}
#: the parameters of :class:`ControllerParameters` whose source :attr:`ControllerParameters.sources` names
PARAMETERS = (
    "f_min", "f_max", "kv", "kp", "ki", "kd", "output_limit", "force_margin", "dt",
    "velocity_feedforward", "integral_leak_time", "derivative_filter", "supervision",
)  # fmt: skip
#: parameters of the force loop, which STD has not: 0 for STD
FORCE_LOOP_ONLY = ("kp", "ki", "kd", "force_margin")


@dataclass(frozen=True)
class ControllerParameters:
    """Gains and limits of a controller (the fields of ``cr_apc_params``) and their sources.

    Attributes
    ----------
    controller : {"apc", "std"}
    dt : float, s
        Control period.
    kv : float, 1/s
    velocity_feedforward : bool
    kp : float, (rad/s)/N
    ki : float, (rad/s)/(N s)
    kd : float, (rad/s) s/N
    output_limit : float, rad/s
    derivative_filter : float, s
    force_margin : float, N
    integral_leak_time : float, s
    f_min, f_max : (m,) ndarray, N
        Force limits of the controller (the robot's, or given ones inside them).
    gain_pose : (pose_size,) ndarray
        Pose at which ``kp`` / ``ki`` were derived and the gains checked.
    scenario : str
        Where the given values came from (a scenario's bundled name or file; "" for none).
    supervision : SupervisorOptions
        Thresholds of the supervisor's per-cycle checks (:meth:`SupervisorOptions.for_robot`;
        APC with ``planned_f_min = f_min``).
    detect_loss : bool
        The supervisor's cable-loss check (APC only).
    sources : dict of str to str
        Per name of :data:`PARAMETERS`: ``"robot"`` (the robot's value or a rule on its data),
        ``"tuning"`` (:func:`~cablerobot.control.tuning.suggest_gains`), ``"default"``,
        ``"scenario NAME"`` or ``"unused"`` (STD: the parameters only APC reads); see the module
        docstring and :func:`source_text`.
    """

    controller: Literal["apc", "std"]
    dt: float
    kv: float
    velocity_feedforward: bool
    kp: float
    ki: float
    kd: float
    output_limit: float
    derivative_filter: float
    force_margin: float
    integral_leak_time: float
    f_min: np.ndarray = field(repr=False)
    f_max: np.ndarray = field(repr=False)
    gain_pose: np.ndarray = field(repr=False)
    scenario: str = ""
    supervision: SupervisorOptions = field(default_factory=SupervisorOptions)
    detect_loss: bool = False
    sources: dict[str, str] = field(default_factory=dict)

    def derived(self) -> list[str]:
        """The parameters not given (their source is not a scenario), in :data:`PARAMETERS` order."""
        return [k for k in PARAMETERS if not self.sources.get(k, "").startswith("scenario")]


def usable_f_max(robot: Robot) -> np.ndarray:
    """Per cable, the upper force limit a controller can plan with: ``f_max``, or :data:`DRIVE_SHARE`
    of the drive's pull ``motor_torque_max i_G / R_D`` where that is less (N, (m,)).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> r = load_robot("copacabana")
    >>> float(usable_f_max(r)[0]), float(usable_f_max(r.replace(motor_torque_max=r.motor_torque_max / 5))[0])
    (700.0, 270.0)
    """
    from cablerobot.model.plausibility import drive_force_limits

    return np.minimum(np.asarray(robot.f_max, dtype=float), DRIVE_SHARE * drive_force_limits(robot))


def f_min_floor(robot: Robot) -> np.ndarray:
    """Per cable, the lower force limit a controller plans with: ``f_min``, raised to
    :data:`F_MIN_SHARE` of the smallest :func:`usable_f_max` (to 3 significant digits) where it is
    lower (N, (m,)).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> r = load_robot("planar4")
    >>> float(r.f_min[0]), float(f_min_floor(r)[0]), float(f_min_floor(r.replace(f_min=[0.0] * 4))[0])
    (10.0, 10.0, 10.0)
    """
    floor = float(f"{F_MIN_SHARE * float(np.min(usable_f_max(robot))):.3g}")
    return np.maximum(np.asarray(robot.f_min, dtype=float), floor)


def source_text(p: ControllerParameters, name: str) -> str:
    """Where parameter ``name`` of ``p`` came from, with the rule of a derived value (one line).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> p = derive_parameters(load_robot("copacabana"), "apc", gain_pose=[0, 0, 1.5, 0, 0, 0])
    >>> source_text(p, "f_max"), source_text(p, "force_margin")
    ('robot', 'robot: 1.5 % of the smallest force range f_max - f_min')
    >>> source_text(p, "kp")
    'tuning: suggest_gains at pose [0, 0, 1.5, 0, 0, 0]'
    """
    src = p.sources.get(name, "")
    if src == "tuning":
        pose = ", ".join(f"{v:.4g}" for v in np.asarray(p.gain_pose).ravel())
        return f"tuning: suggest_gains at pose [{pose}]"
    if src == "robot: floor" and name == "f_min":
        return (f"robot: f_min, raised to {100 * F_MIN_SHARE:g} % of the smallest usable f_max where lower "
                "(a cable planned near 0 N is slack within the sensors' noise)")
    if src == "robot: drives" and name == "f_max":
        return f"robot: f_max, capped at {DRIVE_SHARE:g} x what the drives pull (motor_torque_max i_G / R_D)"
    if src == "robot" and name == "output_limit":
        return f"robot: {OUTPUT_LIMIT_SHARE:g} x the smallest motor speed limit"
    if src == "robot" and name == "force_margin":
        return f"robot: {100 * FORCE_MARGIN_SHARE:g} % of the smallest force range f_max - f_min"
    if src == "robot" and name == "supervision":
        return "robot: SupervisorOptions.for_robot" + (
            " with planned_f_min = f_min" if p.controller == "apc" else ""
        )
    if src == "default" and name == "kv":
        return "default: tuning.KV_DEFAULT (paper eq. 10)"
    if src == "unused":
        return "unused by STD" + (" (0)" if name in FORCE_LOOP_ONLY else "")
    return src


def check_ratings(robot: Robot, f_min: np.ndarray, f_max: np.ndarray, where: str) -> None:
    """Refuse force limits outside the robot's rating, or not ordered, naming the first cable.

    Raises
    ------
    ScenarioError
        ``f_max`` above a cable's ``f_max``, ``f_min`` below its ``f_min``, or ``f_min >= f_max``.
    """
    for arr, rating, key, word, sign, why in (
        (f_max, robot.f_max, "f_max", "above", 1.0, "a controller must never command more than it can take"),
        (f_min, robot.f_min, "f_min", "below", -1.0, "a controller must not plan tensions below its rating"),
    ):
        bad = np.flatnonzero(sign * (arr - rating) > 0.0)
        if bad.size:
            i = int(bad[0])
            more = f" (and {bad.size - 1} more cables)" if bad.size > 1 else ""
            bound = f"<= {float(np.min(rating)):g}" if key == "f_max" else f">= {float(np.max(rating)):g}"
            raise ScenarioError(
                f"{where}: controller.{key} = {arr[i]:g} N is {word} the robot's rating of "
                f"{robot.cable_label(i)}, {key} = {rating[i]:g} N{more}: {why}; use {bound} N or leave "
                f"controller.{key} out (the robot's limits)"
            )
    for i in range(robot.m):
        if not f_min[i] < f_max[i]:
            raise ScenarioError(
                f"{where}: force limits of {robot.cable_label(i)}: f_min = {f_min[i]:g} N must be below "
                f"f_max = {f_max[i]:g} N"
            )


def derive_parameters(
    robot: Robot,
    controller: str,
    *,
    given: Mapping[str, Any] | None = None,
    label: str = "",
    gain_pose: Any,
    kp_velocity: float | None = None,
    check: bool = True,
) -> ControllerParameters:
    """The controller's parameters for ``robot``: the ``given`` values, the rules for the rest.

    Parameters
    ----------
    robot : Robot
    controller : {"apc", "std"}
    given : mapping, optional
        Values set by the caller (a scenario's ``[controller]`` section, ``dt`` its
        ``control_period``), by the names of :data:`PARAMETERS`; ``f_min`` / ``f_max`` a scalar or
        per cable. Their source is ``"scenario LABEL"``.
    label : str
        Name of the scenario the given values come from (for the sources and the messages).
    gain_pose : (pose_size,) array_like
        Pose at which ``kp`` / ``ki`` are derived and the gains checked.
    kp_velocity : float, optional
        The drives' velocity-loop gain (N m s/rad) for the bandwidth check of ``check_gains``.
    check : bool
        Issue :func:`~cablerobot.control.tuning.check_gains`'s findings as ``UserWarning``.

    Returns
    -------
    ControllerParameters

    Raises
    ------
    ScenarioError
        Unknown controller, given force limits outside the robot's rating or not ordered, a force
        margin of half the force range or more.
    ModelError
        APC on a robot without redundancy (``m <= n``); APC force limits that are not finite; ``kp``
        / ``ki`` to derive where the robot's loop gain is not finite and positive; an ``output_limit``
        to derive from a motor speed limit that is not finite.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> p = derive_parameters(load_robot("planar4"), "apc", gain_pose=[0.0, 0.0, 0.0])
    >>> float(p.f_max[0]), p.sources["f_max"], round(p.kp, 4), p.sources["kp"], p.force_margin
    (200.0, 'robot', 0.0262, 'tuning', 2.85)
    """
    from cablerobot.control.tuning import KV_DEFAULT, check_gains, force_loop_gains, suggest_gains

    if controller not in ("apc", "std"):
        raise ScenarioError(f"controller must be 'apc' or 'std', got {controller!r}")
    apc = controller == "apc"
    if apc and robot.m <= robot.n:
        from cablerobot.control.controllers import apc_redundancy_message

        raise ModelError(apc_redundancy_message(robot))
    vals = {k: v for k, v in (given or {}).items() if v is not None}
    unknown = sorted(set(vals) - set(PARAMETERS))
    if unknown:
        raise ScenarioError(f"unknown controller parameter(s) {unknown}; expected some of {list(PARAMETERS)}")
    where = f"scenario {label}" if label else f"robot {robot.name!r}"
    sources: dict[str, str] = {}

    def pick(name: str, derived: Any, how: str) -> Any:
        sources[name] = f"scenario {label}".rstrip() if name in vals else how
        return vals[name] if name in vals else derived

    m = robot.m
    usable = usable_f_max(robot)
    capped = bool(np.any(usable < robot.f_max))
    floored = f_min_floor(robot)
    raised = bool(np.any(floored > robot.f_min))
    f_min = np.array(np.broadcast_to(pick("f_min", floored, "robot: floor" if raised else "robot"), (m,)),
                     dtype=float)  # fmt: skip
    f_max = np.array(np.broadcast_to(pick("f_max", usable, "robot: drives" if capped else "robot"), (m,)),
                     dtype=float)  # fmt: skip
    check_ratings(robot, f_min, f_max, where)
    if apc:
        bad = np.flatnonzero(~(np.isfinite(f_min) & np.isfinite(f_max)))
        if bad.size:
            i = int(bad[0])
            raise ModelError(
                f"robot {robot.name!r}: APC needs finite force limits; {robot.cable_label(i)} has "
                f"f_min = {f_min[i]:g} N, f_max = {f_max[i]:g} N"
            )
    span = float(np.min(f_max - f_min))
    kv = float(pick("kv", KV_DEFAULT, "default"))
    dt = float(pick("dt", DEFAULT_DT, "default"))
    vff = bool(pick("velocity_feedforward", DEFAULTS["velocity_feedforward"], "default"))
    kd = float(pick("kd", DEFAULTS["kd"], "default"))
    leak = float(pick("integral_leak_time", DEFAULTS["integral_leak_time"], "default"))
    speed = float(np.min(robot.motor_speed_max))
    if apc and "output_limit" not in vals and not (math.isfinite(speed) and speed > 0.0):
        raise ModelError(
            f"robot {robot.name!r}: cannot derive output_limit from a motor speed limit of {speed:g} rad/s; "
            "set controller.output_limit in a scenario (--scenario)"
        )
    output_limit = float(pick("output_limit", OUTPUT_LIMIT_SHARE * speed, "robot"))
    force_margin = float(pick("force_margin", FORCE_MARGIN_SHARE * span, "robot"))
    if apc and not force_margin < span / 2:
        raise ScenarioError(
            f"{where}: controller.force_margin = {force_margin:g} N must be below half the smallest "
            f"force range, {span / 2:g} N"
        )
    pose = np.asarray(gain_pose, dtype=float)
    kp = ki = 0.0
    if apc:
        derived = (0.0, 0.0)
        if not {"kp", "ki"} <= set(vals):
            with np.errstate(divide="ignore", invalid="ignore"):  # a zero length: g = inf, refused below
                g = float(np.median(force_loop_gains(robot, pose)))
            if not (math.isfinite(g) and g > 0.0):
                raise ModelError(
                    f"robot {robot.name!r}: cannot derive kp, ki: the force loop's gain g = EA/l R_D/i_G at "
                    f"pose {np.round(pose, 4).tolist()} is {g:g} N/rad (median over the cables; EA or the "
                    "cable lengths unusable); set controller.kp and controller.ki in a scenario (--scenario)"
                )
            s = suggest_gains(robot, pose, kv=kv)
            derived = (s.kp, s.ki)
        kp = float(pick("kp", derived[0], "tuning"))
        ki = float(pick("ki", derived[1], "tuning"))
    sources["derivative_filter"] = "default"
    sources["supervision"] = "robot"
    if not apc:
        for name in (*FORCE_LOOP_ONLY, "output_limit", "integral_leak_time"):
            sources[name] = "unused"
        kp = ki = kd = force_margin = 0.0
    if check:
        msgs = check_gains(
            robot, pose, kv=kv, kp=kp if apc else None, ki=ki if apc else None,
            output_limit=output_limit if apc else None, force_margin=force_margin,
            f_min=vals.get("f_min"), f_max=vals.get("f_max"), dt=dt, kp_velocity=kp_velocity,
            velocity_feedforward=vff,
        )  # fmt: skip
        for msg in msgs:
            warnings.warn(f"{where}: {msg}", UserWarning, stacklevel=2)
    sup = SupervisorOptions.for_robot(robot, planned_f_min=f_min if apc else None)
    return ControllerParameters(
        controller="apc" if apc else "std",
        dt=dt,
        kv=kv,
        velocity_feedforward=vff,
        kp=kp,
        ki=ki,
        kd=kd,
        output_limit=output_limit,
        derivative_filter=DERIVATIVE_FILTER,
        force_margin=force_margin,
        integral_leak_time=leak,
        f_min=np.ascontiguousarray(f_min),
        f_max=np.ascontiguousarray(f_max),
        gain_pose=pose,
        scenario=label,
        supervision=sup,
        detect_loss=apc,
        sources={k: sources[k] for k in PARAMETERS},
    )


def build_controller(robot: Robot, reference: Any, p: ControllerParameters, *, core: str = "auto") -> Any:
    """The :class:`~cablerobot.control.StdController` / :class:`~cablerobot.control.ApcController` of ``p``
    (``p`` kept as its ``parameters`` attribute).

    Parameters
    ----------
    robot : Robot
        The controller's model.
    reference : SampledReference
    p : ControllerParameters
    core : {"auto", "c", "python"}
    """
    from cablerobot.control.controllers import ApcController, StdController

    common = dict(kv=p.kv, velocity_feedforward=p.velocity_feedforward, dt=p.dt, supervision=p.supervision,
                  core=core)  # fmt: skip
    if p.controller == "std":
        ctl = StdController(robot, reference, **common)
        ctl.parameters = p
        return ctl
    ctl = ApcController(
        robot, reference, kp=p.kp, ki=p.ki, kd=p.kd, output_limit=p.output_limit, f_min=p.f_min,
        f_max=p.f_max, force_margin=p.force_margin, integral_leak_time=p.integral_leak_time, **common,
    )  # fmt: skip
    ctl.parameters = p
    return ctl
