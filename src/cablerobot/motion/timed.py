"""Timed trajectories: poses, pose rates and pose accelerations at given times.

A :class:`TimedTrajectory` holds ``k`` samples ``t`` (s) with the pose ``y`` in
the robot's convention (:mod:`cablerobot.kinematics.poses`: ``[x, y, z, alpha,
beta, gamma]`` for ``"3R3T"``, ``[x, y, phi]`` for ``"1R2T"``, ``[x, y, z]`` for
``"3T"``, ``[x, y]`` for ``"2T"``; m and rad), its time derivative ``dy/dt``
(m/s and rad/s *of the pose angles*, not the angular velocity) and ``d2y/dt2``, and
optionally the preload parameter ``eta`` per sample.

Between samples :meth:`TimedTrajectory.at` interpolates with the quintic
Hermite polynomial that matches pose, velocity and acceleration at both ends of
the interval, so the interpolated velocity and acceleration are the derivatives
of the interpolated pose, and sampling at the sample times returns the samples
exactly. ``eta`` is interpolated linearly.

Files: ``.npz`` (:meth:`~TimedTrajectory.save_npz`, read with
``allow_pickle=False``) and CSV (:meth:`~TimedTrajectory.save_csv`) with the
header ``t, <pose names>, v_<name>..., a_<name>..., [eta]`` and every value
written with ``repr`` (17 significant digits: the file reads back exactly).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from cablerobot.model.robot import MOTION_PATTERNS, Robot
from cablerobot.motion._errors import MotionError

__all__ = ["POSE_NAMES", "MotionState", "TimedTrajectory", "csv_header", "resolve_pattern"]

#: pose entry names per motion pattern (CSV headers, messages)
POSE_NAMES: dict[str, tuple[str, ...]] = {
    "3R3T": ("x", "y", "z", "alpha", "beta", "gamma"),
    "1R2T": ("x", "y", "phi"),
    "3T": ("x", "y", "z"),
    "2T": ("x", "y"),
}


def resolve_pattern(robot_or_pattern: Robot | str) -> str:
    """The motion pattern of a robot, or a pattern name checked.

    Parameters
    ----------
    robot_or_pattern : Robot or {"3R3T", "1R2T", "3T", "2T"}

    Returns
    -------
    str
    """
    if isinstance(robot_or_pattern, Robot):
        return robot_or_pattern.motion_pattern
    if robot_or_pattern not in MOTION_PATTERNS:
        known = sorted(MOTION_PATTERNS)
        raise MotionError(f"motion pattern must be one of {known}, got {robot_or_pattern!r}")
    return str(robot_or_pattern)


def csv_header(pattern: str, with_eta: bool) -> list[str]:
    """The CSV header of a timed trajectory: ``t``, the pose names, ``v_*``, ``a_*`` and ``eta``.

    Examples
    --------
    >>> csv_header("2T", True)
    ['t', 'x', 'y', 'v_x', 'v_y', 'a_x', 'a_y', 'eta']
    """
    names = POSE_NAMES[pattern]
    cols = ["t", *names, *(f"v_{n}" for n in names), *(f"a_{n}" for n in names)]
    return cols + (["eta"] if with_eta else [])


class MotionState(NamedTuple):
    """Pose, velocity, acceleration and eta at some times.

    Attributes
    ----------
    pose, velocity, acceleration : (K, p) ndarray
        m, m/s, m/s^2 and rad, rad/s, rad/s^2 of the pose angles.
    eta : (K,) ndarray or None
    """

    pose: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    eta: np.ndarray | None


def _hermite5(h: np.ndarray, x: np.ndarray, y0, v0, a0, y1, v1, a1) -> tuple[np.ndarray, ...]:
    """Quintic Hermite on intervals of length ``h`` (K,) at ``x`` = (t - t0) / h in [0, 1]; values (K, p)."""
    h = h[:, None]
    x = x[:, None]
    # coefficients of y(x) = c0 + c1 x + ... + c5 x^5 with end derivatives scaled by h
    d0, d1 = v0 * h, v1 * h
    e0, e1 = a0 * h * h, a1 * h * h
    c0, c1, c2 = y0, d0, 0.5 * e0
    dy = y1 - y0
    c3 = 10.0 * dy - 6.0 * d0 - 4.0 * d1 - 1.5 * e0 + 0.5 * e1
    c4 = -15.0 * dy + 8.0 * d0 + 7.0 * d1 + 1.5 * e0 - e1
    c5 = 6.0 * dy - 3.0 * d0 - 3.0 * d1 - 0.5 * e0 + 0.5 * e1
    y = c0 + x * (c1 + x * (c2 + x * (c3 + x * (c4 + x * c5))))
    dydx = c1 + x * (2.0 * c2 + x * (3.0 * c3 + x * (4.0 * c4 + x * 5.0 * c5)))
    d2ydx2 = 2.0 * c2 + x * (6.0 * c3 + x * (12.0 * c4 + x * 20.0 * c5))
    return y, dydx / h, d2ydx2 / (h * h)


@dataclass(frozen=True, eq=False)
class TimedTrajectory:
    """Poses with their first and second time derivatives at increasing times.

    Parameters
    ----------
    t : (k,) array_like, s
        Strictly increasing sample times, ``k >= 1``.
    poses : (k, p) array_like
        Poses in the robot's convention (m, rad); ``p`` = the pattern's pose size.
    velocities : (k, p) array_like
        ``d poses / dt`` (m/s, rad/s of the pose angles).
    accelerations : (k, p) array_like
        ``d2 poses / dt2`` (m/s^2, rad/s^2).
    eta : (k,) array_like, optional
        Preload parameter per sample, each in [0, 1].
    motion_pattern : {"3R3T", "1R2T", "3T", "2T"}
        The pose convention (default ``"3R3T"``).

    Raises
    ------
    MotionError
        One line naming the field and the row (0-based) that is wrong: shapes,
        non-finite values, times not increasing, eta outside [0, 1].

    Examples
    --------
    >>> tr = TimedTrajectory([0.0, 1.0], [[0.0, 0.0], [1.0, 0.0]], [[0.0, 0.0]] * 2, [[0.0, 0.0]] * 2,
    ...                      motion_pattern="2T")
    >>> tr.duration, tr.at([0.5]).pose.tolist()
    (1.0, [[0.5, 0.0]])
    """

    t: np.ndarray
    poses: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    eta: np.ndarray | None = None
    motion_pattern: str = "3R3T"

    def __post_init__(self) -> None:
        pattern = resolve_pattern(self.motion_pattern)
        p = len(POSE_NAMES[pattern])
        t = _float_array(self.t, "t").ravel()
        if t.size == 0:
            raise MotionError("trajectory: t is empty (need at least one sample)")
        arrays = {}
        for name in ("poses", "velocities", "accelerations"):
            arr = _float_array(getattr(self, name), name)
            if arr.shape != (t.size, p):
                raise MotionError(
                    f"trajectory: {name} has shape {arr.shape}, expected ({t.size}, {p}) for "
                    f"{pattern} poses {list(POSE_NAMES[pattern])}"
                )
            arrays[name] = arr
        eta = None
        if self.eta is not None:
            eta = _float_array(self.eta, "eta").ravel()
            if eta.shape != t.shape:
                raise MotionError(f"trajectory: eta has {eta.size} values, expected {t.size} (one a sample)")
        _check_values(t, arrays, eta, pattern, where=lambda i: f"row {i}")
        for name, arr in (("t", t), *arrays.items(), ("eta", eta)):
            if arr is not None:
                arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "motion_pattern", pattern)

    # -- properties ---------------------------------------------------------------------------------
    @property
    def pose_names(self) -> tuple[str, ...]:
        """Names of the pose entries."""
        return POSE_NAMES[self.motion_pattern]

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` (s)."""
        return float(self.t[-1] - self.t[0])

    def __len__(self) -> int:
        return int(self.t.size)

    def check_robot(self, robot: Robot) -> TimedTrajectory:
        """Check that the trajectory's poses are the robot's (pattern and width); return self.

        Raises
        ------
        MotionError
            If the motion patterns differ.
        """
        if robot.motion_pattern != self.motion_pattern:
            raise MotionError(
                f"trajectory: poses are {self.motion_pattern} {list(self.pose_names)} but robot "
                f"{robot.name!r} is {robot.motion_pattern} ({robot.pose_size} pose entries)"
            )
        return self

    # -- evaluation ---------------------------------------------------------------------------------
    def at(self, t: np.ndarray | float) -> MotionState:
        """Pose, velocity, acceleration (and eta) at times ``t``.

        Parameters
        ----------
        t : (K,) array_like or float, s
            Any times; before ``t[0]`` and after ``t[-1]`` the first and last
            samples are held.

        Returns
        -------
        MotionState
            Arrays ``(K, p)`` (``eta`` (K,) or None). Between samples, the
            quintic Hermite interpolation of the pose with the samples'
            velocities and accelerations (so velocity and acceleration are its
            derivatives).
        """
        tq = np.atleast_1d(np.asarray(t, dtype=float)).ravel()
        if not np.all(np.isfinite(tq)):
            raise MotionError("trajectory.at: times must be finite")
        k = self.t.size
        if k == 1:
            rep = np.zeros((tq.size, 1), dtype=int).ravel()
            eta = None if self.eta is None else self.eta[rep].copy()
            return MotionState(self.poses[rep].copy(), self.velocities[rep].copy(),
                               self.accelerations[rep].copy(), eta)  # fmt: skip
        tc = np.clip(tq, self.t[0], self.t[-1])
        i = np.clip(np.searchsorted(self.t, tc, side="right") - 1, 0, k - 2)
        h = self.t[i + 1] - self.t[i]
        x = np.clip((tc - self.t[i]) / h, 0.0, 1.0)
        y, v, a = _hermite5(
            h, x, self.poses[i], self.velocities[i], self.accelerations[i],
            self.poses[i + 1], self.velocities[i + 1], self.accelerations[i + 1],
        )  # fmt: skip
        # exact samples at the knots (the polynomial reproduces them up to rounding)
        at0, at1 = x == 0.0, x == 1.0
        for arr, src in ((y, self.poses), (v, self.velocities), (a, self.accelerations)):
            arr[at0] = src[i[at0]]
            arr[at1] = src[i[at1] + 1]
        eta = None
        if self.eta is not None:
            eta = self.eta[i] + x * (self.eta[i + 1] - self.eta[i])
        return MotionState(y, v, a, eta)

    def sample(self, rate_hz: float) -> TimedTrajectory:
        """The trajectory at a fixed rate: times ``t[0] + n / rate_hz``, n = 0, 1, ..., N.

        Parameters
        ----------
        rate_hz : float, Hz
            Control rate.

        Returns
        -------
        TimedTrajectory
            ``N = ceil(duration * rate_hz)`` (up to 1e-9 relative), so the last
            sample is at or just after the end; a sample after the end repeats
            the final state (exact for trajectories ending at rest, as the
            planned ones do).
        """
        if not (np.isfinite(rate_hz) and rate_hz > 0.0):
            raise MotionError(f"trajectory.sample: rate_hz must be > 0, got {rate_hz}")
        n = math.ceil(self.duration * rate_hz * (1.0 - 1e-9))
        tq = self.t[0] + np.arange(n + 1) / rate_hz
        st = self.at(tq)
        return TimedTrajectory(tq, st.pose, st.velocity, st.acceleration, st.eta, self.motion_pattern)

    # -- files --------------------------------------------------------------------------------------
    def save_npz(self, path: str | Path) -> Path:
        """Write ``t``, ``poses``, ``velocities``, ``accelerations``, ``eta`` (if any) and
        ``motion_pattern`` (a string array) to ``path`` (numpy ``.npz``, no pickles).

        Returns
        -------
        Path
        """
        path = Path(path)
        arrays = {"t": self.t, "poses": self.poses, "velocities": self.velocities,
                  "accelerations": self.accelerations, "motion_pattern": np.array(self.motion_pattern)}
        if self.eta is not None:
            arrays["eta"] = self.eta
        with path.open("wb") as fh:
            np.savez(fh, **arrays)
        return path

    @classmethod
    def load_npz(cls, path: str | Path) -> TimedTrajectory:
        """Read a file written by :meth:`save_npz` (``allow_pickle=False``).

        Raises
        ------
        MotionError
            One line naming the file and the missing or wrong array.
        """
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except (OSError, ValueError) as exc:
            raise MotionError(f"{path}: not a readable .npz trajectory file ({exc})") from None
        need = ("t", "poses", "velocities", "accelerations", "motion_pattern")
        missing = [k for k in need if k not in arrays]
        if missing:
            raise MotionError(f"{path}: missing arrays {missing}")
        extra = sorted(set(arrays) - {"t", "poses", "velocities", "accelerations", "motion_pattern", "eta"})
        if extra:
            raise MotionError(f"{path}: unknown arrays {extra}")
        pattern = arrays["motion_pattern"]
        if pattern.dtype.kind != "U" or pattern.shape != ():
            raise MotionError(f"{path}: motion_pattern must be a string, got {pattern.dtype} {pattern.shape}")
        try:
            return cls(arrays["t"], arrays["poses"], arrays["velocities"], arrays["accelerations"],
                       arrays.get("eta"), str(pattern))  # fmt: skip
        except MotionError as exc:
            raise MotionError(f"{path}: {exc}") from None

    def save_csv(self, path: str | Path) -> Path:
        """Write the samples as CSV with the header of :func:`csv_header` (values by ``repr``).

        Returns
        -------
        Path
        """
        path = Path(path)
        cols = [self.t[:, None], self.poses, self.velocities, self.accelerations]
        if self.eta is not None:
            cols.append(self.eta[:, None])
        table = np.hstack(cols)
        with path.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(csv_header(self.motion_pattern, self.eta is not None))
            for row in table:
                w.writerow([repr(float(v)) for v in row])
        return path

    @classmethod
    def load_csv(cls, path: str | Path, motion_pattern: Robot | str | None = None) -> TimedTrajectory:
        """Read a CSV file written by :meth:`save_csv`.

        Parameters
        ----------
        path : str or Path
        motion_pattern : Robot or str, optional
            Expected pattern; without it, the pattern whose names the header has.

        Raises
        ------
        MotionError
            One line naming the file, the line (1-based, the header is line 1) and
            the field: an unknown header, a value that is not a number, times not
            increasing, non-finite values.
        """
        path = Path(path)
        header, rows = read_csv_table(path)
        pattern = _pattern_from_header(path, header, motion_pattern, timed=True)
        want = csv_header(pattern, "eta" in header)
        if header != want:
            raise MotionError(f"{path}: line 1: header {header} does not match the expected {want}")
        table = _numbers(path, header, rows)
        p = len(POSE_NAMES[pattern])
        t = table[:, 0]
        arrays = {"poses": table[:, 1:1 + p], "velocities": table[:, 1 + p:1 + 2 * p],
                  "accelerations": table[:, 1 + 2 * p:1 + 3 * p]}
        eta = table[:, -1] if "eta" in header else None
        lines = [lineno for lineno, _ in rows]
        _check_values(t, arrays, eta, pattern, where=lambda i: f"line {lines[i]}", prefix=f"{path}: ")
        return cls(t, arrays["poses"], arrays["velocities"], arrays["accelerations"], eta, pattern)


# -- shared helpers (also used by the CSV pose import) -----------------------------------------------

def _float_array(value: object, name: str) -> np.ndarray:
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise MotionError(f"trajectory: {name} is not an array of numbers") from None


def _check_values(t, arrays, eta, pattern, *, where, prefix="trajectory: ") -> None:
    """Finite values, strictly increasing t, eta in [0, 1]; one-line errors naming row and field."""
    pose_names = POSE_NAMES[pattern]
    fields = {"poses": pose_names, "velocities": [f"v_{n}" for n in pose_names],
              "accelerations": [f"a_{n}" for n in pose_names]}
    bad_t = np.flatnonzero(~np.isfinite(t))
    if bad_t.size:
        raise MotionError(f"{prefix}{where(int(bad_t[0]))}: field 't' is not finite ({float(t[bad_t[0]])})")
    for name, arr in arrays.items():
        bad = np.argwhere(~np.isfinite(arr))
        if bad.size:
            i, j = (int(v) for v in bad[0])
            value = float(arr[i, j])
            raise MotionError(f"{prefix}{where(i)}: field {fields[name][j]!r} is not finite ({value})")
    steps = np.flatnonzero(np.diff(t) <= 0.0)
    if steps.size:
        i = int(steps[0]) + 1
        raise MotionError(
            f"{prefix}{where(i)}: field 't' = {float(t[i])!r} is not after the previous {float(t[i - 1])!r}"
        )
    if eta is not None:
        bad = np.flatnonzero(~(np.isfinite(eta) & (eta >= 0.0) & (eta <= 1.0)))
        if bad.size:
            i = int(bad[0])
            raise MotionError(f"{prefix}{where(i)}: field 'eta' = {float(eta[i])!r} is not in [0, 1]")


def read_csv_table(path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """Header (stripped names) and the non-empty rows with their 1-based line numbers."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise MotionError(f"{path}: cannot read ({exc})") from None
    rows: list[tuple[int, list[str]]] = []
    header: list[str] | None = None
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        if not row or all(not c.strip() for c in row):
            continue
        if header is None:
            header = [c.strip() for c in row]
            if lineno != 1:
                raise MotionError(f"{path}: line {lineno}: the header must be the first line")
            continue
        rows.append((lineno, row))
    if header is None:
        raise MotionError(f"{path}: empty file (expected a header line)")
    if not rows:
        raise MotionError(f"{path}: no data rows after the header")
    return header, rows


def _numbers(path: Path, header: list[str], rows: list[tuple[int, list[str]]]) -> np.ndarray:
    out = np.empty((len(rows), len(header)))
    for r, (lineno, row) in enumerate(rows):
        if len(row) != len(header):
            raise MotionError(f"{path}: line {lineno}: {len(row)} fields, the header has {len(header)}")
        for c, cell in enumerate(row):
            try:
                out[r, c] = float(cell)
            except ValueError:
                msg = f"{path}: line {lineno}: field {header[c]!r}: not a number: {cell!r}"
                raise MotionError(msg) from None
    return out


def _pattern_from_header(path: Path, header: list[str], expected: Robot | str | None, *, timed: bool) -> str:
    """The motion pattern whose pose names the header lists (after ``t``)."""
    if not header or header[0] != "t":
        raise MotionError(f"{path}: line 1: the first column must be 't', got {header[:1]}")
    names = [h for h in header[1:] if not h.startswith(("v_", "a_")) and h != "eta"]
    found = [pat for pat, pn in POSE_NAMES.items() if list(pn) == names]
    if not found:
        raise MotionError(
            f"{path}: line 1: pose columns {names} are none of "
            + ", ".join(f"{pat} {list(pn)}" for pat, pn in POSE_NAMES.items())
        )
    pattern = found[0]
    if expected is not None and resolve_pattern(expected) != pattern:
        want = resolve_pattern(expected)
        raise MotionError(f"{path}: line 1: pose columns {names} are {pattern}, expected {want}")
    return pattern
