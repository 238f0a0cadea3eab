"""Reading and writing robot files; bundled robots; :func:`load_robot`.

Readers by suffix: ``.toml`` and ``.json`` (the cablerobot format),
``.wcrfx`` (WireX XML, :mod:`cablerobot.model.wirex`) and CASPR's model XML
(a ``*_cables.xml`` file or a model folder holding one,
:mod:`cablerobot.model.caspr`). A name without a path separator or suffix
loads a bundled robot (:func:`bundled_robots`).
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


def _is_caspr(path: Path) -> bool:
    """A CASPR model: a ``*_cables.xml`` file, or a folder that holds one."""
    if path.is_dir():
        return any(path.glob("*_cables.xml"))
    return path.name.lower().endswith("_cables.xml")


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
        Unknown suffix, unreadable or malformed file, invalid content, or an
        option that does not apply to the file type.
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
    try:
        text = raw.decode("utf-8")
        data = tomllib.loads(text) if suffix == ".toml" else json.loads(text)
    except (UnicodeDecodeError, tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise ModelError(f"{path}: not valid {suffix[1:].upper()}: {exc}") from None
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
        path.write_text(tomli_w.dumps(data), "utf-8")
    elif suffix == ".json":
        path.write_text(json.dumps(data, indent=1) + "\n", "utf-8")
    else:
        raise ValueError(f"{path}: can write .toml or .json, not {suffix!r}")
    return path
