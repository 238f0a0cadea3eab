"""Statics: wrenches, nullspace extension, preload optimisation, closed forms, feasibility.

Public names are re-exported by ``cablerobot/__init__.py``.
"""

from cablerobot.statics.closed_form import closed_form_forces
from cablerobot.statics.distributions import DistributionResult, force_distribution
from cablerobot.statics.dynamics import cable_accelerations, cable_velocities, dynamic_wrench, path_dynamics
from cablerobot.statics.exact import FEAS_RTOL, ExactPreload, minimax_forces, preload_exact, project_preload
from cablerobot.statics.feasibility import force_distribution_exists
from cablerobot.statics.nullspace import (
    RANK_TOL,
    advanced_structure_matrix,
    align_nullspace,
    inverse_advanced_structure_matrix,
    nullspace,
    pseudo_inverse_and_nullspace,
    pseudo_inverse_and_nullspace_qr,
)
from cablerobot.statics.planner import KinematicsPlanner, PlannerResult, PreloadPlanner
from cablerobot.statics.preload import SCIPY_RTOL, eta_has_effect, preload_forces
from cablerobot.statics.result import STATUS_CODES, PreloadResult
from cablerobot.statics.topp import ToppResult, time_optimal_timing
from cablerobot.statics.wrench import gravity_wrench

__all__ = [
    "FEAS_RTOL",
    "RANK_TOL",
    "SCIPY_RTOL",
    "STATUS_CODES",
    "DistributionResult",
    "ExactPreload",
    "KinematicsPlanner",
    "PlannerResult",
    "PreloadPlanner",
    "PreloadResult",
    "ToppResult",
    "advanced_structure_matrix",
    "align_nullspace",
    "cable_accelerations",
    "cable_velocities",
    "closed_form_forces",
    "dynamic_wrench",
    "eta_has_effect",
    "force_distribution",
    "force_distribution_exists",
    "gravity_wrench",
    "inverse_advanced_structure_matrix",
    "minimax_forces",
    "nullspace",
    "path_dynamics",
    "preload_exact",
    "preload_forces",
    "project_preload",
    "pseudo_inverse_and_nullspace",
    "pseudo_inverse_and_nullspace_qr",
    "time_optimal_timing",
]
