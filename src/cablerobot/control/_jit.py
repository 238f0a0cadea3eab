"""Lazy, optional numba compilation of the control and simulation loop kernels.

Kernels are written as plain Python loops over arrays. :func:`compiled`
compiles them with ``numba.njit(cache=True)`` on first use (through
:func:`cablerobot.kinematics.fast.jit_kernels`, so that calls between kernels
resolve to compiled code) when numba is installed and not disabled by
``CABLEROBOT_DISABLE_NUMBA=1``; otherwise it returns the Python functions,
which give the same numbers but run far slower than real time.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from cablerobot.kinematics.fast import jit_kernels, numba_available

__all__ = ["compiled"]

_CACHE: dict[tuple[str, tuple[str, ...]], dict[str, Callable[..., Any]]] = {}


def compiled(namespace: dict[str, Any], names: Sequence[str]) -> dict[str, Callable[..., Any]]:
    """Kernels ``names`` of the module whose ``globals()`` is ``namespace``, compiled if possible.

    Parameters
    ----------
    namespace : dict
        Module globals holding the kernels (callees must be listed before callers,
        including kernels imported from other modules).
    names : sequence of str

    Returns
    -------
    dict
        Name -> callable (numba dispatcher or the plain function).
    """
    key = (str(namespace.get("__name__")), tuple(names))
    if key not in _CACHE:
        if numba_available():
            _CACHE[key] = jit_kernels(namespace, names)
        else:
            _CACHE[key] = {name: namespace[name] for name in names}
    return _CACHE[key]
