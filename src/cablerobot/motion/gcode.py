"""G-code import: a program of lines, arcs and dwells for :func:`~.waypoints.build_path`.

Supported (everything else is an error naming the file, the line and the word):

============ ==========================================================================
``G0``       straight line at the rapid speed (``rapid_speed`` m/s; default: the
             planner's ``v_max``)
``G1``       straight line at the feed ``F``
``G2/G3``    arc clockwise / counter-clockwise seen from the positive axis normal to
             the plane (right-handed about ``-n`` / ``+n``: G17 ``n = +z``, G18 ``+y``,
             G19 ``+x``); centre by ``I J K`` (offsets from the start point, always
             incremental: G17 ``I J``, G18 ``I K``, G19 ``J K``) or by ``R`` (radius;
             ``R < 0`` for more than half a turn; not for a full turn); an end point
             equal to the start point with ``I J K`` is a full circle; a change of the
             third axis makes a helix. Start and end radius must agree within
             ``arc_tolerance`` (default 0.002 mm).
``G4``       dwell: ``P`` in **milliseconds** or ``S`` in seconds
``G17-G19``  arc plane XY (default), XZ, YZ
``G20/G21``  inch / **mm (default)**: lengths, ``I J K R`` and ``F`` (units per minute)
``G90/G91``  absolute (default) / incremental ``X Y Z A B C``
``F``        feed, units per minute of the path parameter ``s`` (modal)
``X Y Z``    position; converted to m
``A B C``    orientation ``alpha``, ``beta``, ``gamma`` in **degrees** (converted to rad);
             ``C`` is ``phi`` of a planar (``"1R2T"``) robot
``M100 P``   preload parameter ``eta`` = P (in [0, 1]) from this line on (modal)
``(ETA e)``  the same as a comment
``M2 M30``   end of program (later lines are ignored)
``N``        line numbers: ignored
comments     ``( ... )`` and ``;`` to the end of the line; a line of ``%`` is ignored
============ ==========================================================================

Without ``start``, the program's first motion block does not move: it sets the
start pose (axes it does not name are 0). Axes a robot does not have (``Z`` of a
planar robot, ``A B C`` of a point mass) must stay 0.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath

import numpy as np

from cablerobot.model.robot import MOTION_PATTERNS, Robot
from cablerobot.motion._errors import MotionError
from cablerobot.motion.path import Path
from cablerobot.motion.timed import POSE_NAMES, resolve_pattern
from cablerobot.motion.waypoints import ArcTo, Dwell, LineTo, Move, arc_centre, build_path

__all__ = ["GcodeError", "GcodeProgram", "gcode_path", "parse_gcode", "read_gcode"]

_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)")
_ETA = re.compile(r"\s*ETA\s*[=:]?\s*(\S+)\s*", re.IGNORECASE)
_AXES = {"X": 0, "Y": 1, "Z": 2, "A": 3, "B": 4, "C": 5}
_LETTERS = set("GMNFXYZABCIJKRPS")
_SUPPORTED_G = {0, 1, 2, 3, 4, 17, 18, 19, 20, 21, 90, 91}
_SUPPORTED_M = {2, 30, 100}
#: plane -> (normal axis, allowed centre offset letters)
_PLANES = {17: (2, "IJ"), 18: (1, "IK"), 19: (0, "JK")}
_OFFSET_AXIS = {"I": 0, "J": 1, "K": 2}
_UNIT = {20: 0.0254, 21: 1e-3}


class GcodeError(MotionError):
    """A G-code program is invalid: one line ``file:line: problem with 'WORD'``."""


@dataclass(frozen=True)
class GcodeProgram:
    """A parsed G-code program.

    Attributes
    ----------
    start : (p,) ndarray
        Start pose (m, rad).
    moves : tuple of LineTo, ArcTo, Dwell
        Poses in the robot's convention (m, rad), speeds in m/s.
    motion_pattern : str
    name : str
        File name for messages.
    arc_tolerance : float, m
        Radius tolerance the arcs were checked with.
    """

    start: np.ndarray
    moves: tuple[Move, ...]
    motion_pattern: str
    name: str
    arc_tolerance: float = 2e-6

    def path(self, *, blend: float = 0.0, rotation_length: float = 1.0,
             tangent_tolerance: float = 1e-6) -> Path:  # fmt: skip
        """The geometric path (:func:`~cablerobot.motion.waypoints.build_path`; ``blend`` in m).

        Returns
        -------
        Path
        """
        return build_path(self.start, self.moves, self.motion_pattern, blend=blend,
                          rotation_length=rotation_length, tangent_tolerance=tangent_tolerance,
                          arc_tolerance=self.arc_tolerance)  # fmt: skip


def read_gcode(file: str | FilePath, robot_or_pattern: Robot | str, **kwargs) -> GcodeProgram:
    """Read a G-code file (UTF-8 or ASCII); keyword arguments as :func:`parse_gcode`.

    Returns
    -------
    GcodeProgram
    """
    file = FilePath(file)
    try:
        text = file.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise GcodeError(f"{file}: cannot read ({exc})") from None
    return parse_gcode(text, robot_or_pattern, name=str(file), **kwargs)


def gcode_path(file: str | FilePath, robot_or_pattern: Robot | str, *, blend: float = 0.0,
               rotation_length: float = 1.0, **kwargs) -> Path:  # fmt: skip
    """Read a G-code file and build its path (``blend`` in m); other keywords as :func:`parse_gcode`.

    Returns
    -------
    Path
    """
    return read_gcode(file, robot_or_pattern, **kwargs).path(blend=blend, rotation_length=rotation_length)


def parse_gcode(
    text: str,
    robot_or_pattern: Robot | str,
    *,
    start: Sequence[float] | None = None,
    rapid_speed: float | None = None,
    arc_tolerance: float = 2e-6,
    name: str = "<gcode>",
) -> GcodeProgram:
    """Parse G-code text into moves (see the module notes for the dialect).

    Parameters
    ----------
    text : str
    robot_or_pattern : Robot or {"3R3T", "1R2T", "3T", "2T"}
    start : (p,) array_like, optional
        Start pose (m, rad); without it the first motion block sets it.
    rapid_speed : float, optional, m/s
        Speed of ``G0`` moves (default: the planner's ``v_max``).
    arc_tolerance : float, m
        Largest difference of an arc's start and end radius (and chord excess for ``R``).
    name : str
        File name for messages.

    Returns
    -------
    GcodeProgram

    Raises
    ------
    GcodeError
        One line ``name:line: ...`` naming the word.

    Examples
    --------
    >>> prog = parse_gcode("G21 G90 G1 X100 Y0 F6000\\nG4 P500", "2T", start=[0.0, 0.0])
    >>> [type(m).__name__ for m in prog.moves], prog.moves[0].pose, prog.moves[0].speed
    (['LineTo', 'Dwell'], [0.1, 0.0], 0.1)
    """
    pattern = resolve_pattern(robot_or_pattern)
    idx = list(MOTION_PATTERNS[pattern][1])
    if rapid_speed is not None and not (math.isfinite(rapid_speed) and rapid_speed > 0.0):
        raise GcodeError(f"{name}: rapid_speed must be > 0, got {rapid_speed!r}")
    st = _State(pattern)
    if start is not None:
        arr = np.asarray(start, dtype=float).ravel()
        if arr.size != len(idx) or not np.all(np.isfinite(arr)):
            raise GcodeError(f"{name}: start must be {len(idx)} finite values {list(POSE_NAMES[pattern])}")
        st.pos = np.zeros(6)
        st.pos[idx] = arr
        st.start = st.pos.copy()
    moves: list[Move] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        where = f"{name}:{lineno}"
        words, comments = _tokenize(raw, where)
        for c in comments:
            m = _ETA.fullmatch(c)
            if m:
                st.eta = _eta_value(m.group(1), where, f"(ETA {m.group(1)})")
        if not words:
            continue
        if _line(st, words, where, moves, rapid_speed, arc_tolerance):
            break
    start_pose = (st.start if st.start is not None else np.zeros(6))[idx]
    return GcodeProgram(np.asarray(start_pose, dtype=float), tuple(moves), pattern, name, arc_tolerance)


class _State:
    def __init__(self, pattern: str) -> None:
        self.pattern = pattern
        self.units = 21
        self.plane = 17
        self.incremental = False
        self.motion: int | None = None
        self.feed: float | None = None  # m/s
        self.eta: float | None = None
        self.pos: np.ndarray | None = None  # full pose, None until known
        self.start: np.ndarray | None = None


def _tokenize(raw: str, where: str) -> tuple[list[tuple[str, str]], list[str]]:
    """Words ``(letter, number text)`` and comment texts of one line."""
    code, comments = [], []
    i, n = 0, len(raw)
    while i < n:
        ch = raw[i]
        if ch == "(":
            j = raw.find(")", i + 1)
            if j < 0:
                raise GcodeError(f"{where}: unclosed comment '('")
            body = raw[i + 1:j]
            if "(" in body:
                raise GcodeError(f"{where}: nested comment '(' inside '( ... )'")
            comments.append(body)
            i = j + 1
        elif ch == ")":
            raise GcodeError(f"{where}: ')' without '('")
        elif ch == ";":
            comments.append(raw[i + 1:])
            break
        else:
            code.append(ch)
            i += 1
    s = "".join(code).replace(" ", "").replace("\t", "").upper()
    if s.strip("%") == "" and s:
        return [], comments
    words: list[tuple[str, str]] = []
    pos = 0
    while pos < len(s):
        letter = s[pos]
        if not letter.isalpha():
            end = pos + 1
            while end < len(s) and not s[end].isalpha():
                end += 1
            raise GcodeError(f"{where}: malformed text {s[pos:end]!r} (expected a letter and a number)")
        end = pos + 1
        while end < len(s) and not s[end].isalpha():
            end += 1
        word, num = s[pos:end], s[pos + 1:end]
        if letter not in _LETTERS:
            raise GcodeError(f"{where}: unsupported word {word!r}")
        if not _NUMBER.fullmatch(num):
            raise GcodeError(f"{where}: malformed number in word {word!r}")
        words.append((letter, num))
        pos = end
    return words, comments


def _code(num: str) -> float | int:
    v = float(num)
    return int(v) if v == int(v) else v


def _eta_value(text: str, where: str, word: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise GcodeError(f"{where}: malformed number in {word!r}") from None
    if not (math.isfinite(v) and 0.0 <= v <= 1.0):
        raise GcodeError(f"{where}: eta in {word!r} must lie in [0, 1]")
    return v


def _line(st: _State, words, where, moves, rapid_speed, arc_tol) -> bool:
    """Apply one line's words; True at the end of the program."""
    gs, ms, vals = [], [], {}
    for letter, num in words:
        if letter == "N":
            continue
        if letter == "G":
            code = _code(num)
            if code not in _SUPPORTED_G:
                raise GcodeError(f"{where}: unsupported word 'G{num}'")
            gs.append(code)
        elif letter == "M":
            code = _code(num)
            if code not in _SUPPORTED_M:
                raise GcodeError(f"{where}: unsupported word 'M{num}'")
            ms.append(code)
        else:
            if letter in vals:
                twice = f"'{letter}{vals[letter][1]}', '{letter}{num}'"
                raise GcodeError(f"{where}: word {letter!r} given twice ({twice})")
            vals[letter] = (float(num), num)
    for group, label in (({0, 1, 2, 3, 4}, "motion/dwell"), ({17, 18, 19}, "plane"), ({20, 21}, "units"),
                         ({90, 91}, "distance mode")):  # fmt: skip
        found = [g for g in gs if g in group]
        if len(found) > 1:
            raise GcodeError(f"{where}: two {label} words on one line: {', '.join(f'G{g}' for g in found)}")
    if len(ms) > 1:
        raise GcodeError(f"{where}: two M words on one line: {', '.join(f'M{m}' for m in ms)}")
    for g in gs:
        if g in (20, 21):
            st.units = g
        elif g in _PLANES:
            st.plane = g
        elif g in (90, 91):
            st.incremental = g == 91
    scale = _UNIT[st.units]

    def word(letter: str) -> str:
        return f"{letter}{vals[letter][1]}"

    if "F" in vals:
        f = vals["F"][0]
        if not f > 0.0:
            raise GcodeError(f"{where}: feed {word('F')!r} must be > 0")
        st.feed = f * scale / 60.0
    dwell = 4 in gs
    m100 = 100 in ms
    if "P" in vals and not (dwell or m100):
        raise GcodeError(f"{where}: word {word('P')!r} without G4 or M100")
    if "S" in vals and not dwell:
        raise GcodeError(f"{where}: unsupported word {word('S')!r} (S only as the G4 dwell time)")
    if m100:
        if "P" not in vals:
            raise GcodeError(f"{where}: 'M100' needs the eta as P (e.g. 'M100 P0.8')")
        st.eta = _eta_value(vals["P"][1], where, word("P"))
    if dwell:
        others = [w for w in vals if w in _AXES or w in "IJKR"]
        if others:
            raise GcodeError(f"{where}: word {word(others[0])!r} on a G4 dwell line")
        if ("P" in vals) == ("S" in vals):
            raise GcodeError(f"{where}: 'G4' needs exactly one of P (ms) and S (s)")
        d = vals["P"][0] * 1e-3 if "P" in vals else vals["S"][0]
        if d < 0.0:
            raise GcodeError(f"{where}: negative dwell {word('P' if 'P' in vals else 'S')!r}")
        moves.append(Dwell(d, where))
    motion = [g for g in gs if g in (0, 1, 2, 3)]
    if motion:
        st.motion = motion[0]
    axes = [a for a in vals if a in _AXES]
    centre_words = [a for a in vals if a in "IJKR"]
    if not axes:
        if centre_words:
            raise GcodeError(f"{where}: word {word(centre_words[0])!r} without an arc end point")
        return bool(set(ms) & {2, 30})
    if st.motion is None:
        raise GcodeError(f"{where}: word {word(axes[0])!r} without a motion mode (G0, G1, G2 or G3)")
    if st.motion in (0, 1) and centre_words:
        raise GcodeError(f"{where}: word {word(centre_words[0])!r} on a G{st.motion} line (arcs only)")
    base = st.pos if st.pos is not None else np.zeros(6)
    target = base.copy()
    for a in axes:
        v = vals[a][0] * (scale if _AXES[a] < 3 else math.pi / 180.0)
        target[_AXES[a]] = base[_AXES[a]] + v if st.incremental else v
    _check_axes(st.pattern, target, axes, vals, where)
    if st.pos is None:  # the first block sets the start pose
        st.pos = target
        st.start = target.copy()
        return bool(set(ms) & {2, 30})
    idx = list(MOTION_PATTERNS[st.pattern][1])
    if st.motion == 0:
        moves.append(LineTo(target[idx].tolist(), rapid_speed, None, st.eta, where))
    else:
        if st.feed is None:
            raise GcodeError(f"{where}: 'G{st.motion}' without a feed rate F")
        if st.motion == 1:
            moves.append(LineTo(target[idx].tolist(), st.feed, None, st.eta, where))
        else:
            moves.append(_arc(st, base, target, vals, word, scale, arc_tol, where))
    st.pos = target
    return bool(set(ms) & {2, 30})


def _check_axes(pattern: str, target: np.ndarray, axes, vals, where: str) -> None:
    keep = set(MOTION_PATTERNS[pattern][1])
    if pattern == "1R2T":
        keep = {0, 1, 5}
    for a in axes:
        i = _AXES[a]
        if i not in keep and target[i] != 0.0:
            raise GcodeError(
                f"{where}: word '{a}{vals[a][1]}' moves an axis a {pattern} robot does not have "
                f"(poses {list(POSE_NAMES[pattern])})"
            )


def _arc(st: _State, base, target, vals, word, scale, tol, where) -> ArcTo:
    normal_axis, letters = _PLANES[st.plane]
    if st.pattern in ("1R2T", "2T") and st.plane != 17:
        raise GcodeError(f"{where}: 'G{st.plane}' arc on a planar robot (only G17)")
    n = np.zeros(3)
    n[normal_axis] = 1.0 if st.motion == 3 else -1.0
    offs = [a for a in vals if a in "IJK"]
    for a in offs:
        if a not in letters:
            use = " ".join(letters)
            raise GcodeError(f"{where}: word {word(a)!r} not allowed in the G{st.plane} plane (use {use})")
    pa, pb = base[:3], target[:3]
    if "R" in vals:
        if offs:
            raise GcodeError(f"{where}: word {word('R')!r} together with {word(offs[0])!r} (use R or I J K)")
        r = vals["R"][0] * scale
        if np.linalg.norm(np.delete(pb - pa, normal_axis)) <= tol:
            raise GcodeError(f"{where}: word {word('R')!r}: a full circle needs I J K, not R")
        try:
            centre = arc_centre(pa, pb, r, n, tolerance=tol)
        except MotionError as exc:
            raise GcodeError(f"{where}: word {word('R')!r}: {str(exc).removeprefix('arc: ')}") from None
    else:
        if not offs:
            use = " ".join(letters)
            raise GcodeError(f"{where}: 'G{st.motion}' arc needs a centre ({use}) or a radius R")
        centre = pa.copy()
        for a in offs:
            centre[_OFFSET_AXIS[a]] += vals[a][0] * scale
    inplane = [i for i in range(3) if i != normal_axis]
    ra = float(np.linalg.norm((pa - centre)[inplane]))
    rb = float(np.linalg.norm((pb - centre)[inplane]))
    if ra == 0.0:
        raise GcodeError(f"{where}: arc centre equals the start point (radius 0)")
    if abs(ra - rb) > tol:
        raise GcodeError(
            f"{where}: arc start radius {ra / scale:.6g} and end radius {rb / scale:.6g} "
            f"({'inch' if st.units == 20 else 'mm'}) differ by more than {tol / scale:.3g}"
        )
    idx = list(MOTION_PATTERNS[st.pattern][1])
    return ArcTo(target[idx].tolist(), centre.tolist(), n.tolist(), 0, st.feed, None, st.eta, where)
