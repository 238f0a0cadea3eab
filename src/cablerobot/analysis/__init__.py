"""analysis layer: stiffness, energy and the wrench-feasible workspace.

Public names are re-exported by ``cablerobot/__init__.py``.
"""

from cablerobot.analysis.energy import copper_losses, motor_currents, motor_torques, path_energy
from cablerobot.analysis.stiffness import cable_stiffnesses, stiffness_matrix, stiffness_matrix_from_geometry
from cablerobot.analysis.stiffness_figures import (
    DEFAULT_TEST_FORCE,
    compliance_displacement,
    mass_matrix,
    natural_frequencies,
    smallest_stiffness,
    translational_stiffness,
)

__all__ = [
    "DEFAULT_TEST_FORCE",
    "cable_stiffnesses",
    "compliance_displacement",
    "copper_losses",
    "mass_matrix",
    "motor_currents",
    "motor_torques",
    "natural_frequencies",
    "path_energy",
    "smallest_stiffness",
    "stiffness_matrix",
    "stiffness_matrix_from_geometry",
    "translational_stiffness",
]
