"""cablerobot: cable-driven parallel robots with adaptive preload control.

The public API is re-exported here; modules below are implementation.
"""

# Layers above the kinematics re-export their public names through their own ``__all__``.
from cablerobot import analysis as _analysis
from cablerobot import control as _control
from cablerobot import simulation as _simulation
from cablerobot import statics as _statics
from cablerobot.analysis import *  # noqa: F403
from cablerobot.control import *  # noqa: F403
from cablerobot.errors import (
    CableRobotError,
    InfeasibleError,
    ModelError,
    PlantDivergedError,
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
from cablerobot.simulation import *  # noqa: F403
from cablerobot.statics import *  # noqa: F403

__version__ = "0.1.0"

__all__ = [
    "CableGeometry",
    "CableRobotError",
    "ForwardKinematicsResult",
    "InfeasibleError",
    "ModelError",
    "PlantDivergedError",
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
    *_statics.__all__,
    *_analysis.__all__,
    *_control.__all__,
    *_simulation.__all__,
]
