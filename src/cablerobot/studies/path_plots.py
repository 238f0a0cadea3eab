"""Figure of the path study in the style of the paper's Fig. 3.

One panel per ``eta`` (exact adaptive preload, with SLSQP/COBYLA results as markers
where computed) and one for the closed form (and the improved closed form): the cable
forces along the path (cable ``i`` as ``f_i``, 0-based like the CSV columns and
:meth:`Robot.cable_label`), the limits dashed, the reference force ``f_ref`` dotted,
poses without a feasible distribution shaded, and the feasibility limit of the
exact solver marked with a vertical black line. matplotlib is imported lazily
with the Agg backend.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cablerobot.studies._plotting import import_pyplot
from cablerobot.studies.path_study import PathSeries, PathStudyResult
from cablerobot.studies.path_summary import summarize_path_study

__all__ = ["plot_path_study"]

_MARKERS = {"slsqp": "o", "cobyla": "x"}


def _shade_infeasible(ax, res: PathStudyResult, s: PathSeries) -> None:
    x = res.axis_values[s.indices]
    bad = ~s.feasible
    if not np.any(bad):
        return
    half = 0.5 * res.step * max(s.every, 1) if res.axis_name != "s" else 0.5 / max(res.n_poses - 1, 1)
    k = 0
    while k < len(bad):
        if bad[k]:
            j = k
            while j + 1 < len(bad) and bad[j + 1]:
                j += 1
            ax.axvspan(x[k] - half, x[j] + half, color="0.88", zorder=0, lw=0)
            k = j + 1
        else:
            k += 1


def plot_path_study(res: PathStudyResult, path: str | Path | None = None, dpi: int = 130,
                    max_markers: int = 60):
    """Draw the path study; save it to ``path`` if given.

    Parameters
    ----------
    res : PathStudyResult
    path : str or Path, optional
        Output file (``.png``, ``.pdf``, ...).
    dpi : int
    max_markers : int
        Largest number of SLSQP/COBYLA markers drawn per cable and panel (the data are thinned).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = import_pyplot()
    summary = summarize_path_study(res)
    limits = summary["feasibility_limits"]
    exact = [s for s in res.series if s.method == "exact"]
    primary = exact or [s for s in res.series if s.method in ("slsqp", "cobyla") and s.eta is not None]
    # one panel per eta (first adaptive method found for that eta), then cf and icf
    panels: list[tuple[str, PathSeries, list[PathSeries]]] = []
    seen: set[float] = set()
    for s in primary:
        if s.eta in seen:
            continue
        seen.add(s.eta)
        extra = [o for o in res.series if o.eta == s.eta and o is not s and o.method != s.method]
        panels.append((f"APC {s.method}, $\\eta$ = {100 * s.eta:g} %", s, extra))
    for meth, title in (("cf", "closed form (CF)"), ("icf", "improved closed form")):
        if res.has(meth):
            panels.append((title, res.get(meth), []))
    ncols = 2 if len(panels) > 3 else 1
    nrows = int(np.ceil(len(panels) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(7.5 * ncols, 2.6 * nrows + 0.8), sharex=True,
                             sharey=True, squeeze=False)
    colors = plt.get_cmap("tab10")(np.arange(res.m) % 10)
    xlabel = f"{res.axis_name} in m" if res.axis_name in ("x", "y", "z") else (
        "path fraction" if res.axis_name == "s" else f"{res.axis_name} in rad")
    for a, (title, s, extra) in zip(axes.flat, panels, strict=False):
        _shade_infeasible(a, res, s)
        x = res.axis_values[s.indices]
        for i in range(res.m):
            y = np.where(s.feasible, s.forces[:, i], np.nan)  # plot feasible poses only
            a.plot(x, y, color=colors[i], lw=1.2, label=f"$f_{{{i + 1}}}$")
        for o in extra:
            # at most ~max_markers markers per line, so that a 1 mm path stays readable
            thin = max(1, int(np.ceil(len(o.indices) / max_markers)))
            xo = res.axis_values[o.indices][::thin]
            ok = o.feasible[::thin]
            fo = o.forces[::thin]
            for i in range(res.m):
                a.plot(xo[ok], fo[ok, i], ls="none", marker=_MARKERS.get(o.method, "."), ms=3.5,
                       mfc="none", color=colors[i], alpha=0.8)
            a.plot([], [], ls="none", marker=_MARKERS.get(o.method, "."), color="0.3", mfc="none",
                   label=f"{o.method}, every {o.every * thin}. pose shown")
        for f in (res.f_min, res.f_max):
            a.axhline(f, color="0.35", ls="--", lw=0.9)
        if s.eta is not None:
            a.axhline(s.eta * res.f_max + (1 - s.eta) * res.f_min, color="0.35", ls=":", lw=0.9)
        for v in limits:
            a.axvline(v, color="k", lw=1.6)
        a.set_title(title, fontsize=10)
        a.set_ylabel("cable force in N")
        a.grid(alpha=0.3)
    spare = list(axes.flat[len(panels):])
    for a in spare:
        a.axis("off")
    for a in axes[-1]:
        a.set_xlabel(xlabel)
    if spare and ncols > 1:  # the panel above a spare slot shows its x labels
        axes[-2][-1].xaxis.set_tick_params(labelbottom=True)
        axes[-2][-1].set_xlabel(xlabel)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    for _t, _s, extra in panels:
        if extra:
            handles, labels = [], []
            for a in axes.flat:
                h, lab = a.get_legend_handles_labels()
                for hh, ll in zip(h, lab, strict=True):
                    if ll not in labels:
                        handles.append(hh)
                        labels.append(ll)
            break
    handles.extend([plt.Line2D([], [], color="0.35", ls="--"), plt.Line2D([], [], color="0.35", ls=":"),
                    plt.Line2D([], [], color="k", lw=1.6),
                    plt.Rectangle((0, 0), 1, 1, color="0.88")])
    labels.extend(["limits", "$f_{ref}$", "feasibility limit", "no feasible distribution"])
    lim_txt = ", ".join(f"{res.axis_name} = {v:.3f}" for v in limits) or "none on the path"
    fig.suptitle(f"{res.robot_name}: cable forces along the path, limits [{res.f_min:g}, {res.f_max:g}] N, "
                 f"payload {res.payload_mass:g} kg; feasibility limit: {lim_txt}", fontsize=10)
    if spare:
        spare[0].legend(handles, labels, loc="center", ncol=3, fontsize=9, frameon=False)
        fig.tight_layout(rect=(0, 0, 1, 0.96))
    else:
        ncol = min(len(labels), 8)
        fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
        rows = int(np.ceil(len(labels) / ncol))
        fig.tight_layout(rect=(0, 0.035 * rows + 0.02, 1, 0.96))
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig
