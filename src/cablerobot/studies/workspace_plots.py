"""Figures of the workspace study and of the preload trade-off (matplotlib, imported lazily).

- :func:`plot_workspace_slices`: per eta, x-y slices of the feasible region at a
  few heights, coloured by margin, stiffness and holding power (rows);
  positions that are infeasible for some orientation of the grid are left
  blank, the colour is the worst value over the orientations.
- :func:`plot_preload_tradeoff`: "what preload buys and what it costs":
  stiffness, slack reserve (force and payload) and holding power along each
  path per eta, and their means against eta.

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


def _path_mean(tr: PreloadTradeoff, values: np.ndarray) -> np.ndarray:
    """(E,) mean over the feasible poses of each eta (NaN where none)."""
    out = np.full(tr.etas.size, np.nan)
    for j in range(tr.etas.size):
        v = values[j][tr.feasible[j] & np.isfinite(values[j])]
        if v.size:
            out[j] = v.mean()
    return out


#: (attribute, scale, label) of the along-path panels
_PANELS = (
    ("stiffness", 1e-3, "stiffness, worst direction (kN/m)"),
    ("force_reserve", 1.0, "slack reserve: force to f_min (N)"),
    ("payload_reserve", 1.0, "payload reserve to f_min (kg)"),
    ("power", 1.0, "holding power (W)"),
)


def plot_preload_tradeoff(
    tradeoffs: PreloadTradeoff | Sequence[PreloadTradeoff],
    labels: Sequence[str] | None = None,
) -> Any:
    """"What preload buys and what it costs": stiffness, slack reserve and holding power per eta.

    Parameters
    ----------
    tradeoffs : PreloadTradeoff or sequence of them
        One per path (e.g. the vertical path and the handling trajectory).
    labels : sequence of str, optional
        Names of the paths (row titles and legend of the bottom row).

    Returns
    -------
    matplotlib.figure.Figure
        One row per path with, along it and per eta: worst-direction
        stiffness, force reserve to ``f_min``, payload reserve to ``f_min`` and
        holding power; a bottom row with their means over each path against
        eta (stiffness on an axis from 0, so its small gain shows at its true
        size; payload reserve to ``f_min`` solid and headroom to ``f_max``
        dashed; force reserve to ``f_min`` solid and to slack dashed).
    """
    items = [tradeoffs] if isinstance(tradeoffs, PreloadTradeoff) else list(tradeoffs)
    if not items:
        raise ValueError("need at least one PreloadTradeoff")
    names = list(labels) if labels is not None else [f"path {i + 1}" for i in range(len(items))]
    if len(names) != len(items):
        raise ValueError(f"got {len(names)} labels for {len(items)} paths")
    from matplotlib import colormaps

    cmap = colormaps["plasma"]
    rows = len(items) + 1
    fig = _figure(figsize=(16.0, 3.3 * rows), layout="constrained")
    axes = np.asarray(fig.subplots(rows, 4, squeeze=False))
    for r, (tr, name) in enumerate(zip(items, names, strict=True)):
        for c, (attr, scale, ylabel) in enumerate(_PANELS):
            ax = axes[r, c]
            values = getattr(tr, attr)
            for j, eta in enumerate(tr.etas):
                color = cmap(0.85 * j / max(1, tr.etas.size - 1))
                ax.plot(tr.axis, values[j] * scale, color=color, lw=1.2, label=f"eta = {eta:.2f}")
            ax.set_xlabel(tr.axis_label)
            ax.set_ylabel(ylabel, fontsize=9)
            ax.grid(alpha=0.3)
        carried = tr.payload_mass > 0
        title = name + ("  (grey: object carried)" if carried.any() else "")
        axes[r, 0].set_title(title, fontsize=10, loc="left", fontweight="bold")
        if carried.any():
            for ax in axes[r]:
                ax.fill_between(tr.axis, 0, 1, where=carried, color="0.85", alpha=0.5,
                                transform=ax.get_xaxis_transform(), lw=0)
    axes[0, 0].legend(fontsize=7, loc="upper right")
    b = axes[-1]
    markers = "osD^v"
    for i, (tr, name) in enumerate(zip(items, names, strict=True)):
        mk = markers[i % len(markers)]
        color = f"C{i}"
        b[0].plot(tr.etas, _path_mean(tr, tr.stiffness) / 1e3, mk + "-", color=color, label=name)
        b[1].plot(tr.etas, _path_mean(tr, tr.force_reserve), mk + "-", color=color, label=f"{name}: to f_min")
        b[1].plot(tr.etas, _path_mean(tr, tr.slack_force_reserve), mk + "--", color=color, mfc="none",
                  label=f"{name}: to slack")
        b[2].plot(tr.etas, _path_mean(tr, tr.payload_reserve), mk + "-", color=color,
                  label=f"{name}: to f_min")
        b[2].plot(tr.etas, _path_mean(tr, tr.payload_headroom), mk + "--", color=color, mfc="none",
                  label=f"{name}: to f_max")
        b[3].plot(tr.etas, _path_mean(tr, tr.power), mk + "-", color=color, label=name)
    b[0].set_ylim(0.0, 1.3 * b[0].get_ylim()[1])
    gains = []
    for tr, name in zip(items, names, strict=True):
        k = _path_mean(tr, tr.stiffness)
        if np.isfinite(k[0]) and np.isfinite(k[-1]) and k[0] > 0:
            gains.append(f"{name}: {100 * (k[-1] / k[0] - 1):+.1f} % "
                         f"(eta {tr.etas[0]:.2g} -> {tr.etas[-1]:.2g})")
    if gains:
        b[0].text(0.03, 0.05, "stiffness gain\n" + "\n".join(gains), transform=b[0].transAxes, fontsize=7,
                  va="bottom", bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})
    titles = ("buys: little stiffness (axis from 0)", "buys: slack reserve (force)",
              "buys: payload reserve; costs f_max headroom", "costs: holding power")
    ylabels = ("mean stiffness (kN/m)", "mean force reserve (N)", "mean payload reserve (kg)",
               "mean holding power (W)")
    for ax, title, ylabel in zip(b, titles, ylabels, strict=True):
        ax.set_xlabel("eta")
        ax.set_ylabel(ylabel, fontsize=9)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    b[0].legend(fontsize=7, loc="upper right")
    for ax in b[1:]:
        ax.legend(fontsize=7, loc="best")
    fig.suptitle("What preload buys and what it costs (exact adaptive preload; linear elastic cables, "
                 "winches held: reserves are the disturbance before the first cable reaches the limit)",
                 fontsize=11)
    return fig
