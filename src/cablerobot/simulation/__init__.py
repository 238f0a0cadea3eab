"""simulation layer: plant, model mismatch, trajectories, scenarios and the closed-loop runner.

Public names are re-exported by ``cablerobot/__init__.py``.
"""

from cablerobot.simulation.mismatch import Mismatch, perturbed_robot
from cablerobot.simulation.plant import Payload, Plant, PlantOptions, static_distribution
from cablerobot.simulation.runner import CONTROLLERS, SimulationLog, load_log, run_handling
from cablerobot.simulation.scenario import Scenario, bundled_scenarios, load_scenario, scenario_from_dict
from cablerobot.simulation.trajectory import EtaSchedule, Phase, Trajectory, quintic

__all__ = [
    "CONTROLLERS",
    "EtaSchedule",
    "Mismatch",
    "Payload",
    "Phase",
    "Plant",
    "PlantOptions",
    "Scenario",
    "SimulationLog",
    "Trajectory",
    "bundled_scenarios",
    "load_log",
    "load_scenario",
    "perturbed_robot",
    "quintic",
    "run_handling",
    "scenario_from_dict",
    "static_distribution",
]
