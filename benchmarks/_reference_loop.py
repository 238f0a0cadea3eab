"""The 1 kHz reference both controller benchmarks use (``c_core.py``, ``controllers.py``).

Kept free of ``cablerobot`` imports: ``controllers.py`` also runs it inside the baseline tree.
"""

from __future__ import annotations

import numpy as np


def reference_loop(cycles: int, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """``(poses (cycles, 6), eta (cycles,))``: a smooth loop around copacabana's home pose
    ``[0, 0, 1, 0, 0, 0]`` (period 2.5 s) with eta 0.1 / 0.9 / 0.3 over the thirds of the run."""
    t = np.arange(cycles) * dt
    s = 2 * np.pi * t / 2.5
    poses = np.repeat(np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]), cycles, 0)
    poses[:, 0] += 0.15 * np.sin(s)
    poses[:, 1] += 0.1 * (1 - np.cos(s))
    poses[:, 2] += 0.05 * np.sin(2 * s)
    poses[:, 3] += 0.05 * np.sin(s)
    poses[:, 5] += 0.05 * np.sin(3 * s)
    period = cycles * dt
    eta = np.where(t < period / 3, 0.1, np.where(t < 2 * period / 3, 0.9, 0.3))
    return poses, eta
