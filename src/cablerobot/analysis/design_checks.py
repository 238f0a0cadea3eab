"""Design checks: can this robot work at all? Cheap checks run before the commands that need them.

A valid robot file can describe a design that cannot work: a structure matrix ``A^T`` that is rank
deficient at every pose (all platform anchors on one line or in one point: the platform cannot be
held against a moment about that line), drives too weak for the cables' force limit, an inertia no
rigid body has. :func:`check_design` finds these on a sample of poses over the frame box
(:func:`sample_poses`, about 100 to 200 poses: milliseconds) and returns one line per finding:

- the rank check (:func:`rank_deficiency`, needs kinematics, so it lives here): ``A^T`` has rank
  below ``n`` at every sampled pose; the message names the wrench the cables can never produce
  (a force along or a moment about an axis, else the direction ``w`` of the left null space of
  ``A^T``, i.e. ``A w = 0``, in the pattern's wrench components);
- the model-level checks :func:`cablerobot.model.plausibility.design_warnings` (drives, inertia,
  centre of gravity).

The command line prints each finding as one warning line; ``workspace`` and ``view`` stop with the
rank finding as their one error line (exit 2), see :func:`cablerobot.cli._common.load_cli_robot`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from cablerobot.analysis.workspace_grid import default_bounds
from cablerobot.errors import PoseError
from cablerobot.kinematics.inverse import cable_geometry, structure_matrix_from_geometry
from cablerobot.kinematics.poses import full_poses
from cablerobot.model.plausibility import design_warnings, pose_box
from cablerobot.model.robot import Robot

__all__ = [
    "RANK_TOL",
    "SAMPLE_POSITIONS",
    "SAMPLE_ROTATIONS",
    "WRENCH_COMPONENTS",
    "DesignReport",
    "check_design",
    "rank_deficiency",
    "sample_poses",
]

#: a singular value of the (moment rows scaled by the platform's size) ``A^T`` below this times its
#: largest counts as zero
RANK_TOL = 1e-9
#: cable entries (poses x cables) of A^T computed at a time by :func:`rank_deficiency`
BLOCK_ENTRIES = 200_000
#: about how many positions of the frame box the checks sample, per number of position axes
SAMPLE_POSITIONS = {3: 100, 2: 100}
#: orientations (rad) added at every fourth sampled position, per motion pattern (the rest: no rotation)
SAMPLE_ROTATIONS = {
    "3R3T": ((0.2, -0.15, 0.1), (-0.1, 0.2, -0.25)),
    "1R2T": ((0.3,), (-0.3,)),
    "3T": (),
    "2T": (),
}
#: names of the wrench components per motion pattern (the rows of ``A^T``)
WRENCH_COMPONENTS = {
    "3R3T": ("fx", "fy", "fz", "mx", "my", "mz"),
    "1R2T": ("fx", "fy", "mz"),
    "3T": ("fx", "fy", "fz"),
    "2T": ("fx", "fy"),
}


@dataclass(frozen=True)
class DesignReport:
    """What :func:`check_design` found.

    Attributes
    ----------
    rank_message : str or None
        The rank finding (``A^T`` rank deficient at every sampled pose), None if full rank somewhere.
    warnings : tuple of str
        The findings of :func:`cablerobot.model.plausibility.design_warnings`.
    poses : int
        Sampled poses at which ``A^T`` was evaluated.
    max_rank : int
        Largest rank of ``A^T`` over them (``n``: full rank somewhere).
    seconds : float
        Time the checks took.
    """

    rank_message: str | None
    warnings: tuple[str, ...]
    poses: int
    max_rank: int
    seconds: float

    @property
    def messages(self) -> list[str]:
        """Every finding, one line each: the rank finding first."""
        return ([self.rank_message] if self.rank_message else []) + list(self.warnings)


def sample_poses(robot: Robot) -> np.ndarray:
    """The poses the design checks sample: a coarse default workspace grid, a few of them rotated.

    The positions are the cell centres of
    :func:`~cablerobot.analysis.workspace_grid.default_bounds` with about
    :data:`SAMPLE_POSITIONS` points (e.g. 6 x 4 x 5 for copacabana, 10 x 10 planar; below the
    anchors for a suspended robot), without rotation as the default workspace and ``view`` use
    them; every fourth position also with each orientation of :data:`SAMPLE_ROTATIONS`. A frame
    whose anchors coincide gives the centre of :func:`~cablerobot.model.plausibility.pose_box` only.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    (k, robot.pose_size) ndarray
        m and rad; 100 to 200 poses (copacabana: 120 positions, 60 of them rotated; planar:
        150; point mass: about 100).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> sample_poses(load_robot("copacabana")).shape
    (180, 6)
    """
    n_pos = sum(1 for i in robot.pose_indices if i < 3)
    try:
        bounds = default_bounds(robot, SAMPLE_POSITIONS[n_pos])
    except ValueError:  # all frame anchors coincide
        lo, hi = pose_box(robot)
        positions = (0.5 * (lo + hi))[None, :n_pos]
    else:
        axes = [np.linspace(a, b, int(k)) for a, b, k in bounds]
        positions = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, n_pos)
    n_rot = robot.pose_size - n_pos
    poses = [np.hstack([positions, np.zeros((len(positions), n_rot))])]
    for rot in SAMPLE_ROTATIONS[robot.motion_pattern]:
        some = positions[::4]
        poses.append(np.hstack([some, np.broadcast_to(np.asarray(rot, float), (len(some), n_rot))]))
    return np.vstack(poses)


def _matrices(robot: Robot, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``A^T`` (k, n, m) at the valid poses, the platform rotations (k, 3, 3) and those poses."""
    try:
        geo = cable_geometry(robot, poses)
        return structure_matrix_from_geometry(robot, geo), geo.rotation, poses
    except PoseError:  # a pose on a swivel axis or at an anchor: leave that pose out
        keep, mats, rots = [], [], []
        for k, pose in enumerate(poses):
            try:
                geo = cable_geometry(robot, pose)
            except PoseError:
                continue
            keep.append(k)
            mats.append(structure_matrix_from_geometry(robot, geo))
            rots.append(geo.rotation)
        n = robot.n
        if not keep:
            return np.zeros((0, n, robot.m)), np.zeros((0, 3, 3)), poses[:0]
        return np.array(mats), np.array(rots), poses[keep]


def _platform_frame(robot: Robot, AT: np.ndarray, R: np.ndarray) -> np.ndarray:
    """``A^T`` with its wrench rows in platform coordinates (``R^T f``, ``R^T m``)."""
    Rt = np.swapaxes(R, -1, -2)
    if robot.motion_pattern == "3R3T":
        return np.concatenate([Rt @ AT[:, :3], Rt @ AT[:, 3:]], axis=1)
    if robot.motion_pattern == "1R2T":
        return np.concatenate([Rt[:, :2, :2] @ AT[:, :2], AT[:, 2:]], axis=1)
    return AT


def _null_space(AT: np.ndarray) -> np.ndarray:
    """Orthonormal basis (n, d) of the wrench directions ``w`` with ``A w = 0`` at every one of the poses."""
    stacked = np.swapaxes(AT, -1, -2).reshape(-1, AT.shape[1])  # all A (m x n) on top of each other
    # vt (n x n) is all that is needed: without U (k m x k m, gigabytes for many cables) unless there are
    # fewer rows than wrench directions
    _, s, vt = np.linalg.svd(stacked, full_matrices=stacked.shape[0] < stacked.shape[1])
    s_full = np.zeros(vt.shape[0])
    s_full[: s.size] = s
    top = float(s_full.max(initial=0.0))
    return vt[s_full <= RANK_TOL * top].T if top > 0.0 else np.eye(AT.shape[1])


def _axis_words(robot: Robot, basis: np.ndarray) -> str | None:
    """``"platform force along x or y and moment about z"`` when ``basis`` is spanned by axes, else None."""
    names = WRENCH_COMPONENTS[robot.motion_pattern]
    inside = [j for j in range(len(names)) if float(np.linalg.norm(basis[j])) > 1.0 - 1e-6]
    if len(inside) != basis.shape[1]:
        return None
    forces = [names[j][1] for j in inside if names[j][0] == "f"]
    moments = [names[j][1] for j in inside if names[j][0] == "m"]
    parts = []
    if forces:
        parts.append(f"force along {' or '.join(forces) if len(forces) < 3 else 'x, y or z'}")
    if moments:
        parts.append(f"moment about {' or '.join(moments) if len(moments) < 3 else 'x, y or z'}")
    return "platform " + " and no ".join(parts)


def _vector_words(robot: Robot, basis: np.ndarray, length: float) -> str:
    """The directions as numbers, moment components back in N m per N (undo the row scaling)."""
    names = WRENCH_COMPONENTS[robot.motion_pattern]
    scale = np.array([1.0 if c[0] == "f" else 1.0 / length for c in names])
    vecs = []
    for v in basis.T:
        w = v * scale
        w = w / np.linalg.norm(w)
        w = w * np.sign(w[np.argmax(np.abs(w))])
        vecs.append("[" + ", ".join(f"{x:.3g}" for x in np.where(np.abs(w) < 5e-4, 0.0, w)) + "]")
    comp = "[" + ", ".join(names) + "]"
    if len(vecs) == 1:
        return f"wrench along {comp} = {vecs[0]} (w with A w = 0)"
    return f"wrench in the span of {comp} = {', '.join(vecs)} (w with A w = 0)"


def _hint(robot: Robot) -> str:
    if robot.motion_pattern in ("3T", "2T"):
        return "are the frame anchors in one plane or line with the platform?"
    b = np.asarray(robot.platform_anchors, dtype=float)
    c = b - b.mean(axis=0)
    size = float(np.max(np.linalg.norm(c, axis=1))) if b.size else 0.0
    dims = 2 if robot.motion_pattern == "1R2T" else 3
    rank = int(np.linalg.matrix_rank(c[:, :dims], tol=1e-9 * max(size, 1e-300))) if size > 0.0 else 0
    if rank == 0:
        return "all platform anchors are one point"
    if rank == 1 and dims == 3:
        return "all platform anchors lie on one line"
    return "check the platform anchors and the cable directions"


def rank_deficiency(robot: Robot, poses: np.ndarray | None = None) -> tuple[str | None, int, int]:
    """Whether ``A^T`` is rank deficient at every one of ``poses``, and which wrench is missing.

    The moment rows are divided by the platform's size (largest ``|b_i|``) before the rank is taken
    (:data:`RANK_TOL`). The wrench that cannot be produced is the left null space of ``A^T`` common
    to all poses, sought in world axes and in the platform's axes: an axis is named in words
    (``"no platform moment about z"``), other directions as vectors in the pattern's wrench
    components (:data:`WRENCH_COMPONENTS`). Poses where the pulley kinematics is undefined are left
    out.

    Parameters
    ----------
    robot : Robot
    poses : (k, robot.pose_size) array_like, optional
        Default :func:`sample_poses`.

    Returns
    -------
    message : str or None
        One line, ``"<source>: structure matrix: A^T has rank 5 of 6 at every sampled pose ...: no
        platform moment about z can be produced ..."``; None if ``A^T`` has full rank at some pose
        (or no pose is valid).
    max_rank : int
        The largest rank over the valid poses.
    count : int
        Number of valid poses examined: all of them, unless a pose of full rank ended the check (the
        poses are taken in blocks of :data:`BLOCK_ENTRIES` cable entries).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> rank_deficiency(load_robot("copacabana"))
    (None, 6, 180)
    >>> flat = load_robot("planar4")
    >>> msg, rank, k = rank_deficiency(flat.replace(platform_anchors=0 * flat.platform_anchors))
    >>> rank, "no platform moment about z can be produced" in msg
    (2, True)
    """
    if poses is None:
        poses = sample_poses(robot)
    poses = np.asarray(poses, dtype=float).reshape(-1, robot.pose_size)
    n = robot.n
    moments = [j for j, c in enumerate(WRENCH_COMPONENTS[robot.motion_pattern]) if c[0] == "m"]
    length = float(np.max(np.linalg.norm(robot.platform_anchors, axis=1), initial=0.0)) or 1.0
    # poses in blocks of about BLOCK_ENTRIES cable entries (bounded memory for many cables); a pose of full
    # rank ends the check (the usual case), so all of A^T is kept only for a robot that is rank deficient
    block = max(1, BLOCK_ENTRIES // max(robot.m, 1))
    parts: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    count = 0
    for a in range(0, len(poses), block):
        AT_b, R_b, valid_b = _matrices(robot, poses[a:a + block])
        if not len(AT_b):
            continue
        scaled_b = AT_b.copy()
        scaled_b[:, moments] /= length
        try:
            s = np.linalg.svd(scaled_b, compute_uv=False)  # (k, min(n, m))
        except np.linalg.LinAlgError:  # pragma: no cover - SVD did not converge: no conclusion
            return None, 0, 0
        ranks_b = np.sum(s > RANK_TOL * s[:, :1], axis=1)
        count += len(AT_b)
        if int(ranks_b.max()) >= n:
            return None, int(ranks_b.max()), count
        parts.append((scaled_b, R_b, valid_b, ranks_b))
    if count == 0:
        return None, 0, 0
    scaled = np.concatenate([q[0] for q in parts])
    R = np.concatenate([q[1] for q in parts])
    valid = np.concatenate([q[2] for q in parts])
    ranks = np.concatenate([q[3] for q in parts])
    max_rank = int(ranks.max())
    world = _null_space(scaled)
    plat = _null_space(_platform_frame(robot, scaled, R)) if moments else world
    if world.shape[1] >= plat.shape[1] and world.shape[1] > 0:
        basis, frame = world, "" if plat.shape[1] == world.shape[1] or not moments else " (in world axes)"
    elif plat.shape[1] > 0:
        basis, frame = plat, " (in the platform's axes)"
    else:
        basis, frame = np.zeros((n, 0)), ""
    if basis.shape[1]:
        what = _axis_words(robot, basis) or _vector_words(robot, basis, length)
        missing = f"no {what} can be produced{frame}"
    else:
        k0 = int(np.argmin(np.abs(full_poses(robot, valid)[:, 3:]).sum(axis=1)))
        one = _null_space(scaled[k0 : k0 + 1])
        pose = ", ".join(f"{x:.4g}" for x in valid[k0])
        missing = (f"the missing wrench changes with the pose (at pose [{pose}]: no "
                   f"{_axis_words(robot, one) or _vector_words(robot, one, length)})")
    src = robot.source or robot.name or "<robot>"
    rank_text = f"rank {max_rank} of {n}" if np.all(ranks == max_rank) else f"rank at most {max_rank} of {n}"
    msg = (f"{src}: structure matrix: A^T has {rank_text} at every sampled pose ({count} poses over the "
           f"frame box): {missing}, so the cables cannot hold the platform at any pose ({_hint(robot)})")
    return msg, max_rank, count


def check_design(robot: Robot) -> DesignReport:
    """Run every design check on ``robot``: the rank of ``A^T`` over :func:`sample_poses`, then
    :func:`cablerobot.model.plausibility.design_warnings`.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    DesignReport

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> report = check_design(load_robot("copacabana"))
    >>> report.messages, report.max_rank, report.poses
    ([], 6, 180)
    """
    t0 = time.perf_counter()
    message, max_rank, count = rank_deficiency(robot)
    found = tuple(design_warnings(robot))
    return DesignReport(message, found, count, max_rank, time.perf_counter() - t0)
