"""cablerobot: cable-driven parallel robots with adaptive preload control.

The public API is re-exported here; modules below are implementation.
"""

from cablerobot.errors import (
    CableRobotError,
    InfeasibleError,
    ModelError,
    PoseError,
    ScenarioError,
)
from cablerobot.kinematics import (
    CableGeometry,
    ForwardKinematicsResult,
    cable_geometry,
    cable_lengths,
    euler_rate_matrix,
    forward_kinematics,
    forward_kinematics_from_motor_angles,
    full_poses,
    lengths_from_motor_angles,
    motor_angles_from_lengths,
    rotation_matrix,
    structure_matrix,
)
from cablerobot.model import Robot
from cablerobot.model.io import bundled_robots, load_robot, save_robot

__version__ = "0.1.0"

__all__ = [
    "CableGeometry",
    "CableRobotError",
    "ForwardKinematicsResult",
    "InfeasibleError",
    "ModelError",
    "PoseError",
    "Robot",
    "ScenarioError",
    "__version__",
    "bundled_robots",
    "cable_geometry",
    "cable_lengths",
    "euler_rate_matrix",
    "forward_kinematics",
    "forward_kinematics_from_motor_angles",
    "full_poses",
    "lengths_from_motor_angles",
    "load_robot",
    "motor_angles_from_lengths",
    "rotation_matrix",
    "save_robot",
    "structure_matrix",
]
