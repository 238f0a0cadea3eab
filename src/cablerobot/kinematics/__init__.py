"""Kinematics: poses, inverse kinematics with pulleys, structure matrix, forward kinematics, drives."""

from cablerobot.kinematics.drives import lengths_from_motor_angles, motor_angles_from_lengths
from cablerobot.kinematics.forward import (
    ForwardKinematicsResult,
    box_guess,
    forward_kinematics,
    forward_kinematics_from_motor_angles,
)
from cablerobot.kinematics.inverse import (
    SWIVEL_TOL,
    CableGeometry,
    cable_geometry,
    cable_lengths,
    structure_matrix,
    structure_matrix_from_geometry,
)
from cablerobot.kinematics.poses import euler_rate_matrix, full_poses, reduce_poses, rotation_matrix

__all__ = [
    "SWIVEL_TOL",
    "CableGeometry",
    "ForwardKinematicsResult",
    "box_guess",
    "cable_geometry",
    "cable_lengths",
    "euler_rate_matrix",
    "forward_kinematics",
    "forward_kinematics_from_motor_angles",
    "full_poses",
    "lengths_from_motor_angles",
    "motor_angles_from_lengths",
    "reduce_poses",
    "rotation_matrix",
    "structure_matrix",
    "structure_matrix_from_geometry",
]
