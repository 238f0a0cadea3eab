"""Summary of a path study: the JSON-ready figures, the per-pose table and the markdown text.

:func:`summarize_path_study` condenses a
:class:`~cablerobot.studies.path_study.PathStudyResult` (first infeasible pose per
series, feasible ranges, eta = 0.5 against CF, largest force jump between
neighbouring poses, agreement of the solvers, time per pose);
:func:`path_study_table` lays the study out one row per pose (for a CSV file) and
:func:`format_path_summary` writes the summary as markdown.

Numbering, in everything a user reads: poses are numbered from 0 along the path
("pose k" is row k of the table, column ``pose (from 0)``); cables from 1, as
:meth:`cablerobot.Robot.cable_label` names them (columns ``<series>_f1`` ...
``<series>_f<m>`` hold the force of cable 1 ... m).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cablerobot.studies.path_study import PathSeries, PathStudyResult

__all__ = [
    "FIRST_LISTED",
    "POSE_COLUMN",
    "POSE_NUMBERING",
    "format_path_summary",
    "method_comparison",
    "path_study_table",
    "summarize_path_study",
]


#: name of the table's first column: the pose's index along the path, from 0
POSE_COLUMN = "pose (from 0)"
#: how poses are numbered, stated in the summary
POSE_NUMBERING = "poses are numbered from 0 along the path: pose k is row k of path_study.csv"
#: how many pose indices the summary lists per kind of unsolved pose
FIRST_LISTED = 10

# --------------------------------------------------------------------------- summary


def _feasible_ranges(
    axis: np.ndarray, idx: np.ndarray, feas: np.ndarray, every: int = 1
) -> list[list[float]]:
    """Runs of feasible computed poses as ``[[first, last], ...]`` in axis units.

    A run also ends where the series skips a pose it should have computed (an
    unsolved pose: pulley kinematics undefined or ``A^T`` singular).
    """
    out: list[list[float]] = []
    start = None
    for k in range(len(idx)):
        if feas[k] and start is None:
            start = k
        if start is not None and (k == len(idx) - 1 or not feas[k + 1] or idx[k + 1] - idx[k] != every):
            if feas[k]:
                out.append([float(axis[idx[start]]), float(axis[idx[k]])])
                start = None
    return out


def _unsolved(res: PathStudyResult) -> dict[str, Any]:
    """Count, first pose indices and first message of the poses that were not solved, per status."""
    ax = res.axis_values
    out: dict[str, Any] = {"count": int(np.sum(~res.solved))}
    for status in ("kinematics", "singular"):
        k = np.flatnonzero(res.pose_status == status)
        out[status] = {
            "count": len(k),
            "first_poses": [int(i) for i in k[:FIRST_LISTED]],
            "first": None if not len(k) else {"pose": int(k[0]), res.axis_name: float(ax[k[0]]),
                                               "message": res.pose_messages[k[0]]},
        }
    return out


def _max_jump(res: PathStudyResult, s: PathSeries) -> dict[str, Any]:
    """Largest force change between neighbouring computed poses, both feasible."""
    if len(s.indices) < 2:
        return {"max_jump_N": None, "at": None, "spacing": None}
    d = np.abs(np.diff(s.forces, axis=0)).max(axis=1)
    both = s.feasible[1:] & s.feasible[:-1] & (np.diff(s.indices) == s.every)
    if not np.any(both):
        return {"max_jump_N": None, "at": None, "spacing": None}
    k = int(np.flatnonzero(both)[np.argmax(d[both])])
    spacing = round(float(abs(res.axis_values[s.indices[k + 1]] - res.axis_values[s.indices[k]])), 12)
    return {"max_jump_N": float(d[k]), "at": float(res.axis_values[s.indices[k]]), "spacing": spacing}


def _compare(a: PathSeries, b: PathSeries) -> dict[str, Any]:
    """Max |a - b| where both are feasible; count of feasibility disagreements."""
    common, ia, ib = np.intersect1d(a.indices, b.indices, return_indices=True)
    both = a.feasible[ia] & b.feasible[ib]
    diff = np.abs(a.forces[ia[both]] - b.forces[ib[both]])
    return {
        "poses_compared": int(both.sum()),
        "max_abs_diff_N": float(diff.max()) if diff.size else None,
        "feasibility_disagreements": int(np.sum(a.feasible[ia] != b.feasible[ib])),
        "common_poses": len(common),
    }


def method_comparison(res: PathStudyResult) -> list[dict[str, Any]]:
    """The methods side by side: one JSON-ready row per series.

    Keys per row: ``label``, ``method``, ``eta``, ``every``, ``poses_computed``,
    ``feasible_poses``, ``feasible_share`` (fraction of the computed poses),
    ``seconds_per_pose`` (wall time of the series' batch solves over its poses, as in
    ``series``), ``max_residual_N`` (largest ``|A^T f - w_c|_inf`` over the computed poses),
    ``min_margin_N`` (smallest distance to the limits over the feasible poses; 0: a cable at
    a limit), ``max_violation_N`` (largest limit violation over the infeasible poses, 0 if none)
    and ``mean_force_sum_N`` (mean ``sum f`` over the feasible poses: the 1-norm the
    energy-efficient methods lower). ``None`` where a value has no poses to come from.
    """
    rows = []
    for s in res.series:
        k = len(s.indices)
        feas = np.asarray(s.feasible, dtype=bool)
        resid = s.residual if s.residual is not None else np.zeros(0)
        marg = s.margin if s.margin is not None else np.zeros(0)
        rows.append({
            "label": s.label,
            "method": s.method,
            "eta": s.eta,
            "every": s.every,
            "poses_computed": k,
            "feasible_poses": int(feas.sum()),
            "feasible_share": float(feas.mean()) if k else None,
            "seconds_per_pose": s.seconds_per_pose,
            "max_residual_N": float(resid.max()) if resid.size else None,
            "min_margin_N": float(marg[feas].min()) if marg.size and feas.any() else None,
            "max_violation_N": float(np.max(s.violation, initial=0.0)),
            "mean_force_sum_N": float(s.forces[feas].sum(axis=1).mean()) if feas.any() else None,
        })
    return rows


def summarize_path_study(res: PathStudyResult, compare: bool = False) -> dict[str, Any]:
    """Condense a path study into a JSON-ready dictionary.

    Keys: ``robot``, ``n_poses``, ``pose_numbering``, ``axis``, ``step``, ``start``, ``end``,
    ``path`` (how the path was chosen), ``limits_N``, ``etas``, ``payload_kg``, ``cables``
    (1-based labels), ``redundancy``, ``eta_has_effect``, ``frame_box`` (poses outside it),
    ``kinematics`` (poses where the pulley kinematics is undefined), ``unsolved`` (per status
    ``kinematics``/``singular``: count, first pose indices, first message), ``series`` (per
    method and eta: poses computed, feasible poses, first infeasible pose, feasible ranges,
    largest jump between neighbouring feasible poses, seconds per pose), ``feasibility_limits``
    (the ends of the feasible ranges of the reference series: exact if computed), ``apc_vs_cf`` (max
    ``|exact(eta=0.5) - cf|`` where CF is feasible) and ``solver_agreement`` (exact against
    SLSQP/COBYLA where both are feasible); with ``compare``, also ``methods``
    (:func:`method_comparison`: per series the feasible share, time per pose, largest
    equilibrium residual and smallest margin). ``compare=False`` gives exactly the keys above
    (the reproduce report's summary).
    """
    ax = res.axis_values
    bad = np.flatnonzero(~res.kinematics_ok)
    kin = {
        "valid_poses": int(res.kinematics_ok.sum()),
        "invalid_poses": len(bad),
        "first_invalid": None if not len(bad) else {
            "pose": int(bad[0]), res.axis_name: float(ax[bad[0]]),
            "message": res.kinematics_messages[bad[0]],
        },
    }
    out_box = np.flatnonzero(res.outside_frame_box) if res.outside_frame_box is not None else np.zeros(0, int)
    box = {"poses_outside": len(out_box),
           "first_pose": int(out_box[0]) if len(out_box) else None,
           "last_pose": int(out_box[-1]) if len(out_box) else None}
    rows = []
    for s in res.series:
        inf = np.flatnonzero(~s.feasible)
        first = None
        if len(inf):
            i = int(s.indices[inf[0]])
            first = {"pose": i, res.axis_name: float(ax[i]), "status": str(s.status[inf[0]]),
                     "violation_N": float(s.violation[inf[0]])}
        rows.append({
            "label": s.label,
            "method": s.method,
            "eta": s.eta,
            "every": s.every,
            "poses_computed": len(s.indices),
            "feasible_poses": int(s.feasible.sum()),
            "first_infeasible": first,
            "feasible_ranges": _feasible_ranges(ax, s.indices, s.feasible, s.every),
            **_max_jump(res, s),
            "seconds_per_pose": s.seconds_per_pose,
        })
    ref = next((s for s in res.series if s.method == "exact"), res.series[0])
    limits = [v for r in _feasible_ranges(ax, ref.indices, ref.feasible, ref.every) for v in r
              if not (math.isclose(v, ax[0]) or math.isclose(v, ax[-1]))]
    apc_cf: dict[str, Any] = {"eta": 0.5}
    if res.has("exact", 0.5) and res.has("cf"):
        ex, cf = res.get("exact", 0.5), res.get("cf")
        _, ie, ic = np.intersect1d(ex.indices, cf.indices, return_indices=True)
        m = cf.feasible[ic]
        diff = np.abs(ex.forces[ie[m]] - cf.forces[ic[m]])
        apc_cf.update({
            "cf_feasible_poses": int(m.sum()),
            "max_abs_diff_N": float(diff.max()) if diff.size else None,
            "exact_infeasible_where_cf_feasible": int(np.sum(~ex.feasible[ie[m]])),
        })
    else:
        apc_cf["note"] = "needs methods exact and cf and eta 0.5"
    agree = []
    for s in res.series:
        if s.method in ("slsqp", "cobyla") and res.has("exact", s.eta):
            agree.append({"method": s.method, "eta": s.eta, **_compare(res.get("exact", s.eta), s)})
    n = res.options.get("n")
    out = {
        "robot": res.robot_name,
        "n_poses": res.n_poses,
        "pose_numbering": POSE_NUMBERING,
        "axis": res.axis_name,
        "step": res.step,
        "start": res.poses[0],
        "end": res.poses[-1],
        "path": res.options.get("path", ""),
        "limits_N": [res.f_min, res.f_max],
        "etas": list(res.etas),
        "payload_kg": res.payload_mass,
        "cables": list(res.cable_labels) or [f"cable {i + 1}" for i in range(res.m)],
        "redundancy": None if n is None else res.m - int(n),
        "eta_has_effect": bool(res.eta_has_effect),
        "options": res.options,
        "frame_box": box,
        "kinematics": kin,
        "unsolved": _unsolved(res),
        "feasibility_reference": ref.label,
        "feasibility_limits": limits,
        "series": rows,
        "apc_vs_cf": apc_cf,
        "solver_agreement": agree,
    }
    if compare:
        out["methods"] = method_comparison(res)
    return out


# --------------------------------------------------------------------------- tables


def path_study_table(res: PathStudyResult) -> tuple[list[str], list[list[Any]]]:
    """The study as a table, one row per pose (for a CSV file).

    Columns: :data:`POSE_COLUMN` (``pose (from 0)``: the pose's index along the path,
    counted from 0), the pose components, ``status`` (``ok``, ``kinematics``: pulley
    kinematics undefined, ``singular``: ``A^T`` rank deficient; see
    :data:`cablerobot.studies.path_study.POSE_STATUSES`), then per series
    ``<key>_f1 ... <key>_f<m>`` (force of cable 1 ... m, N; cables numbered from 1) and
    ``<key>_feasible``, where ``key`` is e.g. ``exact_eta0.5`` or ``cf``, and last
    ``message`` (why a pose was not solved). Cells of poses a series did not compute
    are ``None``.

    Returns
    -------
    header : list of str
    rows : list of lists, length ``n_poses``
    """
    names = [f"{n}" for n in _pose_names_from_size(res.poses.shape[1], res)]
    header = [POSE_COLUMN, *names, "status"]
    for s in res.series:
        header += [f"{s.key}_f{i + 1}" for i in range(res.m)] + [f"{s.key}_feasible"]
    header.append("message")
    blocks = []
    for s in res.series:
        block: list[list[Any]] = [[None] * (res.m + 1) for _ in range(res.n_poses)]
        for k, i in enumerate(s.indices):
            block[int(i)] = [*s.forces[k].tolist(), bool(s.feasible[k])]
        blocks.append(block)
    rows = []
    for i in range(res.n_poses):
        row: list[Any] = [i, *res.poses[i].tolist(), str(res.pose_status[i])]
        for block in blocks:
            row.extend(block[i])
        row.append(res.pose_messages[i] or None)
        rows.append(row)
    return header, rows


def _pose_names_from_size(size: int, res: PathStudyResult) -> tuple[str, ...]:
    names = res.options.get("pose_names")
    if names and len(names) == size:
        return tuple(names)
    return tuple(f"pose{j}" for j in range(size))


def _first_infeasible_cell(r: dict[str, Any], ax: str) -> str | None:
    fi = r["first_infeasible"]
    if fi is None:
        return None
    return f"{fi[ax]:.4g} (pose {fi['pose']})"


def _count(k: int, noun: str) -> str:
    return f"{k} {noun}" + ("" if k == 1 else "s")


def format_path_summary(summary: dict[str, Any]) -> str:
    """The summary of :func:`summarize_path_study` as markdown (key lines and two tables)."""
    from cablerobot.studies.report_utils import format_number, markdown_table

    ax = summary["axis"]
    lines = [
        f"## Path study: {summary['robot']}, {summary['n_poses']} poses, step {summary['step']:g}, "
        f"limits {summary['limits_N'][0]:g}-{summary['limits_N'][1]:g} N, "
        f"payload {summary['payload_kg']:g} kg",
        "",
    ]
    if summary.get("path"):
        lines.append(f"- path: {summary['path']}")
    lines.append(f"- numbering: {summary.get('pose_numbering', POSE_NUMBERING)}; cables are numbered from 1")
    box = summary.get("frame_box") or {}
    if box.get("poses_outside"):
        why = (": the default path of a suspended robot runs below its anchors"
               if summary.get("options", {}).get("suspended_default_path") else "")
        lines.append(f"- {_count(box['poses_outside'], 'pose')} outside the frame box (pose "
                     f"{box['first_pose']} to pose {box['last_pose']}){why}")
    if not summary.get("eta_has_effect", True):
        lines.append("- eta has no effect on this robot: no redundancy (m = n), the force distribution "
                     "A^-T w_c is unique, so every eta and method (exact = CF) gives the same forces")
    uns = summary.get("unsolved")
    if uns is None:  # a summary written before pose statuses existed
        kin = summary["kinematics"]
        uns = {"count": kin["invalid_poses"], "singular": {"count": 0},
               "kinematics": {"count": kin["invalid_poses"], "first_poses": [], "first": None}}
    if not uns["count"]:
        lines.append("- every pose solved (pulley kinematics defined, A^T of full rank)")
    for status, what in (("kinematics", "pulley kinematics undefined"), ("singular", "singular pose (A^T "
                                                                                     "rank deficient)")):
        u = uns[status]
        if not u["count"]:
            continue
        first = ", ".join(str(k) for k in u.get("first_poses", []))
        more = ", ..." if u["count"] > len(u.get("first_poses", [])) else ""
        fi = u.get("first")
        why = f" at {ax} = {fi[ax]:.4f}: {fi['message']}" if fi else ""
        lines.append(f"- {what} at {_count(u['count'], 'pose')}, not solved (status '{status}'): "
                     f"pose {first}{more}; first{why}")
    lim = summary["feasibility_limits"]
    lines.append(f"- feasibility limit ({summary['feasibility_reference']}): "
                 + (", ".join(f"{ax} = {v:.4f}" for v in lim) if lim else "none inside the path"))
    ac = summary["apc_vs_cf"]
    if "max_abs_diff_N" in ac:
        lines.append(f"- max |APC(eta=0.5) - CF| where CF is feasible ({ac['cf_feasible_poses']} poses): "
                     f"{format_number(ac['max_abs_diff_N'])} N")
    else:
        lines.append(f"- APC(eta=0.5) vs CF: {ac['note']}")
    lines += ["", markdown_table(
        ["series", "every", "poses", "feasible", f"first infeasible {ax} (pose)", f"feasible {ax} ranges",
         "max jump N", f"at {ax}", "us per pose"],
        [[r["label"], r["every"], r["poses_computed"], r["feasible_poses"], _first_infeasible_cell(r, ax),
          "; ".join(f"{a:.3f}-{b:.3f}" for a, b in r["feasible_ranges"]) or "none",
          r["max_jump_N"], r["at"], None if r["seconds_per_pose"] is None else 1e6 * r["seconds_per_pose"]]
         for r in summary["series"]],
    )]
    if summary.get("methods"):
        lines += ["", "### Methods side by side", "", markdown_table(
            ["method", "every", "poses", "feasible %", "us per pose", "max |A^T f - w_c| N",
             "min margin N (feasible)", "max violation N", "mean sum f N (feasible)"],
            [[r["label"], r["every"], r["poses_computed"],
              None if r["feasible_share"] is None else 100 * r["feasible_share"],
              None if r["seconds_per_pose"] is None else 1e6 * r["seconds_per_pose"],
              r["max_residual_N"], r["min_margin_N"], r["max_violation_N"], r["mean_force_sum_N"]]
             for r in summary["methods"]],
        )]
    if summary["solver_agreement"]:
        lines += ["", markdown_table(
            ["exact vs", "eta", "poses compared", "max abs diff N", "feasibility disagreements"],
            [[a["method"], a["eta"], a["poses_compared"], a["max_abs_diff_N"], a["feasibility_disagreements"]]
             for a in summary["solver_agreement"]],
        )]
    return "\n".join(lines)
