"""Small helpers shared by the file validators (robot files, scenario files)."""

from __future__ import annotations

from typing import Any

__all__ = ["format_location"]


def format_location(loc: tuple[Any, ...]) -> str:
    """A pydantic error location as a field path.

    Examples
    --------
    >>> format_location(("cables", 3, "frame_anchor"))
    'cables[3].frame_anchor'
    >>> format_location(())
    '(top level)'
    """
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"
