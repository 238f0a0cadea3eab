"""The preload trade-off along the handling task's trajectory.

:func:`handling_samples` samples the target poses of a handling scenario over
time together with the payload the platform carries (the object's weight
share: 0 before loading, ramping to the object's mass over the load ramp and
back to 0 over the unload ramp, with the smoothstep of the simulation);
:func:`handling_tradeoff` evaluates stiffness, slack reserve and holding power
per constant eta along them (:func:`~cablerobot.studies.workspace.preload_tradeoff`).

Statics only: the platform rests at each target pose (no inertia, no swing,
no jam force), the force limits are the scenario controller's (else the
robot's) without the planning margin, the object hangs at its hook point.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cablerobot.model.robot import Robot
from cablerobot.simulation import Scenario, load_scenario
from cablerobot.studies.workspace import PreloadTradeoff, preload_tradeoff

__all__ = ["DEFAULT_SAMPLE_INTERVAL", "HandlingSamples", "handling_samples", "handling_tradeoff"]

#: seconds between samples of the handling trajectory
DEFAULT_SAMPLE_INTERVAL = 0.1


@dataclass(frozen=True)
class HandlingSamples:
    """Target poses of a handling scenario over time (``k`` samples).

    Attributes
    ----------
    times : (k,) ndarray, s
    poses : (k, 6) ndarray
        Target poses ``[x, y, z, alpha, beta, gamma]`` (m, rad).
    payload_mass : (k,) ndarray, kg
        Weight of the object carried by the platform.
    payload_cog : (3,) ndarray, m
        Hook point of the object (platform coordinates; zeros without an object).
    f_min, f_max : (m,) ndarray, N
        Force limits of the scenario's controller (else the robot's).
    """

    times: np.ndarray
    poses: np.ndarray
    payload_mass: np.ndarray
    payload_cog: np.ndarray
    f_min: np.ndarray
    f_max: np.ndarray


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def handling_samples(
    robot: Robot,
    scenario: Scenario | str | None = None,
    interval: float = DEFAULT_SAMPLE_INTERVAL,
) -> HandlingSamples:
    """Sample a handling scenario's target poses and carried payload every ``interval`` seconds.

    Parameters
    ----------
    robot : Robot
        Spatial robot (the scenario's poses have 6 entries).
    scenario : Scenario, str or None
        A scenario, a file or bundled name, or None for the bundled default.
    interval : float, s

    Returns
    -------
    HandlingSamples

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> s = handling_samples(load_robot("copacabana"), interval=1.0)
    >>> s.times[[0, -1]].tolist(), float(s.payload_mass.max())
    ([0.0, 80.0], 15.2)
    """
    if robot.motion_pattern != "3R3T":
        raise ValueError(f"the handling scenario needs a spatial (3R3T) robot, got {robot.motion_pattern}")
    if not (np.isfinite(interval) and interval > 0):
        raise ValueError(f"interval must be a positive number of seconds, got {interval}")
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    total = sc.total_duration()
    times = np.arange(0.0, total + 0.5 * interval, interval)
    times[-1] = min(times[-1], total)
    poses = sc.build_trajectory().poses(times)
    mass = np.zeros(times.size)
    cog = np.zeros(3)
    o = sc.object
    if o is not None:
        cog = np.asarray(o.hook_point, dtype=float)
        up = _smoothstep((times - o.load_time) / o.load_ramp)
        down = 1.0 - _smoothstep((times - o.unload_time) / o.unload_ramp)
        mass = o.mass * np.where(times < o.unload_time, up, down)
    c = sc.controller
    lo = robot.f_min if c.f_min is None else np.full(robot.m, float(c.f_min))
    hi = robot.f_max if c.f_max is None else np.full(robot.m, float(c.f_max))
    return HandlingSamples(times, poses, mass, cog, lo, hi)


def handling_tradeoff(
    robot: Robot,
    scenario: Scenario | str | None = None,
    etas: Sequence[float] = (0.0, 0.2, 0.5, 0.8, 1.0),
    interval: float = DEFAULT_SAMPLE_INTERVAL,
) -> PreloadTradeoff:
    """Stiffness, slack reserve and holding power per constant eta along the handling trajectory.

    Parameters
    ----------
    robot : Robot
    scenario : Scenario, str or None
        Default: the bundled handling scenario.
    etas : sequence of float in [0, 1]
    interval : float, s
        Sample spacing.

    Returns
    -------
    PreloadTradeoff
        ``axis`` is the time (s); ``energy`` the holding energy over the task
        per eta (NaN for an eta at which some sample is infeasible).
    """
    s = handling_samples(robot, scenario, interval)
    limited = robot.replace(f_min=s.f_min, f_max=s.f_max)
    return preload_tradeoff(limited, s.poses, etas, times=s.times, payload_mass=s.payload_mass,
                            payload_cog=s.payload_cog, axis=s.times, axis_label="time (s)")
