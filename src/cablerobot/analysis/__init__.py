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
from cablerobot.analysis.workspace_hull import (
    MissingExtraError,
    WorkspaceIntervals,
    WorkspaceMesh,
    WorkspaceOutline,
    grid_volume,
    workspace_intervals,
    workspace_mesh,
    workspace_outline,
)
from cablerobot.analysis.workspace_run import WorkspaceInterrupted, open_workspace_run, run_workspace
from cablerobot.analysis.wrench_sets import WrenchSet, capacity_margin, wrench_closure, wrench_set_feasible

__all__ = [
    "DEFAULT_CHUNK",
    "DEFAULT_TEST_FORCE",
    "InterferenceResult",
    "MissingExtraError",
    "SchedulerError",
    "SlackReserve",
    "WorkspaceEstimate",
    "WorkspaceGrid",
    "WorkspaceInterrupted",
    "WorkspaceIntervals",
    "WorkspaceMesh",
    "WorkspaceOutline",
    "WorkspaceResult",
    "WrenchSet",
    "cable_stiffnesses",
    "capacity_margin",
    "check_interference",
    "compliance_displacement",
    "compute_workspace",
    "connect_scheduler",
    "copper_losses",
    "disturbance_force_map",
    "estimate_workspace",
    "evaluate_poses",
    "grid_volume",
    "mass_matrix",
    "motor_currents",
    "motor_torques",
    "natural_frequencies",
    "open_workspace_run",
    "path_energy",
    "run_workspace",
    "slack_reserve",
    "smallest_stiffness",
    "stiffness_matrix",
    "stiffness_matrix_from_geometry",
    "translational_stiffness",
    "workspace_intervals",
    "workspace_mesh",
    "workspace_outline",
    "wrench_closure",
    "wrench_set_feasible",
]
