"""Write the export folder of ``cablerobot export-c`` (issue 10 item 5).

:func:`export_c` copies into a folder the core's sources and headers a controller needs
(:func:`controller_files`, from ``cablerobot/core_c``), writes the generated ``cr_robot_params.h``
(:func:`cablerobot.deploy.header.params_header`, with the parameters of
:func:`cablerobot.deploy.parameters.controller_parameters`) and fills the host templates of
``cablerobot/deploy/host`` (:func:`host_templates`): the host example ``main.c``, a ``Makefile``, a
``CMakeLists.txt`` and ``INTEGRATION.md``, with the robot's name, controller, cable count and pose
layout put in for their ``@...@`` placeholders. :func:`export_c_with_samples` (``cablerobot export-c``)
also writes ``samples.csv`` and ``samples_expected.csv``: every control cycle of a simulated closed-loop
run of the exported controller on this robot (:mod:`cablerobot.deploy.samples`), the input the host
command of ``INTEGRATION.md`` reads and the commands ``export-c --check`` compares with
(:mod:`cablerobot.deploy.check`).
"""

from __future__ import annotations

import importlib.resources
import re
import time
from dataclasses import dataclass
from importlib.resources.abc import Traversable
from pathlib import Path

from cablerobot import _ccore
from cablerobot.atomic import atomic_write_bytes, atomic_write_text
from cablerobot.deploy.header import POSE_NAMES, comment_safe, params_header
from cablerobot.deploy.parameters import ControllerParameters, controller_parameters
from cablerobot.deploy.samples import (
    EXPECTED_FILE,
    SAMPLE_DURATION,
    SAMPLES_FILE,
    Samples,
    sample_scenario,
    simulate_samples,
    write_expected_csv,
    write_samples_csv,
)
from cablerobot.errors import CableRobotError, ModelError
from cablerobot.model.robot import Robot
from cablerobot.simulation.scenario import Scenario, load_scenario

__all__ = [
    "CONTROLLER_HEADERS",
    "HOST_FILES",
    "ExportResult",
    "controller_files",
    "core_max_cables",
    "core_sources",
    "export_c",
    "export_c_with_samples",
    "host_templates",
]

#: the core's headers a controller needs beside the sources
CONTROLLER_HEADERS = ("cr_core.h", "cr_internal.h")
#: the host templates (in ``cablerobot/deploy/host``), written in this order
HOST_FILES = ("main.c", "Makefile", "CMakeLists.txt", "INTEGRATION.md")


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export_c` wrote.

    Attributes
    ----------
    out_dir : Path
    files : list of Path
        Every file written, in order.
    parameters : ControllerParameters
    samples : Samples or None
        The samples written (``samples.csv``, ``samples_expected.csv``); None without.
    samples_note : str
        One line: what the samples are, or why there are none.
    samples_time : float, s
        Wall time of the samples (scenario, simulation and files; 0 without).
    """

    out_dir: Path
    files: list[Path]
    parameters: ControllerParameters
    samples: Samples | None = None
    samples_note: str = ""
    samples_time: float = 0.0


def core_sources() -> Traversable:
    """The folder of the C core's sources and headers (``cablerobot/core_c``, package data)."""
    return importlib.resources.files("cablerobot") / "core_c"


def host_templates() -> Traversable:
    """The folder of the host templates :data:`HOST_FILES` (``cablerobot/deploy/host``, package data)."""
    return importlib.resources.files("cablerobot.deploy") / "host"


def controller_files() -> tuple[str, ...]:
    """The core's files a controller needs: its headers and ``CORE_SOURCES`` of ``core_c/build_cffi.py``
    (the sources the binding compiles, read from that file without importing cffi; the plant and batch
    parts of the binding are left out)."""
    import ast

    tree = ast.parse((core_sources() / "build_cffi.py").read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "CORE_SOURCES" for t in node.targets):
            return (*CONTROLLER_HEADERS, *ast.literal_eval(node.value))
    raise RuntimeError("core_c/build_cffi.py defines no CORE_SOURCES")  # pragma: no cover - packaging bug


def core_max_cables() -> int:
    """``CR_MAX_CABLES`` of the exported core: the loaded core's (:func:`cablerobot._ccore.max_cables`),
    else the ``#define`` of the ``cr_core.h`` it exports (the export needs no compiled core)."""
    cap = _ccore.max_cables()
    if cap:
        return cap
    text = (core_sources() / "cr_core.h").read_text(encoding="utf-8")
    found = re.search(r"^#define\s+CR_MAX_CABLES\s+(\d+)", text, re.MULTILINE)
    if found is None:  # pragma: no cover - packaging bug
        raise RuntimeError("core_c/cr_core.h defines no CR_MAX_CABLES")
    return int(found.group(1))


def export_c(
    robot: Robot,
    out_dir: str | Path,
    *,
    controller: str = "apc",
    scenario: Scenario | str | Path | None = None,
) -> ExportResult:
    """Write the C core, the robot's parameters, a host example and its build files into ``out_dir``.

    Parameters
    ----------
    robot : Robot
    out_dir : str or Path
        Created if missing; existing files of the same names are overwritten (the CLI asks for
        ``--force`` before writing into a non-empty folder).
    controller : {"apc", "std"}
    scenario : Scenario, bundled name, path or None
        Its ``[controller]`` section's values where it sets them (None: every value from the
        robot's rules, see :func:`~cablerobot.deploy.parameters.controller_parameters`).

    Returns
    -------
    ExportResult
        Without samples (:func:`export_c_with_samples` writes them too, as ``cablerobot export-c``).

    Raises
    ------
    ScenarioError, ModelError
        As :func:`~cablerobot.deploy.parameters.controller_parameters`; ``ModelError`` also for more
        cables than the core's ``CR_MAX_CABLES`` (:func:`core_max_cables`).
    """
    return _export(robot, out_dir, controller, scenario, samples=False, sample_duration=None)


def export_c_with_samples(
    robot: Robot,
    out_dir: str | Path,
    *,
    controller: str = "apc",
    scenario: Scenario | str | Path | None = None,
    duration: float | None = SAMPLE_DURATION,
) -> ExportResult:
    """:func:`export_c` and the samples ``samples.csv``, ``samples_expected.csv`` (``cablerobot export-c``).

    The samples are ``duration`` s of a closed-loop run of the exported controller
    (:func:`~cablerobot.deploy.samples.simulate_samples` with the export's parameters) in the scenario
    of :func:`~cablerobot.deploy.samples.sample_scenario`: ``scenario`` if given, else handling_short
    on copacabana and the generated handling task on another spatial robot. A robot without a handling
    task (planar, point-mass, or none can be derived) or a run that fails is exported without them:
    :attr:`ExportResult.samples_note` and ``INTEGRATION.md`` say why (never an error).

    Parameters
    ----------
    robot, out_dir, controller, scenario
        As :func:`export_c`.
    duration : float or None, s
        Simulated time of the samples (None: the whole scenario).

    Returns
    -------
    ExportResult
        ``samples`` None when there are none.

    Raises
    ------
    ScenarioError, ModelError
        As :func:`export_c`.
    """
    return _export(robot, out_dir, controller, scenario, samples=True, sample_duration=duration)


def _export(
    robot: Robot,
    out_dir: str | Path,
    controller: str,
    scenario: Scenario | str | Path | None,
    *,
    samples: bool,
    sample_duration: float | None,
) -> ExportResult:
    """The folder of :func:`export_c` (with the samples of :func:`export_c_with_samples` if ``samples``)."""
    cap = core_max_cables()
    if robot.m > cap:
        raise ModelError(
            f"robot {robot.name!r} has {robot.m} cables; the C core handles at most {cap} (CR_MAX_CABLES)"
        )
    sc = None if scenario is None else scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    params = controller_parameters(robot, sc, controller)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    core, host = core_sources(), host_templates()
    written: list[Path] = []
    sources: list[str] = []
    for name in controller_files():
        atomic_write_bytes(out / name, (core / name).read_bytes())
        written.append(out / name)
        if name.endswith(".c"):
            sources.append(name)
    header = out / "cr_robot_params.h"
    atomic_write_text(header, params_header(robot, params))
    written.append(header)
    made, spent = None, 0.0
    if samples:
        t0 = time.perf_counter()
        made, note = _samples(robot, params, sc, sample_duration)
        if made is not None:
            written.append(write_samples_csv(out / SAMPLES_FILE, made))
            written.append(write_expected_csv(out / EXPECTED_FILE, made))
            spent = time.perf_counter() - t0
    else:
        note = f"no {SAMPLES_FILE}: exported without samples (export_c; cablerobot export-c writes them)"
    subst = {
        "@CORE_SOURCES@": " ".join(sources),
        "@ROBOT@": comment_safe(robot.name) or "robot",
        "@CONTROLLER@": params.controller,
        "@M@": str(robot.m),
        "@POSE_SIZE@": str(robot.pose_size),
        "@POSE_NAMES@": ", ".join(POSE_NAMES[robot.motion_pattern]),
        "@SAMPLES@": _samples_text(note, made),
    }
    for name in HOST_FILES:
        text = (host / name).read_text(encoding="utf-8")
        for key, val in subst.items():
            text = text.replace(key, val)
        atomic_write_text(out / name, text)
        written.append(out / name)
    return ExportResult(out_dir=out, files=written, parameters=params, samples=made, samples_note=note,
                        samples_time=spent)  # fmt: skip


def _samples(
    robot: Robot, params: ControllerParameters, scenario: Scenario | None, duration: float | None
) -> tuple[Samples | None, str]:
    """The samples of the export and their one-line note; (None, why) when there are none: no handling
    task for the robot, or the run failed."""
    try:
        sc = sample_scenario(robot, scenario)
    except CableRobotError as exc:
        return None, f"no {SAMPLES_FILE}: {' '.join(str(exc).split())}"
    try:
        s = simulate_samples(robot, params, sc, duration=duration)
    except CableRobotError as exc:
        why = " ".join(str(exc).split())
        return None, f"no {SAMPLES_FILE}: the closed-loop run of scenario {sc.name!r} failed: {why}"
    note = (
        f"{SAMPLES_FILE}: {s.cycles} control cycles, the first {s.duration:g} s of scenario {s.scenario!r} "
        f"simulated in closed loop with this {params.controller.upper()} controller; "
        f"{EXPECTED_FILE}: its commands"
    )
    return s, note


def _samples_text(note: str, made: Samples | None) -> str:
    """The sample section's first paragraph of INTEGRATION.md."""
    if made is None:
        return (
            f"This export has no `{SAMPLES_FILE}`: {note.removeprefix(f'no {SAMPLES_FILE}: ')}. To replay "
            "readings of your own (e.g. logged from the drives), write them in the layout below."
        )
    return (
        f"This export has `{SAMPLES_FILE}`: {made.cycles} control cycles, the first {made.duration:g} s of "
        f"the handling scenario `{made.scenario}` simulated in closed loop with this folder's "
        f"{made.controller.upper()} controller, and `{EXPECTED_FILE}`, that controller's commands."
    )
