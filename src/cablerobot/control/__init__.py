"""control layer: position (STD) and adaptive preload (APC) controllers, force PID, reference.

Public names are re-exported by ``cablerobot/__init__.py``.
"""

from cablerobot.control.controllers import ApcController, StdController
from cablerobot.control.force import ForcePID
from cablerobot.control.reference import SampledReference
from cablerobot.control.supervision import EVENT_KINDS, ControlEvent, Supervisor, SupervisorOptions

__all__ = [
    "EVENT_KINDS",
    "ApcController",
    "ControlEvent",
    "ForcePID",
    "SampledReference",
    "StdController",
    "Supervisor",
    "SupervisorOptions",
]
