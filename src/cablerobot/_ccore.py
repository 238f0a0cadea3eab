"""Loader of the compiled C core ``cablerobot._cr_core`` (built by cffi at ``pip install``).

The extension is optional: ``setup.py`` skips it with one warning where no C compiler works, and
the package then runs its numpy implementation. This module imports the extension once, on
first use (never at package import), and tells which path is active:

* :func:`available` - True if the compiled core is loaded;
* :func:`load` - the extension module (``.ffi``, ``.lib``) or None;
* :func:`warn_fallback` - the one ``UserWarning`` of the fallback, issued once per process on the
  first use of a fast API without the core;
* :func:`serves` - whether the core takes a robot of ``m`` cables (``m <= CR_MAX_CABLES``, 32), with
  the one warning of the fallback where it does not: the prepared APIs (planners, plant,
  controllers) check it once when they are built and run the numpy implementation otherwise.

Set ``CABLEROBOT_DISABLE_CCORE=1`` to force the fallback (e.g. to compare both paths).
"""

from __future__ import annotations

import os
import warnings
from types import ModuleType
from typing import Any

__all__ = [
    "ENV_DISABLE", "PATTERN_CODES", "available", "load", "max_cables", "reason", "serves", "warn_fallback",
]

#: environment variable that disables the compiled core (any value but "" and "0")
ENV_DISABLE = "CABLEROBOT_DISABLE_CCORE"
#: motion pattern -> ``cr_pattern`` code of the core
PATTERN_CODES = {"3R3T": 0, "1R2T": 1, "3T": 2, "2T": 3}

#: loader state: "module" (module or None), "reason" (why not), "warned" (bool), "warned_m" (set of
#: cable counts whose "too many cables" warning was issued)
_STATE: dict[str, Any] = {}


def _import() -> ModuleType:
    from cablerobot import _cr_core  # the cffi extension (absent without a compiler)

    return _cr_core


def load() -> ModuleType | None:
    """The compiled core (attributes ``ffi`` and ``lib``), or None if it is not available.

    The import is attempted once; the result (and the reason of a failure, see :func:`reason`)
    is kept for the process.
    """
    if "module" not in _STATE:
        module = None
        if os.environ.get(ENV_DISABLE, "").strip() not in ("", "0"):
            why = f"disabled by {ENV_DISABLE}"
        else:
            try:
                module = _import()
                why = ""
            except ImportError as exc:  # not built (no compiler at install) or broken
                why = f"cablerobot._cr_core not importable: {exc}"
        _STATE["module"] = module
        _STATE["reason"] = why
    return _STATE["module"]


def available() -> bool:
    """True if the compiled C core is loaded (False: the numpy fallback is used)."""
    return load() is not None


def reason() -> str:
    """Why the compiled core is not used ("" if it is)."""
    load()
    return str(_STATE["reason"])


def warn_fallback(what: str, stacklevel: int = 2) -> None:
    """Issue the fallback's ``UserWarning`` (once per process): ``what`` runs without the C core.

    Parameters
    ----------
    what : str
        The API that falls back, e.g. ``"PreloadPlanner"``.
    stacklevel : int
        As :func:`warnings.warn`, counted from the caller of this function.
    """
    if _STATE.get("warned"):
        return
    _STATE["warned"] = True
    hint = "" if ENV_DISABLE in reason() else ". Reinstall with a C compiler to build it"
    warnings.warn(
        f"{what}: the compiled C core is not available ({reason()}); "
        f"using the slower numpy implementation (same results){hint}",
        UserWarning,
        stacklevel=stacklevel + 1,
    )


def max_cables() -> int:
    """``CR_MAX_CABLES`` of the loaded core (the most cables it takes), 0 without the core."""
    module = load()
    return 0 if module is None else int(module.lib.CR_MAX_CABLES)


def serves(what: str, m: int, robot_name: str | None = None, stacklevel: int = 2) -> bool:
    """True if ``what`` can run on the compiled core for a robot of ``m`` cables.

    Otherwise issue the one warning of its numpy fallback and return False: without the core
    :func:`warn_fallback`; with more cables than ``CR_MAX_CABLES`` a ``UserWarning`` naming ``m`` and
    the cap, once per process and cable count (every prepared API falls back for that robot size,
    one line says it for all of them).

    Parameters
    ----------
    what : str
        The API that asks, e.g. ``"KinematicsPlanner"``.
    m : int
        Number of cables of the robot.
    robot_name : str, optional
        Named in the warning.
    stacklevel : int
        As :func:`warnings.warn`, counted from the caller of this function.
    """
    if load() is None:
        warn_fallback(what, stacklevel=stacklevel + 1)
        return False
    cap = max_cables()
    if m <= cap:
        return True
    done = _STATE.setdefault("warned_m", set())
    if m not in done:
        done.add(m)
        robot = f"robot {robot_name!r} has" if robot_name else "the robot has"
        warnings.warn(
            f"{what}: {robot} m = {m} cables, more than the compiled C core takes (m <= CR_MAX_CABLES = "
            f"{cap}); it and the other prepared APIs run the numpy implementation for it (same results, "
            "slower)",
            UserWarning,
            stacklevel=stacklevel + 1,
        )
    return False
