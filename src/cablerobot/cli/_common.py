"""Helpers shared by the CLI subcommands (output folders, robots, poses, progress)."""

from __future__ import annotations

import argparse
import math
import os
import shutil
import tempfile
import warnings
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from cablerobot.output_folder import incomplete_command, incomplete_reason, mark_incomplete

if TYPE_CHECKING:
    from cablerobot.model.robot import Robot

__all__ = [
    "DEFAULT_ROBOT",
    "ROBOT_HELP",
    "add_out_arguments",
    "add_robot_argument",
    "check_out_dir",
    "check_resume_dir",
    "discard_failed_output",
    "load_cli_robot",
    "missing_dirs",
    "parse_pose",
    "prepare_out_dir",
    "progress",
    "remove_empty_dirs",
    "robot_for_scenario",
    "run_design_checks",
    "set_current_command",
]

T = TypeVar("T")

#: the robot a command uses when neither ROBOT nor a scenario names one
DEFAULT_ROBOT = "copacabana"

ROBOT_HELP = (
    "bundled robot name (copacabana, planar4, pointmass4) or robot file: cablerobot .toml or .json, "
    "WireX .wcrfx, CASPR *_cables.xml or a CASPR model folder"
)

#: motion patterns --motion-pattern offers (spatial, planar, planar point mass, point mass)
MOTION_PATTERN_CHOICES = ("3R3T", "1R2T", "2T", "3T")

def add_robot_argument(
    parser: argparse.ArgumentParser, *, optional: bool = True, scenario: bool = False
) -> None:
    """Positional ROBOT plus ``--motion-pattern`` and ``--cable-set``.

    With ``optional`` the positional may be left out: ``args.robot`` is then
    ``None`` and :func:`load_cli_robot` (or, with ``scenario``,
    :func:`robot_for_scenario`) picks the default, ``copacabana``.
    """
    if optional:
        default = f"the scenario file's robot, else {DEFAULT_ROBOT}" if scenario else DEFAULT_ROBOT
        parser.add_argument("robot", nargs="?", default=None, metavar="ROBOT",
                            help=f"{ROBOT_HELP}; default: {default}")
    else:
        parser.add_argument("robot", metavar="ROBOT", help=ROBOT_HELP)
    parser.add_argument("--motion-pattern", choices=MOTION_PATTERN_CHOICES, default=None,
                        help="override the motion pattern a WireX or CASPR file states: 3R3T spatial, "
                             "1R2T planar, 2T point mass in a plane, 3T point mass (default: the file's)")
    parser.add_argument("--cable-set", default=None, metavar="ID",
                        help="CASPR models: the cable_set id to use (default: the file's default set)")


def load_cli_robot(
    name_or_path: str | None,
    *,
    motion_pattern: str | None = None,
    cable_set: str | None = None,
    design_checks: bool = True,
    require_full_rank: bool = False,
) -> Robot:
    """:func:`cablerobot.load_robot` for the CLI (``None``: ``copacabana``), then the design checks.

    Warnings (e.g. WireX defaults) become one line each on stderr,
    ``cablerobot: warning: ...``, instead of Python's warning format. Then the design
    checks (:func:`cablerobot.analysis.design_checks.check_design`: the rank of ``A^T`` over
    a sample of the frame box, drives that cannot pull ``f_max``, an implausible inertia or
    centre of gravity) print one warning line per finding, in the same format.

    Parameters
    ----------
    name_or_path : str or None
        Bundled name or robot file.
    motion_pattern, cable_set : str, optional
        Passed on to :func:`cablerobot.load_robot`.
    design_checks : bool
        Run the design checks (default True).
    require_full_rank : bool
        A structure matrix that is rank deficient at every sampled pose is an error, not a
        warning (``workspace``, ``view``: nothing could be computed or drawn).

    Returns
    -------
    Robot

    Raises
    ------
    ModelError
        With ``require_full_rank``: ``A^T`` has rank below ``n`` at every sampled pose (the one
        line names the wrench the cables can never produce).
    """
    from cablerobot.model.io import load_robot

    name = DEFAULT_ROBOT if name_or_path is None else name_or_path
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = load_robot(name, motion_pattern=motion_pattern, cable_set=cable_set)
    for w in caught:
        _warning_line(str(w.message))
    if design_checks:
        run_design_checks(robot, require_full_rank=require_full_rank)
    return robot


def _warning_line(message: str) -> None:
    import sys

    print(f"cablerobot: warning: {' '.join(message.split())}", file=sys.stderr)


def run_design_checks(robot: Robot, *, require_full_rank: bool = False) -> list[str]:
    """The design checks of :func:`load_cli_robot` for a robot already loaded: one warning line each.

    For commands that build or load their robot otherwise. Findings are printed on stderr as
    ``cablerobot: warning: ...``, the rank finding first.

    Parameters
    ----------
    robot : Robot
    require_full_rank : bool
        Raise the rank finding instead of printing it (after printing the others).

    Returns
    -------
    list of str
        The findings printed.

    Raises
    ------
    ModelError
        With ``require_full_rank``, if ``A^T`` is rank deficient at every sampled pose.
    """
    from cablerobot.analysis.design_checks import check_design
    from cablerobot.errors import ModelError

    report = check_design(robot)
    if require_full_rank and report.rank_message:
        for msg in report.warnings:
            _warning_line(msg)
        raise ModelError(report.rank_message)
    for msg in report.messages:
        _warning_line(msg)
    return report.messages


def _same_robot(a: str, b: str) -> bool:
    """Whether the robot specs ``a`` and ``b`` (bundled names or files) name the same robot: the same
    text or file, else the same content (:func:`cablerobot.model.identity.same_robot`; a copy of the
    file elsewhere, the saved file of a bundled robot)."""
    if a == b:
        return True
    try:
        if Path(a).exists() and Path(b).exists() and Path(a).resolve() == Path(b).resolve():
            return True
    except OSError:
        pass
    from cablerobot.model.identity import same_robot
    from cablerobot.model.io import load_robot

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # load_cli_robot warns when the robot is loaded for the run
        return same_robot(load_robot(a), load_robot(b))


def robot_for_scenario(robot_arg: str | None, scenario: Any) -> str:
    """The robot a scenario-driven command simulates.

    A scenario file that names a ``robot`` decides (a relative path there is
    relative to the scenario file, see :func:`cablerobot.load_scenario`); a
    positional ROBOT that names another robot is an error. Another robot means
    another content (:func:`cablerobot.model.identity.same_robot`): a copy of the
    scenario's robot file at another path, or a bundled name and its saved file, is
    the same robot. A bundled scenario's ``robot`` is only a default: the positional
    ROBOT replaces it. Neither: ``copacabana``.

    Parameters
    ----------
    robot_arg : str or None
        The positional ROBOT (``None`` when not given).
    scenario : Scenario

    Returns
    -------
    str
        Bundled name or robot file for :func:`load_cli_robot`.

    Raises
    ------
    ValueError
        If the positional ROBOT and the scenario file's ``robot`` are different robots.
    ModelError
        If one of them cannot be loaded (the loader's message).
    """
    source = str(getattr(scenario, "source", "") or "")
    named = "robot" in scenario.model_fields_set and not source.startswith("<bundled")
    if not named:
        return robot_arg if robot_arg is not None else scenario.robot
    if robot_arg is not None and not _same_robot(robot_arg, scenario.robot):
        raise ValueError(
            f"robot {robot_arg!r} given on the command line conflicts with robot = {scenario.robot!r} in "
            f"scenario {source} (another robot: {_differences(robot_arg, scenario.robot)}); give only one "
            "of them"
        )
    return scenario.robot


def _differences(a: str, b: str) -> str:
    from cablerobot.model.identity import robot_differences
    from cablerobot.model.io import load_robot

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        diff = robot_differences(load_robot(a), load_robot(b))
    if len(diff) == 1 and " vs " in diff[0]:  # motion pattern or number of cables
        return diff[0]
    return "other " + ", ".join(diff[:3]) + (f" and {len(diff) - 3} more" if len(diff) > 3 else "")


def add_clearance_argument(parser: argparse.ArgumentParser, note: str = "") -> None:
    """Add ``--clearance M`` (default 0) of the interference check; ``note`` ends its help text."""
    parser.add_argument(
        "--clearance",
        type=float,
        default=0.0,
        metavar="M",
        help="smallest allowed distance between two cables and between a cable and an obstacle, m "
        f"(default 0: crossing or touching){note}",
    )


def check_clearance(value: float) -> float:
    """``--clearance`` checked before any computation (ValueError naming the option)."""
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"--clearance must be a distance >= 0 m, got {value}")
    return float(value)


def add_out_arguments(parser: argparse.ArgumentParser, default: str) -> None:
    """``--out DIR`` and ``--force``."""
    parser.add_argument("--out", default=default, help=f"output folder (default: {default})")
    parser.add_argument("--force", action="store_true", help="write into a non-empty output folder")


def missing_dirs(path: str | Path) -> list[Path]:
    """The folders of ``path`` (itself and its parents) that do not exist yet, deepest last."""
    p = Path(os.path.abspath(path))
    out: list[Path] = []
    while not p.exists() and p != p.parent:
        out.append(p)
        p = p.parent
    return out[::-1]


def remove_empty_dirs(dirs: Sequence[Path]) -> None:
    """Remove those of ``dirs`` that are (still) empty folders, deepest first; never anything else."""
    for d in reversed(list(dirs)):
        try:
            if d.is_dir() and not any(d.iterdir()):
                d.rmdir()
        except OSError:
            return


def discard_failed_output(dirs: Sequence[Path]) -> None:
    """After a command failed or was interrupted: remove the output folder it created, deepest of ``dirs``.

    ``dirs`` are the folders the command created (:func:`missing_dirs` before it ran); the deepest is
    ``--out`` and holds only what the command wrote, so it is removed whole, then its created parents if
    empty. A resumable run (:data:`RESUMABLE_MARKER`, kept for ``--resume``) stays; so does every folder
    that existed before (it keeps the incomplete marker: :mod:`cablerobot.output_folder`). Symbolic links
    are removed, never followed.
    """
    dirs = list(dirs)
    if not dirs:
        return
    out = dirs[-1]
    if out.is_dir() and not out.is_symlink() and not (out / RESUMABLE_MARKER).exists():
        shutil.rmtree(out, ignore_errors=True)
    remove_empty_dirs(dirs)


_COMMAND = ""


def set_current_command(name: str) -> None:
    """The command's name for the incomplete marker that :func:`prepare_out_dir` writes (set by ``main``)."""
    global _COMMAND
    _COMMAND = name


def _why(exc: OSError) -> str:
    return exc.strerror or str(exc)


#: a file inside ``--out`` that marks a resumable run (``cablerobot workspace``'s run folder)
RESUMABLE_MARKER = "run/manifest.json"


def check_resume_dir(path: str | Path, marker: str | Path = RESUMABLE_MARKER) -> Path:
    """Check that ``--out`` holds a run that ``--resume`` can continue (``path / marker`` exists).

    Raises
    ------
    ScenarioError
        One line naming the folder: it does not exist, is empty, or holds no run.
    """
    from cablerobot.errors import ScenarioError

    p = Path(path)
    if not p.is_dir() or not any(p.iterdir()):
        state = "does not exist" if not p.exists() else ("is not a folder" if not p.is_dir() else "is empty")
        raise ScenarioError(f"--resume: --out {p} {state}, so there is no run to continue; "
                            "run without --resume to start one")
    if not (p / marker).is_file():
        raise ScenarioError(f"--resume: --out {p} holds no resumable run (no {Path(marker)}); run without "
                            "--resume (and with --force to write into this folder) to start one")
    return p


def check_out_dir(path: str | Path, force: bool) -> Path:
    """Check that ``--out`` can be written, leaving nothing behind.

    Creates the missing folders and a temporary file in the deepest, then
    removes what it created. Run it before any computation.

    Parameters
    ----------
    path : str or Path
        The ``--out`` folder.
    force : bool
        Writing into a non-empty folder is allowed.

    Returns
    -------
    Path

    Raises
    ------
    FileExistsError
        If the folder holds files and ``force`` is false, or the path is a file.
    OSError
        If the folder cannot be created or written (the message names it and why).
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise FileExistsError(f"--out {p} is a file, expected a folder")
    if p.is_dir() and any(p.iterdir()) and not force:
        if (p / RESUMABLE_MARKER).is_file():  # a resumable run (cablerobot workspace)
            raise FileExistsError(
                f"--out {p} holds a workspace run; pass --resume to continue it or --force to start afresh"
            )
        left = incomplete_command(p)
        if left is not None and left in ("", _COMMAND):
            warnings.warn(f"--out {p} holds the incomplete output of an earlier run "
                          f"({incomplete_reason(p)}); writing over it", UserWarning, stacklevel=2)
            force = True
    if p.is_dir() and any(p.iterdir()) and not force:
        raise FileExistsError(
            f"--out {p} is not empty; pass --force to write into it (files may be replaced)"
        )
    created: list[Path] = []
    try:
        for d in missing_dirs(p):
            if d.parent.exists() and not d.parent.is_dir():
                raise OSError(f"--out {p}: cannot create the folder: {d.parent} is a file")
            try:
                d.mkdir()
            except OSError as exc:
                raise OSError(f"--out {p}: cannot create the folder {d}: {_why(exc)}") from None
            created.append(d)
        try:
            with tempfile.TemporaryFile(dir=p, prefix=".cablerobot-probe-"):
                pass
        except OSError as exc:
            raise OSError(f"--out {p}: cannot write into the folder: {_why(exc)}") from None
    finally:
        remove_empty_dirs(created)
    return p


def prepare_out_dir(path: str | Path, force: bool) -> Path:
    """Check ``--out`` (:func:`check_out_dir`) and create it; call it just before writing.

    Puts the incomplete marker into the folder (:func:`cablerobot.output_folder.mark_incomplete`); ``main``
    removes it when the command has finished, so a folder left by an interrupted command is visibly
    incomplete (readers refuse it, a rerun of the same command writes into it without ``--force``).

    Raises
    ------
    FileExistsError
        If the folder holds files and ``force`` is false, or the path is a file.
    OSError
        If the folder cannot be created or written.
    """
    p = check_out_dir(path, force)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OSError(f"--out {p}: cannot create the folder: {_why(exc)}") from None
    mark_incomplete(p, _COMMAND)
    return p


#: angles above this (rad) on the command line without --degrees are suspect
_MAX_PLAIN_ANGLE = 2.0 * math.pi
_FULL_POSE_NAMES = ("x", "y", "z", "alpha", "beta", "gamma")


def parse_pose(values: Sequence[float], degrees: bool, robot: Robot, option: str = "--pose") -> list[float]:
    """A pose for ``robot`` from the command line, angles converted from degrees if asked.

    Which entries are angles follows the robot's motion pattern: ``3R3T`` poses
    ``[x, y, z, alpha, beta, gamma]`` (entries 3-5), ``1R2T`` poses ``[x, y, phi]``
    (entry 2), ``3T`` poses ``[x, y, z]`` and ``2T`` poses ``[x, y]`` (none).

    Suspect but valid poses give one :class:`UserWarning` each (the CLI prints it
    as one line): an angle over 2 pi rad without ``degrees`` ("did you mean
    --degrees?"), and a position outside the frame box
    (:func:`cablerobot.model.plausibility.poses_outside_frame_box`).

    Parameters
    ----------
    values : sequence of float
        Numbers given to the option.
    degrees : bool
        Angles were given in degrees.
    robot : Robot
    option : str
        The option's name for messages (``--pose``, ``--from``, ...).

    Returns
    -------
    list of float, length robot.pose_size
        m and rad.

    Raises
    ------
    PoseError
        If the number of values does not match the robot's pose size, or a value is not finite.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> parse_pose([0.1, 0.2, 90], True, load_robot("planar4"))[2]
    1.5707963267948966
    >>> parse_pose([0.1, 0.2, 1.5], True, load_robot("pointmass4"))
    [0.1, 0.2, 1.5]
    """
    import numpy as np

    from cablerobot.errors import PoseError
    from cablerobot.model.plausibility import pose_box, poses_outside_frame_box

    size = robot.pose_size
    if len(values) != size:
        raise PoseError(
            f"{option} expects {size} numbers for robot {robot.name!r} ({robot.motion_pattern}), "
            f"got {len(values)}"
        )
    out = [float(v) for v in values]
    names = [_FULL_POSE_NAMES[k] if robot.motion_pattern != "1R2T" or k < 3 else "phi"
             for k in robot.pose_indices]
    for name, v in zip(names, out, strict=True):
        if not math.isfinite(v):
            raise PoseError(f"{option}: {name} = {v} for robot {robot.name!r}, expected a finite number")
    for k, full_index in enumerate(robot.pose_indices):
        if full_index < 3:  # x, y, z
            continue
        if degrees:
            out[k] = math.radians(out[k])
        elif abs(out[k]) > _MAX_PLAIN_ANGLE:
            warnings.warn(
                f"{option}: angle {names[k]} = {values[k]:g} rad is more than 2 pi; did you mean --degrees?",
                UserWarning, stacklevel=2,
            )
    if bool(poses_outside_frame_box(robot, np.array(out))):
        lo, hi = pose_box(robot)
        box = " x ".join(f"[{a:g}, {b:g}]" for a, b, k in zip(lo, hi, range(3), strict=True)
                         if k in robot.pose_indices)
        pos = ", ".join(f"{n} = {v:g}" for n, v, k in zip(names, out, robot.pose_indices, strict=True)
                        if k < 3)
        warnings.warn(
            f"{option}: position {pos} m of robot {robot.name!r} lies outside its frame box {box} m "
            "(frame anchors' bounding box; below the anchors for a suspended robot); check the units and the "
            "pose order",
            UserWarning, stacklevel=2,
        )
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
