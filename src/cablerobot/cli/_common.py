"""Helpers shared by the CLI subcommands (output folders, robots, progress)."""

from __future__ import annotations

import argparse
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:
    from cablerobot.model.robot import Robot

__all__ = [
    "add_out_arguments",
    "add_robot_argument",
    "load_cli_robot",
    "parse_pose",
    "prepare_out_dir",
    "progress",
]

T = TypeVar("T")


def add_robot_argument(parser: argparse.ArgumentParser, *, optional: bool = True) -> None:
    """Positional ROBOT: a bundled name or a robot file (default ``copacabana``)."""
    if optional:
        parser.add_argument("robot", nargs="?", default="copacabana",
                            help="bundled robot name or robot file (.toml, .json, .wcrfx); "
                            "default: copacabana")
    else:
        parser.add_argument("robot", help="bundled robot name or robot file (.toml, .json, .wcrfx)")


def load_cli_robot(name_or_path: str) -> Robot:
    """:func:`cablerobot.load_robot` for the CLI: warnings (e.g. WireX defaults) become
    one line each on stderr, ``cablerobot: warning: ...``, instead of Python's warning format."""
    import sys
    import warnings

    from cablerobot.model.io import load_robot

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = load_robot(name_or_path)
    for w in caught:
        print(f"cablerobot: warning: {' '.join(str(w.message).split())}", file=sys.stderr)
    return robot


def add_out_arguments(parser: argparse.ArgumentParser, default: str) -> None:
    """``--out DIR`` and ``--force``."""
    parser.add_argument("--out", default=default, help=f"output folder (default: {default})")
    parser.add_argument("--force", action="store_true", help="write into a non-empty output folder")


def prepare_out_dir(path: str | Path, force: bool) -> Path:
    """Create the output folder; refuse a non-empty one unless ``force``.

    Raises
    ------
    FileExistsError
        If the folder holds files and ``force`` is false, or the path is a file.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise FileExistsError(f"--out {p} is a file, expected a folder")
    if p.is_dir() and any(p.iterdir()) and not force:
        raise FileExistsError(
            f"--out {p} is not empty; pass --force to write into it (files may be replaced)"
        )
    p.mkdir(parents=True, exist_ok=True)
    return p


def parse_pose(values: list[float], degrees: bool, robot: Robot) -> list[float]:
    """A pose for ``robot`` from the command line, angles converted from degrees if asked.

    Which entries are angles follows the robot's motion pattern: ``3R3T`` poses
    ``[x, y, z, alpha, beta, gamma]`` (entries 3-5), ``1R2T`` poses ``[x, y, phi]``
    (entry 2), ``3T`` poses ``[x, y, z]`` (none).

    Parameters
    ----------
    values : list of float
        Numbers given to ``--pose``.
    degrees : bool
        Angles were given in degrees.
    robot : Robot

    Raises
    ------
    ValueError
        If the number of values does not match the robot's pose size.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> parse_pose([1, 2, 90], True, load_robot("planar4"))[2]
    1.5707963267948966
    >>> parse_pose([1, 2, 90], True, load_robot("pointmass4"))
    [1.0, 2.0, 90.0]
    """
    import math

    size = robot.pose_size
    if len(values) != size:
        raise ValueError(
            f"--pose expects {size} numbers for robot {robot.name!r} ({robot.motion_pattern}), "
            f"got {len(values)}"
        )
    out = [float(v) for v in values]
    if degrees:
        for k, full_index in enumerate(robot.pose_indices):
            if full_index >= 3:  # alpha, beta, gamma of the full pose
                out[k] = math.radians(out[k])
    return out


def progress(
    items: Iterable[T], total: int | None = None, desc: str = "", enabled: bool = True
) -> Iterator[T]:
    """Wrap ``items`` in a tqdm progress bar on stderr when tqdm is installed and ``enabled``."""
    if enabled:
        try:
            from tqdm import tqdm
        except ImportError:  # progress extra not installed: run quietly
            pass
        else:
            yield from tqdm(items, total=total, desc=desc, leave=False, mininterval=0.5)
            return
    yield from items
