"""Write the export folder of ``cablerobot export-c`` (issue 10 item 5).

:func:`export_c` copies into a folder the core's sources and headers a controller needs
(:func:`controller_files`, from ``cablerobot/core_c``), writes the generated ``cr_robot_params.h``
(:func:`cablerobot.deploy.header.params_header`, with the parameters of
:func:`cablerobot.deploy.parameters.controller_parameters`) and fills the host templates of
``cablerobot/deploy/host`` (:func:`host_templates`): the host example ``main.c``, a ``Makefile``, a
``CMakeLists.txt`` and ``INTEGRATION.md``, with the robot's name, controller, cable count and pose
layout put in for their ``@...@`` placeholders.
"""

from __future__ import annotations

import importlib.resources
import re
from dataclasses import dataclass
from importlib.resources.abc import Traversable
from pathlib import Path

from cablerobot import _ccore
from cablerobot.deploy.header import POSE_NAMES, comment_safe, params_header
from cablerobot.deploy.parameters import ControllerParameters, controller_parameters
from cablerobot.errors import ModelError
from cablerobot.model.robot import Robot
from cablerobot.simulation.scenario import Scenario

__all__ = [
    "CONTROLLER_HEADERS",
    "HOST_FILES",
    "ExportResult",
    "controller_files",
    "core_max_cables",
    "core_sources",
    "export_c",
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
    """

    out_dir: Path
    files: list[Path]
    parameters: ControllerParameters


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

    Raises
    ------
    ScenarioError, ModelError
        As :func:`~cablerobot.deploy.parameters.controller_parameters`; ``ModelError`` also for more
        cables than the core's ``CR_MAX_CABLES`` (:func:`core_max_cables`).
    """
    cap = core_max_cables()
    if robot.m > cap:
        raise ModelError(
            f"robot {robot.name!r} has {robot.m} cables; the C core handles at most {cap} (CR_MAX_CABLES)"
        )
    params = controller_parameters(robot, scenario, controller)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    core, host = core_sources(), host_templates()
    written: list[Path] = []
    sources: list[str] = []
    for name in controller_files():
        (out / name).write_bytes((core / name).read_bytes())
        written.append(out / name)
        if name.endswith(".c"):
            sources.append(name)
    header = out / "cr_robot_params.h"
    header.write_text(params_header(robot, params), encoding="utf-8")
    written.append(header)
    subst = {
        "@CORE_SOURCES@": " ".join(sources),
        "@ROBOT@": comment_safe(robot.name) or "robot",
        "@CONTROLLER@": params.controller,
        "@M@": str(robot.m),
        "@POSE_SIZE@": str(robot.pose_size),
        "@POSE_NAMES@": ", ".join(POSE_NAMES[robot.motion_pattern]),
    }
    for name in HOST_FILES:
        text = (host / name).read_text(encoding="utf-8")
        for key, val in subst.items():
            text = text.replace(key, val)
        (out / name).write_text(text, encoding="utf-8")
        written.append(out / name)
    return ExportResult(out_dir=out, files=written, parameters=params)
