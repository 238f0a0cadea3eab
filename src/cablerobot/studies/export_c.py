"""Export the C real-time core for a user's controller (``cablerobot export-c``, issue 10 item 5).

:func:`export_c` writes into a folder the core's sources and header (``cablerobot/core_c``), a
generated ``cr_robot_params.h`` with the robot's geometry, drive data, the controller's gains and
limits and the supervisor's thresholds as ``static const`` C99 data, a host example ``main.c`` (CSV
in, motor speeds, status, findings and reactions out; one ``cr_apc_cycle`` / ``cr_std_cycle`` per
row: the supervisor's checks, APC's reactions and the control law in one call), a ``Makefile``, a
``CMakeLists.txt`` and ``INTEGRATION.md`` (the cycle contract and how to wrap it into TwinCAT 3 or
ros2_control).

The controller parameters are chosen as :func:`cablerobot.simulation.run_handling` chooses them:
the scenario's ``[controller]`` section, ``kp`` / ``ki`` from
:func:`cablerobot.control.tuning.suggest_gains` at the home pose where the scenario leaves them out,
and the supervisor's thresholds the controller's default,
:meth:`~cablerobot.control.supervision.SupervisorOptions.for_robot` (APC: with the ``f_min`` it
plans with) (:func:`controller_parameters`).
"""

from __future__ import annotations

import importlib.resources
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from cablerobot.control.supervision import SupervisorOptions
from cablerobot.errors import ModelError, ScenarioError
from cablerobot.model.robot import Robot
from cablerobot.simulation.scenario import Scenario, load_scenario

__all__ = ["DEFAULT_SCENARIO", "ControllerParameters", "ExportResult", "controller_parameters", "export_c"]

#: scenario whose ``[controller]`` section the export uses when none is given
DEFAULT_SCENARIO = "handling_short"
#: ForcePID's derivative filter time constant (s); ApcController does not change it
DERIVATIVE_FILTER = 5e-3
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
        Control period (the scenario's ``control_period``).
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
        Force limits of the controller (the scenario's or the robot's).
    gain_pose : (pose_size,) ndarray
        Pose at which ``kp`` / ``ki`` were derived (when the scenario leaves them out).
    scenario : str
        Name or file of the scenario the parameters come from.
    supervision : SupervisorOptions
        Thresholds of the supervisor's per-cycle checks, as the Python controller chooses them
        (:meth:`SupervisorOptions.for_robot`; APC with ``planned_f_min = f_min``).
    detect_loss : bool
        The supervisor's cable-loss check (APC only, as in Python).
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


def _gain_pose(robot: Robot, sc: Scenario) -> np.ndarray:
    """The pose the force gains are derived at: the scenario's home (as ``run_handling``) for a
    spatial robot, else the middle of the path study's default path."""
    if robot.motion_pattern == "3R3T":
        return np.asarray(sc.trajectory.home(), dtype=float)
    from cablerobot.studies.path_study import default_path

    p = default_path(robot)
    return (np.asarray(p.start, dtype=float) + np.asarray(p.end, dtype=float)) / 2


def controller_parameters(
    robot: Robot, scenario: Scenario | str | Path | None = None, controller: str = "apc"
) -> ControllerParameters:
    """The controller's gains and limits for ``robot``, as ``run_handling`` would use them.

    Parameters
    ----------
    robot : Robot
    scenario : Scenario, bundled name, path or None
        None: :data:`DEFAULT_SCENARIO`.
    controller : {"apc", "std"}

    Returns
    -------
    ControllerParameters

    Raises
    ------
    ScenarioError
        Unknown controller, bad scenario, or force limits that do not fit the robot.
    ModelError
        APC on a robot without redundancy (``m <= n``).

    Warns
    -----
    UserWarning
        One line per parameter :func:`cablerobot.control.tuning.check_gains` finds implausible.
    """
    from cablerobot.control.tuning import check_gains, suggest_gains

    if controller not in ("apc", "std"):
        raise ScenarioError(f"controller must be 'apc' or 'std', got {controller!r}")
    if controller == "apc" and robot.m <= robot.n:
        from cablerobot.control.controllers import apc_redundancy_message

        raise ModelError(apc_redundancy_message(robot))
    sc = (
        scenario
        if isinstance(scenario, Scenario)
        else load_scenario(DEFAULT_SCENARIO if scenario is None else scenario)
    )
    c = sc.controller
    pose = _gain_pose(robot, sc)
    kp, ki = c.kp, c.ki
    if controller == "apc" and (kp is None or ki is None):
        s = suggest_gains(robot, pose, kv=c.kv)
        kp = s.kp if kp is None else kp
        ki = s.ki if ki is None else ki
    m = robot.m
    f_min = np.ascontiguousarray(
        np.broadcast_to(robot.f_min if c.f_min is None else c.f_min, (m,)), dtype=float
    )
    f_max = np.ascontiguousarray(
        np.broadcast_to(robot.f_max if c.f_max is None else c.f_max, (m,)), dtype=float
    )
    where = sc.source or sc.name
    if controller == "apc":
        for i in range(m):
            if not f_min[i] < f_max[i]:
                raise ScenarioError(
                    f"{where}: [controller] force limits of {robot.cable_label(i)}: f_min = {f_min[i]} N "
                    f"must be below f_max = {f_max[i]} N"
                )
        if not c.force_margin < float(np.min(f_max - f_min)) / 2:
            raise ScenarioError(
                f"{where}: [controller] force_margin = {c.force_margin} N must be below half the smallest "
                f"force range, {float(np.min(f_max - f_min)) / 2} N"
            )
    if robot.motion_pattern == "3R3T":
        msgs = check_gains(
            robot, pose, kv=c.kv, kp=kp if controller == "apc" else None,
            ki=ki if controller == "apc" else None,
            output_limit=c.output_limit if controller == "apc" else None,
            force_margin=c.force_margin if controller == "apc" else 0.0, f_min=c.f_min, f_max=c.f_max,
            dt=sc.control_period, kp_velocity=sc.plant.kp_velocity,
            velocity_feedforward=c.velocity_feedforward,
        )  # fmt: skip
        for msg in msgs:
            warnings.warn(f"{where}: {msg}", UserWarning, stacklevel=2)
    apc = controller == "apc"
    # what StdController / ApcController take when no options are given (as run_handling's)
    sup = SupervisorOptions.for_robot(robot, planned_f_min=f_min if apc else None)
    return ControllerParameters(
        controller="apc" if apc else "std",
        dt=float(sc.control_period),
        kv=float(c.kv),
        velocity_feedforward=bool(c.velocity_feedforward),
        kp=float(kp) if apc else 0.0,
        ki=float(ki) if apc else 0.0,
        kd=float(c.kd) if apc else 0.0,
        output_limit=float(c.output_limit),
        derivative_filter=DERIVATIVE_FILTER,
        force_margin=float(c.force_margin) if apc else 0.0,
        integral_leak_time=float(c.integral_leak_time),
        f_min=f_min,
        f_max=f_max,
        gain_pose=pose,
        scenario=str(where),
        supervision=sup,
        detect_loss=apc,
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
        "wrench_time_constant": "s", "wrench_threshold": "N",
    }  # fmt: skip
    for name, unit in units.items():
        lines.append(f"    o->{name} = {_c_double(getattr(o, name))}; /* {unit} */")
    lines += ["}", ""]
    return lines


def _params_header(robot: Robot, p: ControllerParameters) -> str:
    m, n = robot.m, robot.n
    pattern = robot.motion_pattern
    pose_names = POSE_NAMES[pattern]
    scale = np.asarray(robot.gear_ratios, dtype=float) / np.asarray(robot.drum_radii, dtype=float)
    labels = comment_safe(", ".join(f"row {i} = {robot.cable_label(i)}" for i in range(m)))
    gp = ", ".join(f"{v:.6g}" for v in np.asarray(p.gain_pose).ravel())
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
        f" * Controller: {p.controller.upper()}; parameters from scenario {comment_safe(str(p.scenario))}"
        + (
            f" (kp, ki derived at pose [{gp}] unless the scenario gives them)."
            if p.controller == "apc"
            else "."
        ),
        " * All SI units: m, rad, s, N. Matrices row-major.",
        " * Regenerate instead of editing: `cablerobot export-c ROBOT --out DIR --force`.",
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
        Source of the ``[controller]`` section (None: :data:`DEFAULT_SCENARIO`).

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
