"""The grid of a workspace evaluation: positions times orientations, validated.

A grid has one axis per position coordinate of the robot (x, y, z for spatial
and point-mass robots; x, y for planar ones) and a list of orientations
(spatial: ``[alpha, beta, gamma]`` rows, rad; planar: ``[phi]`` rows; point
mass: none). Its poses are ordered ``(orientation, x, y[, z])``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cablerobot.model.robot import Robot

__all__ = ["MAX_GRID_POSES", "WorkspaceGrid"]

#: largest number of poses a grid accepts (guards against a mistyped count)
MAX_GRID_POSES = 50_000_000

_AXIS_NAMES = ("x", "y", "z")


def _rotation_size(robot: Robot) -> int:
    return {"3R3T": 3, "1R2T": 1, "3T": 0}[robot.motion_pattern]


def _position_size(robot: Robot) -> int:
    return 2 if robot.motion_pattern == "1R2T" else 3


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
            One triple per position coordinate (3 spatial/point mass, 2 planar),
            m. ``count >= 1``; ``count == 1`` needs ``min == max``, ``count > 1``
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

    def poses(self) -> np.ndarray:
        """All poses, ``(*shape, pose_size)`` in the robot's convention."""
        mesh = np.meshgrid(*self.axes, indexing="ij")
        pos = np.stack(mesh, axis=-1)  # (k_x, k_y[, k_z], d)
        o = self.orientations.shape[0]
        pos = np.broadcast_to(pos, (o, *pos.shape))
        ori = self.orientations.reshape((o,) + (1,) * len(self.axes) + (self.orientations.shape[1],))
        ori = np.broadcast_to(ori, (*pos.shape[:-1], self.orientations.shape[1]))
        return np.concatenate([pos, ori], axis=-1)
