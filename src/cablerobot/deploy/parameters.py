"""The exported controller's gains and limits, and where each comes from (issue 18 item 3).

:func:`controller_parameters` chooses the values ``cablerobot export-c``
(:func:`cablerobot.deploy.export.export_c`) writes into ``cr_robot_params.h``; :func:`source_text`
names the source of each (the header's comment and the CLI's summary print it).

Where the controller's parameters come from. Without a scenario every value is the robot's or
derived from it:

========================  =====================================================================  =======
parameter                 rule                                                                   source
========================  =====================================================================  =======
``f_min``, ``f_max``      the robot's own limits per cable (``robot.f_min``, ``robot.f_max``)    robot
``kp``, ``ki`` (APC)      :func:`cablerobot.control.tuning.suggest_gains` with ``kv``, at the    tuning
                          middle of the path study's default path
                          (:func:`cablerobot.studies.path_study.default_path`), for every
                          motion pattern (the loop gain ``g = EA/l R_D/i_G`` does not depend
                          on it)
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
                          (APC: with ``planned_f_min = f_min``), as the Python controllers
========================  =====================================================================  =======

``kd``, ``velocity_feedforward``, ``integral_leak_time`` and ``dt`` are the defaults of a
scenario's ``[controller]`` section and ``control_period`` (docs/scenario-format.md). STD has no
force loop: its ``kp``, ``ki``, ``kd`` and ``force_margin`` are written as 0, ``output_limit`` and
``integral_leak_time`` as the rules give them (all unused by ``cr_std_*``).

With a scenario, each value its ``[controller]`` section (or its ``control_period``) sets is used and
the rule above gives the rest (``kp`` / ``ki`` derived at the scenario's home pose for a spatial robot,
as :func:`cablerobot.simulation.run_handling` derives them). A scenario that names a robot (its
``robot`` field; the bundled scenarios name copacabana) must name the exported one: the same bundled
name, the same file (paths resolved, a CASPR folder as its ``*_cables.xml``) or a file with the same
model; else :class:`~cablerobot.errors.ScenarioError`, naming both. A scenario without a ``robot``
field fits any robot. Scenario force limits outside the robot's rating (``f_max`` above a cable's
``f_max``, ``f_min`` below its ``f_min``) are refused (``ScenarioError`` naming the cable): the exported
controller never commands more than the robot can take. The derived parameters are checked with
:func:`cablerobot.control.tuning.check_gains` as a scenario's are (one ``UserWarning`` per finding).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from cablerobot.control.supervision import SupervisorOptions
from cablerobot.errors import CableRobotError, ModelError, ScenarioError
from cablerobot.model.robot import Robot
from cablerobot.simulation.scenario import ControllerSection, Scenario, load_scenario

__all__ = [
    "DEFAULT_DT",
    "DERIVATIVE_FILTER",
    "FORCE_LOOP_ONLY",
    "FORCE_MARGIN_SHARE",
    "OUTPUT_LIMIT_SHARE",
    "PARAMETERS",
    "ControllerParameters",
    "controller_parameters",
    "source_text",
]

#: derived force margin: this share of the smallest force range ``min_i (f_max,i - f_min,i)``
FORCE_MARGIN_SHARE = 0.015
#: derived output limit of the force PID: this share of the smallest motor speed limit
OUTPUT_LIMIT_SHARE = 0.1
#: ForcePID's derivative filter time constant (s); ApcController does not change it
DERIVATIVE_FILTER = 5e-3
#: control period without a scenario (s): a scenario's default ``control_period``
DEFAULT_DT = float(Scenario.model_fields["control_period"].default)
#: the parameters of :class:`ControllerParameters` whose source :attr:`ControllerParameters.sources` names
PARAMETERS = (
    "f_min", "f_max", "kv", "kp", "ki", "kd", "output_limit", "force_margin", "dt",
    "velocity_feedforward", "integral_leak_time", "derivative_filter", "supervision",
)  # fmt: skip
#: parameters of the force loop, which STD has not: written as 0 for STD
FORCE_LOOP_ONLY = ("kp", "ki", "kd", "force_margin")


@dataclass(frozen=True)
class ControllerParameters:
    """Gains and limits of the exported controller (the fields of ``cr_apc_params``).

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
        Force limits of the controller (the robot's, or a scenario's inside them).
    gain_pose : (pose_size,) ndarray
        Pose at which ``kp`` / ``ki`` were derived and the gains checked.
    scenario : str
        The scenario's bundled name or file ("" without a scenario).
    supervision : SupervisorOptions
        Thresholds of the supervisor's per-cycle checks, as the Python controller chooses them
        (:meth:`SupervisorOptions.for_robot`; APC with ``planned_f_min = f_min``).
    detect_loss : bool
        The supervisor's cable-loss check (APC only, as in Python).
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


def source_text(p: ControllerParameters, name: str) -> str:
    """Where parameter ``name`` of ``p`` came from, with the rule of a derived value (one line).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> p = controller_parameters(load_robot("copacabana"))
    >>> source_text(p, "f_max"), source_text(p, "force_margin")
    ('robot', 'robot: 1.5 % of the smallest force range f_max - f_min')
    >>> source_text(p, "kp")
    'tuning: suggest_gains at pose [0, 0, 1.5, 0, 0, 0]'
    """
    src = p.sources.get(name, "")
    if src == "tuning":
        pose = ", ".join(f"{v:.4g}" for v in np.asarray(p.gain_pose).ravel())
        return f"tuning: suggest_gains at pose [{pose}]"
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


def _scenario_label(sc: Scenario) -> str:
    """A scenario's bundled name, or its file (or its ``name`` when built in code)."""
    source = str(sc.source or "")
    if source.startswith("<bundled ") and source.endswith(">"):
        return source[len("<bundled ") : -1]
    return source or sc.name


def _robot_key(spec: str) -> str:
    """What identifies a robot given as a bundled name, ``<bundled NAME>`` or a file path: the
    ``<bundled NAME>`` form, or the resolved file (a CASPR model folder: its ``*_cables.xml``)."""
    from cablerobot.model.io import bundled_robots

    if spec in bundled_robots():
        return f"<bundled {spec}>"
    if spec.startswith("<bundled ") or not spec:
        return spec
    p = Path(spec)
    try:
        if p.is_dir():
            found = sorted(p.glob("*_cables.xml"))
            if len(found) == 1:
                p = found[0]
        return str(p.resolve())
    except OSError:  # pragma: no cover - unreadable folder: compare the text
        return spec


def _check_scenario_robot(robot: Robot, sc: Scenario, label: str) -> None:
    """Refuse a scenario whose ``robot`` field names another robot than ``robot``."""
    if "robot" not in sc.model_fields_set:
        return  # the scenario names no robot: its [controller] section is meant for any
    if robot.source and _robot_key(sc.robot) == _robot_key(robot.source):
        return
    from cablerobot.model.io import load_robot

    try:  # a copy of the same model under another name or folder is the same robot
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            same = load_robot(sc.robot) == robot
    except (CableRobotError, OSError, ValueError):
        same = False
    if not same:
        raise ScenarioError(
            f"scenario {label}: robot = {sc.robot!r} is not the exported robot {robot.name!r} "
            f"({robot.source or 'built in code'}): its [controller] section is meant for that robot; give a "
            "scenario written for this robot (or one without a robot field), or leave --scenario out to "
            "derive the limits and gains from the robot"
        )


def _check_ratings(robot: Robot, f_min: np.ndarray, f_max: np.ndarray, where: str) -> None:
    """Refuse force limits outside the robot's rating, or not ordered, naming the first cable."""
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


def _gain_pose(robot: Robot, sc: Scenario | None) -> np.ndarray:
    """The pose the force gains are derived and checked at: a scenario's home (as ``run_handling``)
    for a spatial robot, else the middle of the path study's default path."""
    if sc is not None and robot.motion_pattern == "3R3T":
        return np.asarray(sc.trajectory.home(), dtype=float)
    from cablerobot.studies.path_study import default_path

    p = default_path(robot)
    return (np.asarray(p.start, dtype=float) + np.asarray(p.end, dtype=float)) / 2


def controller_parameters(
    robot: Robot, scenario: Scenario | str | Path | None = None, controller: str = "apc"
) -> ControllerParameters:
    """The controller's gains and limits for ``robot`` (rules and sources: the module docstring).

    Parameters
    ----------
    robot : Robot
    scenario : Scenario, bundled name, path or None
        None: every parameter from the robot's rules. Else the values the scenario's
        ``[controller]`` section (and ``control_period``) sets, the robot's rules for the rest.
    controller : {"apc", "std"}

    Returns
    -------
    ControllerParameters

    Raises
    ------
    ScenarioError
        Unknown controller, bad scenario, a scenario for another robot, scenario force limits
        outside the robot's rating or not ordered, a force margin of half the force range or more.
    ModelError
        APC on a robot without redundancy (``m <= n``); APC force limits that are not finite; ``kp``
        / ``ki`` to derive where the robot's loop gain is not finite and positive (set them in a
        scenario); an ``output_limit`` to derive from a motor speed limit that is not finite.

    Warns
    -----
    UserWarning
        One line per parameter :func:`cablerobot.control.tuning.check_gains` finds implausible.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> p = controller_parameters(load_robot("planar4"))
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
    sc = None if scenario is None else scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    label = "" if sc is None else _scenario_label(sc)
    where = f"scenario {label}" if sc is not None else f"robot {robot.name!r}"
    c = ControllerSection() if sc is None else sc.controller
    given = set() if sc is None else {k for k in c.model_fields_set if getattr(c, k) is not None}
    if sc is not None:
        _check_scenario_robot(robot, sc, label)
        if "control_period" in sc.model_fields_set:
            given.add("dt")
    sources: dict[str, str] = {}

    def pick(name: str, value_given: object, derived: object, how: str) -> object:
        sources[name] = f"scenario {label}" if name in given else how
        return value_given if name in given else derived

    m = robot.m
    f_min = np.array(pick("f_min", np.full(m, c.f_min or 0.0), robot.f_min, "robot"), dtype=float)
    f_max = np.array(pick("f_max", np.full(m, c.f_max or 0.0), robot.f_max, "robot"), dtype=float)
    _check_ratings(robot, f_min, f_max, where)
    if apc:
        bad = np.flatnonzero(~(np.isfinite(f_min) & np.isfinite(f_max)))
        if bad.size:
            i = int(bad[0])
            raise ModelError(
                f"robot {robot.name!r}: APC needs finite force limits; {robot.cable_label(i)} has "
                f"f_min = {f_min[i]:g} N, f_max = {f_max[i]:g} N"
            )
    span = float(np.min(f_max - f_min))
    defaults = ControllerSection()
    kv = float(pick("kv", c.kv, KV_DEFAULT, "default"))
    dt = float(pick("dt", None if sc is None else sc.control_period, DEFAULT_DT, "default"))
    vff = bool(pick("velocity_feedforward", c.velocity_feedforward, defaults.velocity_feedforward, "default"))
    kd = float(pick("kd", c.kd, defaults.kd, "default"))
    leak = float(pick("integral_leak_time", c.integral_leak_time, defaults.integral_leak_time, "default"))
    speed = float(np.min(robot.motor_speed_max))
    if apc and "output_limit" not in given and not (math.isfinite(speed) and speed > 0.0):
        raise ModelError(
            f"robot {robot.name!r}: cannot derive output_limit from a motor speed limit of {speed:g} rad/s; "
            "set controller.output_limit in a scenario (--scenario)"
        )
    output_limit = float(pick("output_limit", c.output_limit, OUTPUT_LIMIT_SHARE * speed, "robot"))
    force_margin = float(pick("force_margin", c.force_margin, FORCE_MARGIN_SHARE * span, "robot"))
    if apc and not force_margin < span / 2:
        raise ScenarioError(
            f"{where}: controller.force_margin = {force_margin:g} N must be below half the smallest "
            f"force range, {span / 2:g} N"
        )
    pose = _gain_pose(robot, sc)
    kp = ki = 0.0
    if apc:
        derived = (0.0, 0.0)
        if not {"kp", "ki"} <= given:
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
        kp = float(pick("kp", c.kp, derived[0], "tuning"))
        ki = float(pick("ki", c.ki, derived[1], "tuning"))
    sources["derivative_filter"] = "default"
    sources["supervision"] = "robot"
    if not apc:
        for name in (*FORCE_LOOP_ONLY, "output_limit", "integral_leak_time"):
            sources[name] = "unused"
        kp = ki = kd = force_margin = 0.0
    msgs = check_gains(
        robot, pose, kv=kv, kp=kp if apc else None, ki=ki if apc else None,
        output_limit=output_limit if apc else None, force_margin=force_margin,
        f_min=c.f_min if "f_min" in given else None, f_max=c.f_max if "f_max" in given else None,
        dt=dt, kp_velocity=None if sc is None else sc.plant.kp_velocity, velocity_feedforward=vff,
    )  # fmt: skip
    for msg in msgs:
        warnings.warn(f"{where}: {msg}", UserWarning, stacklevel=2)
    # what StdController / ApcController take when no options are given (as run_handling's)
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
