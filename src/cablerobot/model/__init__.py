"""Robot description, validation, file formats and bundled robots."""

from cablerobot.model.obstacles import BoxObstacle, MeshObstacle, TriangleMesh
from cablerobot.model.robot import MOTION_PATTERNS, MotionPattern, Robot

__all__ = ["MOTION_PATTERNS", "BoxObstacle", "MeshObstacle", "MotionPattern", "Robot", "TriangleMesh"]
