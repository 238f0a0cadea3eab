"""``cablerobot kinematics ROBOT --pose ...``: inverse kinematics, A^T and interference at one pose.

The interference section (``--clearance M``, default 0) comes from
:func:`cablerobot.analysis.interference.check_interference` on the pulley model's free spans: the
closest pair of cables with its distance, every pair within the clearance, cables through the
platform (its mesh or its anchors' hull) and cables meeting one of the robot's obstacles. The exit
code stays 0 (it is a report); interfering lines start with ``INTERFERENCE``.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

import numpy as np

from cablerobot.cli._common import (
    add_clearance_argument,
    add_robot_argument,
    check_clearance,
    load_cli_robot,
    parse_pose,
)

if TYPE_CHECKING:
    from cablerobot.model.robot import Robot

__all__ = ["format_interference", "format_kinematics", "register", "run"]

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
        "robots x y z, planar point-mass robots x y; metres and radians (degrees with --degrees). Then the "
        "interference at the pose: the closest pair of cables and its distance, pairs closer than "
        "--clearance, cables through the platform (its mesh or its anchors' hull) and cables meeting "
        "the robot's obstacles, each such line starting with INTERFERENCE (exit code 0 all the same).",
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
    add_clearance_argument(p, "; the interference section after the tables reports them")
    p.set_defaults(func=run)


def format_interference(robot: Robot, pose: np.ndarray, clearance: float = 0.0) -> str:
    """The interference section printed by ``cablerobot kinematics``.

    Parameters
    ----------
    robot : Robot
    pose : (robot.pose_size,) array_like
        SI units (m, rad).
    clearance : float, m
        Smallest allowed distance between two cables and between a cable and an obstacle.

    Returns
    -------
    str
        A heading and one indented line per finding (:meth:`SceneInterference.lines
        <cablerobot.viz.scene.SceneInterference.lines>`): the closest pair of cables, one
        ``INTERFERENCE: ...`` line per pair within the clearance, per cable through the platform
        and per cable meeting an obstacle, and a last line ``no interference`` or
        ``INTERFERENCE at this pose: ...``.

    Raises
    ------
    ScenarioError
        Negative or non-finite ``clearance`` (named ``--clearance``).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> print(format_interference(load_robot("copacabana"), [0, 0, 1.2, 0, 0, 0]).splitlines()[-1])
      no interference (clearance 0 m)
    """
    from cablerobot.errors import ScenarioError
    from cablerobot.viz.scene import scene_interference

    if not (np.isfinite(clearance) and clearance >= 0.0):
        raise ScenarioError(f"--clearance: expected a distance >= 0 m, got {clearance!r}")
    itf = scene_interference(robot, np.asarray(pose, dtype=float), clearance)
    spans = "free spans from the pulley leaving points" if robot.has_pulleys else "free spans"
    platform = {
        "mesh": f"platform mesh ({len(robot.platform_mesh.faces)} triangles)"
        if robot.platform_mesh is not None
        else "",
        "hull": "platform as its anchors' convex hull",
        "none": "no platform test (anchors on a line or a point)",
    }[itf.platform_shape]
    k = len(robot.obstacles)
    obstacles = f"{k} obstacle{'s' if k != 1 else ''}" if k else "no obstacles"
    head = (
        f"interference at this pose (clearance {clearance:g} m)\n  checked: {spans}; {platform}; {obstacles}"
    )
    return "\n".join([head, *(f"  {line}" for line in itf.lines(robot))])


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
    check_clearance(args.clearance)  # before any computation
    print(format_kinematics(robot, np.array(pose), args.model))
    print()
    print(format_interference(robot, np.array(pose), args.clearance))
    return 0
