"""Reading and writing robot files; bundled robots; :func:`load_robot`.

Readers by suffix: ``.toml`` and ``.json`` (the cablerobot format),
``.wcrfx`` (WireX XML, :mod:`cablerobot.model.wirex`) and CASPR's model XML
(a ``*_cables.xml`` file or a model folder holding one,
:mod:`cablerobot.model.caspr`). A name without a path separator or suffix
loads a bundled robot (:func:`bundled_robots`).

Every file is measured before it is read: one larger than the limit of
:mod:`cablerobot.model.limits` (64 MB; environment variable
``CABLEROBOT_MAX_INPUT_MB``) is refused. A JSON object with a key given twice
is refused (TOML refuses that itself).
"""

from __future__ import annotations

import json
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w

from cablerobot.atomic import atomic_write_text
from cablerobot.errors import ModelError
from cablerobot.model.limits import check_file_size, shorten
from cablerobot.model.robot import Robot
from cablerobot.model.schema import robot_from_dict, robot_to_dict

__all__ = ["bundled_robots", "load_robot", "read_robot_file", "save_robot"]

_BUNDLED = {"copacabana": "copacabana.toml", "planar4": "planar4.toml", "pointmass4": "pointmass4.toml"}


def bundled_robots() -> list[str]:
    """Names of the robots that ship with cablerobot."""
    return sorted(_BUNDLED)


def _is_caspr(path: Path) -> bool:
    """A CASPR model: a ``*_cables.xml`` file, or a folder that holds one."""
    if path.is_dir():
        return any(path.glob("*_cables.xml"))
    return path.name.lower().endswith("_cables.xml")


class _DuplicateKey(ValueError):
    """A JSON object gives ``key`` twice."""

    def __init__(self, key: str) -> None:
        super().__init__(key)
        self.key = key


def _unique_pairs(pairs: list[tuple[str, object]]) -> dict[str, object]:
    """``object_pairs_hook`` for :func:`json.loads` that refuses a key given twice in one object."""
    out = dict(pairs)
    if len(out) != len(pairs):
        seen: set[str] = set()
        for key, _ in pairs:
            if key in seen:
                raise _DuplicateKey(key)
            seen.add(key)
    return out


def _duplicate_key_position(text: str, key: str) -> tuple[int, int] | None:
    """Line and column (1-based) of the JSON object that gives ``key`` twice (the pure-Python
    decoder, which knows where each object starts; used only after the fast one found a duplicate)."""
    from json.scanner import py_make_scanner

    found: list[int] = []

    def parse_object(s_and_end: tuple[str, int], *args: Any) -> tuple[dict[str, object], int]:
        start = s_and_end[1] - 1

        def hook(pairs: list[tuple[str, object]]) -> dict[str, object]:
            if not found and sum(1 for k, _ in pairs if k == key) > 1:
                found.append(start)
            return dict(pairs)

        strict, scan_once, object_hook, _, *memo = args
        return json.decoder.JSONObject(s_and_end, strict, scan_once, object_hook, hook, *memo)

    dec = json.JSONDecoder()
    dec.parse_object = parse_object  # type: ignore[assignment]
    dec.scan_once = py_make_scanner(dec)  # type: ignore[attr-defined]
    try:
        dec.decode(text)
    except (ValueError, RecursionError):
        return None
    if not found:
        return None
    pos = found[0]
    line = text.count("\n", 0, pos) + 1
    return line, pos - (text.rfind("\n", 0, pos) + 1) + 1


def _parse(path: Path, suffix: str, raw: bytes) -> object:
    """The parsed TOML or JSON content of ``raw`` (read from ``path``)."""
    try:
        text = raw.decode("utf-8")
        if suffix == ".toml":
            return tomllib.loads(text)
        return json.loads(text, object_pairs_hook=_unique_pairs)
    except _DuplicateKey as exc:
        at = _duplicate_key_position(text, exc.key)
        where = f" in the object at line {at[0]}, column {at[1]}" if at else ""
        raise ModelError(
            f"{path}: duplicate JSON key {shorten(exc.key)}{where}: each key may appear once per object "
            "(JSON readers would silently keep the last value)"
        ) from None
    except RecursionError:
        raise ModelError(f"{path}: not valid {suffix[1:].upper()}: nested too deeply") from None
    except (UnicodeDecodeError, tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise ModelError(f"{path}: not valid {suffix[1:].upper()}: {exc}") from None


def read_robot_file(
    path: str | Path, *, motion_pattern: str | None = None, cable_set: str | None = None
) -> Robot:
    """Read a robot file, picking the reader by suffix (``.toml``, ``.json``, ``.wcrfx``, CASPR XML).

    Parameters
    ----------
    path : str or Path
        The file; for CASPR, a ``*_cables.xml`` file or the model folder holding it.
    motion_pattern : {"3R3T", "1R2T", "2T", "3T"}, optional
        Overrides the motion pattern a WireX or CASPR file states (e.g. a planar
        robot labelled ``3R3T``); refused for the cablerobot format, whose vectors
        follow its own ``motion_pattern``.
    cable_set : str, optional
        CASPR only: the ``cable_set`` id to use (default: the file's default set).

    Raises
    ------
    ModelError
        Unknown suffix, a file over the size limit (64 MB, environment variable
        ``CABLEROBOT_MAX_INPUT_MB``; checked before reading), unreadable or
        malformed file (a JSON key given twice in one object included), invalid
        content, or an option that does not apply to the file type.
    """
    path = Path(path)
    if _is_caspr(path):
        from cablerobot.model.caspr import robot_from_caspr

        return robot_from_caspr(path, cable_set=cable_set, motion_pattern=motion_pattern)
    if cable_set is not None:
        raise ModelError(f"{path}: cable_set applies to CASPR models (*_cables.xml) only")
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".json", ".wcrfx", ".xml"):
        raise ModelError(
            f"{path}: unknown robot file type {suffix!r}; expected .toml, .json, .wcrfx, a CASPR "
            "*_cables.xml file or a CASPR model folder"
        )
    check_file_size(path, "robot")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ModelError(f"{path}: cannot read file: {exc.strerror or exc}") from None
    if suffix in (".wcrfx", ".xml"):
        from cablerobot.model.wirex import robot_from_wirex_bytes

        return robot_from_wirex_bytes(raw, str(path), motion_pattern=motion_pattern)
    if motion_pattern is not None:
        raise ModelError(
            f"{path}: motion_pattern overrides apply to WireX and CASPR files; edit the file's "
            "motion_pattern field instead"
        )
    data = _parse(path, suffix, raw)
    if not isinstance(data, dict):
        raise ModelError(f"{path}: (top level): expected a table/object, got {type(data).__name__}")
    return robot_from_dict(data, str(path), base_dir=path.parent)


def load_robot(
    name_or_path: str | Path, *, motion_pattern: str | None = None, cable_set: str | None = None
) -> Robot:
    """Load a bundled robot by name or a robot file by path.

    Parameters
    ----------
    name_or_path : str or Path
        ``"copacabana"``, ``"planar4"``, ``"pointmass4"``, or a path to a
        ``.toml``, ``.json`` or ``.wcrfx`` file, a CASPR ``*_cables.xml`` file or
        a CASPR model folder.
    motion_pattern, cable_set : str, optional
        See :func:`read_robot_file`.

    Returns
    -------
    Robot

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> robot.m, robot.n, robot.redundancy
    (8, 6, 2)
    """
    s = str(name_or_path)
    if s in _BUNDLED:
        if motion_pattern is not None or cable_set is not None:
            raise ModelError(f"<bundled {s}>: motion_pattern and cable_set apply to WireX and CASPR files")
        text = resources.files("cablerobot.data").joinpath(_BUNDLED[s]).read_text("utf-8")
        robot = robot_from_dict(tomllib.loads(text), f"<bundled {s}>")
        return robot
    p = Path(s)
    if not p.suffix and not p.exists():
        raise ModelError(
            f"unknown robot {s!r}: not a bundled robot ({', '.join(bundled_robots())}) nor a file"
        )
    return read_robot_file(p, motion_pattern=motion_pattern, cable_set=cable_set)


def save_robot(robot: Robot, path: str | Path, *, overwrite: bool = False) -> Path:
    """Write ``robot`` as TOML or JSON (by suffix); every field written out.

    Obstacles and a platform mesh are written too; a mesh read from a file is
    written by its path, relative to ``path``'s folder (see
    :func:`cablerobot.model.schema.robot_to_dict`).

    Raises
    ------
    FileExistsError
        If ``path`` exists and ``overwrite`` is false.
    """
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; pass overwrite=True to replace it")
    data = robot_to_dict(robot, base_dir=path.parent)  # mesh paths relative to the file's folder
    suffix = path.suffix.lower()
    if suffix == ".toml":
        atomic_write_text(path, tomli_w.dumps(data))
    elif suffix == ".json":
        atomic_write_text(path, json.dumps(data, indent=1) + "\n")
    else:
        raise ValueError(f"{path}: can write .toml or .json, not {suffix!r}")
    return path
