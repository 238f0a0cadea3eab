"""Plausibility of robots and poses: the frame box, and checks that warn (never fail) on suspect input.

A value can be valid and still suspect: anchors in millimetres, limits in kN, a
pose far outside the frame. The functions here return what they find; callers
turn findings into one :class:`UserWarning` line each.
"""

from __future__ import annotations

import numpy as np

from cablerobot.model.robot import Robot

__all__ = [
    "COG_RANGE_FACTOR",
    "FRAME_BOX_MARGIN",
    "LENGTH_RANGE",
    "MAX_FORCE",
    "MAX_GRAVITY",
    "MAX_MASS",
    "PLANAR_AXIS_TOL",
    "SUSPENDED_RATIO",
    "frame_box",
    "pose_box",
    "poses_outside_frame_box",
    "robot_warnings",
]

#: relative margin (of the box diagonal) by which a pose may leave the frame box before it is "outside"
FRAME_BOX_MARGIN = 0.05
#: plausible range (m) of a robot's lengths: frame size, anchor coordinates, pulley and drum radii
LENGTH_RANGE = (0.01, 1000.0)
#: platform mass (kg) above which a robot file is suspect (10 t)
MAX_MASS = 1e4
#: cable force limit (N) above which a robot file is suspect (1 MN)
MAX_FORCE = 1e6
#: magnitude of gravity (m/s^2) above which a robot file is suspect (mm/s^2 instead of m/s^2)
MAX_GRAVITY = 100.0


def frame_box(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned bounding box of the frame anchors, world coordinates.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    lo, hi : (3,) ndarray, m
        Smallest and largest coordinate of the frame anchors per axis (z = 0 for
        a planar robot).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> lo, hi = frame_box(load_robot("planar4"))
    >>> bool(lo[2] == hi[2] == 0.0)
    True
    """
    a = np.asarray(robot.frame_anchors, dtype=float)
    return a.min(axis=0), a.max(axis=0)


#: a frame whose anchors span less than this fraction of its width along gravity is "suspended"
SUSPENDED_RATIO = 0.25


def pose_box(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Where the platform's reference point plausibly is: the frame box, extended for suspended robots.

    A suspended robot (every frame anchor at about one height, as CoGiRo, FAST or a crane: the
    anchors' extent along gravity below :data:`SUSPENDED_RATIO` times the frame's width) holds its
    platform below the anchors, so its box reaches down along gravity by the frame's width.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    lo, hi : (3,) ndarray, m
        World coordinates.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> lo, hi = pose_box(load_robot("copacabana"))
    >>> bool(np.all(lo == frame_box(load_robot("copacabana"))[0]))
    True
    """
    lo, hi = frame_box(robot)
    g = np.asarray(robot.gravity, dtype=float)
    gn = float(np.linalg.norm(g))
    if gn == 0.0:
        return lo, hi
    k = int(np.argmax(np.abs(g)))
    if abs(g[k]) < 0.99 * gn:  # gravity not along a world axis: keep the box
        return lo, hi
    span = hi - lo
    width = float(np.max(np.delete(span, k)[: 2 if robot.motion_pattern in ("3R3T", "3T") else 1]))
    if width > 0.0 and span[k] < SUSPENDED_RATIO * width:
        lo, hi = lo.copy(), hi.copy()
        if g[k] < 0.0:
            lo[k] -= width
        else:
            hi[k] += width
    return lo, hi


def poses_outside_frame_box(robot: Robot, poses: np.ndarray, margin: float = FRAME_BOX_MARGIN) -> np.ndarray:
    """Which poses put the platform's reference point outside the frame box (:func:`pose_box`).

    Parameters
    ----------
    robot : Robot
    poses : (..., pose_size) array_like
        Poses in the robot's convention.
    margin : float
        Tolerance as a fraction of the box diagonal (a pose on the box face is inside).

    Returns
    -------
    (...,) ndarray of bool
        True where the position leaves the box by more than ``margin`` times its diagonal.
        Axes along which the box is flat (a planar robot's z) are not checked; a suspended robot's
        box reaches below its anchors (:func:`pose_box`).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> poses_outside_frame_box(robot, [[0, 0, 1, 0, 0, 0], [0, 0, 30, 0, 0, 0]]).tolist()
    [False, True]
    """
    poses = np.asarray(poses, dtype=float)
    lo, hi = pose_box(robot)
    tol = margin * float(np.linalg.norm(hi - lo))
    idx = [i for i in robot.pose_indices if i < 3]
    pos = poses[..., : len(idx)]
    lo_k, hi_k = lo[idx], hi[idx]
    checked = hi_k > lo_k
    out = (pos < lo_k - tol) | (pos > hi_k + tol)
    return np.any(out & checked, axis=-1)


def _cables(robot: Robot, rows: np.ndarray) -> str:
    """``"cable 2, cable 5"`` (1-based labels) for the 0-based ``rows``; all cables as ``"every cable"``."""
    rows = [int(i) for i in np.flatnonzero(rows)]
    if len(rows) == robot.m and robot.m > 1:
        return "every cable"
    shown = ", ".join(robot.cable_label(i) for i in rows[:4])
    return shown + (f" and {len(rows) - 4} more" if len(rows) > 4 else "")


def _g(x: float) -> str:
    return f"{x:.4g}"


def _g_vec(v: np.ndarray) -> str:
    return "[" + ", ".join(_g(float(x)) for x in v) + "]"


#: a centre of gravity farther from the platform anchors' centre than this times the platform size is suspect
COG_RANGE_FACTOR = 2.0

#: largest ``|z component|`` of a planar robot's pulley swivel axis accepted as "in the plane"
PLANAR_AXIS_TOL = 1e-6


def robot_warnings(robot: Robot) -> list[str]:
    """Valid but suspect values of a robot: one message (one line) per finding, never an error.

    Checks (each names the source, the field, the suspect value and the likely mistake):

    - frame size (diagonal of the frame anchors' bounding box), anchor coordinates, platform size,
      non-zero pulley radii and drum radii outside :data:`LENGTH_RANGE` (1 cm .. 1 km: millimetres
      instead of metres, or the reverse);
    - a pulley radius over half the frame size (pulley radius in mm while anchors are in m);
    - a centre of gravity farther from the platform anchors' centre than :data:`COG_RANGE_FACTOR`
      times the platform's size (at least 1 cm): a placeholder or a value in another frame;
    - a platform mass over :data:`MAX_MASS` (10 t: grams instead of kilograms);
    - a force limit ``f_max`` over :data:`MAX_FORCE` (1 MN: mN or a wrong factor);
    - cables that together cannot hold the platform's weight (``sum f_max < m_p |g|``: limits in kN
      instead of N, or the mass too large);
    - gravity over :data:`MAX_GRAVITY` (100 m/s^2: mm/s^2 instead of m/s^2);
    - a planar robot's pulley whose swivel axis leaves the x-y plane (``|R_A[2, 2]| >``
      :data:`PLANAR_AXIS_TOL`): the cable wraps out of the plane.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    list of str
        Messages ``"<source>: <field>: <value> ...: <likely cause>"``; empty for a plausible robot.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> robot_warnings(robot)
    []
    >>> [msg.split(": ")[1] for msg in robot_warnings(robot.replace(platform_mass=2e4))]
    ['platform.mass', 'f_max']
    """
    src = robot.source or robot.name or "<robot>"
    lo_ok, hi_ok = LENGTH_RANGE
    rng = "outside 1 cm .. 1 km"
    out: list[str] = []

    a = np.asarray(robot.frame_anchors, dtype=float)
    frame = float(np.linalg.norm(np.ptp(a, axis=0))) if a.size else 0.0
    if frame > hi_ok or frame < lo_ok:
        out.append(
            f"{src}: cables[*].frame_anchor: the frame anchors span {_g(frame)} m (bounding-box diagonal), "
            f"{rng}: coordinates in mm instead of m (or km)?"
        )
    coord = float(np.max(np.abs(a))) if a.size else 0.0
    if coord > hi_ok and frame <= hi_ok:  # a far-away frame of plausible size (else: the size check)
        rows = np.any(np.abs(a) > hi_ok, axis=1)
        out.append(
            f"{src}: cables[*].frame_anchor: {_cables(robot, rows)} has a coordinate of {_g(coord)} m, "
            f"{rng}: coordinates in mm instead of m, or an offset origin?"
        )
    b = np.asarray(robot.platform_anchors, dtype=float)
    plat = float(np.linalg.norm(np.ptp(b, axis=0))) if b.size else 0.0
    if plat > hi_ok or 0.0 < plat < lo_ok:
        out.append(
            f"{src}: cables[*].platform_anchor: the platform anchors span {_g(plat)} m, {rng}: "
            "coordinates in mm instead of m?"
        )

    rp = np.asarray(robot.pulley_radii, dtype=float)
    bad = (rp > 0.0) & ((rp < lo_ok) | (rp > hi_ok))
    if np.any(bad):
        out.append(
            f"{src}: pulley_radius: {_cables(robot, bad)}: {_g(float(rp[bad][0]))} m, {rng}: "
            "radius in mm instead of m?"
        )
    big = (rp > 0.5 * frame) & ~bad & (frame > 0.0)
    if np.any(big):
        out.append(
            f"{src}: pulley_radius: {_cables(robot, big)}: {_g(float(rp[big][0]))} m, more than half the "
            f"frame size ({_g(frame)} m): radius in mm instead of m?"
        )
    if robot.motion_pattern in ("1R2T", "2T"):
        axis_z = np.abs(np.asarray(robot.pulley_rotations, dtype=float)[:, 2, 2])  # swivel axis . world z
        tilted = (rp > 0.0) & (axis_z > PLANAR_AXIS_TOL)
        if np.any(tilted):
            out.append(
                f"{src}: pulley_rotation: {_cables(robot, tilted)}: the pulley's swivel axis (its z axis) is "
                f"not in the x-y plane of a planar ({robot.motion_pattern}) robot: the cable wraps out of "
                f"the plane by up to the pulley radius ({_g(float(rp[tilted].max()))} m) and the planar "
                "structure matrix ignores that; give swivel axes in the plane, or pulley_radius = 0"
            )
    rd = np.asarray(robot.drum_radii, dtype=float)
    bad = (rd < lo_ok) | (rd > hi_ok)
    if np.any(bad):
        out.append(
            f"{src}: drum_radius: {_cables(robot, bad)}: {_g(float(rd[bad][0]))} m, {rng}: "
            "radius in mm instead of m (or the diameter)?"
        )

    cog = np.asarray(robot.platform_cog, dtype=float)
    off = float(np.linalg.norm(cog - b.mean(axis=0))) if b.size else float(np.linalg.norm(cog))
    if off > max(COG_RANGE_FACTOR * plat, lo_ok):
        out.append(
            f"{src}: platform.center_of_gravity: {_g_vec(cog)} m lies {_g(off)} m from the centre of the "
            f"platform anchors, more than {COG_RANGE_FACTOR:g} times the platform's size ({_g(plat)} m): a "
            "placeholder value (WireX's default platform has (0, 1, 0.2)) or another frame? It makes the "
            "weight a large torque"
        )
    mass = float(robot.platform_mass)
    if mass > MAX_MASS:
        out.append(
            f"{src}: platform.mass: {_g(mass)} kg, over {_g(MAX_MASS / 1e3)} t: mass in g instead of kg?"
        )
    fmax = np.asarray(robot.f_max, dtype=float)
    bad = fmax > MAX_FORCE
    if np.any(bad):
        out.append(
            f"{src}: f_max: {_cables(robot, bad)}: {_g(float(fmax[bad][0]))} N, over 1 MN: "
            "a wrong unit or factor (N expected)?"
        )
    g = float(np.linalg.norm(robot.gravity))
    weight = mass * g
    total = float(np.sum(fmax))
    if weight > 0.0 and total < weight:
        out.append(
            f"{src}: f_max: the cables together hold at most {_g(total)} N (sum of f_max), less than the "
            f"platform's weight {_g(weight)} N ({_g(mass)} kg): no pose is feasible; limits in kN instead "
            "of N, or the mass too large?"
        )
    if g > MAX_GRAVITY:
        out.append(
            f"{src}: gravity: |g| = {_g(g)} m/s^2, over {_g(MAX_GRAVITY)} m/s^2: mm/s^2 instead of m/s^2?"
        )
    return out
