"""The sample readings of an export: a closed-loop run of the exported controller, every cycle recorded.

``cablerobot export-c`` writes ``samples.csv`` (the host's input, one row per control cycle: ``t``, the
target pose, ``eta``, the raw encoder angles ``phi`` and force readings ``f_meas``) and
``samples_expected.csv`` (the Python controller's commands of the same cycles), so that the host
command of ``INTEGRATION.md`` runs as written and ``export-c --check``
(:func:`cablerobot.deploy.check.check_export`) can compare the host's commands with Python's.

:func:`simulate_samples` runs :func:`cablerobot.simulation.run_handling` (plant, sensors, model
mismatch, the scenario's timeline) with **the exported controller**: the controller of every cycle is
:func:`cablerobot.control.parameters.build_controller` of the export's
:class:`~cablerobot.deploy.parameters.ControllerParameters` (``run_handling(..., parameters=...)``), not
the one it would derive from the scenario's ``[controller]`` section, and a recording wrapper
(``wrap=``) keeps what the controller got and commanded every cycle (the simulation log keeps only every
``log_interval``).

The scenario (:func:`sample_scenario`): a given one (a file that leaves the whole task out gets the
task derived for the robot, :func:`~cablerobot.simulation.robot_scenario.complete_scenario`); else the
bundled ``handling_short`` on copacabana (the bundled robot or a file with the same model) and the
handling task generated for any other spatial robot
(:func:`~cablerobot.simulation.robot_scenario.scenario_for_robot`). Planar and point-mass robots have
no handling task (the simulation is spatial): :class:`~cablerobot.errors.ScenarioError`, one line.
"""

from __future__ import annotations

import io
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cablerobot.atomic import atomic_write_text
from cablerobot.deploy.header import POSE_NAMES
from cablerobot.errors import ScenarioError
from cablerobot.model.robot import Robot
from cablerobot.simulation.scenario import Scenario, load_scenario

__all__ = [
    "DEFAULT_SCENARIO",
    "EXPECTED_FILE",
    "SAMPLES_FILE",
    "SAMPLE_DURATION",
    "Samples",
    "expected_header",
    "sample_scenario",
    "samples_csv_text",
    "samples_header",
    "simulate_samples",
    "write_expected_csv",
    "write_samples_csv",
]

#: simulated time of the samples (s): the first move of the handling task starts at 1 s
SAMPLE_DURATION = 3.0
#: the bundled scenario of the bundled copacabana
DEFAULT_SCENARIO = "handling_short"
#: the host's input in the export folder (the file INTEGRATION.md's command reads)
SAMPLES_FILE = "samples.csv"
#: the Python controller's commands of the same cycles (what ``export-c --check`` compares with)
EXPECTED_FILE = "samples_expected.csv"

#: one run at a time replaces the runner's controller factory


@dataclass(frozen=True, eq=False)
class Samples:
    """Every control cycle of a closed-loop run: what the controller got and what it commanded.

    ``K`` cycles, ``m`` cables, ``p`` pose components (the robot's pose size); row ``k`` is the cycle
    at ``t[k]``, column ``i`` cable ``i + 1``.

    Attributes
    ----------
    t : (K,) ndarray, s
    target_pose : (K, p) ndarray, m and rad
        The target pose the controller used (``y_tar``).
    eta : (K,) ndarray
        The preload parameter it used.
    motor_angles : (K, m) ndarray, rad
        The raw (quantised) encoder angles it got (``phi``).
    forces_measured : (K, m) ndarray, N
        The raw force readings it got (``f_meas``).
    omega : (K, m) ndarray, rad/s
        Its motor speed commands.
    feasible : (K,) ndarray of bool
        APC: the preload was feasible (STD: True).
    std_mode : (K,) ndarray of bool
        APC ran as STD (its fallback).
    controller : {"apc", "std"}
    scenario : str
        The scenario's name.
    robot : str
        The robot's name.
    pose_names : tuple of str
    wall_time : float, s
        Wall time of the whole run (plant, controller, recording).
    events : tuple of ControlEvent
        The controller's findings and reactions (the supervisor's list).
    log : SimulationLog
        The run's log (every ``log_interval``).
    final_controller : object
        The run's controller after the last cycle.
    """

    t: np.ndarray
    target_pose: np.ndarray
    eta: np.ndarray
    motor_angles: np.ndarray
    forces_measured: np.ndarray
    omega: np.ndarray
    feasible: np.ndarray
    std_mode: np.ndarray
    controller: str
    scenario: str
    robot: str
    pose_names: tuple[str, ...]
    wall_time: float
    events: tuple[Any, ...] = ()
    log: Any = field(default=None, repr=False)
    final_controller: Any = field(default=None, repr=False)

    @property
    def cycles(self) -> int:
        """Number of control cycles ``K``."""
        return int(self.t.size)

    @property
    def m(self) -> int:
        """Number of cables."""
        return int(self.omega.shape[1])

    @property
    def duration(self) -> float:
        """Simulated time (s): cycles times the control period."""
        return float(self.log.duration) if self.log is not None else float(self.t[-1] - self.t[0])

    def csv_text(self) -> str:
        """``samples.csv``: the host's input (:func:`samples_csv_text` of the recorded cycles)."""
        return samples_csv_text(self.t, self.target_pose, self.eta, self.motor_angles, self.forces_measured,
                                self.pose_names)  # fmt: skip

    def expected_csv_text(self) -> str:
        """``samples_expected.csv``: ``t, omega_1 .. omega_m`` of every cycle (exact doubles)."""
        return _table(expected_header(self.m), np.column_stack([self.t, self.omega]))


def samples_header(pose_names: Sequence[str], m: int) -> list[str]:
    """Columns of ``samples.csv``: ``t``, the pose's components, ``eta``, ``phi_1 .. phi_m``,
    ``f_1 .. f_m`` (the layout ``main.c`` reads; its header line is skipped)."""
    return ["t", *pose_names, "eta", *(f"phi_{i + 1}" for i in range(m)), *(f"f_{i + 1}" for i in range(m))]


def samples_csv_text(
    t: np.ndarray,
    target_pose: np.ndarray,
    eta: np.ndarray,
    motor_angles: np.ndarray,
    forces_measured: np.ndarray,
    pose_names: Sequence[str] | None = None,
) -> str:
    """The host's input CSV of readings: :func:`samples_header`, then one row per cycle (exact doubles).

    Parameters
    ----------
    t : (K,) s
    target_pose : (K, p) m, rad
    eta : (K,)
    motor_angles : (K, m) rad
        Raw encoder angles (NaN is written as ``nan``, which ``cr_host`` reads).
    forces_measured : (K, m) N
    pose_names : sequence of str, optional
        Column names of the pose (default ``y_1 .. y_p``).
    """
    pose = np.atleast_2d(np.asarray(target_pose, dtype=float))
    phi = np.atleast_2d(np.asarray(motor_angles, dtype=float))
    names = tuple(pose_names) if pose_names is not None else tuple(f"y_{j + 1}" for j in range(pose.shape[1]))
    rows = np.column_stack([t, pose, eta, phi, forces_measured])
    return _table(samples_header(names, phi.shape[1]), rows)


def expected_header(m: int) -> list[str]:
    """Columns of ``samples_expected.csv``: ``t, omega_1 .. omega_m`` (as the first of ``cr_host``'s)."""
    return ["t", *(f"omega_{i + 1}" for i in range(m))]


def _table(header: list[str], rows: np.ndarray) -> str:
    buf = io.StringIO()
    np.savetxt(buf, rows, fmt="%.17g", delimiter=",", header=",".join(header), comments="")
    return buf.getvalue()


def write_samples_csv(path: str | Path, samples: Samples) -> Path:
    """Write :meth:`Samples.csv_text` to ``path``; returns the path."""
    return atomic_write_text(path, samples.csv_text())


def write_expected_csv(path: str | Path, samples: Samples) -> Path:
    """Write :meth:`Samples.expected_csv_text` to ``path``; returns the path."""
    return atomic_write_text(path, samples.expected_csv_text())


def sample_scenario(robot: Robot, scenario: Scenario | str | Path | None = None) -> Scenario:
    """The scenario the samples of ``robot`` are simulated with (see the module docstring).

    Parameters
    ----------
    robot : Robot
    scenario : Scenario, bundled name, path or None
        The export's scenario, if any.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        No handling task for this robot: not spatial (3R3T), or none can be derived
        (:func:`~cablerobot.simulation.robot_scenario.scenario_for_robot`'s one line).
    """
    if robot.motion_pattern != "3R3T":
        raise ScenarioError(
            f"robot {robot.name!r} is {robot.motion_pattern}: the closed-loop simulation (run_handling) "
            "needs a spatial robot (3R3T)"
        )
    from cablerobot.simulation.robot_scenario import complete_scenario, scenario_for_robot

    if scenario is not None:
        sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        if str(sc.source or "").startswith("<bundled "):
            return sc
        return complete_scenario(sc, robot)[0]
    from cablerobot.model.identity import same_robot
    from cablerobot.model.io import load_robot

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bundled = load_robot("copacabana")
    if same_robot(robot, bundled):
        return load_scenario(DEFAULT_SCENARIO)
    return scenario_for_robot(robot)[0]


class _Recorder:
    """Wraps a controller: every cycle's readings, target, eta and command (a copy each)."""

    def __init__(self, ctl: Any) -> None:
        self.__dict__["_ctl"] = ctl
        self.__dict__["rows"] = []

    def step(self, t: float, enc: np.ndarray, fmeas: np.ndarray) -> np.ndarray:
        ctl = self._ctl
        omega = ctl.step(t, enc, fmeas)
        std_mode = bool(getattr(ctl, "std_mode", False))
        self.rows.append((t, np.array(ctl.target_pose), ctl.eta, np.array(enc), np.array(fmeas),
                          np.array(omega), bool(ctl.feasible), std_mode))  # fmt: skip
        return omega

    def __getattr__(self, name: str) -> Any:
        return getattr(self._ctl, name)


def simulate_samples(
    robot: Robot,
    parameters: Any,
    scenario: Scenario | str | Path | None = None,
    *,
    duration: float | None = SAMPLE_DURATION,
    seed: int | None = None,
) -> Samples:
    """A closed-loop run of the controller of ``parameters`` on ``robot``, every cycle recorded.

    Parameters
    ----------
    robot : Robot
        The controller's model (the exported robot).
    parameters : ControllerParameters
        The export's parameters (:func:`cablerobot.deploy.parameters.controller_parameters`, or any
        object with the fields :func:`cablerobot.control.parameters.build_controller` reads): the
        controller of the run is ``build_controller(robot, reference, parameters)``.
    scenario : Scenario, bundled name, path or None
        The task (plant, sensors, trajectory, eta, object, faults); None: :func:`sample_scenario`.
        A given scenario is used as it is (its ``[controller]`` section is not: ``parameters`` are);
        its ``control_period`` is set to ``parameters.dt`` where they differ.
    duration : float or None, s
        Simulate the first ``duration`` seconds (None: the whole scenario).
    seed : int, optional
        Overrides the scenario's seed.

    Returns
    -------
    Samples

    Raises
    ------
    ScenarioError
        No handling task for this robot (:func:`sample_scenario`), a bad duration.
    PoseError, ModelError
        As :func:`cablerobot.simulation.run_handling` (a plant that leaves its geometry or diverges).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> from cablerobot.deploy.parameters import controller_parameters
    >>> robot = load_robot("copacabana")
    >>> s = simulate_samples(robot, controller_parameters(robot), duration=0.05)
    >>> s.cycles, s.motor_angles.shape, s.omega.shape
    (50, (50, 8), (50, 8))
    """
    from cablerobot.simulation.runner import run_handling

    if scenario is None:
        sc = sample_scenario(robot)
    elif isinstance(scenario, Scenario):
        sc = scenario
    else:
        sc = load_scenario(scenario)
    dt = float(parameters.dt)
    if sc.control_period != dt:
        sc = sc.with_changes(control_period=dt, log_interval=max(sc.log_interval, dt))
    made: list[_Recorder] = []

    def record(ctl: Any) -> Any:
        rec = _Recorder(ctl)
        made.append(rec)
        return rec

    t0 = time.perf_counter()
    log = run_handling(robot, sc, parameters.controller, seed=seed, duration=duration, parameters=parameters,
                       wrap=record)  # fmt: skip
    wall = time.perf_counter() - t0
    # the run's controller is the one that stepped every cycle (the runner's second one only warms up)
    rec = next((r for r in made if len(r.rows) == log.step_times.size), None)
    if rec is None:  # pragma: no cover - the runner changed how it builds its controller
        raise RuntimeError("simulate_samples: no recorded controller stepped every cycle of the run")
    cols = list(zip(*rec.rows, strict=True))
    names = POSE_NAMES[robot.motion_pattern]
    return Samples(
        t=np.array(cols[0], dtype=float), target_pose=np.array(cols[1], dtype=float),
        eta=np.array(cols[2], dtype=float), motor_angles=np.array(cols[3], dtype=float),
        forces_measured=np.array(cols[4], dtype=float), omega=np.array(cols[5], dtype=float),
        feasible=np.array(cols[6], dtype=bool), std_mode=np.array(cols[7], dtype=bool),
        controller=str(parameters.controller), scenario=sc.name, robot=robot.name, pose_names=names,
        wall_time=wall, events=tuple(rec._ctl.events), log=log, final_controller=rec._ctl,
    )  # fmt: skip
