"""A command's output folder is complete or visibly incomplete.

A command that writes into ``--out`` first puts the marker :data:`INCOMPLETE_MARKER` there (a small JSON file
naming the command and when it started), then writes its files (each atomically, :mod:`cablerobot.atomic`)
and removes the marker as its very last step. A folder holding the marker was written by a command that did
not finish (interrupted, killed, out of disk space): readers refuse it (:func:`require_complete`), and a rerun
of the command may write into it without ``--force``.

Lowest layer: imports only :mod:`cablerobot.atomic`.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from cablerobot.atomic import fsync_dir, remove_stale_temporaries

__all__ = [
    "INCOMPLETE_MARKER",
    "IncompleteFolderError",
    "incomplete_command",
    "incomplete_reason",
    "mark_complete",
    "mark_incomplete",
    "require_complete",
]

#: the marker of a folder whose command has not finished
INCOMPLETE_MARKER = ".cablerobot-incomplete"


class IncompleteFolderError(OSError):
    """A folder (or a file in it) was left by a command that did not finish."""


def mark_incomplete(folder: str | Path, command: str) -> Path:
    """Put the incomplete marker into ``folder`` (before the first file is written); returns the marker.

    Also removes temporary files an earlier interrupted write left there.
    """
    p = Path(folder)
    remove_stale_temporaries(p)
    info = {"command": command, "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "pid": os.getpid()}
    marker = p / INCOMPLETE_MARKER
    # written in place, not renamed: the marker's presence is what counts, and it must be there before the
    # first output file (a half-written marker still marks the folder incomplete)
    if marker.is_symlink():
        marker.unlink()
    fd = os.open(marker, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_NOFOLLOW", 0), 0o644)
    try:
        os.write(fd, (json.dumps(info) + "\n").encode())
        os.fsync(fd)
    finally:
        os.close(fd)
    fsync_dir(p)
    return marker


def mark_complete(folder: str | Path) -> None:
    """Remove the incomplete marker (the command's last step), flushed to disk."""
    p = Path(folder)
    marker = p / INCOMPLETE_MARKER
    if marker.is_symlink() or marker.exists():
        marker.unlink()
        fsync_dir(p)


def _marker_info(folder: str | Path) -> dict | None:
    """The marker's content (``{}`` if unreadable), or None without a marker."""
    marker = Path(folder) / INCOMPLETE_MARKER
    if not (marker.is_symlink() or marker.exists()):
        return None
    try:
        if marker.is_file() and not marker.is_symlink() and marker.stat().st_size < 4096:
            info = json.loads(marker.read_text(encoding="utf-8"))
            return info if isinstance(info, dict) else {}
    except (OSError, ValueError):
        pass
    return {}


def incomplete_command(folder: str | Path) -> str | None:
    """The command that left ``folder`` incomplete (``""`` if the marker does not say); None if complete."""
    info = _marker_info(folder)
    return None if info is None else str(info.get("command", ""))


def incomplete_reason(folder: str | Path) -> str | None:
    """Why ``folder`` is incomplete (``"cablerobot handling started ... did not finish"``), or None."""
    info = _marker_info(folder)
    if info is None:
        return None
    command = f"cablerobot {info['command']}" if info.get("command") else "a command"
    started = f" started {info['started']}" if info.get("started") else ""
    return f"{command}{started} did not finish writing it"


def require_complete(path: str | Path, what: str = "") -> None:
    """Refuse a folder (or a file in a folder) that holds the incomplete marker.

    Parameters
    ----------
    path : str or Path
        A folder, or a file whose folder is checked.
    what : str
        How to call it in the message (default: the path).

    Raises
    ------
    IncompleteFolderError
        One line: the folder, which command did not finish, and to rerun it.
    """
    p = Path(path)
    folder = p if p.is_dir() else p.parent
    why = incomplete_reason(folder)
    if why is not None:
        label = what or str(p)
        raise IncompleteFolderError(
            f"{label}: the folder {folder} is incomplete ({why}); rerun that command with the same --out "
            "to complete it"
        )
