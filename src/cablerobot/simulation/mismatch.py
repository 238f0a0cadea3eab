"""Seeded model mismatch between the simulated robot (plant) and the controller's model."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cablerobot.errors import ModelError
from cablerobot.model.robot import Robot

__all__ = ["Mismatch", "perturbed_robot"]


@dataclass(frozen=True)
class Mismatch:
    """Standard deviations of the calibration error of the plant against the model.

    Attributes
    ----------
    frame_anchor_std : float, m
        Per coordinate of every frame anchor (default 3 mm).
    platform_anchor_std : float, m
        Per coordinate of every platform anchor (default 1 mm); a point-mass robot
        (``3T``, ``2T``) gets one offset for all its cables (it stays a point).
    drum_radius_rel_std : float
        Relative error of each drum radius (default 0.5 %).
    EA_rel_std : float
        Relative error of each cable's axial stiffness (default 5 %).

    All zero means plant and model are identical.
    """

    frame_anchor_std: float = 3e-3
    platform_anchor_std: float = 1e-3
    drum_radius_rel_std: float = 5e-3
    EA_rel_std: float = 0.05

    def __post_init__(self) -> None:
        for name in ("frame_anchor_std", "platform_anchor_std", "drum_radius_rel_std", "EA_rel_std"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0.0):
                raise ModelError(f"Mismatch.{name} must be finite and >= 0, got {v!r}")
        if self.drum_radius_rel_std >= 0.2 or self.EA_rel_std >= 0.3:
            raise ModelError("Mismatch: relative errors must stay below 20 % (drum) and 30 % (EA)")

    @property
    def is_zero(self) -> bool:
        """True if the plant equals the model."""
        return (
            self.frame_anchor_std == 0.0
            and self.platform_anchor_std == 0.0
            and self.drum_radius_rel_std == 0.0
            and self.EA_rel_std == 0.0
        )


def perturbed_robot(robot: Robot, mismatch: Mismatch, seed: int | np.random.Generator) -> Robot:
    """The "true" robot: ``robot`` with a seeded random calibration error.

    Parameters
    ----------
    robot : Robot
        The controller's (nominal) model.
    mismatch : Mismatch
        Standard deviations (normal distribution; relative errors clipped to
        3 standard deviations so that no radius or stiffness becomes
        non-physical).
    seed : int or numpy.random.Generator

    Returns
    -------
    Robot
        A new robot (``robot.replace``); ``robot`` itself is unchanged.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> r = load_robot("copacabana")
    >>> perturbed_robot(r, Mismatch(0, 0, 0, 0), seed=1) == r
    True
    """
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    m = robot.m
    da = rng.standard_normal((m, 3)) * mismatch.frame_anchor_std
    db = rng.standard_normal((m, 3)) * mismatch.platform_anchor_std
    dr = np.clip(rng.standard_normal(m), -3, 3) * mismatch.drum_radius_rel_std
    de = np.clip(rng.standard_normal(m), -3, 3) * mismatch.EA_rel_std
    if robot.motion_pattern in ("3T", "2T"):
        # a point mass: every cable ends at the same point, so its error is one offset for all cables
        db = np.broadcast_to(db[0], db.shape).copy()
    if robot.motion_pattern in ("1R2T", "2T"):
        da[:, 2] = 0.0
        db[:, 2] = 0.0
    return robot.replace(
        frame_anchors=robot.frame_anchors + da,
        platform_anchors=robot.platform_anchors + db,
        drum_radii=robot.drum_radii * (1.0 + dr),
        EA=robot.EA * (1.0 + de),
    )
