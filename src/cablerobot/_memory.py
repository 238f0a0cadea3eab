"""Peak Python memory of a call (tracemalloc), for the up-front estimates of long commands.

Lowest layer: imports nothing of the package.
"""

from __future__ import annotations

import tracemalloc
from collections.abc import Callable
from typing import Any

__all__ = ["traced_peak"]


def traced_peak(fn: Callable[[], Any]) -> tuple[Any, int]:
    """``fn()`` and the peak of the memory it allocated through Python's allocators (bytes).

    Starts :mod:`tracemalloc` unless it is running already (then only its peak is reset), and stops it
    again afterwards in that case; exceptions of ``fn`` pass through.
    """
    was_tracing = tracemalloc.is_tracing()
    if not was_tracing:
        tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        out = fn()
        return out, int(tracemalloc.get_traced_memory()[1] - base)
    finally:
        if not was_tracing:
            tracemalloc.stop()
