"""``cablerobot info [ROBOT] [--out DIR]``: a summary of a robot model.

The summary goes to stdout; the design checks (:func:`cablerobot.analysis.design_checks.check_design`:
the rank of ``A^T`` over a sample of the frame box, drives that cannot pull ``f_max``, an implausible
inertia or centre of gravity) print one warning line each on stderr, as for every command that loads
a robot (:func:`cablerobot.cli._common.load_cli_robot`), and ``info`` goes on. With ``--out`` the
command also writes ``DIR/info.md`` (a picture
of the robot on top, then the summary), ``DIR/info.txt`` (the summary) and ``DIR/robot.png``
(:func:`cablerobot.viz.png.robot_picture`: the robot at the middle of its default path with the
exact preload at eta = 0.5; needs matplotlib, the ``plot`` extra).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cablerobot.atomic import atomic_write_text
from cablerobot.cli._common import add_robot_argument, load_cli_robot

if TYPE_CHECKING:
    from cablerobot.model.robot import Robot

__all__ = ["format_robot_summary", "register", "run", "write_info"]

_PATTERN_TEXT = {
    "3R3T": "spatial", "1R2T": "planar, x-y plane", "3T": "point mass", "2T": "point mass, x-y plane"
}

#: per-cable parameters shown once if equal for all cables, else per cable: (attribute, label, unit)
_PER_CABLE = (
    ("f_min", "force limit f_min", "N"),
    ("f_max", "force limit f_max", "N"),
    ("EA", "cable stiffness EA", "N"),
    ("damping", "cable damping", "N s/m"),
    ("drum_radii", "drum radius", "m"),
    ("gear_ratios", "gear ratio", ""),
    ("motor_inertias", "motor inertia", "kg m^2"),
    ("motor_torque_max", "motor torque max", "N m"),
    ("motor_speed_max", "motor speed max", "rad/s"),
    ("length_offsets", "length offset l_0", "m"),
)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "info",
        help="summary of a robot model (sizes, anchors, pulleys, limits, mass)",
        description="Print a summary of a robot: motion pattern, m, n, redundancy, frame box, per-cable "
        "frame and platform anchors (cables numbered from 1), pulleys, force limits, platform mass and "
        "inertia, cable and winch parameters; the design checks (A^T rank deficient at every sampled "
        "pose, drives that cannot pull f_max, an implausible inertia or centre of gravity) print one "
        "warning line each. --out DIR also writes info.md with a picture of the robot (robot.png, "
        "matplotlib) on top, and info.txt.",
    )
    add_robot_argument(p)
    p.add_argument("--out", default=None, metavar="DIR",
                   help="also write info.md, info.txt and a picture of the robot (robot.png) into DIR")
    p.add_argument("--force", action="store_true", help="write into a non-empty --out folder")
    p.set_defaults(func=run)


def _vec(v: np.ndarray, fmt: str = "{:9.4f}") -> str:
    return " ".join(fmt.format(float(x)) for x in v)


def _num(x: float) -> str:
    return f"{float(x):.6g}"


def format_robot_summary(robot: Robot) -> str:
    """The text printed by ``cablerobot info``.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    str

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> print(format_robot_summary(load_robot("pointmass4")).splitlines()[2])
    size:           m=4 n=3 redundancy 1 (cables, degrees of freedom, m - n)
    """
    from scipy.spatial.transform import Rotation

    from cablerobot.model.plausibility import frame_box

    point_mass = robot.motion_pattern in ("3T", "2T")
    lines = [f"robot:          {robot.name or '(the file gives no name)'}"]
    lines.append(f"motion pattern: {robot.motion_pattern} ({_PATTERN_TEXT[robot.motion_pattern]})")
    lines.append(
        f"size:           m={robot.m} n={robot.n} redundancy {robot.redundancy} "
        "(cables, degrees of freedom, m - n)"
    )
    if robot.redundancy > 0:
        lines.append(f"                {robot.redundancy} internal (nullspace) force"
                     f"{'s' if robot.redundancy > 1 else ''}: the preload can be chosen (APC)")
    else:
        lines.append("                no redundant cable: unique force distribution (feasible iff inside "
                     "the limits); APC needs m > n")
    if robot.source:
        lines.append(f"source:         {robot.source}")
    if robot.description:
        lines.append(f"description:    {robot.description}")
    weight = robot.platform_mass * float(np.linalg.norm(robot.gravity))
    lines.append(f"platform mass:  {_num(robot.platform_mass)} kg (weight {_num(weight)} N)")
    if not point_mass:
        lines.append(f"centre of grav: [{_vec(robot.platform_cog, '{:.6g}')}] m (platform frame)")
        inertia = robot.platform_inertia
        note = "about the cog" + ("; planar: only Izz acts" if robot.motion_pattern == "1R2T" else "")
        if np.count_nonzero(inertia - np.diag(np.diag(inertia))) == 0:
            lines.append(f"inertia:        diag[{_vec(np.diag(inertia), '{:.6g}')}] kg m^2 ({note})")
        else:
            rows = "; ".join(_vec(r, "{:.6g}") for r in inertia)
            lines.append(f"inertia:        [{rows}] kg m^2 ({note})")
    lines.append(f"gravity:        [{_vec(robot.gravity, '{:.6g}')}] m/s^2")
    lo, hi = frame_box(robot)
    axes = [k for k in range(3) if k in robot.pose_indices] if robot.motion_pattern in ("1R2T", "2T") \
        else [0, 1, 2]
    box = "  ".join(f"{'xyz'[k]} [{lo[k]:.6g}, {hi[k]:.6g}]" for k in axes)
    lines.append(f"frame box:      {box} m (bounding box of the frame anchors)")
    lines.append(f"pulleys:        {'yes' if robot.has_pulleys else 'none (standard model)'}")

    lines.append("")
    header = f"{'cable':>6} {'name':>6} | {'frame anchor a_i [m]':^29}"
    if not point_mass:
        header += f" | {'platform anchor b_i [m]':^29}"
    if robot.has_pulleys:
        header += f" | {'r_p [m]':>7} | {'pulley abc [deg]':^23}"
    header = header.rstrip()
    lines.append(header)
    lines.append("-" * len(header))
    for i in range(robot.m):
        row = f"{i + 1:>6} {robot.cable_names[i]:>6} | {_vec(robot.frame_anchors[i])}"
        if not point_mass:
            row += f" | {_vec(robot.platform_anchors[i])}"
        if robot.has_pulleys:
            abc = np.degrees(Rotation.from_matrix(robot.pulley_rotations[i]).as_euler("xyz"))
            abc = np.where(np.abs(abc) < 5e-9, 0.0, abc)  # print -0.0 and round-off as 0
            row += f" | {robot.pulley_radii[i]:7.4f} | {_vec(abc, '{:7.2f}')}"
        lines.append(row)

    lines.append("")
    lines.append("cable and winch parameters (per cable: cables 1 to m):")
    for attr, label, unit in _PER_CABLE:
        vals = getattr(robot, attr)
        unit_s = f" {unit}" if unit else ""
        if np.all(vals == vals[0]):
            lines.append(f"  {label:<18} {_num(vals[0])}{unit_s} (all cables)")
        else:
            lines.append(f"  {label:<18} [{' '.join(_num(v) for v in vals)}]{unit_s}")
    lines.append(f"  {'motor k_t':<18} {_num(robot.motor_torque_constant)} N m/A")
    lines.append(f"  {'motor resistance':<18} {_num(robot.motor_resistance)} Ohm")
    return "\n".join(lines)


def write_info(robot: Robot, out: Path, text: str | None = None) -> list[Path]:
    """Write ``info.md`` (robot picture on top, then the summary), ``info.txt`` and ``robot.png``.

    Parameters
    ----------
    robot : Robot
    out : Path
        An existing folder.
    text : str, optional
        The summary (default :func:`format_robot_summary`).

    Returns
    -------
    list of Path
        The files written.
    """
    from cablerobot.viz.png import robot_picture

    text = format_robot_summary(robot) if text is None else text
    name = robot.name or "robot"
    png = robot_picture(robot, out / "robot.png")
    md = out / "info.md"
    atomic_write_text(
        md,
        f"# {name}\n\n![{name}](robot.png)\n\nThe robot at the middle of its default path with the "
        "exact preload at eta = 0.5 for gravity: cables numbered from 1, coloured by force (`cablerobot "
        f"view` draws the same scene in 3-D).\n\n```text\n{text}\n```\n",
    )
    txt = out / "info.txt"
    atomic_write_text(txt, text + "\n")
    return [md, txt, png]


def run(args: argparse.Namespace) -> int:
    """Print the summary (and write the ``--out`` files); returns 0."""
    from cablerobot.cli._common import check_out_dir, prepare_out_dir

    if args.out is not None:
        check_out_dir(args.out, args.force)  # before loading, leaves nothing behind
    robot = load_cli_robot(args.robot, motion_pattern=args.motion_pattern, cable_set=args.cable_set)
    text = format_robot_summary(robot)
    print(text)
    if args.out is not None:
        from cablerobot.viz._deps import require_matplotlib

        require_matplotlib()  # a missing extra creates no folder
        files = write_info(robot, prepare_out_dir(args.out, args.force), text)
        print(f"\nwrote {', '.join(str(f) for f in files)}")
    return 0
