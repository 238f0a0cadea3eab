"""Figures of the workspace study and of the preload trade-off (matplotlib, imported lazily).

- :func:`plot_workspace_slices`: per eta, x-y slices of the feasible region at a
  few heights, coloured by margin, stiffness and holding power (rows), for one
  orientation or for the *total orientation workspace* (positions feasible at
  every orientation of the grid, colour the worst value over them); the title
  says which, with the feasible count and volume; the workspace kind (wrench
  set: plus a row of the capacity margin; closure: of the closure measure) and
  the interference condition are named in the title.
- :func:`plot_orientation_feasibility`: with several orientations, the margin
  per orientation (one row each) and for the total orientation workspace.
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
from cablerobot.atomic import save_figure
from cablerobot.studies.workspace import PreloadTradeoff

__all__ = [
    "QUANTITIES",
    "plot_orientation_feasibility",
    "plot_preload_tradeoff",
    "plot_workspace_slices",
    "save_workspace_figures",
]

Quantity = Literal["margin", "stiffness", "power", "capacity_margin", "closure_measure"]
#: quantity -> (label, reduction over orientations: worst value)
QUANTITIES: dict[str, tuple[str, str]] = {
    "margin": ("margin (N)", "min"),
    "stiffness": ("stiffness, worst direction (N/m)", "min"),
    "power": ("holding power (W)", "max"),
    "capacity_margin": ("capacity margin (N, N m)", "min"),
    "closure_measure": ("closure measure (min f / max f)", "min"),
}
#: quantities stored per pose (no eta axis)
_PER_POSE = ("capacity_margin", "closure_measure")
#: the extra row of each workspace kind
_KIND_QUANTITY = {"wrench-set": "capacity_margin", "closure": "closure_measure"}


#: margins (N) smaller than this are drawn as 0 (rounding noise of forces on a limit)
MARGIN_DISPLAY_TOL = 1e-6


def _figure(**kw: Any) -> Any:
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("figures need matplotlib: pip install 'cablerobot[plot]'") from exc
    return Figure(**kw)


def _pick(result: WorkspaceResult, name: str, e: int, zs: list[int | None]) -> np.ndarray:
    """``result.<name>[e]`` restricted to the z slices shown: (O, kx, ky, len(zs)) or (O, kx, ky)."""
    arr = getattr(result, name)
    if arr is None:
        raise ValueError(f"this workspace result (kind {result.kind!r}) has no {name!r}")
    arr = arr if name in _PER_POSE else arr[e]
    if zs == [None]:
        return arr
    return arr[..., zs]


def _worst(result: WorkspaceResult, quantity: str, e: int, zs: list[int | None],
           orientation: int | None) -> np.ndarray:
    """Positions of the slices shown: the value at ``orientation``, or (None) the worst value over
    orientations where every orientation is feasible (total orientation workspace); NaN elsewhere."""
    values = _pick(result, quantity, e, zs).astype(float)
    if quantity == "margin":  # forces on a limit give margins of +-1e-13 N: show them as 0
        values = np.where(np.abs(values) < MARGIN_DISPLAY_TOL, 0.0, values)
    feasible = _pick(result, "feasible", e, zs)
    if orientation is not None:
        return np.where(feasible[orientation], values[orientation], np.nan)
    feas = np.all(feasible, axis=0)
    red = np.min if QUANTITIES[quantity][1] == "min" else np.max
    out = red(np.where(feasible, values, np.inf if red is np.min else -np.inf), axis=0)
    return np.where(feas, out, np.nan)


def _slice_indices(k: int, count: int, occupied: np.ndarray | None = None) -> list[int]:
    """Up to ``count`` evenly spread indices of ``k``; with ``occupied`` ((k,) bool), spread over
    the span from the first to the last occupied index (all of them if none is occupied)."""
    first, last = 0, k - 1
    if occupied is not None and occupied.any():
        idx = np.flatnonzero(occupied)
        first, last = int(idx[0]), int(idx[-1])
    if last - first + 1 <= count:
        return list(range(first, last + 1))
    return sorted({round(v) for v in np.linspace(first, last, count)})


def _z_slices(result: WorkspaceResult, feasible: np.ndarray, max_slices: int) -> list[int | None]:
    """z levels to draw: spread over the levels with a feasible position (``feasible``: (..., kz))."""
    grid = result.grid
    if len(grid.axes) != 3:
        return [None]
    occupied = feasible.reshape(-1, grid.axes[2].size).any(axis=0)
    return list(_slice_indices(grid.axes[2].size, max_slices, occupied))


def _eta_title(result: WorkspaceResult, e: int) -> str:
    if result.eta_has_effect:
        return f"eta = {result.etas[e]:.3g}"
    return "eta: any (no redundancy, m = n: eta has no effect)"


def _kind_title(result: WorkspaceResult) -> str:
    """``"wrench-set workspace (16 applied wrenches), interference-free (clearance 0.01 m)"``."""
    kind = getattr(result, "kind", "feasible")
    if kind == "wrench-set":
        k = 0 if result.wrench_set is None else result.wrench_set.shape[0]
        text = f"wrench-set workspace ({k} applied wrench vertices)"
    elif kind == "closure":
        text = "wrench-closure workspace"
    else:
        text = "wrench-feasible workspace"
    c = result.info.get("interference_clearance")
    return text if c is None else f"{text}, interference-free (clearance {c:g} m)"


def _draw(ax: Any, x: np.ndarray, y: np.ndarray, sl: np.ndarray, vmin: float, vmax: float,
          cmap: str = "viridis") -> Any:
    if x.size > 1 and y.size > 1:
        return ax.pcolormesh(x, y, np.ma.masked_invalid(sl).T, shading="nearest", vmin=vmin, vmax=vmax,
                             cmap=cmap)
    xx, yy = np.meshgrid(x, y, indexing="ij")  # a line of points: draw them as a scatter
    return ax.scatter(xx.ravel(), yy.ravel(), c=np.ma.masked_invalid(sl).ravel(), vmin=vmin, vmax=vmax,
                      cmap=cmap, s=12)


def _colour_range(*arrays: np.ndarray) -> tuple[float, float]:
    """``(vmin, vmax)`` of the finite values of ``arrays`` (``(0, 1)`` if none; widened if constant)."""
    finite = np.concatenate([np.ravel(a)[np.isfinite(np.ravel(a))] for a in arrays])
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    return (vmin - 0.5, vmax + 0.5) if vmin == vmax else (vmin, vmax)


def _empty_note(ax: Any, text: str) -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=7, wrap=True,
            bbox={"facecolor": "white", "alpha": 0.85, "lw": 0})


def plot_workspace_slices(
    result: WorkspaceResult,
    eta_index: int = 0,
    quantities: Sequence[Quantity] | None = None,
    max_slices: int = 4,
    orientation: int | None = None,
) -> Any:
    """x-y slices of the workspace for one eta, one row per quantity.

    Parameters
    ----------
    result : WorkspaceResult
    eta_index : int
        Which eta of ``result.etas``.
    quantities : sequence of {"margin", "stiffness", "power", "capacity_margin", "closure_measure"}, optional
        Default: margin, stiffness and power, plus the capacity margin (kind
        ``"wrench-set"``) or the closure measure (kind ``"closure"``).
    max_slices : int
        Most z levels shown (evenly picked between the lowest and the highest level with a
        feasible position; planar robots have one slice).
    orientation : int, optional
        0-based orientation of the grid to show. Default: the total
        orientation workspace (positions feasible at every orientation, the
        colour the worst value over them); with one orientation that is the
        workspace at that orientation. The title names which.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from cablerobot.studies.workspace import orientation_label, total_orientation_label

    if quantities is None:
        extra = _KIND_QUANTITY.get(getattr(result, "kind", "feasible"))
        quantities = ("margin", "stiffness", "power", *([extra] if extra else []))
    for q in quantities:
        if q not in QUANTITIES:
            raise ValueError(f"quantity must be one of {sorted(QUANTITIES)}, got {q!r}")
    if not 0 <= eta_index < result.etas.size:
        raise ValueError(f"eta_index {eta_index} out of range for {result.etas.size} etas")
    grid = result.grid
    O = grid.orientations.shape[0]
    if orientation is not None and not 0 <= orientation < O:
        raise ValueError(f"orientation {orientation} out of range for {O} orientations")
    if orientation is None and O == 1:
        orientation = 0
    x, y = grid.axes[0], grid.axes[1]
    shown = result.feasible[eta_index] if orientation is None else result.feasible[eta_index, orientation]
    zs = _z_slices(result, np.all(shown, axis=0) if orientation is None else shown, max_slices)
    nr, nc = len(quantities), len(zs)
    fig = _figure(figsize=(max(3.2 * nc + 1.0, 6.0), 2.9 * nr + 0.3), layout="constrained")
    axes = np.asarray(fig.subplots(nr, nc, squeeze=False, sharex=True, sharey=True))
    if orientation is None:
        which = total_orientation_label(grid)
        feas_all = np.all(result.feasible[eta_index], axis=0)
        empty = "no position is feasible at every orientation\n(see the per-orientation figure)"
    else:
        has_rotation = grid.orientations.shape[1] > 0
        which = f"workspace at {orientation_label(grid, orientation)}" if has_rotation else "workspace"
        feas_all = result.feasible[eta_index, orientation]
        empty = "no feasible position"
    cell, dim = grid.cell_measure
    count = int(feas_all.sum())
    for r, q in enumerate(quantities):
        data = _worst(result, q, eta_index, zs, orientation)
        vmin, vmax = _colour_range(data)
        mesh = None
        for c, k in enumerate(zs):
            ax = axes[r, c]
            sl = data if k is None else data[..., c]
            mesh = _draw(ax, x, y, sl, vmin, vmax)
            if not np.isfinite(sl).any():
                _empty_note(ax, empty)
            title = QUANTITIES[q][0].split(" (")[0] if k is None else f"z = {grid.axes[2][k]:.3g} m"
            ax.set_title(title, fontsize=9)
            ax.set_aspect("equal")
            if r == nr - 1:
                ax.set_xlabel("x (m)")
            if c == 0:
                ax.set_ylabel("y (m)")
        if mesh is not None:
            fig.colorbar(mesh, ax=list(axes[r]), label=QUANTITIES[q][0], shrink=0.9)
    red = "; colour: worst over the orientations" if orientation is None else ""
    fig.suptitle(f"{_kind_title(result)}\n{which}\n{_eta_title(result, eta_index)}, "
                 f"payload {result.payload_mass:g} kg: {count} feasible positions, volume "
                 f"{count * cell:.3g} m^{dim}\n(blank: infeasible{red})",
                 fontsize=10)
    return fig


#: most orientation rows drawn in the per-orientation figure (evenly picked beyond)
MAX_ORIENTATION_ROWS = 8


def plot_orientation_feasibility(result: WorkspaceResult, eta_index: int = 0, max_slices: int = 4) -> Any:
    """Per orientation and for the total orientation workspace: x-y slices of the margin.

    One row per orientation of the grid (at most :data:`MAX_ORIENTATION_ROWS`,
    evenly picked) and a last row for the total orientation workspace (positions
    feasible at every orientation, worst margin over them); blank: infeasible.
    Row titles give the feasible positions and volume.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from cablerobot.studies.workspace import orientation_label, total_orientation_label

    if not 0 <= eta_index < result.etas.size:
        raise ValueError(f"eta_index {eta_index} out of range for {result.etas.size} etas")
    grid = result.grid
    O = grid.orientations.shape[0]
    x, y = grid.axes[0], grid.axes[1]
    zs = _z_slices(result, result.feasible[eta_index], max_slices)
    rows: list[int | None] = [*_slice_indices(O, MAX_ORIENTATION_ROWS), None]
    cell, dim = grid.cell_measure
    data = {o: _worst(result, "margin", eta_index, zs, o) for o in rows}
    vmin, vmax = _colour_range(*data.values())
    nr, nc = len(rows), len(zs)
    fig = _figure(figsize=(3.0 * nc + 1.2, 2.7 * nr + 0.4), layout="constrained")
    axes = np.asarray(fig.subplots(nr, nc, squeeze=False, sharex=True, sharey=True))
    mesh = None
    for r, o in enumerate(rows):
        if o is None:
            feas = np.all(result.feasible[eta_index], axis=0)
            label = total_orientation_label(grid)
        else:
            feas = result.feasible[eta_index, o]
            label = orientation_label(grid, o)
        k = int(feas.sum())
        for c, z in enumerate(zs):
            ax = axes[r, c]
            sl = data[o] if z is None else data[o][..., c]
            mesh = _draw(ax, x, y, sl, vmin, vmax)
            if not np.isfinite(sl).any():
                _empty_note(ax, "no feasible position here")
            ztxt = "" if z is None else f"z = {grid.axes[2][z]:.3g} m"
            ax.set_title(f"{label}: {k} feasible, {k * cell:.3g} m^{dim}\n{ztxt}" if c == 0 else ztxt,
                         fontsize=8, loc="left" if c == 0 else "center")
            ax.set_aspect("equal")
            if r == nr - 1:
                ax.set_xlabel("x (m)")
            if c == 0:
                ax.set_ylabel("y (m)")
    if mesh is not None:
        fig.colorbar(mesh, ax=axes.ravel().tolist(), label=QUANTITIES["margin"][0], shrink=0.6)
    fig.suptitle(f"{_kind_title(result)}\nper orientation and total orientation workspace, "
                 f"{_eta_title(result, eta_index)}, payload {result.payload_mass:g} kg (blank: infeasible)",
                 fontsize=10)
    return fig


def save_workspace_figures(result: WorkspaceResult, out: str | Path, fmt: str = "png") -> list[Path]:
    """Per eta: ``slices_eta<eta>.<fmt>`` (the total orientation workspace, or the workspace at the
    grid's only orientation) and, with several orientations, ``orientations_eta<eta>.<fmt>``
    (:func:`plot_orientation_feasibility`); returns the files written."""
    out = Path(out)
    files = []
    several = result.grid.orientations.shape[0] > 1
    for e, eta in enumerate(result.etas):
        fig = plot_workspace_slices(result, e)
        path = out / f"slices_eta{eta:.2f}.{fmt}"
        save_figure(fig, path, dpi=110)
        files.append(path)
        if several:
            fig = plot_orientation_feasibility(result, e)
            path = out / f"orientations_eta{eta:.2f}.{fmt}"
            save_figure(fig, path, dpi=100)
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
