"""Trajectories users program: waypoints, arcs and blends, G-code, CSV and TOML files, and their timing.

* :mod:`~cablerobot.motion.timed`: :class:`TimedTrajectory` (t, poses, velocities,
  accelerations, eta) with interpolation, resampling and ``.npz``/CSV files;
* :mod:`~cablerobot.motion.path`: the geometric :class:`Path` ``y(s)`` with ``dy/ds``, ``d2y/ds2``;
* :mod:`~cablerobot.motion.waypoints`: moves (:class:`LineTo`, :class:`ArcTo`, :class:`Dwell`)
  and :func:`build_path` (blends);
* :mod:`~cablerobot.motion.timing`: jerk-limited timing along ``s`` with ruckig
  (:func:`time_path`, :class:`PathLimits`);
* :mod:`~cablerobot.motion.gcode`: G-code import;
* :mod:`~cablerobot.motion.waypoints_file`: TOML waypoints and CSV of timed poses.

See ``docs/trajectories.md``.
"""

from cablerobot.motion._errors import MotionError
from cablerobot.motion.gcode import GcodeError, GcodeProgram, gcode_path, parse_gcode, read_gcode
from cablerobot.motion.path import Path, PathPoint, Span
from cablerobot.motion.timed import POSE_NAMES, MotionState, TimedTrajectory
from cablerobot.motion.timing import PathLimits, PathTiming, plan_timing, time_path
from cablerobot.motion.waypoints import ArcTo, Dwell, LineTo, arc_centre, build_path
from cablerobot.motion.waypoints_file import WaypointProgram, load_pose_csv, load_waypoints

__all__ = [
    "POSE_NAMES",
    "ArcTo",
    "Dwell",
    "GcodeError",
    "GcodeProgram",
    "LineTo",
    "MotionError",
    "MotionState",
    "Path",
    "PathLimits",
    "PathPoint",
    "PathTiming",
    "Span",
    "TimedTrajectory",
    "WaypointProgram",
    "arc_centre",
    "build_path",
    "gcode_path",
    "load_pose_csv",
    "load_waypoints",
    "parse_gcode",
    "plan_timing",
    "read_gcode",
    "time_path",
]
