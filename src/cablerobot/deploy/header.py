"""The C text of the export: ``cr_robot_params.h``, the robot's and the controller's data as C99.

:func:`params_header` writes the header ``cablerobot export-c`` (:func:`cablerobot.deploy.export.export_c`)
puts beside the core's sources: the robot's geometry and drive data, the controller's gains and limits
(:class:`~cablerobot.deploy.parameters.ControllerParameters`, each with the source
:func:`~cablerobot.deploy.parameters.source_text` names) and the supervisor's thresholds, as
``static const`` C99 data and two ``static inline`` fill functions (``crp_fill``, ``crp_fill_sup``).
Every double is written so that it reads back to the same value (:func:`c_double`); names from the
user's files go into comments only, made safe by :func:`comment_safe`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from cablerobot.deploy.parameters import PARAMETERS, ControllerParameters, source_text
from cablerobot.errors import ModelError
from cablerobot.model.robot import Robot

__all__ = [
    "MEMORY_BOUND_DOUBLES",
    "PATTERN_ENUM",
    "POSE_NAMES",
    "SUP_MEMORY_BOUND_DOUBLES",
    "c_double",
    "comment_safe",
    "params_header",
]

#: the ``cr_pattern`` constant of each motion pattern
PATTERN_ENUM = {
    "3R3T": "CR_PATTERN_3R3T",
    "1R2T": "CR_PATTERN_1R2T",
    "3T": "CR_PATTERN_3T",
    "2T": "CR_PATTERN_2T",
}
#: the names of a pose's entries per motion pattern (the header's and INTEGRATION.md's pose layout)
POSE_NAMES = {
    "3R3T": ("x", "y", "z", "alpha", "beta", "gamma"),
    "1R2T": ("x", "y", "phi"),
    "3T": ("x", "y", "z"),
    "2T": ("x", "y"),
}
#: what the header's comment calls a parameter that is not a ``crp_`` constant of its name
_SOURCE_NAMES = {"supervision": "crp_fill_sup"}


def c_double(x: float) -> str:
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
    rows = [", ".join(c_double(v) for v in flat[k : k + per_row]) for k in range(0, flat.size, per_row)]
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

#: an upper bound of ``cr_apc_size(m, n) / 8`` and ``cr_std_size(m, n) / 8`` for every m <= CR_MAX_CABLES (32)
#: (checked in tests/test_export_c.py); used where the compiled core is not installed
MEMORY_BOUND_DOUBLES = "(6 * CRP_M * CRP_M + 64 * CRP_M + 64)"
#: an upper bound of ``cr_sup_size(m) / 8`` for every m <= CR_MAX_CABLES (32) and any ``sizeof(long) <= 8``,
#: ``sizeof(int) <= 8`` (checked in tests/test_export_c.py): the supervisor's memory in the export
#: (it holds longs and ints, so the exporting machine's size need not fit the target)
SUP_MEMORY_BOUND_DOUBLES = "(CR_SUP_WORDS_PER_CABLE * CRP_M + 1)"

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
            lines.append(f"    o->{f.name} = {c_double(getattr(o, f.name))}; /* {unit} */")
    lines += ["}", ""]
    return lines


def params_header(robot: Robot, p: ControllerParameters) -> str:
    """The text of ``cr_robot_params.h`` for ``robot`` and the controller's parameters ``p``.

    Parameters
    ----------
    robot : Robot
    p : ControllerParameters
        As :func:`~cablerobot.deploy.parameters.controller_parameters` gives them.

    Returns
    -------
    str
        The header, C99; its comment names the source of every parameter.

    Raises
    ------
    ModelError
        A NaN among the values (:func:`c_double`).
    """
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
        " * default; scenario NAME: its [controller] section; the rules: cablerobot.deploy.parameters):",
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
        f"static const double crp_dt = {c_double(p.dt)};                 /* s, control period */",
        f"static const double crp_kv = {c_double(p.kv)};                 /* 1/s, position gain Kv */",
        f"static const int crp_velocity_feedforward = {int(p.velocity_feedforward)}; /* 0/1 */",
        f"static const double crp_kp = {c_double(p.kp)};                 /* (rad/s)/N, force PID */",
        f"static const double crp_ki = {c_double(p.ki)};                 /* (rad/s)/(N s) */",
        f"static const double crp_kd = {c_double(p.kd)};                 /* (rad/s) s/N */",
        f"static const double crp_output_limit = {c_double(p.output_limit)}; /* rad/s, PID output */",
        f"static const double crp_derivative_filter = {c_double(p.derivative_filter)}; /* s */",
        f"static const double crp_force_margin = {c_double(p.force_margin)};  /* N */",
        f"static const double crp_integral_leak_time = {c_double(p.integral_leak_time)}; /* s */",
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
