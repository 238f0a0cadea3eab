"""Figures of the workspace study and of the preload trade-off (matplotlib, imported lazily).

- :func:`plot_workspace_slices`: per eta, x-y slices of the feasible region at a
  few heights, coloured by margin, stiffness and holding power (rows);
  positions that are infeasible for some orientation of the grid are left
  blank, the colour is the worst value over the orientations.
- :func:`plot_preload_tradeoff`: "what preload buys and what it costs":
  stiffness and holding power along a path per eta, and the mean stiffness
  against the mean power per eta.

Figures are built with :class:`matplotlib.figure.Figure` (no pyplot state, no
GUI backend needed).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from cablerobot.analysis import WorkspaceResult
from cablerobot.studies.workspace import PreloadTradeoff

__all__ = ["QUANTITIES", "plot_preload_tradeoff", "plot_workspace_slices", "save_workspace_figures"]

Quantity = Literal["margin", "stiffness", "power"]
#: quantity -> (label, reduction over orientations: worst value)
QUANTITIES: dict[str, tuple[str, str]] = {
    "margin": ("margin (N)", "min"),
    "stiffness": ("stiffness, worst direction (N/m)", "min"),
    "power": ("holding power (W)", "max"),
}


#: margins (N) smaller than this are drawn as 0 (rounding noise of forces on a limit)
MARGIN_DISPLAY_TOL = 1e-6


def _figure(**kw: Any) -> Any:
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("figures need matplotlib: pip install 'cablerobot[plot]'") from exc
    return Figure(**kw)


def _worst(result: WorkspaceResult, quantity: str, e: int) -> np.ndarray:
    """(*positions) array of the worst value over orientations, NaN where some orientation is infeasible."""
    values = getattr(result, quantity)[e]
    if quantity == "margin":  # forces on a limit give margins of +-1e-13 N: show them as 0
        values = np.where(np.abs(values) < MARGIN_DISPLAY_TOL, 0.0, values)
    feas = np.all(result.feasible[e], axis=0)
    red = np.min if QUANTITIES[quantity][1] == "min" else np.max
    out = red(np.where(result.feasible[e], values, np.inf if red is np.min else -np.inf), axis=0)
    return np.where(feas, out, np.nan)


def _slice_indices(k: int, count: int) -> list[int]:
    if k <= count:
        return list(range(k))
    return sorted({round(v) for v in np.linspace(0, k - 1, count)})


def plot_workspace_slices(
    result: WorkspaceResult,
    eta_index: int = 0,
    quantities: Sequence[Quantity] = ("margin", "stiffness", "power"),
    max_slices: int = 4,
) -> Any:
    """x-y slices of the workspace for one eta, one row per quantity.

    Parameters
    ----------
    result : WorkspaceResult
    eta_index : int
        Which eta of ``result.etas``.
    quantities : sequence of {"margin", "stiffness", "power"}
    max_slices : int
        Most z levels shown (evenly picked; planar robots have one slice).

    Returns
    -------
    matplotlib.figure.Figure
    """
    for q in quantities:
        if q not in QUANTITIES:
            raise ValueError(f"quantity must be one of {sorted(QUANTITIES)}, got {q!r}")
    if not 0 <= eta_index < result.etas.size:
        raise ValueError(f"eta_index {eta_index} out of range for {result.etas.size} etas")
    grid = result.grid
    x, y = grid.axes[0], grid.axes[1]
    zs = _slice_indices(grid.axes[2].size, max_slices) if len(grid.axes) == 3 else [None]
    nr, nc = len(quantities), len(zs)
    fig = _figure(figsize=(3.2 * nc + 1.0, 2.9 * nr), layout="constrained")
    axes = np.asarray(fig.subplots(nr, nc, squeeze=False, sharex=True, sharey=True))
    for r, q in enumerate(quantities):
        data = _worst(result, q, eta_index)
        finite = data[np.isfinite(data)]
        vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        if vmin == vmax:
            vmin, vmax = vmin - 0.5, vmax + 0.5
        mesh = None
        for c, k in enumerate(zs):
            ax = axes[r, c]
            sl = data if k is None else data[..., k]
            if x.size > 1 and y.size > 1:
                mesh = ax.pcolormesh(x, y, np.ma.masked_invalid(sl).T, shading="nearest", vmin=vmin,
                                     vmax=vmax, cmap="viridis")
            else:  # a line of points: draw them as a scatter
                xx, yy = np.meshgrid(x, y, indexing="ij")
                mesh = ax.scatter(xx.ravel(), yy.ravel(), c=np.ma.masked_invalid(sl).ravel(), vmin=vmin,
                                  vmax=vmax, cmap="viridis", s=12)
            title = QUANTITIES[q][0].split(" (")[0] if k is None else f"z = {grid.axes[2][k]:.3g} m"
            ax.set_title(title, fontsize=9)
            ax.set_aspect("equal")
            if r == nr - 1:
                ax.set_xlabel("x (m)")
            if c == 0:
                ax.set_ylabel("y (m)")
        if mesh is not None:
            fig.colorbar(mesh, ax=list(axes[r]), label=QUANTITIES[q][0], shrink=0.9)
    fig.suptitle(f"workspace, eta = {result.etas[eta_index]:.3g}, payload {result.payload_mass:g} kg "
                 f"(blank: infeasible)", fontsize=10)
    return fig


def save_workspace_figures(result: WorkspaceResult, out: str | Path, fmt: str = "png") -> list[Path]:
    """One slice figure per eta (``slices_eta<eta>.<fmt>``); returns the files written."""
    out = Path(out)
    files = []
    for e, eta in enumerate(result.etas):
        fig = plot_workspace_slices(result, e)
        path = out / f"slices_eta{eta:.2f}.{fmt}"
        fig.savefig(path, dpi=110)
        files.append(path)
    return files


def plot_preload_tradeoff(
    tradeoffs: PreloadTradeoff | Sequence[PreloadTradeoff],
    labels: Sequence[str] | None = None,
) -> Any:
    """"What preload buys and what it costs": stiffness and holding power per eta.

    Parameters
    ----------
    tradeoffs : PreloadTradeoff or sequence of them
        One per path (e.g. the vertical path and a handling trajectory).
    labels : sequence of str, optional
        Names of the paths for the legend of the right panel.

    Returns
    -------
    matplotlib.figure.Figure
        Left: stiffness along the (first) path per eta; middle: holding power
        along it; right: mean stiffness against mean power per eta, one curve
        per path.
    """
    items = [tradeoffs] if isinstance(tradeoffs, PreloadTradeoff) else list(tradeoffs)
    if not items:
        raise ValueError("need at least one PreloadTradeoff")
    names = list(labels) if labels is not None else [f"path {i + 1}" for i in range(len(items))]
    if len(names) != len(items):
        raise ValueError(f"got {len(names)} labels for {len(items)} paths")
    fig = _figure(figsize=(13.0, 3.8), layout="constrained")
    a1, a2, a3 = fig.subplots(1, 3)
    first = items[0]
    from matplotlib import colormaps

    cmap = colormaps["plasma"]
    for j, eta in enumerate(first.etas):
        color = cmap(0.85 * j / max(1, first.etas.size - 1))
        a1.plot(first.axis, first.stiffness[j] / 1e3, color=color, label=f"eta = {eta:.2f}")
        a2.plot(first.axis, first.power[j], color=color)
    a1.set_xlabel(first.axis_label)
    a1.set_ylabel("stiffness, worst direction (kN/m)")
    a1.set_title("what preload buys", fontsize=10)
    a1.legend(fontsize=8)
    a2.set_xlabel(first.axis_label)
    a2.set_ylabel("holding power (W)")
    a2.set_title("what it costs", fontsize=10)
    for tr, name in zip(items, names, strict=True):
        ks, ps = [], []
        for j in range(tr.etas.size):
            ok = tr.feasible[j]
            ks.append(np.mean(tr.stiffness[j][ok]) / 1e3 if ok.any() else np.nan)
            ps.append(np.mean(tr.power[j][ok]) if ok.any() else np.nan)
        a3.plot(ps, ks, "o-", label=name)
        for eta, p, k in zip(tr.etas, ps, ks, strict=True):
            if np.isfinite(p) and np.isfinite(k):
                a3.annotate(f"{eta:.2f}", (p, k), textcoords="offset points", xytext=(4, -10), fontsize=7)
    a3.set_xlabel("mean holding power (W)")
    a3.set_ylabel("mean stiffness (kN/m)")
    a3.set_title("trade-off per eta (labels: eta)", fontsize=10)
    a3.legend(fontsize=8)
    fig.suptitle("What preload buys and what it costs", fontsize=11)
    return fig
