"""The 3-D scene of a robot at one pose, as geometry in the world frame (no plotting here).

:func:`build_scene` takes a :class:`~cablerobot.model.robot.Robot`, a pose and cable forces and
returns a :class:`Scene`: what a picture of the robot shows, in world coordinates (m):

- the frame anchors ``a_i`` and, per cable with a pulley, a :class:`PulleyDrawing`: the pulley as a
  disc in its swivelled plane, its swivel axis, and the arc the cable wraps from ``a_i`` to the
  leaving point ``C_i``. Everything comes from the pulley kinematics of
  :func:`cablerobot.kinematics.cable_geometry` (swivel angle ``gamma_i``, wrap angle ``beta_i``,
  leaving point ``C_i``), so the drawn cable leaves the pulley where the model says;
- the winch-side cable: a short stub that enters the pulley along its swivel axis (``+z`` of the
  pulley frame); none for a cable without pulley (the model knows no winch direction there);
- the cables as straight segments from ``C_i`` to the platform anchor ``r + R b_i``, each with its
  force and its state against the limits (``"slack"`` below ``f_min``, ``"over"`` above ``f_max``);
- the platform: its anchors' convex hull (:class:`scipy.spatial.ConvexHull`; a polygon when the
  anchors lie in a plane, a point for a point mass) and its frame axes;
- the platform mesh (``robot.platform_mesh``, moved to the pose) when the robot has one;
- the robot's obstacles (:class:`ObstacleDrawing`: boxes as their 8 corners and 12 triangles,
  meshes as given);
- the world axes and a floor perpendicular to gravity below everything;
- with ``clearance=`` (:func:`scene_interference`): the interference at the pose, from
  :func:`cablerobot.analysis.interference.check_interference` (the cable pairs closer than the
  clearance with their closest points, cables through the platform or meeting an obstacle);
- a caption with the pose, the wrench and the interference.

The force colour scale (:class:`ForceScale`) is fixed between ``f_min`` and ``f_max`` of the robot,
with a grey band below (slack) and a red band above (over the limit), so that the colour of a cable
is a function of its force alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cablerobot.analysis.interference import InterferenceResult
from cablerobot.errors import PoseError, ScenarioError
from cablerobot.kinematics.inverse import CableGeometry, KinematicsModel, cable_geometry
from cablerobot.kinematics.poses import full_poses
from cablerobot.model.obstacles import BoxObstacle, MeshObstacle, obstacle_label
from cablerobot.model.robot import Robot

__all__ = [
    "FORCE_COLORS",
    "INTERFERENCE_COLOR",
    "OBSTACLE_COLOR",
    "OVER_COLOR",
    "SLACK_COLOR",
    "ForceScale",
    "ObstacleDrawing",
    "PulleyDrawing",
    "Scene",
    "SceneInterference",
    "box_surface",
    "build_scene",
    "cable_states",
    "default_pose",
    "force_scale",
    "format_pose",
    "format_wrench",
    "obstacle_drawings",
    "platform_outline",
    "scene_bounds",
    "scene_forces",
    "scene_interference",
]

#: colours of the force scale from f_min to f_max (viridis, 6 stops)
FORCE_COLORS = ("#440154", "#414487", "#2a788e", "#22a884", "#7ad151", "#fde725")
#: colour of a cable below f_min (slack or nearly)
SLACK_COLOR = "#9a9a9a"
#: colour of a cable above f_max
OVER_COLOR = "#e0121b"
#: colour of the obstacles (drawn translucent); an obstacle that a cable meets takes INTERFERENCE_COLOR
OBSTACLE_COLOR = "#d9822b"
#: colour of interfering cables (a wide band around their force colour) and of their closest points
INTERFERENCE_COLOR = "#ff00c8"
#: width of the slack and over-limit bands of the colour scale, as a share of f_max - f_min
BAND_SHARE = 0.08
#: points on a pulley's rim
RIM_POINTS = 41

_POSE_NAMES = ("x", "y", "z", "alpha", "beta", "gamma")
_WRENCH_NAMES = ("f_x", "f_y", "f_z", "m_x", "m_y", "m_z")


@dataclass(frozen=True)
class ForceScale:
    """The fixed colour scale of cable forces.

    The colour axis runs from ``cmin = f_min - band`` to ``cmax = f_max + band``: grey below
    ``f_min`` (slack), viridis from ``f_min`` to ``f_max``, red above ``f_max``.

    Attributes
    ----------
    f_min, f_max : float, N
        Smallest lower and largest upper force limit of the robot's cables.
    band : float, N
        Width of the grey and the red band.
    """

    f_min: float
    f_max: float
    band: float

    @property
    def cmin(self) -> float:
        """Lower end of the colour axis, N."""
        return self.f_min - self.band

    @property
    def cmax(self) -> float:
        """Upper end of the colour axis, N."""
        return self.f_max + self.band

    @property
    def colorscale(self) -> list[list[float | str]]:
        """Stops ``[[s, colour], ...]`` on ``s in [0, 1]`` over ``[cmin, cmax]`` (plotly's format)."""
        span = self.cmax - self.cmin
        lo, hi = self.band / span, 1.0 - self.band / span
        eps = 1e-6
        stops: list[list[float | str]] = [[0.0, SLACK_COLOR], [lo - eps, SLACK_COLOR]]
        k = len(FORCE_COLORS) - 1
        stops += [[lo + (hi - lo) * j / k, c] for j, c in enumerate(FORCE_COLORS)]
        stops += [[hi + eps, OVER_COLOR], [1.0, OVER_COLOR]]
        return stops

    def normalize(self, forces: np.ndarray) -> np.ndarray:
        """Forces mapped onto the colour axis ``[0, 1]`` (clipped), as a colour scale reads them."""
        f = np.asarray(forces, dtype=float)
        return np.clip((f - self.cmin) / (self.cmax - self.cmin), 0.0, 1.0)


def force_scale(robot: Robot) -> ForceScale:
    """The fixed force colour scale of ``robot``: ``min f_min`` .. ``max f_max`` plus the bands.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> s = force_scale(load_robot("copacabana"))
    >>> s.f_min, s.f_max, round(s.band, 6)
    (50.0, 700.0, 52.0)
    """
    lo, hi = float(np.min(robot.f_min)), float(np.max(robot.f_max))
    return ForceScale(lo, hi, BAND_SHARE * (hi - lo))


def cable_states(robot: Robot, forces: np.ndarray) -> tuple[str, ...]:
    """Per cable ``"ok"``, ``"slack"`` (below its ``f_min``) or ``"over"`` (above its ``f_max``).

    A relative tolerance of 1e-6 (of the larger limit magnitude) keeps forces the solver put on a
    limit inside.

    Parameters
    ----------
    robot : Robot
    forces : (m,) array_like, N

    Returns
    -------
    tuple of str, length m
    """
    f = np.asarray(forces, dtype=float)
    tol = 1e-6 * max(1.0, float(np.max(np.abs(robot.f_max))), float(np.max(np.abs(robot.f_min))))
    return tuple(
        "slack" if fi < lo - tol else "over" if fi > hi + tol else "ok"
        for fi, lo, hi in zip(f, robot.f_min, robot.f_max, strict=True)
    )


@dataclass(frozen=True)
class PulleyDrawing:
    """One pulley at a pose, world coordinates (m).

    Attributes
    ----------
    cable : int
        Row of the cable (0-based; label it with ``robot.cable_label(cable)``).
    anchor : (3,) ndarray
        Frame anchor ``a_i``: where the cable enters the pulley (on its swivel axis).
    centre : (3,) ndarray
        Pulley centre ``a_i + R_A Rz(gamma_i) [r_p, 0, 0]``.
    radius : float
        Pulley radius ``r_p``.
    swivel_axis : (3,) ndarray
        Unit swivel axis ``R_A e_z`` (the cable comes from the winch along it).
    normal : (3,) ndarray
        Unit normal of the pulley's plane, ``R_A Rz(gamma_i) e_y``.
    rim : (RIM_POINTS, 3) ndarray
        Closed rim circle (first point repeated at the end).
    arc : (k, 3) ndarray
        The wrapped cable from ``a_i`` (first point) to the leaving point ``C_i`` (last point).
    swivel_angle, wrap_angle : float, rad
        ``gamma_i`` and ``beta_i`` of the pulley kinematics.
    """

    cable: int
    anchor: np.ndarray
    centre: np.ndarray
    radius: float
    swivel_axis: np.ndarray
    normal: np.ndarray
    rim: np.ndarray
    arc: np.ndarray
    swivel_angle: float
    wrap_angle: float


@dataclass(frozen=True)
class ObstacleDrawing:
    """One obstacle of the robot as a triangle surface, world coordinates (m).

    Attributes
    ----------
    index : int
        Position in ``robot.obstacles`` (0-based); :attr:`label` numbers it from 1.
    name : str
    label : str
        ``"obstacle 2 ('shelf')"``, as in the messages of
        :func:`~cablerobot.analysis.interference.check_interference`.
    kind : {"box", "mesh"}
    vertices : (k, 3) ndarray
        A box's 8 corners (corner ``4 ix + 2 iy + iz`` takes ``lo`` or ``hi`` per axis as
        ``ix, iy, iz`` are 0 or 1); a mesh's vertices as given. A planar robot's box (which
        spans every z) is drawn as a slab ``|z| <= 0.03`` times the scene's size.
    faces : (t, 3) ndarray of int
        Triangles (12 for a box).
    edges : (q, 3) ndarray
        A box's 12 edges as a polyline with NaN rows between segments; empty for a mesh.
    """

    index: int
    name: str
    label: str
    kind: str
    vertices: np.ndarray
    faces: np.ndarray
    edges: np.ndarray


@dataclass(frozen=True)
class SceneInterference:
    """Interference of the cables at the scene's pose (see :func:`scene_interference`).

    Cable rows are 0-based here; :meth:`lines` numbers cables from 1.

    Attributes
    ----------
    result : InterferenceResult
        :func:`~cablerobot.analysis.interference.check_interference` at the pose (batch shape ``()``).
    clearance : float, m
    closest_pair : tuple of int or None
        ``result.closest_pair`` (None if no pair was checked, e.g. a point mass).
    min_distance : float, m
        Its distance (``inf`` if none).
    closest_points : (2, 3) ndarray or None
        The closest points of that pair, on its first and second cable.
    pairs : tuple of (int, int)
        Every pair of cables closer than the clearance (or crossing), closest first.
    pair_points : (len(pairs), 2, 3) ndarray
        Their closest points.
    platform_cables : tuple of int
        Cables that pass through the platform.
    obstacle_hits : tuple of (int, int)
        ``(cable, obstacle)`` pairs: the cable meets the obstacle (0-based position in ``robot.obstacles``).
    cables : tuple of int
        Every cable in one of the above, sorted.
    platform_shape : str
        ``"mesh"`` (``robot.platform_mesh``), ``"hull"`` (the anchors' convex hull) or ``"none"``
        (anchors on a line or a point: nothing can pass through).
    tol : float, m
        Distances up to this print as 0 (``1e-9`` times the robot's size).
    """

    result: InterferenceResult
    clearance: float
    closest_pair: tuple[int, int] | None
    min_distance: float
    closest_points: np.ndarray | None
    pairs: tuple[tuple[int, int], ...]
    pair_points: np.ndarray
    platform_cables: tuple[int, ...]
    obstacle_hits: tuple[tuple[int, int], ...]
    cables: tuple[int, ...]
    platform_shape: str
    tol: float

    @property
    def free(self) -> bool:
        """No cable-cable, cable-platform or cable-obstacle interference."""
        return bool(self.result.free)

    def distance_text(self, d: float) -> str:
        """``"0.012 m"``; ``"0 m"`` up to :attr:`tol` (crossing or touching)."""
        return "0 m" if d <= self.tol else f"{d:.4g} m"

    def lines(self, robot: Robot) -> list[str]:
        """The interference as sentences, one per finding, cables numbered from 1.

        The first line names the closest pair of cables (``"closest cables: cable 3 and
        cable 7: 0.012 m"``), then one ``"INTERFERENCE: ..."`` line per pair within the
        clearance, per cable through the platform and per cable meeting an obstacle; the last
        line is ``"no interference"`` or ``"INTERFERENCE at this pose: ..."`` with the counts.
        """
        res = self.result
        lab = robot.cable_label
        out = []
        nskip = len(res.skipped_pairs)
        if self.closest_pair is None:
            out.append("closest cables: no pair checked (every pair shares an anchor point)")
        else:
            i, j = self.closest_pair
            skip = f" ({nskip} pairs sharing an anchor point not checked)" if nskip else ""
            out.append(
                f"closest cables: {lab(i)} and {lab(j)}: {self.distance_text(self.min_distance)}{skip}"
            )
        within = (
            f", within the clearance {self.clearance:g} m" if self.clearance > 0 else " (they cross or touch)"
        )
        for i, j in self.pairs:
            d = float(res.distances[i, j])
            out.append(f"INTERFERENCE: {lab(i)} and {lab(j)}: {self.distance_text(d)}{within}")
        shape = {"mesh": "the platform mesh", "hull": "the platform (its anchors' hull)"}.get(
            self.platform_shape, ""
        )
        for i in self.platform_cables:
            out.append(f"INTERFERENCE: {lab(i)} passes through {shape}")
        near = f" (or comes within {self.clearance:g} m of it)" if self.clearance > 0 else ""
        for i, j in self.obstacle_hits:
            out.append(f"INTERFERENCE: {lab(i)} meets {res.obstacle_labels[j]}{near}")
        if self.free:
            out.append(f"no interference (clearance {self.clearance:g} m)")
        else:
            counts = []
            if self.pairs:
                counts.append(f"{len(self.pairs)} cable pair{'s' if len(self.pairs) > 1 else ''}")
            if self.platform_cables:
                counts.append(f"{len(self.platform_cables)} through the platform")
            if self.obstacle_hits:
                counts.append(f"{len(self.obstacle_hits)} cable-obstacle")
            out.append(f"INTERFERENCE at this pose: {', '.join(counts)} (clearance {self.clearance:g} m)")
        return out


@dataclass(frozen=True)
class Scene:
    """What a picture of the robot at one pose shows, in world coordinates (m, N).

    Attributes
    ----------
    robot : Robot
    pose : (robot.pose_size,) ndarray
        The pose in the robot's convention (m, rad).
    pose6 : (6,) ndarray
        The full pose ``[x, y, z, alpha, beta, gamma]``.
    geometry : CableGeometry
        The pulley kinematics at the pose (:func:`cablerobot.kinematics.cable_geometry`).
    forces : (m,) ndarray or None, N
        Cable forces (None: the cables are drawn without forces).
    force_source : str
        Where the forces come from (``"eta = 0.8 (exact preload)"``, ``"given"``, ...).
    states : tuple of str
        Per cable ``"ok"``, ``"slack"``, ``"over"`` (``"ok"`` without forces).
    wrench_cables : (n,) ndarray or None, N and N m
        ``A^T f``: the wrench the cables exert on the platform.
    wrench_gravity : (n,) ndarray, N and N m
        ``w_c`` that holds the platform (and payload) at rest (:func:`cablerobot.gravity_wrench`).
    feasible : bool or None
        The forces are inside the limits and balance ``w_c`` (None without forces).
    message : str
        The force solver's message (empty for given forces).
    scale : ForceScale
    pulleys : tuple of PulleyDrawing
        One per cable with a pulley (``r_p > 0``).
    winch_stubs : (m, 2, 3) ndarray
        Winch-side cable per cable: from a point on the swivel axis (winch side) to ``a_i``; both
        points are ``a_i`` for a cable without pulley (the model knows no winch direction).
    platform_vertices : (k, 3) ndarray
        Platform hull vertices (world); one point for a point-mass platform.
    platform_faces : (t, 3) ndarray of int
        Triangles of the hull (indices into ``platform_vertices``); empty for fewer than 3 vertices.
    platform_outline : (q, 3) ndarray
        Edges of the hull as a polyline, segments separated by NaN rows (for drawing only).
    platform_axes : (3, 3) ndarray or None
        Columns: the platform's x, y, z axes scaled to :attr:`axis_length` (None for a point mass).
    axis_length : float, m
        Length of the platform's axes.
    world_axis_length : float, m
        Length of the world axes drawn at the origin.
    floor : (4, 3) ndarray or None
        Corners of the floor rectangle (perpendicular to gravity, below everything).
    lo, hi : (3,) ndarray
        Bounding box of everything drawn.
    payload_mass : float, kg
    platform_mesh_vertices : (k, 3) ndarray or None
        ``robot.platform_mesh`` moved to the pose, ``r + R v`` (world); None without a mesh.
    platform_mesh_faces : (t, 3) ndarray of int or None
    obstacles : tuple of ObstacleDrawing
        The robot's obstacles, in the order of ``robot.obstacles``.
    interference : SceneInterference or None
        The interference at the pose (``build_scene(..., clearance=...)``); None: not checked.
    """

    robot: Robot
    pose: np.ndarray
    pose6: np.ndarray
    geometry: CableGeometry
    forces: np.ndarray | None
    force_source: str
    states: tuple[str, ...]
    wrench_cables: np.ndarray | None
    wrench_gravity: np.ndarray
    feasible: bool | None
    message: str
    scale: ForceScale
    pulleys: tuple[PulleyDrawing, ...]
    winch_stubs: np.ndarray
    platform_vertices: np.ndarray
    platform_faces: np.ndarray
    platform_outline: np.ndarray
    platform_axes: np.ndarray | None
    axis_length: float
    world_axis_length: float
    floor: np.ndarray | None
    lo: np.ndarray
    hi: np.ndarray
    payload_mass: float = 0.0
    platform_mesh_vertices: np.ndarray | None = None
    platform_mesh_faces: np.ndarray | None = None
    obstacles: tuple[ObstacleDrawing, ...] = ()
    interference: SceneInterference | None = None

    @property
    def cable_starts(self) -> np.ndarray:
        """(m, 3): where each cable's free part starts, the leaving point ``C_i`` (``a_i`` without pulley)."""
        return self.geometry.leaving_points

    @property
    def cable_ends(self) -> np.ndarray:
        """(m, 3): the platform anchors in world coordinates ``r + R b_i``."""
        return self.geometry.platform_points

    @property
    def caption(self) -> str:
        """Pose, force source and wrench in one or two lines (for a figure's caption)."""
        return scene_caption(self)


# --------------------------------------------------------------------------- text


def format_pose(robot: Robot, pose: np.ndarray) -> str:
    """``"x = 0.1 m, ..., gamma = 5 deg"`` for a pose in the robot's convention (m, rad).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> format_pose(load_robot("planar4"), [0.1, 0.0, 0.0872665])
    'x = 0.1 m, y = 0 m, phi = 5.00 deg'
    """
    parts = []
    for k, v in zip(robot.pose_indices, np.asarray(pose, dtype=float), strict=True):
        if k < 3:
            parts.append(f"{_POSE_NAMES[k]} = {v + 0.0:.4g} m")
        else:
            name = "phi" if robot.motion_pattern == "1R2T" else _POSE_NAMES[k]
            parts.append(f"{name} = {round(math.degrees(v), 2) + 0.0:.2f} deg")
    return ", ".join(parts)


def format_wrench(robot: Robot, w: np.ndarray) -> str:
    """``"[f_x, f_y, f_z] = [0, 0, 136.4] N, [m_x, m_y, m_z] = [0, 0, 0] N m"`` (reduced wrench)."""
    w = np.asarray(w, dtype=float)
    w = np.where(np.abs(w) <= 1e-9 * max(1.0, float(np.max(np.abs(w)))), 0.0, w)  # solver round-off
    names = [_WRENCH_NAMES[k] for k in robot.pose_indices]
    f = [(n, v) for n, v in zip(names, w, strict=True) if not n.startswith("m")]
    m = [(n, v) for n, v in zip(names, w, strict=True) if n.startswith("m")]

    def block(items: list[tuple[str, float]], unit: str) -> str:
        return (
            f"[{', '.join(n for n, _ in items)}] = [{', '.join(f'{v:.4g}' for _, v in items)}] {unit}"
            if items
            else ""
        )

    return ", ".join(s for s in (block(f, "N"), block(m, "N m")) if s)


def scene_caption(scene: Scene) -> str:
    """The caption of a scene: robot, pose, forces and wrench (two lines)."""
    robot = scene.robot
    line1 = f"{robot.name} ({robot.motion_pattern}, {robot.m} cables): {format_pose(robot, scene.pose)}"
    if scene.payload_mass:
        line1 += f", payload {scene.payload_mass:g} kg"
    if scene.forces is None:
        return (
            line1
            + f"\nno forces; gravity needs w_c: {format_wrench(robot, scene.wrench_gravity)}"
            + _interference_caption(scene)
        )
    slack = [robot.cable_label(i) for i, s in enumerate(scene.states) if s == "slack"]
    over = [robot.cable_label(i) for i, s in enumerate(scene.states) if s == "over"]
    flags = []
    if slack:
        flags.append("below f_min: " + ", ".join(slack))
    if over:
        flags.append("above f_max: " + ", ".join(over))
    status = "feasible" if scene.feasible else "NOT feasible"
    line2 = (
        f"forces {scene.force_source}, {status}"
        + (f" ({'; '.join(flags)})" if flags else "")
        + f"; cables exert A^T f: {format_wrench(robot, scene.wrench_cables)}"
    )
    if scene.force_source == "given" or scene.force_source.startswith("of the run"):
        line2 += f"; gravity needs w_c: {format_wrench(robot, scene.wrench_gravity)}"
    return line1 + "\n" + line2 + _interference_caption(scene)


def _interference_caption(scene: Scene) -> str:
    """``"\\nINTERFERENCE (clearance 0 m): cable 1 and cable 5 at 0 m; ..."``, or empty if not checked."""
    itf = scene.interference
    if itf is None:
        return ""
    lab = scene.robot.cable_label
    if itf.free:
        closest = (
            "no cable pair checked"
            if itf.closest_pair is None
            else f"closest cables: {lab(itf.closest_pair[0])} and {lab(itf.closest_pair[1])} at "
            f"{itf.distance_text(itf.min_distance)}"
        )
        return f"\nno interference (clearance {itf.clearance:g} m); {closest}"
    res = itf.result
    parts = []
    if itf.pairs:
        parts.append(
            ", ".join(
                f"{lab(i)} and {lab(j)} at {itf.distance_text(float(res.distances[i, j]))}"
                for i, j in itf.pairs
            )
        )
    if itf.platform_cables:
        parts.append(", ".join(lab(i) for i in itf.platform_cables) + " through the platform")
    parts += [f"{lab(i)} meets {res.obstacle_labels[j]}" for i, j in itf.obstacle_hits]
    return f"\nINTERFERENCE (clearance {itf.clearance:g} m): " + "; ".join(parts)


# --------------------------------------------------------------------------- poses and forces


def default_pose(robot: Robot) -> np.ndarray:
    """The pose a view shows by default: the middle of the robot's default path, no rotation.

    The default path of the path study (:func:`cablerobot.studies.path_study.default_path`) runs
    through the centre of the frame box, so its middle is the centre of the frame box for most
    robots; for the bundled copacabana it is the paper's home ``[0, 0, 1.5]`` m, and for a
    suspended robot a point below its anchors but above the floor ``z = 0``. Without a default
    path (a degenerate frame), the centre of :func:`cablerobot.model.plausibility.pose_box`.
    Where the pulley kinematics is undefined there (on a swivel axis), the first of a few small
    deterministic offsets that is valid is taken.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    (robot.pose_size,) ndarray
        m and rad.

    Raises
    ------
    PoseError
        If no pose near the centre is valid.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> default_pose(load_robot("planar4")).tolist()
    [0.0, 0.0, 0.0]
    >>> default_pose(load_robot("copacabana")).tolist()
    [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
    """
    from cablerobot.errors import ModelError
    from cablerobot.model.plausibility import pose_box
    from cablerobot.studies.path_study import default_path

    lo, hi = pose_box(robot)
    size = float(np.linalg.norm(hi - lo)) or 1.0
    try:
        path = default_path(robot)
    except ModelError:
        centre = 0.5 * (lo + hi)
    else:
        centre = 0.5 * (full_poses(robot, path.start)[:3] + full_poses(robot, path.end)[:3])
    idx = list(robot.pose_indices)
    last: PoseError | None = None
    for offset in (0.0, 0.01, -0.01, 0.03, -0.03, 0.1):
        full = np.zeros(6)
        full[:3] = centre + offset * size * np.array([1.0, 0.7, 0.4])
        pose = full[idx]
        try:
            cable_geometry(robot, pose)
        except PoseError as exc:
            last = exc
            continue
        return pose + 0.0
    raise PoseError(
        f"robot {robot.name!r}: no valid default pose near the centre of its frame box ({last}); give --pose"
    )


def scene_forces(
    robot: Robot,
    pose: np.ndarray,
    *,
    eta: float | None = None,
    forces: np.ndarray | None = None,
    payload_mass: float = 0.0,
) -> tuple[np.ndarray, str, bool, str]:
    """Cable forces for a view: the exact preload at ``eta``, or given forces checked.

    Parameters
    ----------
    robot : Robot
    pose : (robot.pose_size,) array_like
    eta : float, optional
        Preload parameter in [0, 1]: forces from :func:`cablerobot.preload_forces` (exact method)
        for the gravity wrench (platform plus ``payload_mass``).
    forces : (m,) array_like, N, optional
        Given forces (exclusive with ``eta``).
    payload_mass : float, kg

    Returns
    -------
    forces : (m,) ndarray, N
    source : str
        ``"eta = 0.8 (exact preload)"`` or ``"given"``.
    feasible : bool
        Inside the limits (and, for the preload, the distribution exists).
    message : str
        The solver's message (empty for given forces).

    Raises
    ------
    ScenarioError
        Both or neither of ``eta`` and ``forces``; given forces of the wrong length or not finite.
    """
    from cablerobot.statics.preload import preload_forces
    from cablerobot.statics.wrench import gravity_wrench

    if (eta is None) == (forces is None):
        raise ScenarioError("give either eta or forces for the cable forces of a view")
    if forces is not None:
        f = np.asarray(forces, dtype=float).reshape(-1)
        if f.size != robot.m:
            raise ScenarioError(f"--forces: robot {robot.name!r} has {robot.m} cables, got {f.size} forces")
        bad = np.flatnonzero(~np.isfinite(f))
        if bad.size:
            raise ScenarioError(
                f"--forces: {robot.cable_label(int(bad[0]))}: force {f[bad[0]]} is not a "
                "finite number of newtons"
            )
        feasible = all(s == "ok" for s in cable_states(robot, f))
        return f, "given", feasible, ""
    if not (math.isfinite(eta) and 0.0 <= eta <= 1.0):
        raise ScenarioError(f"--eta must be in [0, 1], got {eta}")
    w_c = gravity_wrench(robot, pose, payload_mass=payload_mass)
    res = preload_forces(robot, pose, w_c, eta)
    return (
        np.asarray(res.forces, dtype=float),
        f"eta = {eta:g} (exact preload)",
        bool(res.feasible),
        str(res.message),
    )


# --------------------------------------------------------------------------- geometry


def _pulleys(robot: Robot, geo: CableGeometry, rim_points: int = RIM_POINTS) -> tuple[PulleyDrawing, ...]:
    out = []
    t = np.linspace(0.0, 2.0 * np.pi, rim_points)
    for i in np.flatnonzero(robot.pulley_radii > 0.0):
        rp = float(robot.pulley_radii[i])
        RA = robot.pulley_rotations[i]
        g, b = float(geo.swivel_angles[i]), float(geo.wrap_angles[i])
        cg, sg = math.cos(g), math.sin(g)
        S = RA @ np.array([[cg, -sg, 0.0], [sg, cg, 0.0], [0.0, 0.0, 1.0]])  # R_A Rz(gamma)
        ex, ey, ez = S[:, 0], S[:, 1], S[:, 2]
        a = robot.frame_anchors[i]
        centre = a + rp * ex
        rim = centre + rp * (np.cos(t)[:, None] * ex + np.sin(t)[:, None] * ez)
        k = max(2, math.ceil(rim_points * b / (2.0 * np.pi)) + 1)
        s = np.linspace(0.0, b, k)
        arc = a + rp * ((1.0 - np.cos(s))[:, None] * ex + np.sin(s)[:, None] * ez)
        arc[-1] = geo.leaving_points[i]  # the model's leaving point, to the last bit
        out.append(PulleyDrawing(int(i), a.copy(), centre, rp, RA[:, 2].copy(), ey.copy(), rim, arc, g, b))
    return tuple(out)


def _segments(pairs: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    rows = []
    for p, q in pairs:
        rows += [p, q, np.full(3, np.nan)]
    return np.array(rows, dtype=float).reshape(-1, 3)


def platform_outline(points: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Convex hull of platform points in world coordinates.

    Parameters
    ----------
    points : (k, 3) array_like, m
        Platform anchors in world coordinates.
    tol : float, m
        Points closer than this count as one; extents below it count as flat.

    Returns
    -------
    vertices : (q, 3) ndarray
        Hull vertices (a polygon's in order around it; one point for coincident anchors).
    faces : (t, 3) ndarray of int
        Triangles into ``vertices`` (empty below 3 vertices).
    outline : (s, 3) ndarray
        Hull edges as a polyline with NaN rows between segments.

    Examples
    --------
    >>> v, f, _ = platform_outline([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], 1e-9)
    >>> len(v), len(f)
    (4, 2)
    """
    from scipy.spatial import ConvexHull

    pts = np.asarray(points, dtype=float)
    # distinct points (the anchors of one platform point may coincide)
    uniq: list[np.ndarray] = []
    for p in pts:
        if all(np.linalg.norm(p - q) > tol for q in uniq):
            uniq.append(p)
    P = np.array(uniq)
    empty = np.zeros((0, 3), dtype=int)
    if len(P) == 1:
        return P, empty, np.zeros((0, 3))
    c = P.mean(axis=0)
    _, sv, Vt = np.linalg.svd(P - c)
    rank = int(np.sum(sv > tol))
    if rank >= 3 and len(P) >= 4:
        hull = ConvexHull(P)
        used = np.unique(hull.simplices)
        remap = {int(j): k for k, j in enumerate(used)}
        faces = np.array([[remap[int(j)] for j in s] for s in hull.simplices], dtype=int)
        V = P[used]
        # orient every triangle outwards (qhull's simplices have no consistent order)
        mid = V.mean(axis=0)
        nrm = np.cross(V[faces[:, 1]] - V[faces[:, 0]], V[faces[:, 2]] - V[faces[:, 0]])
        inward = np.einsum("ij,ij->i", nrm, V[faces].mean(axis=1) - mid) < 0.0
        faces[inward] = faces[inward][:, ::-1]
        edges = set()
        for s in faces:  # edges between non-coplanar faces would be nicer; all triangle edges are fine
            for a, b in ((s[0], s[1]), (s[1], s[2]), (s[2], s[0])):
                edges.add((min(a, b), max(a, b)))
        # drop the diagonals inside flat faces: keep an edge if its two faces are not coplanar
        normals = np.cross(V[faces[:, 1]] - V[faces[:, 0]], V[faces[:, 2]] - V[faces[:, 0]])
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        keep = []
        for e in sorted(edges):
            adj = [k for k, s in enumerate(faces) if e[0] in s and e[1] in s]
            if len(adj) != 2 or abs(float(normals[adj[0]] @ normals[adj[1]])) < 1.0 - 1e-9:
                keep.append((V[e[0]], V[e[1]]))
        return V, faces, _segments(keep)
    if rank >= 2:
        uv = (P - c) @ Vt[:2].T
        hull = ConvexHull(uv)
        V = P[hull.vertices]  # counter-clockwise in the plane
        faces = np.array([[0, k, k + 1] for k in range(1, len(V) - 1)], dtype=int)
        return V, faces, _segments([(V[k], V[(k + 1) % len(V)]) for k in range(len(V))])
    # collinear: the two extreme points
    s = (P - c) @ Vt[0]
    V = P[[int(np.argmin(s)), int(np.argmax(s))]]
    return V, empty, _segments([(V[0], V[1])])


def scene_bounds(robot: Robot, *points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box (lo, hi), each (3,), of the frame anchors and further point arrays (NaN rows skipped)."""
    pts = [np.asarray(robot.frame_anchors, dtype=float).reshape(-1, 3)]
    pts += [np.asarray(p, dtype=float).reshape(-1, 3) for p in points]
    P = np.concatenate(pts)
    P = P[np.all(np.isfinite(P), axis=1)]
    return P.min(axis=0), P.max(axis=0)


def _floor(robot: Robot, lo: np.ndarray, hi: np.ndarray, size: float) -> np.ndarray | None:
    g = np.asarray(robot.gravity, dtype=float)
    k = int(np.argmax(np.abs(g))) if np.any(g) else 2
    if robot.motion_pattern in ("1R2T", "2T") and k != 2:
        return None  # a vertical plane: the floor would be a line across the picture; leave it out
    down = -1.0 if (g[k] <= 0.0) else 1.0
    level = min(0.0, float(lo[k])) if down < 0 else max(0.0, float(hi[k]))
    level += down * 0.01 * size
    others = [j for j in range(3) if j != k]
    pad = 0.1 * size
    a0, a1 = lo[others[0]] - pad, hi[others[0]] + pad
    b0, b1 = lo[others[1]] - pad, hi[others[1]] + pad
    corners = np.zeros((4, 3))
    for row, (u, v) in enumerate(((a0, b0), (a1, b0), (a1, b1), (a0, b1))):
        corners[row, k] = level
        corners[row, others[0]] = u
        corners[row, others[1]] = v
    return corners


#: corners of a box: corner ``4 ix + 2 iy + iz``; its 6 faces as quads and its 12 edges
_BOX_QUADS = ((0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3))
_BOX_EDGES = tuple((a, a | bit) for a in range(8) for bit in (1, 2, 4) if not a & bit)


def box_surface(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Corners, triangles and edges of the axis-aligned box ``[lo, hi]``.

    Parameters
    ----------
    lo, hi : (3,) array_like, m

    Returns
    -------
    vertices : (8, 3) ndarray
        Corner ``4 ix + 2 iy + iz`` takes ``hi`` in axis x if ``ix = 1`` (and so on), else ``lo``.
    faces : (12, 3) ndarray of int
        Two triangles per side, oriented outwards.
    edges : (36, 3) ndarray
        The 12 edges as a polyline, NaN rows between segments.

    Examples
    --------
    >>> v, f, e = box_surface([0, 0, 0], [1, 2, 3])
    >>> v[7].tolist(), f.shape, int(np.isnan(e[:, 0]).sum())
    ([1.0, 2.0, 3.0], (12, 3), 12)
    """
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    V = np.array([[(hi if (c >> (2 - k)) & 1 else lo)[k] for k in range(3)] for c in range(8)])
    F = np.array([t for a, b, c, d in _BOX_QUADS for t in ((a, b, c), (a, c, d))], dtype=int)
    return V, F, _segments([(V[a], V[b]) for a, b in _BOX_EDGES])


def obstacle_drawings(robot: Robot, slab: float = 0.0) -> tuple[ObstacleDrawing, ...]:
    """The robot's obstacles as triangle surfaces (world coordinates, m).

    Parameters
    ----------
    robot : Robot
    slab : float, m
        Half height of a planar robot's box (which spans every z), drawn as ``|z| <= slab``.

    Returns
    -------
    tuple of ObstacleDrawing
        In the order of ``robot.obstacles``.
    """
    out = []
    for j, ob in enumerate(robot.obstacles):
        label = obstacle_label(j, ob.name)
        if isinstance(ob, MeshObstacle):
            V = np.array(ob.mesh.vertices, dtype=float)
            F = np.array(ob.mesh.faces, dtype=int)
            out.append(ObstacleDrawing(j, ob.name, label, "mesh", V, F, np.zeros((0, 3))))
            continue
        assert isinstance(ob, BoxObstacle)
        lo, hi = np.asarray(ob.lo, dtype=float), np.asarray(ob.hi, dtype=float)
        if lo.shape == (2,):
            lo, hi = np.append(lo, -slab), np.append(hi, slab)
        V, F, E = box_surface(lo, hi)
        out.append(ObstacleDrawing(j, ob.name, label, "box", V, F, E))
    return tuple(out)


def _robot_size(robot: Robot) -> float:
    """Size of the robot (as the interference check's tolerance uses it), m."""
    pts = np.vstack([robot.frame_anchors, robot.platform_anchors])
    return float(max(np.ptp(pts, axis=0).max(), np.abs(pts).max(), np.finfo(float).tiny))


def scene_interference(robot: Robot, pose: np.ndarray, clearance: float = 0.0) -> SceneInterference:
    """The interference of the cables at one pose, with the closest points of the pairs.

    :func:`~cablerobot.analysis.interference.check_interference` (the robot's own obstacles and
    platform: its mesh or its anchors' hull) on the free spans of the pulley model, plus the
    closest points of the closest pair and of every pair within the clearance
    (:func:`~cablerobot.analysis.interference.segment_distance`).

    Parameters
    ----------
    robot : Robot
    pose : (robot.pose_size,) array_like
        m and rad.
    clearance : float, m
        Smallest allowed distance between two cables and between a cable and an obstacle.

    Returns
    -------
    SceneInterference

    Raises
    ------
    PoseError
        Bad pose.
    ScenarioError
        Negative or non-finite clearance.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> itf = scene_interference(robot, [0, 0, 1.2, 0, 0, 0])
    >>> itf.free, itf.lines(robot)[0]
    (True, 'closest cables: cable 4 and cable 8: 0.1066 m')
    """
    from cablerobot.analysis.interference import cable_segments, check_interference, segment_distance

    pose = np.asarray(pose, dtype=float)
    res = check_interference(robot, pose, clearance=clearance)
    start, end = cable_segments(robot, pose)

    def points(i: int, j: int) -> np.ndarray:
        _, cp, cq = segment_distance(start[i], end[i], start[j], end[j])
        return np.array([cp, cq])

    i0, j0 = (int(x) for x in res.closest_pair)
    closest = None if i0 < 0 else (i0, j0)
    iu, ju = np.nonzero(np.triu(res.cable_cable, 1))
    order = np.argsort(res.distances[iu, ju], kind="stable")
    pairs = tuple((int(iu[k]), int(ju[k])) for k in order)
    if closest is not None and closest in pairs:  # ties: the pair check_interference names comes first
        pairs = (closest, *(p for p in pairs if p != closest))
    pair_points = np.array([points(i, j) for i, j in pairs]).reshape(-1, 2, 3)
    platform_cables = tuple(int(i) for i in np.flatnonzero(res.platform_hits))
    ci, oj = np.nonzero(res.obstacle_hits)
    obstacle_hits = tuple((int(i), int(j)) for i, j in zip(ci, oj, strict=True))
    cables = sorted({c for p in pairs for c in p} | set(platform_cables) | {i for i, _ in obstacle_hits})
    size = _robot_size(robot)
    b = robot.platform_anchors
    rank = int(np.sum(np.linalg.svd(b - b.mean(axis=0), compute_uv=False) > 1e-9 * size))
    shape = "mesh" if robot.platform_mesh is not None else "hull" if rank >= 2 else "none"
    return SceneInterference(
        result=res,
        clearance=float(clearance),
        closest_pair=closest,
        min_distance=float(res.min_distance),
        closest_points=None if closest is None else points(*closest),
        pairs=pairs,
        pair_points=pair_points,
        platform_cables=platform_cables,
        obstacle_hits=obstacle_hits,
        cables=tuple(cables),
        platform_shape=shape,
        tol=1e-9 * size,
    )


def build_scene(
    robot: Robot,
    pose: np.ndarray | None = None,
    *,
    forces: np.ndarray | None = None,
    eta: float | None = None,
    payload_mass: float = 0.0,
    model: KinematicsModel = "pulley",
    rim_points: int = RIM_POINTS,
    force_label: str = "given",
    clearance: float | None = None,
) -> Scene:
    """The scene of ``robot`` at ``pose``: geometry in world coordinates plus forces.

    Parameters
    ----------
    robot : Robot
    pose : (robot.pose_size,) array_like, optional
        m and rad; default :func:`default_pose`.
    forces : (m,) array_like, N, optional
        Given cable forces.
    eta : float, optional
        Preload parameter in [0, 1]: forces from the exact preload (:func:`scene_forces`). Neither
        ``forces`` nor ``eta``: the cables are drawn without forces.
    payload_mass : float, kg
        Payload at the platform's centre of gravity (for the gravity wrench and ``eta``).
    model : {"pulley", "standard"}
        Kinematic model (``"standard"`` ignores pulleys).
    rim_points : int
        Points on each pulley's rim (fewer for animation frames).
    force_label : str
        How the caption names given ``forces`` (default ``"given"``: then "feasible" also needs
        ``A^T f = w_c``; any other label, e.g. a run's measured forces, only checks the limits).
    clearance : float, m, optional
        Check the interference at the pose with this clearance (:func:`scene_interference`;
        ``0``: crossing or touching cables only) and put it in :attr:`Scene.interference` and the
        caption. None (default): not checked (animation frames).

    Returns
    -------
    Scene

    Raises
    ------
    PoseError
        If the pose is invalid (names the cable and the pose).
    ScenarioError
        Both ``forces`` and ``eta``, or bad forces.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> scene = build_scene(load_robot("copacabana"), [0, 0, 1.2, 0, 0, 0], eta=0.8)
    >>> len(scene.pulleys), scene.cable_starts.shape, bool(scene.feasible)
    (8, (8, 3), True)
    """
    from cablerobot.kinematics.inverse import structure_matrix_from_geometry
    from cablerobot.statics.wrench import gravity_wrench

    if forces is not None and eta is not None:
        raise ScenarioError("give either eta or forces for the cable forces of a view, not both")
    pose_arr = default_pose(robot) if pose is None else np.asarray(pose, dtype=float).reshape(-1)
    pose6 = full_poses(robot, pose_arr)  # checks size and finiteness
    geo = cable_geometry(robot, pose_arr, model)
    w_g = gravity_wrench(robot, pose_arr, payload_mass=payload_mass)
    f = wrench = feasible = None
    source, message = "", ""
    if forces is not None or eta is not None:
        f, source, feasible, message = scene_forces(
            robot, pose_arr, eta=eta, forces=forces, payload_mass=payload_mass
        )
        wrench = structure_matrix_from_geometry(robot, geo) @ f
        if source == "given" and force_label != "given":
            source = force_label
        elif source == "given":
            scale_w = max(1.0, float(np.max(np.abs(f))))
            balanced = bool(np.all(np.abs(wrench - w_g) <= 1e-6 * scale_w))
            st = cable_states(robot, f)
            why = []
            if not all(x == "ok" for x in st):
                why.append(
                    "outside the limits: "
                    + ", ".join(robot.cable_label(i) for i, x in enumerate(st) if x != "ok")
                )
            if not balanced:
                why.append(f"they do not balance gravity: A^T f - w_c = {format_wrench(robot, wrench - w_g)}")
            feasible = not why
            message = "; ".join(why)
    states = cable_states(robot, f) if f is not None else ("ok",) * robot.m
    lo_f, hi_f = scene_bounds(robot, geo.platform_points)
    size = float(np.linalg.norm(hi_f - lo_f)) or 1.0
    pulleys = _pulleys(robot, geo, rim_points) if model == "pulley" else ()
    # winch side: along the swivel axis, against +z (the cable comes from the winch along +z)
    stub = 0.06 * size
    rp = robot.pulley_radii
    ez = robot.pulley_rotations[:, :, 2]
    reach = np.where(rp > 0.0, np.maximum(stub, 4.0 * rp), 0.0)  # no pulley: no known winch direction
    stubs = np.stack([robot.frame_anchors - reach[:, None] * ez, robot.frame_anchors], axis=1)
    verts, faces, outline = platform_outline(geo.platform_points, 1e-9 * size)
    point_mass = robot.motion_pattern in ("3T", "2T")
    plat = float(np.max(np.linalg.norm(robot.platform_anchors - robot.platform_anchors.mean(axis=0), axis=1)))
    axis_length = max(0.6 * plat, 0.04 * size)
    axes = None if point_mass else geo.rotation * axis_length
    mesh_v = mesh_f = None
    if robot.platform_mesh is not None:  # platform frame -> world: r + R v
        mesh_v = pose6[:3] + robot.platform_mesh.vertices @ geo.rotation.T
        mesh_f = np.array(robot.platform_mesh.faces, dtype=int)
    obstacles = obstacle_drawings(robot, slab=0.03 * size)
    shown = [geo.platform_points, stubs.reshape(-1, 3), *(p.rim for p in pulleys)]
    shown += [o.vertices for o in obstacles] + ([mesh_v] if mesh_v is not None else [])
    lo, hi = scene_bounds(robot, *shown)
    floor = _floor(robot, lo, hi, size)
    if floor is not None:
        lo, hi = scene_bounds(robot, *shown, floor)
    interference = None if clearance is None else scene_interference(robot, pose_arr, clearance)
    return Scene(
        robot=robot,
        pose=pose_arr,
        pose6=pose6,
        geometry=geo,
        forces=f,
        force_source=source,
        states=states,
        wrench_cables=wrench,
        wrench_gravity=w_g,
        feasible=feasible,
        message=message,
        scale=force_scale(robot),
        pulleys=pulleys,
        winch_stubs=stubs,
        platform_vertices=verts,
        platform_faces=faces,
        platform_outline=outline,
        platform_axes=axes,
        axis_length=axis_length,
        world_axis_length=0.12 * size,
        floor=floor,
        lo=lo,
        hi=hi,
        payload_mass=float(payload_mass),
        platform_mesh_vertices=mesh_v,
        platform_mesh_faces=mesh_f,
        obstacles=obstacles,
        interference=interference,
    )
