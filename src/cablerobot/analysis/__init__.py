"""analysis layer: stiffness, energy and the wrench-feasible workspace.

Public names are re-exported by ``cablerobot/__init__.py``.
"""

from cablerobot.analysis.energy import copper_losses, motor_currents, motor_torques, path_energy
from cablerobot.analysis.interference import InterferenceResult, check_interference
from cablerobot.analysis.stiffness import cable_stiffnesses, stiffness_matrix, stiffness_matrix_from_geometry
from cablerobot.analysis.stiffness_figures import (
    DEFAULT_TEST_FORCE,
    SlackReserve,
    compliance_displacement,
    disturbance_force_map,
    mass_matrix,
    natural_frequencies,
    slack_reserve,
    smallest_stiffness,
    translational_stiffness,
)
from cablerobot.analysis.workspace import (
    DEFAULT_CHUNK,
    SchedulerError,
    WorkspaceEstimate,
    WorkspaceResult,
    compute_workspace,
    connect_scheduler,
    estimate_workspace,
    evaluate_poses,
)
from cablerobot.analysis.workspace_grid import WorkspaceGrid

__all__ = [
    "DEFAULT_CHUNK",
    "DEFAULT_TEST_FORCE",
    "InterferenceResult",
    "SchedulerError",
    "SlackReserve",
    "WorkspaceEstimate",
    "WorkspaceGrid",
    "WorkspaceResult",
    "cable_stiffnesses",
    "check_interference",
    "compliance_displacement",
    "compute_workspace",
    "connect_scheduler",
    "copper_losses",
    "disturbance_force_map",
    "estimate_workspace",
    "evaluate_poses",
    "mass_matrix",
    "motor_currents",
    "motor_torques",
    "natural_frequencies",
    "path_energy",
    "slack_reserve",
    "smallest_stiffness",
    "stiffness_matrix",
    "stiffness_matrix_from_geometry",
    "translational_stiffness",
]
