"""The grid of a workspace evaluation: positions times orientations, validated.

A grid has one axis per position coordinate of the robot (x, y, z for spatial
and point-mass robots; x, y for planar robots and planar point masses) and a
list of orientations (spatial: ``[alpha, beta, gamma]`` rows, rad; planar:
``[phi]`` rows; point mass: none). Its poses are ordered ``(orientation, x, y[, z])``.

:func:`default_bounds` derives a modest grid (about :data:`DEFAULT_GRID_POINTS`
positions) from the frame's bounding box
(:func:`cablerobot.model.plausibility.frame_box`) for every motion pattern.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cablerobot.model.plausibility import SUSPENDED_RATIO
from cablerobot.model.robot import Robot

__all__ = ["DEFAULT_GRID_POINTS", "FLAT_BOX_RATIO", "MAX_GRID_POSES", "WorkspaceGrid", "default_bounds",
           "suspended_frame"]

#: largest number of poses a grid accepts (guards against a mistyped count)
MAX_GRID_POSES = 50_000_000

_AXIS_NAMES = ("x", "y", "z")


#: positions of the default grid per number of position axes (about 20^3 spatial, 40^2 planar)
DEFAULT_GRID_POINTS = {3: 8000, 2: 1600}
#: fewest and most points per axis of the default grid
DEFAULT_GRID_COUNT_RANGE = (3, 60)


def _rotation_size(robot: Robot) -> int:
    """Number of orientation entries of a pose (3 spatial, 1 planar, 0 point mass)."""
    return sum(1 for i in robot.pose_indices if i >= 3)


def _position_size(robot: Robot) -> int:
    """Number of position entries of a pose (3, or 2 for motion in the x-y plane)."""
    return sum(1 for i in robot.pose_indices if i < 3)


#: a frame box whose z extent is below this fraction of its smaller horizontal extent is "flat"
#: (the ratio of :func:`cablerobot.model.plausibility.pose_box`, one value for both)
FLAT_BOX_RATIO = SUSPENDED_RATIO


def suspended_frame(robot: Robot) -> bool:
    """True for a spatial or point-mass robot whose frame anchors are all at about one height.

    The frame box's z extent is below :data:`FLAT_BOX_RATIO` times its smaller
    horizontal extent (a suspended robot such as CoGiRo); :func:`default_bounds`
    then reaches below the anchors.
    """
    from cablerobot.model.plausibility import frame_box

    if _position_size(robot) < 3:
        return False
    lo, hi = frame_box(robot)
    ext = hi - lo
    horizontal = float(min(ext[0], ext[1]))
    return horizontal > 0 and float(ext[2]) < FLAT_BOX_RATIO * horizontal


def default_bounds(robot: Robot, points: int | None = None) -> list[tuple[float, float, int]]:
    """A default grid from the frame's bounding box: cell-centred, roughly cubic cells.

    Each position axis spans the frame box (:func:`~cablerobot.model.plausibility.frame_box`);
    the grid points are the centres of ``count`` equal cells, so no point lies on the
    box faces (where the anchors are). A robot whose frame anchors are all at about one
    height (a suspended robot: the box's z extent below :data:`FLAT_BOX_RATIO` times
    its smaller horizontal extent) gets a z axis reaching that horizontal extent below
    the highest anchor, where its platform hangs; another flat axis spans the
    largest extent around the anchors.

    Parameters
    ----------
    robot : Robot
    points : int, optional
        About how many positions (default :data:`DEFAULT_GRID_POINTS`: 8000 with
        three position axes, 1600 with two).

    Returns
    -------
    list of (min, max, count)
        One triple per position axis, m, for :meth:`WorkspaceGrid.from_bounds`.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> [(round(lo, 3), round(hi, 3), k) for lo, hi, k in default_bounds(load_robot("planar4"))]
    [(-0.975, 0.975, 40), (-0.975, 0.975, 40)]
    """
    from cablerobot.model.plausibility import frame_box

    k = _position_size(robot)
    target = DEFAULT_GRID_POINTS[k] if points is None else int(points)
    if target < 1:
        raise ValueError(f"points must be >= 1, got {points}")
    lo3, hi3 = frame_box(robot)
    lo, hi = lo3[:k].astype(float), hi3[:k].astype(float)
    ext = hi - lo
    flat = ~(ext > 0.0)
    if np.all(flat):
        raise ValueError(f"robot {robot.name!r}: all frame anchors coincide; give --grid explicitly")
    side = float(ext[~flat].max())
    if suspended_frame(robot):  # anchors all at about one height: the platform hangs below them
        lo[2] = min(lo[2], hi[2] - float(min(ext[0], ext[1])))
        flat[2] = False
    for j in np.flatnonzero(flat):
        lo[j], hi[j] = lo[j] - side / 2, hi[j] + side / 2
    ext = hi - lo
    step = (float(np.prod(ext)) / target) ** (1.0 / k)
    c_lo, c_hi = DEFAULT_GRID_COUNT_RANGE
    out = []
    for j in range(k):
        count = int(np.clip(round(ext[j] / step), c_lo, c_hi))
        d = ext[j] / count
        out.append((float(lo[j] + d / 2), float(hi[j] - d / 2), count))
    return out


@dataclass(frozen=True, eq=False)
class WorkspaceGrid:
    """Positions on a regular grid times a set of orientations.

    Build it with :meth:`from_bounds`; the attributes are read-only arrays.

    Attributes
    ----------
    axes : tuple of (k_j,) ndarray, m
        Grid values of each position coordinate (``x, y, z`` or ``x, y``).
    orientations : (o, r) ndarray, rad
        Orientation rows (``r = 3`` spatial, 1 planar, 0 point mass; ``o >= 1``).
    """

    axes: tuple[np.ndarray, ...]
    orientations: np.ndarray

    @classmethod
    def default(cls, robot: Robot, orientations: np.ndarray | Sequence[Sequence[float]] | None = None,
                points: int | None = None) -> WorkspaceGrid:
        """The grid of :func:`default_bounds` times ``orientations`` (default: no rotation)."""
        return cls.from_bounds(robot, default_bounds(robot, points), orientations)

    @classmethod
    def from_bounds(
        cls,
        robot: Robot,
        bounds: Sequence[tuple[float, float, int]],
        orientations: np.ndarray | Sequence[Sequence[float]] | None = None,
    ) -> WorkspaceGrid:
        """A validated grid for ``robot``.

        Parameters
        ----------
        robot : Robot
        bounds : sequence of (min, max, count)
            One triple per position coordinate (3 spatial/point mass, 2 for motion
            in the x-y plane), m. ``count >= 1``; ``count == 1`` needs ``min == max``, ``count > 1``
            needs ``min < max``.
        orientations : (o, r) array_like, rad, optional
            Orientations (default: the zero orientation only).

        Raises
        ------
        ValueError
            For a wrong number of triples, a non-finite bound, reversed or
            degenerate bounds, a count below 1 or too many poses, or bad
            orientations; the message names the axis.

        Examples
        --------
        >>> from cablerobot import load_robot
        >>> g = WorkspaceGrid.from_bounds(load_robot("copacabana"), [(-0.5, 0.5, 3), (0, 0, 1), (1, 2, 2)])
        >>> g.shape, g.size
        ((1, 3, 1, 2), 6)
        """
        k = _position_size(robot)
        if len(bounds) != k:
            raise ValueError(
                f"grid needs {k} (min, max, count) triples for a {robot.motion_pattern} robot "
                f"({', '.join(_AXIS_NAMES[:k])}), got {len(bounds)}"
            )
        axes = []
        for name, triple in zip(_AXIS_NAMES, bounds, strict=False):
            if len(triple) != 3:
                raise ValueError(f"grid axis {name}: expected (min, max, count), got {triple!r}")
            lo, hi, count = float(triple[0]), float(triple[1]), triple[2]
            if not (np.isfinite(lo) and np.isfinite(hi)):
                raise ValueError(f"grid axis {name}: bounds must be finite, got min={lo}, max={hi}")
            if isinstance(count, float) and not count.is_integer():
                raise ValueError(f"grid axis {name}: count must be an integer, got {count}")
            count = int(count)
            if count < 1:
                raise ValueError(f"grid axis {name}: empty grid (count {count}); need count >= 1")
            if hi < lo:
                raise ValueError(f"grid axis {name}: reversed bounds, min={lo} > max={hi}")
            if count == 1 and hi != lo:
                raise ValueError(f"grid axis {name}: count 1 needs min == max, got min={lo}, max={hi}")
            if count > 1 and hi == lo:
                raise ValueError(f"grid axis {name}: count {count} needs min < max, got min == max == {lo}")
            axes.append(np.linspace(lo, hi, count))
        r = _rotation_size(robot)
        if orientations is None:
            ori = np.zeros((1, r))
        else:
            ori = np.asarray(orientations, dtype=float)
            if ori.ndim == 1 and r > 0 and ori.size == r:
                ori = ori[None, :]
            if ori.ndim != 2 or ori.shape[1] != r or ori.shape[0] < 1:
                raise ValueError(
                    f"orientations must have shape (o, {r}) with o >= 1 for a {robot.motion_pattern} robot, "
                    f"got {ori.shape}"
                )
            if not np.all(np.isfinite(ori)):
                raise ValueError("orientations must be finite")
        total = ori.shape[0] * int(np.prod([a.size for a in axes]))
        if total > MAX_GRID_POSES:
            raise ValueError(f"grid has {total} poses, more than the limit {MAX_GRID_POSES}")
        for a in axes:
            a.setflags(write=False)
        ori.setflags(write=False)
        return cls(tuple(axes), ori)

    @property
    def axis_names(self) -> tuple[str, ...]:
        """Names of the position axes (``("x", "y", "z")`` or ``("x", "y")``)."""
        return _AXIS_NAMES[: len(self.axes)]

    @property
    def shape(self) -> tuple[int, ...]:
        """``(orientations, k_x, k_y[, k_z])``."""
        return (self.orientations.shape[0], *(a.size for a in self.axes))

    @property
    def size(self) -> int:
        """Number of poses."""
        return int(np.prod(self.shape))

    @property
    def spacing(self) -> tuple[float, ...]:
        """Grid step per axis (m); 0 for an axis with one value."""
        return tuple(float(a[1] - a[0]) if a.size > 1 else 0.0 for a in self.axes)

    @property
    def cell_measure(self) -> tuple[float, int]:
        """Measure of one grid cell and its dimension: product of the non-zero steps (m^d)."""
        steps = [s for s in self.spacing if s > 0.0]
        return float(np.prod(steps)) if steps else 1.0, len(steps)

    def flat_poses(self, start: int, stop: int) -> np.ndarray:
        """Poses ``start .. stop - 1`` of the flattened grid, ``(stop - start, pose_size)``.

        Equal to ``poses().reshape(-1, pose_size)[start:stop]`` without building the
        whole grid (memory proportional to ``stop - start``).
        """
        start, stop = max(0, int(start)), min(self.size, int(stop))
        return self.poses_at(np.arange(start, max(start, stop)))

    def poses_at(self, flat_index: np.ndarray) -> np.ndarray:
        """Poses at the flat indices ``flat_index`` of the grid, ``(len(flat_index), pose_size)``."""
        idx = np.unravel_index(np.asarray(flat_index, dtype=np.int64), self.shape)
        cols = [a[i] for a, i in zip(self.axes, idx[1:], strict=True)]
        pos = np.stack(cols, axis=-1) if cols else np.zeros((idx[0].size, 0))
        return np.concatenate([pos, self.orientations[idx[0]]], axis=-1)

    def poses(self) -> np.ndarray:
        """All poses, ``(*shape, pose_size)`` in the robot's convention."""
        mesh = np.meshgrid(*self.axes, indexing="ij")
        pos = np.stack(mesh, axis=-1)  # (k_x, k_y[, k_z], d)
        o = self.orientations.shape[0]
        pos = np.broadcast_to(pos, (o, *pos.shape))
        ori = self.orientations.reshape((o,) + (1,) * len(self.axes) + (self.orientations.shape[1],))
        ori = np.broadcast_to(ori, (*pos.shape[:-1], self.orientations.shape[1]))
        return np.concatenate([pos, ori], axis=-1)
