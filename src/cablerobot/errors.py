"""Exception classes of cablerobot.

Every class subclasses a builtin so that callers can catch ``ValueError`` or
``RuntimeError`` without knowing this package; the CLI turns all of them into one
readable line and exit code 2.
"""

from __future__ import annotations

__all__ = [
    "CableRobotError",
    "InfeasibleError",
    "ModelError",
    "PlantDivergedError",
    "PoseError",
    "ScenarioError",
    "SchedulerError",
]


class CableRobotError(Exception):
    """Base class of all errors raised on purpose by cablerobot."""


class ModelError(CableRobotError, ValueError):
    """A robot model or robot file is invalid (names file, field path and expectation)."""


class PoseError(CableRobotError, ValueError):
    """A pose is invalid for the kinematic model (names the cable and the pose)."""


class PlantDivergedError(PoseError):
    """The simulated plant's state became non-finite (or ran off far enough to break the geometry)
    because the RK4 sub-step is too long for the robot's fastest mode.

    A :class:`PoseError` (what the plant raised for it before) so that callers catching that keep
    working; catch this class first to tell a numerical failure from a platform that left its
    workspace. The message is one line naming the time, the sub-step, the fastest mode and the
    stable bound (:func:`cablerobot.simulation.stability.plant_stability`).
    """


class InfeasibleError(CableRobotError, RuntimeError):
    """No force distribution exists where one was required."""


class ScenarioError(CableRobotError, ValueError):
    """A simulation scenario or study input is invalid (names the field path)."""


class SchedulerError(CableRobotError, ConnectionError):
    """A Dask scheduler cannot be reached or used, or a run on it failed (one line naming the address).

    Raised by :mod:`cablerobot.analysis.cluster` (also importable as
    ``cablerobot.analysis.workspace.SchedulerError``).

    Attributes
    ----------
    address : str or None
        The scheduler's address (set for a failed run).
    run_dir : Path or None
        The run folder of a failed run.
    saved, total : int or None
        Chunks saved in ``run_dir`` and chunks of the run (None without a run folder).
    reason : BaseException or None
        What the failed run raised.
    """

    address: str | None = None
    run_dir: object | None = None
    saved: int | None = None
    total: int | None = None
    reason: BaseException | None = None
