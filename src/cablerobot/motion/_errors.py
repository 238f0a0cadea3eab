"""The error class of :mod:`cablerobot.motion`."""

from __future__ import annotations

from cablerobot.errors import ScenarioError

__all__ = ["MotionError"]


class MotionError(ScenarioError):
    """A trajectory, waypoint file, G-code program or CSV file is invalid.

    One line naming the file, the line, row or field and what was expected. A
    :class:`~cablerobot.errors.ScenarioError` (so a ``ValueError`` and a
    :class:`~cablerobot.errors.CableRobotError`), which the command line prints as one line.
    """
