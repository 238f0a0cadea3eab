"""Figure of the handling task in the style of the paper's Fig. 5.

One column per controller (STD beside APC), rows sharing the time axis and, across the
columns, the y axis: measured cable forces with the limits dashed (and the APC target
forces thin), position errors ``e = y_tar - y_DK`` (mm), rotation errors (mrad), the
observed translational wrench ``w_c,x/y/z`` (N) and ``eta``. Loading, unloading and the
excluded jam window are marked. matplotlib is imported lazily with the Agg backend.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from cablerobot.atomic import save_figure
from cablerobot.studies._plotting import import_pyplot
from cablerobot.studies.handling import HandlingTrace, _is_angle

__all__ = ["plot_handling"]

#: largest number of points drawn per line (longer logs are thinned, keeping extremes)
MAX_POINTS = 6000


def _thin(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Thin ``(k,)``/``(k, c)`` data to about ``max_points`` samples, keeping each bucket's min and max
    (so that short force peaks such as the jam stay visible)."""
    k = len(t)
    if k <= max_points:
        return t, y
    size = int(np.ceil(2 * k / max_points))
    nb = k // size
    tb = t[: nb * size].reshape(nb, size)
    yb = y[: nb * size].reshape((nb, size, *y.shape[1:]))
    t2 = np.stack([tb[:, 0], tb[:, size // 2]], axis=1).reshape(-1)
    y2 = np.stack([yb.min(axis=1), yb.max(axis=1)], axis=1).reshape((2 * nb, *y.shape[1:]))
    return t2, y2


def _marks(ax, tr: HandlingTrace) -> None:
    for a, b in tr.exclude:
        ax.axvspan(a, b, color="#f4c7c3", alpha=0.5, lw=0, zorder=0)
    for t in tr.events.values():
        ax.axvline(t, color="0.25", lw=0.8, ls="-.", zorder=1)


def plot_handling(
    traces: Sequence[HandlingTrace],
    path: str | Path | None = None,
    *,
    f_min: float | None = None,
    f_max: float | None = None,
    dpi: int = 120,
):
    """Draw the handling task (Fig. 5 style), one column per trace; save to ``path`` if given.

    Parameters
    ----------
    traces : sequence of HandlingTrace
        Usually STD then APC.
    path : str or Path, optional
        Output file (``.png``, ``.pdf``, ...).
    f_min, f_max : float, N, optional
        Force limits drawn as red dashed lines (none if not given).
    dpi : int

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not traces:
        raise ValueError("plot_handling needs at least one trace")
    plt = import_pyplot()
    ncols = len(traces)
    rows = ["forces", "position", "rotation", "wrench", "eta"]
    heights = [3.0, 1.7, 1.7, 1.7, 1.0]
    fig, axes = plt.subplots(len(rows), ncols, figsize=(7.2 * ncols, 11.5), sharex="col", sharey="row",
                             squeeze=False, gridspec_kw={"height_ratios": heights})
    m = traces[0].m
    colors = plt.get_cmap("tab10")(np.arange(m) % 10)
    comp_colors = ["tab:blue", "tab:orange", "tab:green"]
    zaxes: list = []
    for col, tr in enumerate(traces):
        ax = axes[:, col]
        t = np.asarray(tr.t)
        # forces
        a = ax[0]
        _marks(a, tr)
        tt, fm = _thin(t, np.asarray(tr.forces_measured))
        for i in range(m):
            a.plot(tt, fm[:, i], color=colors[i], lw=0.9, label=f"$f_{{{i + 1}}}$")
        if tr.forces_target is not None:
            tt, ftar = _thin(t, np.asarray(tr.forces_target))
            for i in range(m):
                a.plot(tt, ftar[:, i], color=colors[i], lw=0.6, ls=(0, (2, 2)), alpha=0.8)
        for f in (f_min, f_max):
            if f is not None:
                a.axhline(f, color="red", ls="--", lw=1.1)
        title = "STD (position control)" if tr.controller == "std" else "APC (position + preload control)"
        a.set_title(title, fontsize=11)
        a.set_ylabel("cable force\n$f_{meas}$ in N")
        # pose errors from the encoders (FK), as in the paper; the true error norm thin grey
        ef = tr.pose_error_fk
        et = tr.pose_error_true
        trans = [j for j, n in enumerate(tr.pose_names) if not _is_angle(n)]
        rot = [j for j, n in enumerate(tr.pose_names) if _is_angle(n)]
        panels = ((ax[1], trans, "position error\nin mm"), (ax[2], rot, "rotation error\nin mrad"))
        for a, idx, label in panels:
            _marks(a, tr)
            for c, j in enumerate(idx):
                tt, y = _thin(t, 1e3 * ef[:, j])
                a.plot(tt, y, color=comp_colors[c % 3], lw=0.9, label=f"$e_{{\\{tr.pose_names[j]}}}$"
                       if _is_angle(tr.pose_names[j]) else f"$e_{tr.pose_names[j]}$ (FK)")
            if idx:
                tt, y = _thin(t, 1e3 * np.linalg.norm(et[:, idx], axis=1))
                a.plot(tt, y, color="0.45", lw=0.7, ls=":", label="|e| true")
            a.set_ylabel(label)
        # observed wrench, translational part: w_c,x and w_c,y left, w_c,z (gravity) on the right axis
        a = ax[3]
        _marks(a, tr)
        w = np.asarray(tr.wrench_observed)
        nt = min(3, len(trans))
        for c in range(min(2, nt)):
            tt, y = _thin(t, w[:, c])
            a.plot(tt, y, color=comp_colors[c], lw=0.9, label=f"$w_{{c,{'xyz'[c]}}}$")
        a.set_ylabel("observed wrench\n$w_{c,x}$, $w_{c,y}$ in N")
        if nt == 3:
            az = a.twinx()
            tt, y = _thin(t, w[:, 2])
            az.plot(tt, y, color=comp_colors[2], lw=0.9)
            a.plot([], [], color=comp_colors[2], lw=0.9, label="$w_{c,z}$ (right)")
            zaxes.append(az)
            az.set_ylabel("$w_{c,z}$ in N", color=comp_colors[2])
        # eta
        a = ax[4]
        _marks(a, tr)
        a.plot(t, tr.eta, color="k", lw=1.2, label=r"$\eta$")
        if tr.feasible is not None and not np.all(tr.feasible):
            bad = ~np.asarray(tr.feasible, bool)
            a.fill_between(t, 0, 1, where=bad, color="tab:red", alpha=0.3, lw=0, label="infeasible",
                           step="post")
        a.set_ylim(-0.05, 1.05)
        a.set_ylabel(r"$\eta$")
        a.set_xlabel("time in s")
        for a in ax:
            a.grid(alpha=0.3)
    if zaxes:  # same w_c,z scale in every column
        lo = min(z.get_ylim()[0] for z in zaxes)
        hi = max(z.get_ylim()[1] for z in zaxes)
        for z in zaxes:
            z.set_ylim(lo, hi)
    for r in range(len(rows)):
        if r == 0:
            continue
        axes[r, -1].legend(loc="upper right", fontsize=8, ncol=4, framealpha=0.8)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    handles += [plt.Line2D([], [], color="red", ls="--"),
                plt.Line2D([], [], color="0.3", lw=0.6, ls=(0, (2, 2))),
                plt.Line2D([], [], color="0.25", lw=0.8, ls="-."),
                plt.Rectangle((0, 0), 1, 1, color="#f4c7c3", alpha=0.5)]
    labels += ["$f_{min}$, $f_{max}$", "$f_{tar}$ (APC)", "load / unload", "jam (excluded)"]
    fig.legend(handles, labels, loc="upper center", ncol=min(len(labels), 7), fontsize=9, frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.955))
    if path is not None:
        save_figure(fig, path, dpi=dpi)
    return fig
