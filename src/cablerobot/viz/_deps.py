"""Lazy imports of the optional plotting libraries, with errors that name the extra to install."""

from __future__ import annotations

from types import ModuleType

__all__ = ["require_matplotlib", "require_plotly"]


def require_plotly() -> ModuleType:
    """``plotly.graph_objects``, or an ImportError that names the ``view`` extra.

    Raises
    ------
    ImportError
        If plotly is not installed.
    """
    try:
        import plotly.graph_objects as go
    except ImportError as exc:
        raise ImportError(
            'the 3-D view needs plotly, which is not installed: pip install "cablerobot[view]" '
            "(or pip install plotly)"
        ) from exc
    return go


def require_matplotlib() -> ModuleType:
    """``matplotlib.pyplot`` on the non-interactive Agg backend, or an ImportError naming the extra.

    Raises
    ------
    ImportError
        If matplotlib is not installed.
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise ImportError(
            'the PNG view needs matplotlib, which is not installed: pip install "cablerobot[plot]"'
        ) from exc
    return plt
