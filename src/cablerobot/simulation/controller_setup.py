"""The controller a scenario asks for on a robot: its ``[controller]`` values, the robot's rules for the rest.

:func:`scenario_controller_parameters` turns a :class:`~cablerobot.simulation.scenario.Scenario` into the
values :func:`cablerobot.control.parameters.derive_parameters` takes (only what the scenario file sets;
``control_period`` as ``dt``), with the gains derived at the scenario's home pose. The closed-loop
simulation (:func:`cablerobot.simulation.run_handling`) and the C export (:mod:`cablerobot.deploy`) both
build their controllers from it, so a robot gets its own limits, gains and supervisor thresholds,
never a bundled robot's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cablerobot.control.parameters import ControllerParameters, derive_parameters
from cablerobot.model.robot import Robot
from cablerobot.simulation.scenario import Scenario

__all__ = ["scenario_controller_given", "scenario_controller_parameters", "scenario_label"]


def scenario_label(sc: Scenario) -> str:
    """A scenario's bundled name, or its file (or its ``name`` when built in code)."""
    source = str(sc.source or "")
    if source.startswith("<bundled ") and source.endswith(">"):
        return source[len("<bundled ") : -1]
    return source or sc.name


def scenario_controller_given(sc: Scenario) -> dict[str, Any]:
    """The controller values the scenario sets (``[controller]`` fields, ``control_period`` as ``dt``)."""
    c = sc.controller
    given = {k: getattr(c, k) for k in c.model_fields_set if getattr(c, k) is not None}
    if "control_period" in sc.model_fields_set:
        given["dt"] = sc.control_period
    return given


def scenario_controller_parameters(
    robot: Robot, sc: Scenario, controller: str, *, gain_pose: Any = None, check: bool = True
) -> ControllerParameters:
    """The controller of ``sc`` on ``robot`` (see the module docstring).

    Parameters
    ----------
    robot : Robot
        The controller's model.
    sc : Scenario
    controller : {"apc", "std"}
    gain_pose : (pose_size,) array_like, optional
        Where the gains are derived and checked (default: the scenario's home, a spatial pose).
    check : bool
        Issue ``check_gains``' findings as ``UserWarning`` (one line each).

    Returns
    -------
    ControllerParameters

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> from cablerobot.simulation import load_scenario
    >>> p = scenario_controller_parameters(load_robot("copacabana"), load_scenario("handling_short"), "apc")
    >>> p.kp, p.force_margin, p.sources["kp"], p.sources["integral_leak_time"]
    (0.02, 10.0, 'scenario handling_short', 'default')
    """
    pose = np.asarray(sc.trajectory.home() if gain_pose is None else gain_pose, dtype=float)
    return derive_parameters(
        robot, controller, given=scenario_controller_given(sc), label=scenario_label(sc), gain_pose=pose,
        kp_velocity=sc.plant.kp_velocity, check=check,
    )  # fmt: skip
