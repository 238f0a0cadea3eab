"""``cablerobot info [ROBOT]``: a summary of a robot model."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

import numpy as np

from cablerobot.cli._common import add_robot_argument, load_cli_robot

if TYPE_CHECKING:
    from cablerobot.model.robot import Robot

__all__ = ["format_robot_summary", "register", "run"]

_PATTERN_TEXT = {"3R3T": "spatial", "1R2T": "planar, x-y plane", "3T": "point mass"}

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
        description="Print a summary of a robot: motion pattern, m, n, redundancy, per-cable frame and "
        "platform "
        "anchors, pulleys, force limits, platform mass and inertia, cable and winch parameters.",
    )
    add_robot_argument(p)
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

    lines = [f"robot:          {robot.name}"]
    lines.append(f"motion pattern: {robot.motion_pattern} ({_PATTERN_TEXT[robot.motion_pattern]})")
    lines.append(
        f"size:           m={robot.m} n={robot.n} redundancy {robot.redundancy} "
        "(cables, degrees of freedom, m - n)"
    )
    if robot.source:
        lines.append(f"source:         {robot.source}")
    if robot.description:
        lines.append(f"description:    {robot.description}")
    lines.append(f"platform mass:  {_num(robot.platform_mass)} kg")
    lines.append(f"centre of grav: [{_vec(robot.platform_cog, '{:.6g}')}] m (platform frame)")
    inertia = robot.platform_inertia
    if np.count_nonzero(inertia - np.diag(np.diag(inertia))) == 0:
        lines.append(f"inertia:        diag[{_vec(np.diag(inertia), '{:.6g}')}] kg m^2 (about the cog)")
    else:
        rows = "; ".join(_vec(r, "{:.6g}") for r in inertia)
        lines.append(f"inertia:        [{rows}] kg m^2 (about the cog)")
    lines.append(f"gravity:        [{_vec(robot.gravity, '{:.6g}')}] m/s^2")
    lines.append(f"pulleys:        {'yes' if robot.has_pulleys else 'none (standard model)'}")

    lines.append("")
    header = (
        f"{'cable':>6} {'name':>6} | {'frame anchor a_i [m]':^29} | {'platform anchor b_i [m]':^29} | "
        f"{'r_p [m]':>7} | {'pulley abc [deg]':^23}"
    )
    lines.append(header)
    lines.append("-" * len(header))
    for i in range(robot.m):
        abc = np.degrees(Rotation.from_matrix(robot.pulley_rotations[i]).as_euler("xyz"))
        abc = np.where(np.abs(abc) < 5e-9, 0.0, abc)  # print -0.0 and round-off as 0
        lines.append(
            f"{i:>6} {robot.cable_names[i]:>6} | {_vec(robot.frame_anchors[i])} | "
            f"{_vec(robot.platform_anchors[i])} | {robot.pulley_radii[i]:7.4f} | {_vec(abc, '{:7.2f}')}"
        )

    lines.append("")
    lines.append("cable and winch parameters:")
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


def run(args: argparse.Namespace) -> int:
    print(format_robot_summary(load_cli_robot(args.robot)))
    return 0
