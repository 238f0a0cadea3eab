"""Input checks shared by the analysis modules."""

from __future__ import annotations

import numpy as np

from cablerobot.model.robot import Robot

__all__ = ["check_forces"]


def check_forces(robot: Robot, forces: np.ndarray, name: str = "forces") -> np.ndarray:
    """``forces`` as a float array ``(..., m)``.

    Raises ValueError naming ``name`` on a wrong shape or a non-finite entry.
    """
    f = np.asarray(forces, dtype=float)
    if f.ndim == 0 or f.shape[-1] != robot.m:
        raise ValueError(f"Expected `{name}` with shape (..., {robot.m}) (one per cable), got {f.shape}")
    if not np.all(np.isfinite(f)):
        bad = np.argwhere(~np.isfinite(f))[0]
        raise ValueError(f"`{name}` has a non-finite value at index {tuple(int(i) for i in bad)}")
    return f
