"""Robot description, validation, file formats and bundled robots."""

from cablerobot.model.robot import MOTION_PATTERNS, MotionPattern, Robot

__all__ = ["MOTION_PATTERNS", "MotionPattern", "Robot"]
