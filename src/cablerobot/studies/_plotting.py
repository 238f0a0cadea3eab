"""Lazy matplotlib import shared by the figure modules (headless Agg backend)."""

from __future__ import annotations

__all__ = ["import_pyplot"]


def import_pyplot():
    """``matplotlib.pyplot`` on the Agg backend, or an ImportError naming the extra to install."""
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("plotting needs matplotlib: pip install 'cablerobot[plot]'") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
