"""Figure of the path study in the style of the paper's Fig. 3.

One panel per ``eta`` (exact adaptive preload, with SLSQP/COBYLA results as markers
where computed) and one for the closed form (and the improved closed form): the cable
forces along the path (legend: :meth:`Robot.cable_label`, "cable 1" ... "cable m",
numbered from 1 like the CSV columns ``..._f1`` ... ``..._f<m>``), the limits
dashed, the reference force ``f_ref`` dotted, poses without a feasible
distribution shaded grey, poses that were not solved (singular ``A^T``, pulley
kinematics undefined) marked red with their count and first pose in the title,
and the feasibility limit of the exact solver marked with a vertical black line.
On a robot without redundancy the title says that eta has no effect. The
other methods of :func:`cablerobot.force_distribution` (``cablerobot study
--methods``) get one panel each after CF/ICF, in the order of the study, on a
grid of 2 (up to 8 panels) or 3 columns; :func:`plot_method_comparison` draws
the methods' feasible share and time per pose side by side.
matplotlib is imported lazily with the Agg backend.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cablerobot.atomic import save_figure
from cablerobot.studies._plotting import import_pyplot
from cablerobot.studies.path_study import PathSeries, PathStudyResult
from cablerobot.studies.path_summary import summarize_path_study

__all__ = ["METHOD_TITLES", "plot_method_comparison", "plot_path_study"]

#: panel titles of the methods outside the paper's set
METHOD_TITLES = {
    "cfee": "energy-efficient closed form (CFEE)",
    "acfee": "advanced energy-efficient closed form (ACFEE)",
    "puncture": "puncture method",
    "dykstra": "Dykstra's projections",
    "barycentre": "barycentre of the feasible polygon",
    "weighted_sum": "weighted sum (vertex mean)",
    "min_2norm": "minimum 2-norm",
    "p_norm": "minimum p-norm",
    "minimax": "minimax (optimally safe)",
}

_MARKERS = {"slsqp": "o", "cobyla": "x"}
_UNSOLVED = {"singular": ("tab:red", "singular pose (A^T rank deficient)"),
             "kinematics": ("tab:purple", "pulley kinematics undefined")}


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[(first, last), ...]`` of the runs of True in ``mask``."""
    k = np.flatnonzero(mask)
    if not len(k):
        return []
    cut = np.flatnonzero(np.diff(k) > 1)
    firsts = np.concatenate([[k[0]], k[cut + 1]])
    lasts = np.concatenate([k[cut], [k[-1]]])
    return list(zip(firsts.tolist(), lasts.tolist(), strict=True))


def _mark_unsolved(ax, res: PathStudyResult) -> None:
    """Red (singular) / purple (kinematics) bands with a line in the middle, visible even for one pose."""
    half = 0.5 * res.step if res.axis_name != "s" else 0.5 / max(res.n_poses - 1, 1)
    for status, (color, _label) in _UNSOLVED.items():
        for a, b in _runs(res.pose_status == status)[:200]:
            xa, xb = res.axis_values[a], res.axis_values[b]
            ax.axvspan(min(xa, xb) - half, max(xa, xb) + half, color=color, alpha=0.25, lw=0, zorder=0.5)
            ax.axvline(0.5 * (xa + xb), color=color, lw=0.9, ls="-", alpha=0.8)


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
        same = "" if res.eta_has_effect else " (no effect: unique distribution)"
        panels.append((f"APC {s.method}, $\\eta$ = {100 * s.eta:g} %{same}", s, extra))
    for meth, title in (("cf", "closed form (CF)"), ("icf", "improved closed form")):
        if res.has(meth):
            panels.append((title, res.get(meth), []))
    p_opt = res.options.get("method_options", {}).get("p_norm", {}).get("p")
    for s in res.series:
        if s.eta is None and s.method not in ("cf", "icf"):
            title = METHOD_TITLES.get(s.method, s.method)
            if s.method == "p_norm" and p_opt is not None:
                title += f", p = {p_opt:g}"
            if s.every > 1:
                title += f", every {s.every}th pose"
            panels.append((title, s, []))
    ncols = 1 if len(panels) <= 3 else (2 if len(panels) <= 8 else 3)
    nrows = int(np.ceil(len(panels) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(7.5 * ncols, 2.6 * nrows + 0.8), sharex=True,
                             sharey=True, squeeze=False)
    colors = plt.get_cmap("tab10" if res.m <= 10 else "tab20")(np.arange(res.m) % (10 if res.m <= 10 else 20))
    labels_c = list(res.cable_labels) or [f"cable {i + 1}" for i in range(res.m)]
    xlabel = f"{res.axis_name} in m" if res.axis_name in ("x", "y", "z") else (
        "path fraction" if res.axis_name == "s" else f"{res.axis_name} in rad")
    for a, (title, s, extra) in zip(axes.flat, panels, strict=False):
        _shade_infeasible(a, res, s)
        _mark_unsolved(a, res)
        x = res.axis_values[s.indices]
        # a gap in the series (an unsolved pose) breaks the line
        gap = np.concatenate([[False], np.diff(s.indices) != s.every])
        for i in range(res.m):
            y = np.where(s.feasible, s.forces[:, i], np.nan)  # plot feasible poses only
            xs, ys = np.insert(x, np.flatnonzero(gap), np.nan), np.insert(y, np.flatnonzero(gap), np.nan)
            a.plot(xs, ys, color=colors[i], lw=1.2, label=labels_c[i])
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
                   label=f"{o.method}, every {o.every * thin}th pose shown")
        for f in (res.f_min, res.f_max):
            a.axhline(f, color="0.35", ls="--", lw=0.9)
        if s.eta is not None and res.eta_has_effect:  # f_ref means nothing when eta has no effect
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
    for status, (color, label) in _UNSOLVED.items():
        if np.any(res.pose_status == status):
            handles.append(plt.Rectangle((0, 0), 1, 1, color=color, alpha=0.5))
            labels.append(f"{label}, not solved")
    lim_txt = ", ".join(f"{res.axis_name} = {v:.3f}" for v in limits) or "none on the path"
    title = (f"{res.robot_name}: cable forces along the path, limits [{res.f_min:g}, {res.f_max:g}] N, "
             f"payload {res.payload_mass:g} kg; feasibility limit: {lim_txt}")
    notes = []
    for status, (_color, label) in _UNSOLVED.items():
        k = np.flatnonzero(res.pose_status == status)
        if len(k):
            notes.append(f"{label} at {len(k)} poses, first pose {k[0]} (from 0)")
    if not res.eta_has_effect:
        notes.append(f"m = n = {res.m}: eta has no effect, every panel shows the unique distribution")
    if notes:
        title += "\n" + "; ".join(notes)
    fig.suptitle(title, fontsize=10)
    if spare:
        spare[0].legend(handles, labels, loc="center", ncol=3, fontsize=9, frameon=False)
        fig.tight_layout(rect=(0, 0, 1, 0.96 if not notes else 0.93))
    else:
        ncol = min(len(labels), 8)
        fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
        rows = int(np.ceil(len(labels) / ncol))
        fig.tight_layout(rect=(0, 0.035 * rows + 0.02, 1, 0.96 if not notes else 0.93))
    if path is not None:
        save_figure(fig, path, dpi=dpi)
    return fig


def plot_method_comparison(summary: dict, path: str | Path | None = None, dpi: int = 130):
    """Feasible share and time per pose of every series, side by side (two bar panels).

    Parameters
    ----------
    summary : dict
        :func:`cablerobot.studies.path_summary.summarize_path_study` with ``compare=True``
        (its ``methods`` rows).
    path : str or Path, optional
        Output file.
    dpi : int

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ValueError
        If the summary has no ``methods`` rows.
    """
    rows = summary.get("methods")
    if not rows:
        raise ValueError("plot_method_comparison needs summarize_path_study(..., compare=True)")
    plt = import_pyplot()
    labels = [r["label"] + (f" (every {r['every']}th pose)" if r["every"] > 1 else "") for r in rows]
    share = [100.0 * (r["feasible_share"] or 0.0) for r in rows]
    us = [1e6 * r["seconds_per_pose"] if r["seconds_per_pose"] else np.nan for r in rows]
    y = np.arange(len(rows))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 0.32 * len(rows) + 1.6), sharey=True)
    a1.barh(y, share, color="tab:blue")
    for k, v in enumerate(share):
        a1.text(min(v, 100.0) + 1, k, f"{v:.1f} %", va="center", fontsize=7)
    a1.set_xlim(0, 115)
    a1.set_xlabel("feasible share of the computed poses in %")
    a2.barh(y, us, color="tab:orange")
    a2.set_xscale("log")
    a2.set_xlabel("time per pose in us (log)")
    for a in (a1, a2):
        a.grid(axis="x", alpha=0.3)
    a1.set_yticks(y, labels, fontsize=8)
    a1.invert_yaxis()
    lim = summary["limits_N"]
    fig.suptitle(f"{summary['robot']}: force-distribution methods along the path "
                 f"({summary['n_poses']} poses, limits {lim[0]:g}-{lim[1]:g} N)", fontsize=10)
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path, dpi=dpi)
    return fig
