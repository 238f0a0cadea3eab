"""Limits on what a robot file may hold: file sizes, name lengths and the characters of names.

Every input file is measured (``os.stat``) before it is read: a robot file (TOML, JSON, WireX,
CASPR XML) above :data:`ROBOT_FILE_LIMIT_MB` and a mesh file above :data:`MESH_FILE_LIMIT_MB`
are refused with one line naming the file, its size, the limit and the environment variable
that raises it (:data:`ROBOT_LIMIT_ENV`, :data:`MESH_LIMIT_ENV`). Names (robot, cables,
obstacles) longer than :data:`MAX_NAME_LENGTH` characters, a description longer than
:data:`MAX_DESCRIPTION_LENGTH`, and text holding a control character (C0, DEL, C1) or a bidi
override / isolate (U+202A..U+202E, U+2066..U+2069) are refused: they would reach the terminal
raw in ``cablerobot info`` and ``cablerobot kinematics``. See ``docs/robot-format.md``, "Limits".
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

from cablerobot.errors import ModelError

__all__ = [
    "MAX_DESCRIPTION_LENGTH",
    "MAX_NAME_LENGTH",
    "MESH_FILE_LIMIT_MB",
    "MESH_LIMIT_ENV",
    "ROBOT_FILE_LIMIT_MB",
    "ROBOT_LIMIT_ENV",
    "check_file_size",
    "file_size_limit_mb",
    "shorten",
    "text_problem",
]

#: longest robot, cable or obstacle name accepted (characters)
MAX_NAME_LENGTH = 200
#: longest robot description accepted (characters)
MAX_DESCRIPTION_LENGTH = 10_000
#: largest robot file (TOML, JSON, WireX ``.wcrfx``, each CASPR XML file) read by default, MB (10^6 bytes)
ROBOT_FILE_LIMIT_MB = 64.0
#: largest mesh file (obstacle or platform mesh) read by default, MB (10^6 bytes)
MESH_FILE_LIMIT_MB = 50.0
#: environment variable that replaces :data:`ROBOT_FILE_LIMIT_MB` (a number of MB)
ROBOT_LIMIT_ENV = "CABLEROBOT_MAX_INPUT_MB"
#: environment variable that replaces :data:`MESH_FILE_LIMIT_MB` (a number of MB)
MESH_LIMIT_ENV = "CABLEROBOT_MAX_MESH_MB"

_KINDS = {"robot": (ROBOT_LIMIT_ENV, ROBOT_FILE_LIMIT_MB), "mesh": (MESH_LIMIT_ENV, MESH_FILE_LIMIT_MB)}

#: characters refused in names: C0 controls, DEL, C1 controls, bidi embeddings/overrides and isolates
_BAD_CHARS = re.compile("[\x00-\x1f\x7f-\x9f\u202a-\u202e\u2066-\u2069]")
#: the same, but tab and newline allowed (descriptions may span lines)
_BAD_CHARS_TEXT = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u202a-\u202e\u2066-\u2069]")


def shorten(text: str, keep: int = 40, *, count: bool = True) -> str:
    """``repr`` of at most the first ``keep`` characters of ``text`` (escaped; fewer when the escapes
    would make it longer than ``2 keep`` characters), with ``...`` and the length if cut.

    Examples
    --------
    >>> shorten("cable")
    "'cable'"
    >>> shorten("x" * 1000, 5)
    "'xxxxx'... (1000 characters)"
    >>> shorten("x" * 1000, 5, count=False)
    "'xxxxx'..."
    """
    k = min(len(text), keep)
    while k > 0 and len(repr(text[:k])) > 2 * keep + 2:
        k -= 1
    shown = repr(text[:k])
    if k == len(text):
        return shown
    return f"{shown}... ({len(text)} characters)" if count else f"{shown}..."


def text_problem(value: str, *, description: bool = False) -> str | None:
    """What is wrong with a name (or, with ``description``, a description), or None.

    Parameters
    ----------
    value : str
    description : bool
        Allow tab and newline and up to :data:`MAX_DESCRIPTION_LENGTH` characters (else
        :data:`MAX_NAME_LENGTH`, no control character at all).

    Returns
    -------
    str or None
        A one-line message that shows at most the first 40 characters, escaped.

    Examples
    --------
    >>> text_problem("cable 1") is None
    True
    >>> print(text_problem("ab" + chr(27)))
    contains the control character '\\x1b' (U+001B) at position 2 of 'ab\\x1b': names must be printable text
    """
    limit = MAX_DESCRIPTION_LENGTH if description else MAX_NAME_LENGTH
    what = "descriptions" if description else "names"
    if len(value) > limit:
        return f"{len(value)} characters, over the limit of {limit} for {what}: {shorten(value, count=False)}"
    bad = (_BAD_CHARS_TEXT if description else _BAD_CHARS).search(value)
    if bad is not None:
        ch, k = bad.group(), bad.start()
        kind = "bidi control character" if ch >= "\u202a" else "control character"
        return (f"contains the {kind} {ch!r} (U+{ord(ch):04X}) at position {k} of {shorten(value, 24)}: "
                f"{what} must be printable text")
    return None


def file_size_limit_mb(kind: str) -> float:
    """The size limit (MB) for input files of ``kind`` (``"robot"`` or ``"mesh"``).

    The environment variable (:data:`ROBOT_LIMIT_ENV` or :data:`MESH_LIMIT_ENV`) replaces the default
    when set.

    Raises
    ------
    ModelError
        The variable is set to something other than a positive number.
    """
    env, default = _KINDS[kind]
    raw = os.environ.get(env)
    if raw is None or not raw.strip():
        return default
    try:
        val = float(raw)
    except ValueError:
        val = float("nan")
    if not val > 0.0:
        raise ModelError(f"{env} = {shorten(raw)}: expected a positive number of MB (10^6 bytes)")
    return val


def check_file_size(path: str | Path, kind: str, where: str = "") -> None:
    """Refuse a file larger than its limit, from ``os.stat`` (before anything reads it).

    Parameters
    ----------
    path : str or Path
    kind : {"robot", "mesh"}
    where : str
        Prefix for the message (``"robot.toml: obstacles[2].mesh"``).

    Raises
    ------
    ModelError
        One line: the file, its size, the limit and the variable that raises it; or the file is
        not a regular file (a device or FIFO, which could be read forever). A file that cannot be
        stat'ed is left to the reader (which names the problem).
    """
    try:
        st = os.stat(path)
    except OSError:
        return
    pre = f"{where}: " if where else ""
    if not stat.S_ISREG(st.st_mode):  # a FIFO or device (/dev/zero) has no size and may never end
        raise ModelError(f"{pre}{path}: not a regular file (a folder, device, FIFO or socket)")
    size = st.st_size
    limit = file_size_limit_mb(kind)
    if size > limit * 1e6:
        env = _KINDS[kind][0]
        what = "a robot file" if kind == "robot" else "a mesh file"
        raise ModelError(
            f"{pre}{path}: file of {size / 1e6:.1f} MB is over the {limit:g} MB limit for {what}; "
            f"set {env} to a larger number of MB to read it"
        )
