"""Helpers shared by the CLI subcommands (output folders, robots, progress)."""

from __future__ import annotations

import argparse
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TypeVar

__all__ = ["add_robot_argument", "add_out_arguments", "prepare_out_dir", "progress", "parse_pose"]

T = TypeVar("T")


def add_robot_argument(parser: argparse.ArgumentParser, *, optional: bool = True) -> None:
    """Positional ROBOT: a bundled name or a robot file (default ``copacabana``)."""
    if optional:
        parser.add_argument("robot", nargs="?", default="copacabana",
                            help="bundled robot name or robot file (.toml, .json, .wcrfx); default: copacabana")
    else:
        parser.add_argument("robot", help="bundled robot name or robot file (.toml, .json, .wcrfx)")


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
        raise FileExistsError(f"--out {p} is not empty; pass --force to write into it (files may be replaced)")
    p.mkdir(parents=True, exist_ok=True)
    return p


def parse_pose(values: list[float], degrees: bool, size: int) -> list[float]:
    """A pose from the command line (angles converted from degrees if asked)."""
    import math

    if len(values) != size:
        raise ValueError(f"--pose expects {size} numbers for this robot, got {len(values)}")
    out = list(values)
    angle_idx = {6: (3, 4, 5), 3: (2,)}.get(size, ())
    if degrees:
        for i in angle_idx:
            out[i] = math.radians(out[i])
    return out


def progress(items: Iterable[T], total: int | None = None, desc: str = "", enabled: bool = True) -> Iterator[T]:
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
