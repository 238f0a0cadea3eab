"""The exported controller's gains and limits, and where each comes from (issue 18 item 3).

:func:`controller_parameters` chooses the values ``cablerobot export-c``
(:func:`cablerobot.deploy.export.export_c`) writes into ``cr_robot_params.h``; :func:`source_text`
names the source of each (the header's comment and the CLI's summary print it). The rules are the
library's one set (:mod:`cablerobot.control.parameters`: the robot's force limits, ``f_max`` capped
at 0.9 x what a drive pulls, ``kp`` / ``ki`` from :func:`~cablerobot.control.tuning.suggest_gains`,
``force_margin`` and ``output_limit`` from the limits and the drives, ...): the closed-loop
simulation builds its controllers with them too, so an export and ``cablerobot handling`` with the
same scenario run the same controller.

Without a scenario the gains are derived at the middle of the path study's default path
(:func:`cablerobot.studies.path_study.default_path`); with one, at its home pose for a spatial robot
(as :func:`cablerobot.simulation.run_handling`), and each value its ``[controller]`` section (or its
``control_period``) sets is used. A scenario that names a robot (its ``robot`` field; the bundled
scenarios name copacabana) must name the exported one, by content
(:func:`cablerobot.model.identity.robot_differences`); else :class:`~cablerobot.errors.ScenarioError`
naming both. Scenario force limits outside the robot's rating are refused
(:func:`cablerobot.control.parameters.check_ratings`): the exported controller never commands more than
the robot can take.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from cablerobot.control.parameters import (
    DEFAULT_DT,
    DERIVATIVE_FILTER,
    DRIVE_SHARE,
    FORCE_LOOP_ONLY,
    FORCE_MARGIN_SHARE,
    OUTPUT_LIMIT_SHARE,
    PARAMETERS,
    ControllerParameters,
    derive_parameters,
    source_text,
)
from cablerobot.errors import CableRobotError, ScenarioError
from cablerobot.model.robot import Robot
from cablerobot.simulation.controller_setup import scenario_controller_given, scenario_label
from cablerobot.simulation.scenario import Scenario, load_scenario

__all__ = [
    "DEFAULT_DT",
    "DERIVATIVE_FILTER",
    "DRIVE_SHARE",
    "FORCE_LOOP_ONLY",
    "FORCE_MARGIN_SHARE",
    "OUTPUT_LIMIT_SHARE",
    "PARAMETERS",
    "ControllerParameters",
    "controller_parameters",
    "source_text",
]


def _check_scenario_robot(robot: Robot, sc: Scenario, label: str) -> None:
    """Refuse a scenario whose ``robot`` field names another robot than ``robot``.

    Another robot by content (:func:`cablerobot.model.identity.same_robot`): the bundled name, its
    saved file, or a copy of the file at another path or under another name are the same robot.
    """
    if "robot" not in sc.model_fields_set:
        return  # the scenario names no robot: its [controller] section is meant for any
    from cablerobot.model.identity import robot_differences
    from cablerobot.model.io import load_robot

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            diff = robot_differences(load_robot(sc.robot), robot)
    except (CableRobotError, OSError, ValueError) as exc:
        diff = [f"it cannot be loaded: {' '.join(str(exc).split())}"]
    if diff:
        raise ScenarioError(
            f"scenario {label}: robot = {sc.robot!r} is not the exported robot {robot.name!r} "
            f"({robot.source or 'built in code'}; differs: {', '.join(diff)}): its [controller] section is "
            "meant for that robot; give a scenario written for this robot (or one without a robot field), or "
            "leave --scenario out to derive the limits and gains from the robot"
        )


def _gain_pose(robot: Robot, sc: Scenario | None) -> np.ndarray:
    """The pose the force gains are derived and checked at: a scenario's home (as ``run_handling``)
    for a spatial robot, else the middle of the path study's default path."""
    if sc is not None and robot.motion_pattern == "3R3T":
        return np.asarray(sc.trajectory.home(), dtype=float)
    from cablerobot.studies.path_study import default_path

    p = default_path(robot)
    return (np.asarray(p.start, dtype=float) + np.asarray(p.end, dtype=float)) / 2


def controller_parameters(
    robot: Robot, scenario: Scenario | str | Path | None = None, controller: str = "apc"
) -> ControllerParameters:
    """The controller's gains and limits for ``robot`` (rules and sources: the module docstring).

    Parameters
    ----------
    robot : Robot
    scenario : Scenario, bundled name, path or None
        None: every parameter from the robot's rules. Else the values the scenario's
        ``[controller]`` section (and ``control_period``) sets, the robot's rules for the rest.
    controller : {"apc", "std"}

    Returns
    -------
    ControllerParameters

    Raises
    ------
    ScenarioError
        Unknown controller, bad scenario, a scenario for another robot, scenario force limits
        outside the robot's rating or not ordered, a force margin of half the force range or more.
    ModelError
        As :func:`cablerobot.control.parameters.derive_parameters` (APC without redundancy, limits
        or gains that cannot be derived).

    Warns
    -----
    UserWarning
        One line per parameter :func:`cablerobot.control.tuning.check_gains` finds implausible.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> p = controller_parameters(load_robot("planar4"))
    >>> float(p.f_max[0]), p.sources["f_max"], round(p.kp, 4), p.sources["kp"], p.force_margin
    (200.0, 'robot', 0.0262, 'tuning', 2.85)
    """
    if controller not in ("apc", "std"):
        raise ScenarioError(f"controller must be 'apc' or 'std', got {controller!r}")
    sc = None if scenario is None else scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    given: dict[str, object] = {}
    label = ""
    if sc is not None:
        label = scenario_label(sc)
        _check_scenario_robot(robot, sc, label)
        given = scenario_controller_given(sc)
    kp_velocity = None if sc is None else sc.plant.kp_velocity
    return derive_parameters(robot, controller, given=given, label=label, gain_pose=_gain_pose(robot, sc),
                             kp_velocity=kp_velocity)  # fmt: skip
