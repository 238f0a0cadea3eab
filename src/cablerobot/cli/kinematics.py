"""``cablerobot kinematics ROBOT --pose ...``: inverse kinematics and structure matrix at one pose."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

import numpy as np

from cablerobot.cli._common import add_robot_argument, load_cli_robot, parse_pose

if TYPE_CHECKING:
    from cablerobot.model.robot import Robot

__all__ = ["format_kinematics", "register", "run"]

_POSE_NAMES = {"3R3T": "x y z alpha beta gamma", "1R2T": "x y phi", "3T": "x y z", "2T": "x y"}
_WRENCH_ROWS = {
    "3R3T": ("f_x", "f_y", "f_z", "m_x", "m_y", "m_z"),
    "1R2T": ("f_x", "f_y", "m_z"),
    "3T": ("f_x", "f_y", "f_z"),
    "2T": ("f_x", "f_y"),
}


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "kinematics",
        help="cable lengths, wrap and swivel angles, leaving points and A^T at a pose",
        description="Inverse kinematics of a robot at one pose: cable lengths (pulley or standard model), "
        "free "
        "lengths, wrap and swivel angles, pulley leaving points, motor angles, and the structure matrix A^T "
        "(rows: force and moment components, columns: cables, numbered from 1). Pose: spatial robots "
        "x y z alpha beta gamma (R = Rz(gamma) Ry(beta) Rx(alpha)), planar robots x y phi, point-mass "
        "robots x y z, planar point-mass robots x y; metres and radians (degrees with --degrees).",
    )
    add_robot_argument(p, optional=False)
    p.add_argument(
        "--pose",
        nargs="+",
        type=float,
        required=True,
        metavar="V",
        help="pose: x y z alpha beta gamma (spatial), x y phi (planar), x y z (point mass) or x y "
        "(point mass in a plane)",
    )
    p.add_argument("--degrees", action="store_true", help="the pose's angles are in degrees")
    p.add_argument(
        "--model",
        choices=("pulley", "standard"),
        default="pulley",
        help="kinematic model (default: pulley; standard ignores the pulleys)",
    )
    p.set_defaults(func=run)


def format_kinematics(robot: Robot, pose: np.ndarray, model: str = "pulley") -> str:
    """The text printed by ``cablerobot kinematics``.

    Parameters
    ----------
    robot : Robot
    pose : (robot.pose_size,) array_like
        SI units (m, rad).
    model : {"pulley", "standard"}

    Returns
    -------
    str

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> text = format_kinematics(load_robot("pointmass4"), [0.0, 0.0, 1.0])
    >>> "A^T" in text
    True
    """
    from cablerobot.kinematics import (
        cable_geometry,
        motor_angles_from_lengths,
        structure_matrix_from_geometry,
    )

    pose = np.asarray(pose, dtype=float)
    geo = cable_geometry(robot, pose, model)  # validates the pose
    AT = structure_matrix_from_geometry(robot, geo)
    phi = motor_angles_from_lengths(robot, geo.lengths)
    names = _POSE_NAMES[robot.motion_pattern].split()
    pose_txt = ", ".join(
        f"{n} = {v:.6g}" + (f" rad ({np.degrees(v):.6g} deg)" if k >= 3 else " m")
        for n, v, k in zip(names, pose, robot.pose_indices, strict=True)
    )
    model_txt = f"{model} model" + (
        " (the robot has no pulleys: same as standard)" if model == "pulley" and not robot.has_pulleys else ""
    )
    lines = [f"robot {robot.name!r} ({robot.motion_pattern}), {model_txt}", f"pose: {pose_txt}", ""]
    header = (
        f"{'cable':>5} {'name':>5} | {'length [m]':>11} {'free [m]':>10} | {'wrap [deg]':>10} "
        f"{'swivel [deg]':>12} | {'leaving point C_i [m]':^29} | {'motor [rad]':>11}"
    )
    lines += [header, "-" * len(header)]
    for i in range(robot.m):
        C = " ".join(f"{c:9.4f}" for c in geo.leaving_points[i])
        lines.append(
            f"{i + 1:>5} {robot.cable_names[i]:>5} | {geo.lengths[i]:11.6f} {geo.free_lengths[i]:10.6f} | "
            f"{np.degrees(geo.wrap_angles[i]):10.4f} {np.degrees(geo.swivel_angles[i]):12.4f} | {C} | "
            f"{phi[i]:11.4f}"
        )
    lines += [
        "",
        f"structure matrix A^T ({robot.n} x {robot.m}); column k = cable k (numbered from 1), "
        "A^T f = wrench on the platform [N, N m]",
    ]
    lines.append(" " * 5 + " ".join(f"{i + 1:>9}" for i in range(robot.m)))
    for label, row in zip(_WRENCH_ROWS[robot.motion_pattern], AT, strict=True):
        lines.append(f"{label:<5}" + " ".join(f"{v:9.5f}" for v in row))
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    robot = load_cli_robot(args.robot, motion_pattern=args.motion_pattern, cable_set=args.cable_set)
    pose = parse_pose(args.pose, args.degrees, robot)
    print(format_kinematics(robot, np.array(pose), args.model))
    return 0
