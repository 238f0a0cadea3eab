"""Plausibility of robots and poses: the frame box, and checks that warn (never fail) on suspect input.

A value can be valid and still suspect: anchors in millimetres, limits in kN, a
pose far outside the frame (:func:`robot_warnings`, at load time); or a valid design
that cannot work as given: drives too weak for the cables' force limit, a platform
inertia no rigid body has, a centre of gravity off the platform (:func:`design_warnings`,
run with the structure-matrix rank check of :mod:`cablerobot.analysis.design_checks`
before the commands that need them). The functions here return what they find; callers
turn findings into one :class:`UserWarning` line each.
"""

from __future__ import annotations

import math

import numpy as np

from cablerobot.model.robot import Robot

__all__ = [
    "COG_HULL_TOL",
    "COG_RANGE_FACTOR",
    "FRAME_BOX_MARGIN",
    "INERTIA_MAX_RATIO",
    "INERTIA_MIN_RATIO",
    "INERTIA_TRIANGLE_TOL",
    "LENGTH_RANGE",
    "MAX_FORCE",
    "MAX_GRAVITY",
    "MAX_MASS",
    "PLANAR_AXIS_TOL",
    "SUSPENDED_RATIO",
    "cog_hull_distance",
    "design_warnings",
    "drive_force_limits",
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


# --------------------------------------------------------------------------- design checks

#: a principal inertia below this fraction of ``m r^2`` (r: the platform anchors' radius) is suspect
INERTIA_MIN_RATIO = 1e-3
#: a principal inertia above this multiple of ``m r^2`` is suspect: its radius of gyration is over
#: ``sqrt(10) = 3.2`` times the platform anchors' radius (CASPR's and WireX's placeholders 1 and 14 kg m^2)
INERTIA_MAX_RATIO = 10.0
#: relative slack of the triangle inequality ``I1 + I2 >= I3`` of the principal inertias (rounded data)
INERTIA_TRIANGLE_TOL = 1e-3
#: a centre of gravity farther outside the platform anchors' convex hull than this times the platform's
#: size (bounding-box diagonal of the platform anchors; at least 1 cm) is suspect (3R3T)
COG_HULL_TOL = 0.1


def drive_force_limits(robot: Robot) -> np.ndarray:
    """The largest cable force each drive can pull: ``motor_torque_max * gear_ratio / drum_radius``.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    (m,) ndarray, N

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> drive_force_limits(load_robot("planar4")).tolist()
    [250.0, 250.0, 250.0, 250.0]
    """
    tau = np.asarray(robot.motor_torque_max, dtype=float)
    return tau * np.asarray(robot.gear_ratios, dtype=float) / np.asarray(robot.drum_radii, dtype=float)


def cog_hull_distance(robot: Robot) -> float:
    """Distance (m) of the centre of gravity from the convex hull of the platform anchors (0 inside).

    Works for flat or collinear anchor sets too (the distance to the polygon or segment they span):
    a non-negative least-squares fit of convex weights (``scipy.optimize.nnls``).

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    float, m
        0 also when the fit does not converge (no finding).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> round(cog_hull_distance(robot), 9)
    0.0
    >>> round(cog_hull_distance(robot.replace(platform_cog=[0.0, 0.0, 2.0])), 3)
    1.502
    """
    from scipy.optimize import nnls

    b = np.asarray(robot.platform_anchors, dtype=float)
    p = np.asarray(robot.platform_cog, dtype=float)
    if b.size == 0:
        return float(np.linalg.norm(p))
    c = b.mean(axis=0)
    scale = max(float(np.max(np.abs(b - c))), float(np.max(np.abs(p - c))), 1e-12)
    bs, ps = (b - c) / scale, (p - c) / scale
    w = 1e4  # weight of the row sum(lambda) = 1: its residual is below 1e-8 of the fit's
    try:
        lam, _ = nnls(np.vstack([bs.T, np.full(len(b), w)]), np.append(ps, w))
    except RuntimeError:  # pragma: no cover - nnls did not converge: no conclusion
        return 0.0
    return float(np.linalg.norm(bs.T @ lam - ps)) * scale


def _drive_warning(robot: Robot, src: str) -> str | None:
    reach = drive_force_limits(robot)
    fmax = np.asarray(robot.f_max, dtype=float)
    weak = ~(reach >= fmax * (1.0 - 1e-9))  # also NaN (a zero drum radius is refused on load)
    if not np.any(weak):
        return None
    rows = np.flatnonzero(weak)
    pairs = {(_g(float(reach[i])), _g(float(fmax[i]))) for i in rows}
    if len(pairs) == 1:
        got, want = next(iter(pairs))
        what = (f"{_cables(robot, weak)}: the drive pulls at most {got} N (motor_torque_max * gear_ratio / "
                f"drum_radius), below f_max = {want} N")
    else:
        each = [f"{robot.cable_label(int(i))} {_g(float(reach[i]))} N < {_g(float(fmax[i]))} N"
                for i in rows[:4]]
        more = f" and {len(rows) - 4} more" if len(rows) > 4 else ""
        what = (f"{len(rows)} cables: the drive pulls at most (motor_torque_max * gear_ratio / drum_radius) "
                f"less than f_max: {', '.join(each)}{more}")
    return (f"{src}: motor_torque_max: {what}: the motors cannot hold the rated cable force; a larger motor "
            "torque or gear ratio, a smaller drum, or a lower f_max?")


def _inertia_warnings(robot: Robot, src: str) -> list[str]:
    if robot.motion_pattern in ("3T", "2T"):
        return []  # a point mass: no rotation, the inertia is unused
    out: list[str] = []
    inertia = np.asarray(robot.platform_inertia, dtype=float)
    mass = float(robot.platform_mass)
    b = np.asarray(robot.platform_anchors, dtype=float)
    planar = robot.motion_pattern == "1R2T"
    dims = 2 if planar else 3
    rad = float(np.max(np.linalg.norm((b - b.mean(axis=0))[:, :dims], axis=1))) if b.size else 0.0
    if not np.all(np.isfinite(inertia)):
        return [f"{src}: platform.inertia: not finite ({_g_vec(inertia.ravel())} kg m^2)"]
    if planar:
        moments = np.array([inertia[2, 2]])
        names = "Izz"
        if not moments[0] > 0.0:
            return [f"{src}: platform.inertia: Izz = {_g(float(moments[0]))} kg m^2, not positive: no rigid "
                    "body has it (the planar platform turns about z)"]
    else:
        scale = float(np.max(np.abs(inertia)))
        sym = bool(np.all(np.abs(inertia - inertia.T) <= 1e-9 * scale))
        moments = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
        names = "principal moments"
        if not sym or not moments[0] > 0.0:
            why = "not symmetric" if not sym else f"principal moments {_g_vec(moments)} kg m^2"
            return [f"{src}: platform.inertia: not symmetric positive definite ({why}): no rigid body has "
                    "this inertia tensor"]
        lo2, mid, hi3 = (float(x) for x in moments)
        if lo2 + mid < hi3 * (1.0 - INERTIA_TRIANGLE_TOL):
            out.append(
                f"{src}: platform.inertia: principal moments {_g_vec(moments)} kg m^2 violate the triangle "
                f"inequality I1 + I2 >= I3 of every rigid body ({_g(lo2 + mid)} < {_g(hi3)} kg m^2): one "
                "moment about another axis, in another unit, or a placeholder?"
            )
    bound = INERTIA_MIN_RATIO * mass * rad**2
    if bound > 0.0 and float(moments.min()) < bound:
        which = "Izz" if planar else "smallest principal moment"
        out.append(
            f"{src}: platform.inertia: {which} {_g(float(moments.min()))} kg m^2 is below "
            f"{INERTIA_MIN_RATIO:g} of m r^2 = {_g(mass * rad**2)} kg m^2 (mass {_g(mass)} kg, platform "
            f"anchors' radius {_g(rad)} m): a solid of that mass and size has far more; {names} in another "
            "unit (g m^2?) or a placeholder?"
        )
    top = INERTIA_MAX_RATIO * mass * rad**2
    if top > 0.0 and float(moments.max()) > top:
        which = "Izz" if planar else "largest principal moment"
        gyration = math.sqrt(float(moments.max()) / mass)
        out.append(
            f"{src}: platform.inertia: {which} {_g(float(moments.max()))} kg m^2 is above "
            f"{INERTIA_MAX_RATIO:g} x m r^2 = {_g(top)} kg m^2 (mass {_g(mass)} kg, platform anchors' radius "
            f"{_g(rad)} m): its radius of gyration {_g(gyration)} m puts the mass far beyond the anchors, so "
            "the platform turns slowly on short lever arms (a slow, lightly damped mode in closed loop); a "
            "placeholder?"
        )
    return out


def _cog_warning(robot: Robot, src: str) -> str | None:
    if robot.motion_pattern != "3R3T":
        return None
    b = np.asarray(robot.platform_anchors, dtype=float)
    cog = np.asarray(robot.platform_cog, dtype=float)
    plat = float(np.linalg.norm(np.ptp(b, axis=0))) if b.size else 0.0
    off = float(np.linalg.norm(cog - b.mean(axis=0))) if b.size else float(np.linalg.norm(cog))
    if off > max(COG_RANGE_FACTOR * plat, LENGTH_RANGE[0]):
        return None  # robot_warnings names this far-off centre of gravity already
    tol = max(COG_HULL_TOL * plat, LENGTH_RANGE[0])
    dist = cog_hull_distance(robot)
    if dist <= tol:
        return None
    return (f"{src}: platform.center_of_gravity: {_g_vec(cog)} m lies {_g(dist)} m outside the convex hull "
            f"of the platform anchors (tolerance {_g(tol)} m): a centre of gravity off the platform, in "
            "another frame, or a placeholder?")


def design_warnings(robot: Robot) -> list[str]:
    """Valid values that make a design that cannot work as given: one message (one line) per finding.

    The model-level part of the design checks (the structure matrix's rank is checked by
    :func:`cablerobot.analysis.design_checks.check_design`, which also runs these):

    - drives that cannot pull ``f_max``: ``motor_torque_max * gear_ratio / drum_radius < f_max``
      (:func:`drive_force_limits`), naming the cables, the force they reach and ``f_max``;
    - an inertia no rigid body has: not symmetric positive definite, or principal moments that
      violate the triangle inequality ``I1 + I2 >= I3`` (by more than :data:`INERTIA_TRIANGLE_TOL`);
      spatial robots; planar (``1R2T``): ``Izz > 0``;
    - an implausibly small inertia: the smallest principal moment (planar: ``Izz``) below
      :data:`INERTIA_MIN_RATIO` times ``m r^2``, ``r`` the platform anchors' largest distance from
      their centre (planar: in the x-y plane): far below what a solid of that mass and size has;
    - an implausibly large inertia: the largest principal moment (planar: ``Izz``) above
      :data:`INERTIA_MAX_RATIO` times ``m r^2``: a radius of gyration over 3.2 times ``r``;
    - a centre of gravity outside the platform anchors' convex hull (:func:`cog_hull_distance`) by
      more than :data:`COG_HULL_TOL` times the platform's size, at least 1 cm (``3R3T``; one far
      beyond the platform is named by :func:`robot_warnings` already).

    Point-mass robots (``3T``, ``2T``) get the drive check only.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    list of str
        Messages ``"<source>: <field>: ..."``; empty for a plausible design.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> design_warnings(robot)
    []
    >>> weak = robot.replace(motor_torque_max=robot.motor_torque_max * 0.25)
    >>> design_warnings(weak)[0].split(": ")[1:3]
    ['motor_torque_max', 'every cable']
    """
    src = robot.source or robot.name or "<robot>"
    out: list[str] = []
    drive = _drive_warning(robot, src)
    if drive is not None:
        out.append(drive)
    out.extend(_inertia_warnings(robot, src))
    cog = _cog_warning(robot, src)
    if cog is not None:
        out.append(cog)
    return out
