"""Plausibility of robots and poses: the frame box, and checks that warn (never fail) on suspect input.

A value can be valid and still suspect: anchors in millimetres, limits in kN, a
pose far outside the frame. The functions here return what they find; callers
turn findings into one :class:`UserWarning` line each.
"""

from __future__ import annotations

import numpy as np

from cablerobot.model.robot import Robot

__all__ = ["FRAME_BOX_MARGIN", "frame_box", "poses_outside_frame_box"]

#: relative margin (of the box diagonal) by which a pose may leave the frame box before it is "outside"
FRAME_BOX_MARGIN = 0.05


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


def poses_outside_frame_box(robot: Robot, poses: np.ndarray, margin: float = FRAME_BOX_MARGIN) -> np.ndarray:
    """Which poses put the platform's reference point outside the frame box.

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
        Axes along which the box is flat (a planar robot's z) are not checked.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> poses_outside_frame_box(robot, [[0, 0, 1, 0, 0, 0], [0, 0, 30, 0, 0, 0]]).tolist()
    [False, True]
    """
    poses = np.asarray(poses, dtype=float)
    lo, hi = frame_box(robot)
    tol = margin * float(np.linalg.norm(hi - lo))
    idx = [i for i in robot.pose_indices if i < 3]
    pos = poses[..., : len(idx)]
    lo_k, hi_k = lo[idx], hi[idx]
    checked = hi_k > lo_k
    out = (pos < lo_k - tol) | (pos > hi_k + tol)
    return np.any(out & checked, axis=-1)
