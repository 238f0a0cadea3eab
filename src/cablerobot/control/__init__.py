"""control layer: position (STD) and adaptive preload (APC) controllers, force PID, reference.

Public names are re-exported by ``cablerobot/__init__.py``.
"""

from cablerobot.control.controllers import ApcController, StdController
from cablerobot.control.force import ForcePID
from cablerobot.control.reference import SampledReference

__all__ = ["ApcController", "ForcePID", "SampledReference", "StdController"]
