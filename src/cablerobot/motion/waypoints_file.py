"""Waypoint files (TOML) and CSV files of timed poses.

TOML waypoints (``format = "cablerobot-waypoints/1"``, optional)::

    motion_pattern = "3R3T"     # optional; checked against the robot
    angles = "rad"              # or "deg": the pose angles of the waypoints
    v_max = 0.5                 # m/s, path speed limit            (required)
    a_max = 2.0                 # m/s^2, path acceleration limit   (required)
    j_max = 20.0                # m/s^3, path jerk limit           (required)
    v_axis = [0.5, 0.5, 0.5, 1, 1, 1]   # optional per-pose-entry rate limits (m/s, rad/s)
    a_axis = [...]              # optional per-pose-entry normal acceleration limits
    a_normal = 2.0              # optional, default a_max
    blend = 0.02                # m, default blend radius at the corners (default 0)
    rotation_length = 1.0       # m/rad (see cablerobot.motion.path)

    [[waypoint]]                # the first waypoint is the start pose
    pose = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    eta = 0.5                   # optional: eta from the start on (modal)
    dwell = 1.0                 # optional: rest here (s)

    [[waypoint]]
    pose = [0.3, 0.0, 1.0, 0.0, 0.0, 0.2]
    speed = 0.2                 # optional: path speed of the move to this waypoint (m/s)
    blend = 0.05                # optional: blend radius at this waypoint (m)
    eta = 0.8                   # optional: eta of the move to this waypoint and on (modal)
    arc = { centre = [0.15, 0.0, 1.0], normal = [0.0, 0.0, 1.0], turns = 0 }   # optional
    # or arc = { radius = 0.15, normal = [0, 0, 1] } (radius < 0: more than half a turn)

CSV of timed poses: a header ``t, <pose names>`` (``x, y, z, alpha, beta, gamma``;
``x, y, phi``; ``x, y, z``; ``x, y``) and optionally ``eta``; times strictly
increasing (s), poses in m and rad. Velocities and accelerations are the
derivatives of a cubic smoothing spline per pose entry
(``scipy.interpolate.make_smoothing_spline``, penalty ``lam``; default None:
chosen by generalised cross-validation), and the poses are the spline's values
(so the three are consistent); the spline's second derivative is zero at both
ends (natural spline), so files should start and end at rest. A CSV that also
has the ``v_*`` and ``a_*`` columns is read as is
(:meth:`~cablerobot.motion.timed.TimedTrajectory.load_csv`).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path as FilePath

import numpy as np

from cablerobot.model.robot import Robot
from cablerobot.motion._errors import MotionError
from cablerobot.motion.path import Path
from cablerobot.motion.timed import (
    POSE_NAMES,
    TimedTrajectory,
    _check_values,
    _numbers,
    _pattern_from_header,
    read_csv_table,
    resolve_pattern,
)
from cablerobot.motion.timing import PathLimits, time_path
from cablerobot.motion.waypoints import ArcTo, Dwell, LineTo, Move, arc_centre, build_path

__all__ = ["WaypointProgram", "load_pose_csv", "load_waypoints"]

_TOP = {"format", "motion_pattern", "angles", "v_max", "a_max", "j_max", "v_axis", "a_axis", "a_normal",
        "blend", "rotation_length", "waypoint"}  # fmt: skip
_WP = {"pose", "speed", "blend", "eta", "dwell", "arc"}
_ARC = {"centre", "radius", "normal", "turns"}


@dataclass(frozen=True)
class WaypointProgram:
    """A waypoint file: its path and its limits.

    Attributes
    ----------
    path : Path
    limits : PathLimits
    name : str
    """

    path: Path
    limits: PathLimits
    name: str

    def timed(self, rate_hz: float) -> TimedTrajectory:
        """The path timed under the file's limits at ``rate_hz`` (Hz).

        Returns
        -------
        TimedTrajectory
        """
        return time_path(self.path, self.limits, rate_hz)


def _number(value: object, where: str, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise MotionError(f"{where}: expected a finite number, got {value!r}")
    if positive and not value > 0:
        raise MotionError(f"{where}: must be > 0, got {value!r}")
    if nonneg and value < 0:
        raise MotionError(f"{where}: must be >= 0, got {value!r}")
    return float(value)


def _vector(value: object, n: int | None, where: str) -> list[float]:
    if not isinstance(value, list) or (n is not None and len(value) != n):
        count = n if n is not None else "some"
        raise MotionError(f"{where}: expected a list of {count} numbers, got {value!r}")
    return [_number(v, where) for v in value]


def load_waypoints(file: str | FilePath, robot_or_pattern: Robot | str) -> WaypointProgram:
    """Read a TOML waypoint file (format in the module notes).

    Parameters
    ----------
    file : str or Path
    robot_or_pattern : Robot or {"3R3T", "1R2T", "3T", "2T"}

    Returns
    -------
    WaypointProgram

    Raises
    ------
    MotionError
        One line ``file: waypoint[k].field: problem`` (k 0-based) or ``file: field: problem``.
    """
    file = FilePath(file)
    pattern = resolve_pattern(robot_or_pattern)
    names = POSE_NAMES[pattern]
    try:
        data = tomllib.loads(file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise MotionError(f"{file}: cannot read ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise MotionError(f"{file}: not valid TOML ({exc})") from None
    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise MotionError(f"{file}: unknown field {unknown[0]!r} (known: {', '.join(sorted(_TOP))})")
    if "format" in data and data["format"] != "cablerobot-waypoints/1":
        raise MotionError(f"{file}: format: expected 'cablerobot-waypoints/1', got {data['format']!r}")
    if "motion_pattern" in data and data["motion_pattern"] != pattern:
        got = data["motion_pattern"]
        raise MotionError(f"{file}: motion_pattern: the file is {got!r}, the robot {pattern!r}")
    angles = data.get("angles", "rad")
    if angles not in ("rad", "deg"):
        raise MotionError(f"{file}: angles: expected 'rad' or 'deg', got {angles!r}")
    ang_scale = math.pi / 180.0 if angles == "deg" else 1.0
    for key in ("v_max", "a_max", "j_max"):
        if key not in data:
            raise MotionError(f"{file}: {key}: missing (path limits v_max, a_max, j_max are required)")
    lim = {k: _number(data[k], f"{file}: {k}", positive=True) for k in ("v_max", "a_max", "j_max")}
    if "a_normal" in data:
        lim["a_normal"] = _number(data["a_normal"], f"{file}: a_normal", positive=True)
    for key in ("v_axis", "a_axis"):
        if key in data:
            vals = _vector(data[key], len(names), f"{file}: {key}")
            if not all(v > 0 for v in vals):
                raise MotionError(f"{file}: {key}: every value must be > 0, got {data[key]!r}")
            lim[key] = tuple(vals)
    limits = PathLimits(**lim)
    blend = _number(data.get("blend", 0.0), f"{file}: blend", nonneg=True)
    rot_len = _number(data.get("rotation_length", 1.0), f"{file}: rotation_length", positive=True)
    wps = data.get("waypoint")
    if not isinstance(wps, list) or not wps:
        raise MotionError(f"{file}: waypoint: need at least one [[waypoint]] table")
    is_angle = np.array([n in ("alpha", "beta", "gamma", "phi") for n in names])
    moves: list[Move] = []
    start = None
    first_eta = None
    for k, wp in enumerate(wps):
        where = f"{file}: waypoint[{k}]"
        if not isinstance(wp, dict):
            raise MotionError(f"{where}: expected a table, got {wp!r}")
        bad = sorted(set(wp) - _WP)
        if bad:
            raise MotionError(f"{where}.{bad[0]}: unknown field (known: {', '.join(sorted(_WP))})")
        if "pose" not in wp:
            raise MotionError(f"{where}.pose: missing")
        pose = np.array(_vector(wp["pose"], len(names), f"{where}.pose ({pattern} {list(names)})"))
        pose = np.where(is_angle, pose * ang_scale, pose)
        eta = None
        if "eta" in wp:
            eta = _number(wp["eta"], f"{where}.eta")
            if not 0.0 <= eta <= 1.0:
                raise MotionError(f"{where}.eta: must lie in [0, 1], got {wp['eta']!r}")
        speed = _number(wp["speed"], f"{where}.speed", positive=True) if "speed" in wp else None
        wblend = _number(wp["blend"], f"{where}.blend", nonneg=True) if "blend" in wp else None
        src = f"{file.name}: waypoint[{k}]"
        if k == 0:
            for key in ("speed", "arc"):
                if key in wp:
                    raise MotionError(f"{where}.{key}: not allowed on the first waypoint (the start pose)")
            start, first_eta = pose, eta
        elif "arc" in wp:
            moves.append(_arc(wp["arc"], moves, start, pose, pattern, speed, wblend, eta, where, src))
        else:
            moves.append(LineTo(pose, speed, wblend, eta, src))
        if "dwell" in wp:
            moves.append(Dwell(_number(wp["dwell"], f"{where}.dwell", nonneg=True), src))
    if first_eta is not None:  # the start's eta applies from the start: to the first move without one
        for i, mv in enumerate(moves):
            if isinstance(mv, LineTo | ArcTo):
                if mv.eta is None:
                    moves[i] = dataclasses.replace(mv, eta=first_eta)
                break
    try:
        path = build_path(start, moves, pattern, blend=blend, rotation_length=rot_len)
    except MotionError as exc:
        raise MotionError(f"{file}: {exc}") from None
    return WaypointProgram(path, limits, str(file))


def _arc(spec, moves, start, pose, pattern, speed, blend, eta, where, src) -> ArcTo:
    if not isinstance(spec, dict):
        raise MotionError(f"{where}.arc: expected a table {{centre = [...]}} or {{radius = ...}}")
    bad = sorted(set(spec) - _ARC)
    if bad:
        raise MotionError(f"{where}.arc.{bad[0]}: unknown field (known: {', '.join(sorted(_ARC))})")
    normal = _vector(spec.get("normal", [0.0, 0.0, 1.0]), 3, f"{where}.arc.normal")
    turns = spec.get("turns", 0)
    if isinstance(turns, bool) or not isinstance(turns, int) or turns < 0:
        raise MotionError(f"{where}.arc.turns: expected an integer >= 0, got {turns!r}")
    if ("centre" in spec) == ("radius" in spec):
        raise MotionError(f"{where}.arc: give exactly one of centre and radius")
    if "centre" in spec:
        centre = _vector(spec["centre"], 3, f"{where}.arc.centre")
    else:
        radius = _number(spec["radius"], f"{where}.arc.radius")
        prev = start
        for mv in reversed(moves):
            if isinstance(mv, LineTo | ArcTo):
                prev = np.asarray(mv.pose, dtype=float)
                break
        p0, p1 = _position(prev, pattern), _position(pose, pattern)
        try:
            centre = arc_centre(p0, p1, radius, normal).tolist()
        except MotionError as exc:
            raise MotionError(f"{where}.arc.radius: {str(exc).removeprefix('arc: ')}") from None
    return ArcTo(pose, centre, normal, turns, speed, blend, eta, src)


def _position(pose: np.ndarray, pattern: str) -> np.ndarray:
    p = np.zeros(3)
    n = 3 if pattern in ("3R3T", "3T") else 2
    p[:n] = pose[:n]
    return p


def load_pose_csv(file: str | FilePath, robot_or_pattern: Robot | str | None = None, *,
                  lam: float | None = None) -> TimedTrajectory:  # fmt: skip
    """Read a CSV of timed poses; velocities and accelerations from a smoothing spline.

    Parameters
    ----------
    file : str or Path
    robot_or_pattern : Robot or str, optional
        Expected motion pattern (default: from the header's pose names).
    lam : float, optional
        Penalty of ``scipy.interpolate.make_smoothing_spline`` (s^3 scaled;
        None: generalised cross-validation; 0: interpolation).

    Returns
    -------
    TimedTrajectory
        At the file's times (resample with :meth:`~TimedTrajectory.sample`).

    Raises
    ------
    MotionError
        One line ``file: line n: field 'name': problem`` (lines 1-based, the
        header is line 1).
    """
    from scipy.interpolate import make_smoothing_spline

    file = FilePath(file)
    header, rows = read_csv_table(file)
    if any(h.startswith(("v_", "a_")) for h in header):
        return TimedTrajectory.load_csv(file, robot_or_pattern)
    pattern = _pattern_from_header(file, header, robot_or_pattern, timed=False)
    want = ["t", *POSE_NAMES[pattern]] + (["eta"] if "eta" in header else [])
    if header != want:
        raise MotionError(f"{file}: line 1: header {header} does not match the expected {want}")
    table = _numbers(file, header, rows)
    p = len(POSE_NAMES[pattern])
    t, poses = table[:, 0], table[:, 1:1 + p]
    eta = table[:, -1] if "eta" in header else None
    _check_values(t, {"poses": poses}, eta, pattern, where=lambda i: f"line {rows[i][0]}", prefix=f"{file}: ")
    if t.size < 5:
        raise MotionError(f"{file}: need at least 5 rows for the smoothing spline, got {t.size}")
    if lam is not None and not (math.isfinite(lam) and lam >= 0.0):
        raise MotionError(f"{file}: lam must be >= 0, got {lam!r}")
    y, v, a = np.empty_like(poses), np.empty_like(poses), np.empty_like(poses)
    for j in range(p):
        spl = make_smoothing_spline(t, poses[:, j], lam=lam)
        y[:, j], v[:, j], a[:, j] = spl(t), spl(t, 1), spl(t, 2)
    return TimedTrajectory(t, y, v, a, eta, pattern)
