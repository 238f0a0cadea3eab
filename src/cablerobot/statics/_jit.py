"""Access to the statics loop kernels: numba-compiled (lazily, cached) or plain Python."""

from __future__ import annotations

from typing import Any

from cablerobot.kinematics.fast import jit_kernels, resolve_backend
from cablerobot.statics import _loops

__all__ = ["kernels"]

_STATE: dict[str, Any] = {}


def kernels(backend: str) -> dict[str, Any]:
    """Kernel name -> callable for ``backend`` (``"auto"``, ``"numba"`` or ``"numpy"``).

    The numpy backend gets the plain-Python loop functions (used where no
    vectorised numpy version exists, e.g. the dual active set for rho >= 3).
    """
    if resolve_backend(backend) == "numba":
        if "numba" not in _STATE:
            _STATE["numba"] = jit_kernels(vars(_loops), _loops.KERNELS)
        return _STATE["numba"]
    return _loops.PY_KERNELS
