"""Target poses and preload parameter on the controller's time grid."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cablerobot.errors import ScenarioError

__all__ = ["SampledReference"]


@dataclass(frozen=True, eq=False)
class SampledReference:
    """Target pose ``y_tar`` and preload parameter ``eta`` sampled every ``dt``.

    Attributes
    ----------
    t0 : float, s
        Time of the first sample.
    dt : float, s
        Sample period (the controller's cycle).
    poses : (K, pose_size) ndarray
        Target poses.
    etas : (K,) ndarray
        Preload parameter in [0, 1].

    Examples
    --------
    >>> import numpy as np
    >>> ref = SampledReference(0.0, 1e-3, np.zeros((3, 6)), np.array([0.2, 0.3, 0.4]))
    >>> ref.target(1e-3)[1], ref.target(5.0)[1]
    (0.3, 0.4)
    """

    t0: float
    dt: float
    poses: np.ndarray
    etas: np.ndarray

    def __post_init__(self) -> None:
        poses = np.ascontiguousarray(self.poses, dtype=float)
        etas = np.ascontiguousarray(self.etas, dtype=float)
        if poses.ndim != 2 or etas.shape != (poses.shape[0],) or poses.shape[0] == 0:
            raise ScenarioError(
                f"reference: poses (K, n) and etas (K,) expected, got {poses.shape}, {etas.shape}"
            )
        if not (np.all(np.isfinite(poses)) and np.all(np.isfinite(etas))):
            raise ScenarioError("reference: poses and etas must be finite")
        if np.any((etas < 0.0) | (etas > 1.0)):
            raise ScenarioError("reference: eta must lie in [0, 1]")
        if not self.dt > 0.0:
            raise ScenarioError(f"reference: dt must be > 0, got {self.dt!r}")
        poses.setflags(write=False)
        etas.setflags(write=False)
        object.__setattr__(self, "poses", poses)
        object.__setattr__(self, "etas", etas)

    def __len__(self) -> int:
        return int(self.poses.shape[0])

    def index(self, t: float) -> int:
        """Sample index nearest to ``t`` (clamped to the ends)."""
        k = round((t - self.t0) / self.dt)
        return min(max(k, 0), self.poses.shape[0] - 1)

    def target(self, t: float) -> tuple[np.ndarray, float]:
        """``(pose (pose_size,), eta)`` at time ``t`` (read-only view, float)."""
        k = self.index(t)
        return self.poses[k], float(self.etas[k])
