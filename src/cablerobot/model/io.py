"""Reading and writing robot files; bundled robots; :func:`load_robot`.

Readers by suffix: ``.toml`` and ``.json`` (the cablerobot format) and
``.wcrfx`` (WireX XML, :mod:`cablerobot.model.wirex`). A name without a path
separator or suffix loads a bundled robot (:func:`bundled_robots`).
"""

from __future__ import annotations

import json
import tomllib
from importlib import resources
from pathlib import Path

import tomli_w

from cablerobot.errors import ModelError
from cablerobot.model.robot import Robot
from cablerobot.model.schema import robot_from_dict, robot_to_dict

__all__ = ["bundled_robots", "load_robot", "read_robot_file", "save_robot"]

_BUNDLED = {"copacabana": "copacabana.toml", "planar4": "planar4.toml", "pointmass4": "pointmass4.toml"}


def bundled_robots() -> list[str]:
    """Names of the robots that ship with cablerobot."""
    return sorted(_BUNDLED)


def read_robot_file(path: str | Path) -> Robot:
    """Read a robot file, picking the reader by suffix (``.toml``, ``.json``, ``.wcrfx``).

    Raises
    ------
    ModelError
        Unknown suffix, unreadable or malformed file, or invalid content.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".json", ".wcrfx", ".xml"):
        raise ModelError(f"{path}: unknown robot file type {suffix!r}; expected .toml, .json or .wcrfx")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ModelError(f"{path}: cannot read file: {exc.strerror or exc}") from None
    if suffix in (".wcrfx", ".xml"):
        from cablerobot.model.wirex import robot_from_wirex_bytes

        return robot_from_wirex_bytes(raw, str(path))
    try:
        text = raw.decode("utf-8")
        data = tomllib.loads(text) if suffix == ".toml" else json.loads(text)
    except (UnicodeDecodeError, tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise ModelError(f"{path}: not valid {suffix[1:].upper()}: {exc}") from None
    if not isinstance(data, dict):
        raise ModelError(f"{path}: (top level): expected a table/object, got {type(data).__name__}")
    return robot_from_dict(data, str(path))


def load_robot(name_or_path: str | Path) -> Robot:
    """Load a bundled robot by name or a robot file by path.

    Parameters
    ----------
    name_or_path : str or Path
        ``"copacabana"``, ``"planar4"``, ``"pointmass4"``, or a path to a
        ``.toml``, ``.json`` or ``.wcrfx`` file.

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
        text = resources.files("cablerobot.data").joinpath(_BUNDLED[s]).read_text("utf-8")
        robot = robot_from_dict(tomllib.loads(text), f"<bundled {s}>")
        return robot
    p = Path(s)
    if not p.suffix and not p.exists():
        raise ModelError(
            f"unknown robot {s!r}: not a bundled robot ({', '.join(bundled_robots())}) nor a file"
        )
    return read_robot_file(p)


def save_robot(robot: Robot, path: str | Path, *, overwrite: bool = False) -> Path:
    """Write ``robot`` as TOML or JSON (by suffix); every field written out.

    Raises
    ------
    FileExistsError
        If ``path`` exists and ``overwrite`` is false.
    """
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; pass overwrite=True to replace it")
    data = robot_to_dict(robot)
    suffix = path.suffix.lower()
    if suffix == ".toml":
        path.write_text(tomli_w.dumps(data), "utf-8")
    elif suffix == ".json":
        path.write_text(json.dumps(data, indent=1) + "\n", "utf-8")
    else:
        raise ValueError(f"{path}: can write .toml or .json, not {suffix!r}")
    return path
