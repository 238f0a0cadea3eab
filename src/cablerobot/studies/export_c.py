"""Export the C real-time core for a user's controller (``cablerobot export-c``, issue 10 item 5).

:func:`export_c` writes into a folder the core's sources and header (``cablerobot/core_c``), a
generated ``cr_robot_params.h`` with the robot's geometry, drive data, the controller's gains and
limits and the supervisor's thresholds as ``static const`` C99 data, a host example ``main.c`` (CSV
in, motor speeds, status, findings and reactions out; one ``cr_apc_cycle`` / ``cr_std_cycle`` per
row: the supervisor's checks, APC's reactions and the control law in one call), a ``Makefile``, a
``CMakeLists.txt`` and ``INTEGRATION.md`` (the cycle contract and how to wrap it into TwinCAT 3 or
ros2_control).

Where the controller's parameters come from (:func:`controller_parameters`; issue 18 item 3).
Without a scenario every value is the robot's or derived from it:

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

import dataclasses
import importlib.resources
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
    "FORCE_MARGIN_SHARE",
    "OUTPUT_LIMIT_SHARE",
    "ControllerParameters",
    "ExportResult",
    "controller_parameters",
    "export_c",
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
#: what the header's comment calls a parameter that is not a ``crp_`` constant of its name
_SOURCE_NAMES = {"supervision": "crp_fill_sup"}
#: parameters of the force loop, which STD has not: written as 0 for STD
FORCE_LOOP_ONLY = ("kp", "ki", "kd", "force_margin")
PATTERN_ENUM = {
    "3R3T": "CR_PATTERN_3R3T",
    "1R2T": "CR_PATTERN_1R2T",
    "3T": "CR_PATTERN_3T",
    "2T": "CR_PATTERN_2T",
}
POSE_NAMES = {
    "3R3T": ("x", "y", "z", "alpha", "beta", "gamma"),
    "1R2T": ("x", "y", "phi"),
    "3T": ("x", "y", "z"),
    "2T": ("x", "y"),
}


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


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export_c` wrote.

    Attributes
    ----------
    out_dir : Path
    files : list of Path
        Every file written, in order.
    parameters : ControllerParameters
    """

    out_dir: Path
    files: list[Path]
    parameters: ControllerParameters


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


# ---- C text -------------------------------------------------------------------------------------


def _c_double(x: float) -> str:
    """A C99 double literal that reads back to exactly ``x`` (``HUGE_VAL`` for +inf)."""
    x = float(x)
    if math.isinf(x):
        return "HUGE_VAL" if x > 0 else "(-HUGE_VAL)"
    if math.isnan(x):
        raise ModelError("a NaN cannot be exported as a robot parameter")
    text = repr(x)
    return text if ("." in text or "e" in text) else text + ".0"


def _c_array(name: str, values: np.ndarray, size: str, unit: str, per_row: int) -> str:
    flat = np.asarray(values, dtype=float).ravel()
    rows = [", ".join(_c_double(v) for v in flat[k : k + per_row]) for k in range(0, flat.size, per_row)]
    body = ",\n".join(f"    {r}" for r in rows)
    return f"/* {unit} */\nstatic const double {name}[{size}] = {{\n{body}\n}};\n"


def comment_safe(text: str) -> str:
    """``text`` fit for a C block comment: printable ASCII only and no ``*/`` (robot and cable names
    come from the user's files; a ``*/`` in one would end the comment and paste code into the build).

    Examples
    --------
    >>> comment_safe("robot */ int x; /* \u00e9")
    'robot * / int x; / * ?'
    """
    clean = "".join(c if " " <= c <= "~" else "?" for c in text)
    while "*/" in clean or "/*" in clean:
        clean = clean.replace("*/", "* /").replace("/*", "/ *")
    return clean


#: the core's headers a controller needs beside the sources
CONTROLLER_HEADERS = ("cr_core.h", "cr_internal.h")


def controller_files() -> tuple[str, ...]:
    """The core's files a controller needs: its headers and ``CORE_SOURCES`` of ``core_c/build_cffi.py``
    (the sources the binding compiles, read from that file without importing cffi; the plant and batch
    parts of the binding are left out)."""
    import ast

    tree = ast.parse((_templates()[0] / "build_cffi.py").read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "CORE_SOURCES" for t in node.targets):
            return (*CONTROLLER_HEADERS, *ast.literal_eval(node.value))
    raise RuntimeError("core_c/build_cffi.py defines no CORE_SOURCES")  # pragma: no cover - packaging bug


#: an upper bound of ``cr_apc_size(m, n) / 8`` and ``cr_std_size(m, n) / 8`` for every m <= 32
#: (checked in tests/test_export_c.py); used where the compiled core is not installed
MEMORY_BOUND_DOUBLES = "(6 * CRP_M * CRP_M + 64 * CRP_M + 64)"
#: an upper bound of ``cr_sup_size(m) / 8`` for every m <= 32 and any ``sizeof(long) <= 8``,
#: ``sizeof(int) <= 8`` (checked in tests/test_export_c.py): the supervisor's memory in the export
#: (it holds longs and ints, so the exporting machine's size need not fit the target)
SUP_MEMORY_BOUND_DOUBLES = "(19 * CRP_M + 1)"


def _memory_lines(m: int, n: int, controller: str) -> list[str]:
    """The ``CRP_CTL_MEM_DOUBLES`` / ``CRP_SUP_MEM_DOUBLES`` lines: the core's own sizes if it is
    installed, else the bounds."""
    from cablerobot import _ccore

    mod = _ccore.load()
    if mod is None:
        return [
            "/* doubles of caller-owned controller memory: an upper bound of cr_apc_size(CRP_M, CRP_N) / 8;",
            "   the host checks cr_apc_size() (or cr_std_size()) against it at start-up */",
            f"#define CRP_CTL_MEM_DOUBLES {MEMORY_BOUND_DOUBLES}",
            "/* doubles of caller-owned supervisor memory: an upper bound of cr_sup_size(CRP_M) / 8;",
            "   the host checks cr_sup_size() against it at start-up */",
            f"#define CRP_SUP_MEM_DOUBLES {SUP_MEMORY_BOUND_DOUBLES}",
        ]
    size = int(mod.lib.cr_apc_size(m, n) if controller == "apc" else mod.lib.cr_std_size(m, n))
    fn = "cr_apc_size" if controller == "apc" else "cr_std_size"
    ssize = int(mod.lib.cr_sup_size(m))
    return [
        f"/* doubles of caller-owned controller memory: {fn}(CRP_M, CRP_N) = {size} bytes, as the core",
        "   of this export computes it; the host checks it again at start-up */",
        f"#define CRP_CTL_MEM_DOUBLES {(size + 7) // 8}",
        f"/* doubles of caller-owned supervisor memory: cr_sup_size(CRP_M) = {ssize} bytes on the machine",
        "   that exported this; it holds longs and ints, so the bound for any sizeof(long), sizeof(int) <= 8",
        "   is used; the host checks cr_sup_size() against it at start-up */",
        f"#define CRP_SUP_MEM_DOUBLES {SUP_MEMORY_BOUND_DOUBLES}",
    ]


def _sup_lines(p: ControllerParameters) -> list[str]:
    """``CRP_DETECT_LOSS`` and ``crp_fill_sup``: the supervisor's options as the Python controller's."""
    o = p.supervision
    lines = [
        "/* ---- supervisor (cr_sup_*): the thresholds the Python controller uses for this robot",
        "   (SupervisorOptions.for_robot"
        + (", planned_f_min = crp_f_min" if p.controller == "apc" else "")
        + "), SI units ---- */",
        f"#define CRP_DETECT_LOSS {int(p.detect_loss)} /* 1: cable-loss check (APC) */",
        "static inline void crp_fill_sup(cr_sup_options *o)",
        "{",
        f"    o->enabled = {int(o.enabled)}; /* 0: no checks (non-finite readings still held) */",
        f"    o->freeze_cycles = {int(o.freeze_cycles)}; /* identical readings in a row = frozen */",
    ]
    units = {
        "force_low": "N", "force_high": "N", "max_force_step": "N per cycle", "loss_force": "N",
        "loss_time": "s", "encoder_speed_factor": "1", "encoder_tolerance": "rad", "encoder_timeout": "s",
        "drive_speed_error": "rad/s", "drive_time": "s", "drive_force_margin": "1",
        "wrench_time_constant": "s", "wrench_threshold": "N", "encoder_low": "rad", "encoder_high": "rad",
        "encoder_trust_tolerance": "rad", "hold_deceleration": "rad/s^2",
    }  # fmt: skip
    # every option of SupervisorOptions, so that none is left unset in cr_sup_options
    for f in dataclasses.fields(o):
        if f.name not in ("enabled", "freeze_cycles"):
            unit = units.get(f.name, "SI")
            lines.append(f"    o->{f.name} = {_c_double(getattr(o, f.name))}; /* {unit} */")
    lines += ["}", ""]
    return lines


def _params_header(robot: Robot, p: ControllerParameters) -> str:
    m, n = robot.m, robot.n
    pattern = robot.motion_pattern
    pose_names = POSE_NAMES[pattern]
    scale = np.asarray(robot.gear_ratios, dtype=float) / np.asarray(robot.drum_radii, dtype=float)
    labels = comment_safe(", ".join(f"row {i} = {robot.cable_label(i)}" for i in range(m)))
    lines = [
        "/*",
        " * cr_robot_params.h - generated by `cablerobot export-c` for robot "
        f"{comment_safe(repr(robot.name))}: DO NOT EDIT.",
        " *",
        f" * Robot: {comment_safe(robot.name)}, motion pattern {pattern}, m = {m} cables, n = {n} degrees of "
        "freedom.",
        f" * Pose layout ({len(pose_names)} entries, m and rad): [{', '.join(pose_names)}]"
        + ("; R = Rz(gamma) Ry(beta) Rx(alpha)." if pattern == "3R3T" else "."),
        f" * Cable order (arrays are in rows 0 .. m-1): {labels}.",
        f" * Controller: {p.controller.upper()}. Where each value below comes from (robot: the robot file's,",
        " * or a rule on its data; tuning: cablerobot.control.tuning.suggest_gains; default: a documented",
        " * default; scenario NAME: its [controller] section; the rules: cablerobot.studies.export_c):",
        *[f" *   {_SOURCE_NAMES.get(k, 'crp_' + k)}: {comment_safe(source_text(p, k))}" for k in PARAMETERS],
        " * All SI units: m, rad, s, N. Matrices row-major.",
        " * Regenerate instead of editing: `cablerobot export-c ROBOT --out DIR --force"
        + (f" --scenario {comment_safe(p.scenario)}" if p.scenario else "")
        + "`.",
        " */",
        "#ifndef CR_ROBOT_PARAMS_H",
        "#define CR_ROBOT_PARAMS_H",
        "",
        "#include <math.h> /* HUGE_VAL */",
        '#include "cr_core.h"',
        "",
        f"#define CRP_M {m}          /* cables */",
        f"#define CRP_N {n}          /* degrees of freedom */",
        f"#define CRP_POSE_SIZE {len(pose_names)}  /* entries of a pose y_tar */",
        f"#define CRP_PATTERN {PATTERN_ENUM[pattern]}",
        f"#define CRP_CONTROLLER_APC {1 if p.controller == 'apc' else 0} /* 1: APC, 0: STD */",
        *_memory_lines(m, n, p.controller),
        "",
        "/* ---- geometry ---- */",
        _c_array(
            "crp_frame_anchors",
            robot.frame_anchors,
            "CRP_M * 3",
            "m, (m, 3) world frame: frame anchors a_i",
            3,
        ),
        _c_array(
            "crp_platform_anchors",
            robot.platform_anchors,
            "CRP_M * 3",
            "m, (m, 3) platform frame: platform anchors b_i",
            3,
        ),
        _c_array(
            "crp_pulley_radii",
            robot.pulley_radii,
            "CRP_M",
            "m, (m,): pulley radii r_p (0 = standard model)",
            8,
        ),
        _c_array(
            "crp_pulley_rotations",
            robot.pulley_rotations,
            "CRP_M * 9",
            "1, (m, 3, 3) row-major R_Ai: columns = pulley x, y, z (swivel axis) in world coordinates",
            9,
        ),
        "/* ---- drives: l = l_0 + R_D phi / i_G (motor angle grows when cable is paid out) ---- */",
        _c_array("crp_drum_radii", robot.drum_radii, "CRP_M", "m, (m,): drum radii R_D", 8),
        _c_array("crp_gear_ratios", robot.gear_ratios, "CRP_M", "1, (m,): gear ratios i_G", 8),
        _c_array(
            "crp_length_offsets",
            robot.length_offsets,
            "CRP_M",
            "m, (m,): cable length l_0 at motor angle 0",
            8,
        ),
        _c_array(
            "crp_scale", scale, "CRP_M", "rad/m, (m,): i_G / R_D (computed by the exporter, same doubles)", 8
        ),
        _c_array("crp_speed_max", robot.motor_speed_max, "CRP_M", "rad/s, (m,): motor speed limits", 8),
        "/* ---- controller ---- */",
        _c_array("crp_f_min", p.f_min, "CRP_M", "N, (m,): lower force limits f_min", 8),
        _c_array("crp_f_max", p.f_max, "CRP_M", "N, (m,): upper force limits f_max", 8),
        f"static const double crp_dt = {_c_double(p.dt)};                 /* s, control period */",
        f"static const double crp_kv = {_c_double(p.kv)};                 /* 1/s, position gain Kv */",
        f"static const int crp_velocity_feedforward = {int(p.velocity_feedforward)}; /* 0/1 */",
        f"static const double crp_kp = {_c_double(p.kp)};                 /* (rad/s)/N, force PID */",
        f"static const double crp_ki = {_c_double(p.ki)};                 /* (rad/s)/(N s) */",
        f"static const double crp_kd = {_c_double(p.kd)};                 /* (rad/s) s/N */",
        f"static const double crp_output_limit = {_c_double(p.output_limit)}; /* rad/s, PID output */",
        f"static const double crp_derivative_filter = {_c_double(p.derivative_filter)}; /* s */",
        f"static const double crp_force_margin = {_c_double(p.force_margin)};  /* N */",
        f"static const double crp_integral_leak_time = {_c_double(p.integral_leak_time)}; /* s */",
        "",
        "/* Fill the robot and the controller parameters from the arrays above (pointers into them:",
        "   cr_std_init / cr_apc_init copy everything, so the structs may live on the stack). */",
        "static inline void crp_fill(cr_robot *robot, cr_apc_params *apc)",
        "{",
        "    robot->m = CRP_M;",
        "    robot->pattern = CRP_PATTERN;",
        "    robot->frame_anchors = crp_frame_anchors;",
        "    robot->platform_anchors = crp_platform_anchors;",
        "    robot->pulley_radii = crp_pulley_radii;",
        "    robot->pulley_rotations = crp_pulley_rotations;",
        "    apc->std.dt = crp_dt;",
        "    apc->std.kv = crp_kv;",
        "    apc->std.velocity_feedforward = crp_velocity_feedforward;",
        "    apc->std.length_offsets = crp_length_offsets;",
        "    apc->std.scale = crp_scale;",
        "    apc->std.speed_max = crp_speed_max;",
        "    apc->kp = crp_kp;",
        "    apc->ki = crp_ki;",
        "    apc->kd = crp_kd;",
        "    apc->output_limit = crp_output_limit;",
        "    apc->derivative_filter = crp_derivative_filter;",
        "    apc->force_margin = crp_force_margin;",
        "    apc->integral_leak_time = crp_integral_leak_time;",
        "    apc->f_min = crp_f_min;",
        "    apc->f_max = crp_f_max;",
        "    (void)crp_drum_radii; /* documentation: crp_scale = crp_gear_ratios / crp_drum_radii */",
        "    (void)crp_gear_ratios;",
        "}",
        "",
        *_sup_lines(p),
        "#endif /* CR_ROBOT_PARAMS_H */",
        "",
    ]
    return "\n".join(lines)


def _templates() -> tuple[object, object]:
    core = importlib.resources.files("cablerobot") / "core_c"
    return core, core / "host"


def export_c(
    robot: Robot,
    out_dir: str | Path,
    *,
    controller: str = "apc",
    scenario: Scenario | str | Path | None = None,
) -> ExportResult:
    """Write the C core, the robot's parameters, a host example and its build files into ``out_dir``.

    Parameters
    ----------
    robot : Robot
    out_dir : str or Path
        Created if missing; existing files of the same names are overwritten (the CLI asks for
        ``--force`` before writing into a non-empty folder).
    controller : {"apc", "std"}
    scenario : Scenario, bundled name, path or None
        Its ``[controller]`` section's values where it sets them (None: every value from the
        robot's rules, see :func:`controller_parameters`).

    Returns
    -------
    ExportResult

    Raises
    ------
    ScenarioError, ModelError
        As :func:`controller_parameters`; ``ModelError`` also for more cables than the core's
        ``CR_MAX_CABLES`` (32).
    """
    if robot.m > 32:
        raise ModelError(
            f"robot {robot.name!r} has {robot.m} cables; the C core handles at most 32 (CR_MAX_CABLES)"
        )
    params = controller_parameters(robot, scenario, controller)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    core, host = _templates()
    written: list[Path] = []
    sources: list[str] = []
    for name in controller_files():
        (out / name).write_bytes((core / name).read_bytes())
        written.append(out / name)
        if name.endswith(".c"):
            sources.append(name)
    header = out / "cr_robot_params.h"
    header.write_text(_params_header(robot, params), encoding="utf-8")
    written.append(header)
    subst = {
        "@CORE_SOURCES@": " ".join(sources),
        "@ROBOT@": comment_safe(robot.name) or "robot",
        "@CONTROLLER@": params.controller,
        "@M@": str(robot.m),
        "@POSE_SIZE@": str(robot.pose_size),
        "@POSE_NAMES@": ", ".join(POSE_NAMES[robot.motion_pattern]),
    }
    for name in ("main.c", "Makefile", "CMakeLists.txt", "INTEGRATION.md"):
        text = (host / name).read_text(encoding="utf-8")
        for key, val in subst.items():
            text = text.replace(key, val)
        (out / name).write_text(text, encoding="utf-8")
        written.append(out / name)
    return ExportResult(out_dir=out, files=written, parameters=params)
