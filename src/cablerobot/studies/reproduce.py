"""``cablerobot reproduce``: the paper's studies in one report, with its claims checked.

:func:`run_reproduce` runs the path study (paper Fig. 3) and the handling task (Fig. 5,
STD and APC), the preload trade-off ("what preload buys and what it costs"), and
writes into one folder: ``report.md`` (and ``report.html``), ``summary.json``, the
figures and the logs. :func:`check_claims` decides for each of the paper's claims
whether the simulation reproduces it, from the two summaries only, so that every
verdict in the report is backed by a number in ``summary.json``:

(a) ``eta_half_equals_cf``: adaptive preload with eta = 0.5 equals the closed-form
    method: ``max |f_APC(0.5) - f_CF|`` over the poses where CF is feasible <= ``cf_tol``
    and the exact solver feasible there.
(b) ``feasibility_limit``: along the vertical path the optimisation stops being
    feasible at one height for every eta (feasibility does not depend on eta), inside
    the path: the upper end of the exact solver's feasible range, equal for all etas,
    and SLSQP's within its sampling spacing. The paper's z = 2.4 m belongs to the
    rebuilt robot; this robot has its own limit.
(c) ``std_below_fmin_apc_inside``: STD's measured forces fall below ``f_min`` for at
    least ``std_share_min`` of the time, APC's stay inside the limits outside the
    jam window (share of time outside the limits <= ``apc_share_max``).
(d) ``apc_pose_within_std``: APC's pose errors from the encoders stay within
    ``pose_ratio_max`` times STD's (max and RMS, position and rotation).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from cablerobot.atomic import atomic_write_text, save_figure

__all__ = [
    "CLAIM_KEYS",
    "ClaimCheck",
    "ReproduceSettings",
    "check_claims",
    "format_claims",
    "markdown_to_html",
    "require_markdown_it",
    "run_reproduce",
    "write_report",
]

#: the paper's claims, in the order of the report
CLAIM_KEYS: tuple[str, ...] = (
    "eta_half_equals_cf", "feasibility_limit", "std_below_fmin_apc_inside", "apc_pose_within_std",
)

ProgressFn = Callable[[Iterable[Any], int, str], Iterable[Any]]


@dataclass(frozen=True)
class ClaimCheck:
    """One of the paper's claims and whether the simulation reproduces it.

    Attributes
    ----------
    key : str
        One of :data:`CLAIM_KEYS`.
    claim : str
        The claim in the paper's words (shortened).
    reproduced : bool or None
        ``None`` when the summaries lack the numbers to decide.
    evidence : str
        One sentence with the numbers behind the verdict.
    numbers : dict
        Those numbers (JSON-ready), also written to ``summary.json``.
    criterion : str
        What "reproduced" means here.
    """

    key: str
    claim: str
    reproduced: bool | None
    evidence: str
    numbers: dict[str, Any] = field(default_factory=dict)
    criterion: str = ""


def _fmt(x: float | None, digits: int = 4) -> str:
    from cablerobot.studies.report_utils import format_number

    return format_number(x, digits)


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.2f} %"


def _claim_cf(path: dict[str, Any], cf_tol: float) -> ClaimCheck:
    claim = "A preload parameter eta = 50 % gives the forces of the closed-form (CF) method."
    crit = f"max |f_APC(eta=0.5) - f_CF| <= {cf_tol:g} N where CF is feasible, exact solver feasible there"
    ac = path.get("apc_vs_cf", {})
    if "max_abs_diff_N" not in ac or ac.get("cf_feasible_poses", 0) == 0:
        return ClaimCheck("eta_half_equals_cf", claim, None, "the path study has no CF-feasible pose with "
                          "exact eta = 0.5 and CF", dict(ac), crit)
    diff = ac["max_abs_diff_N"]
    bad = ac["exact_infeasible_where_cf_feasible"]
    ok = diff is not None and diff <= cf_tol and bad == 0
    ev = (f"max |f_APC(0.5) - f_CF| = {_fmt(diff)} N over {ac['cf_feasible_poses']} CF-feasible poses; "
          f"exact infeasible at {bad} of them")
    return ClaimCheck("eta_half_equals_cf", claim, ok, ev,
                      {"max_abs_diff_N": diff, "cf_feasible_poses": ac["cf_feasible_poses"],
                       "exact_infeasible_where_cf_feasible": bad, "tolerance_N": cf_tol}, crit)


def _upper_limit(row: dict[str, Any], end: float) -> float | None:
    """Upper end of the last feasible range if it lies inside the path (None otherwise)."""
    ranges = row.get("feasible_ranges") or []
    if not ranges:
        return None
    top = ranges[-1][1]
    return None if math.isclose(top, end, abs_tol=1e-12) else float(top)


def _claim_limit(path: dict[str, Any]) -> ClaimCheck:
    ax = path.get("axis", "z")
    claim = (f"Along the vertical path the optimisation converges for every eta up to one height "
             f"{ax}_0 (2.4 m on the paper's rebuilt robot) and not beyond.")
    crit = (f"the exact solver's feasible {ax} range is one interval that ends inside the path at the same "
            f"{ax} for every eta (no infeasible gap before it); SLSQP's ends within its sampling spacing")
    end = 1.0 if ax == "s" else float(path["end"][{"x": 0, "y": 1, "z": 2}.get(ax, 0)])
    rows = path.get("series", [])
    step = float(path.get("step", 0.0))
    per: dict[str, Any] = {}
    for r in rows:
        if r["method"] in ("exact", "slsqp"):
            per[r["label"]] = {"upper_limit": _upper_limit(r, end), "every": r["every"],
                               "feasible_ranges": r["feasible_ranges"]}
    exact = {k: v for k, v in per.items() if k.startswith("exact")}
    if not exact:
        return ClaimCheck("feasibility_limit", claim, None, "the path study has no exact series", per, crit)
    lims = [v["upper_limit"] for v in exact.values()]
    same = all(v is not None for v in lims) and max(lims) - min(lims) <= step * (1 + 1e-9)
    one_interval = all(len(v["feasible_ranges"] or []) == 1 for v in exact.values())
    slsqp_ok = True
    for k, v in per.items():
        if k.startswith("slsqp"):
            lim = v["upper_limit"]
            tol = step * v["every"] * 1.001
            slsqp_ok &= lim is not None and lims[0] is not None and abs(lim - lims[0]) <= tol
    ok = bool(same and one_interval and slsqp_ok)
    z0 = lims[0]
    parts = [f"{k}: {ax} = {_fmt(v['upper_limit'])} m" for k, v in per.items()]
    ev = (f"feasible up to {ax}_0 = {_fmt(z0)} m (step {step:g} m); " + "; ".join(parts)) if z0 is not None \
        else "no feasibility limit inside the path: " + "; ".join(parts)
    return ClaimCheck("feasibility_limit", claim, ok, ev,
                      {"limit": z0, "axis": ax, "step": step, "series": per,
                       "feasibility_limits": path.get("feasibility_limits")}, crit)


def _claim_forces(handling: dict[str, Any], std_share_min: float, apc_share_max: float) -> ClaimCheck:
    claim = ("Under position control (STD) the cable forces often fall below f_min; with APC they stay "
             "inside the limits, except while the object is jammed at unloading (lower cables above f_max).")
    per = handling.get("controllers", {})
    crit = (f"true cable forces in the plant, counted strictly: STD: share of time any cable < f_min "
            f">= {_pct(std_share_min)}; APC: share of time any cable outside [f_min, f_max] outside the "
            f"jam window <= {_pct(apc_share_max)} (measured forces, which carry sensor bias and noise, "
            f"are listed beside)")
    if "std" not in per or "apc" not in per:
        return ClaimCheck("std_below_fmin_apc_inside", claim, None, "needs both controllers", {}, crit)
    s, a = per["std"]["forces_true"], per["apc"]["forces_true"]
    sm, am = per["std"]["forces"], per["apc"]["forces"]
    std_share = s["share_any_below_f_min"]
    apc_out = a["share_any_outside_limits_outside"]
    nums = {
        "std_share_any_below_f_min": std_share,
        "std_share_any_below_f_min_outside_jam": s["share_any_below_f_min_outside"],
        "std_min_force_N": s["min_N"],
        "apc_share_any_outside_limits_outside_jam": apc_out,
        "apc_share_any_below_f_min": a["share_any_below_f_min"],
        "apc_share_any_above_f_max": a["share_any_above_f_max"],
        "apc_min_force_outside_jam_N": a["min_N_outside"],
        "apc_max_force_outside_jam_N": a["max_N_outside"],
        "apc_max_force_N": a["max_N"],
        "apc_share_above_f_max_per_cable": a["share_above_f_max"],
        "measured_std_share_any_below_f_min": sm["share_any_below_f_min"],
        "measured_apc_share_any_outside_limits_outside_jam": am["share_any_outside_limits_outside"],
        "jam_window_s": per["apc"]["exclude_s"],
        "std_share_min": std_share_min,
        "apc_share_max": apc_share_max,
    }
    ok = (std_share is not None and apc_out is not None and std_share >= std_share_min
          and apc_out <= apc_share_max)
    above = [i + 1 for i, v in enumerate(a["share_above_f_max"]) if v > 0]
    ev = (f"STD below f_min {_pct(std_share)} of the time (min {_fmt(s['min_N'])} N); APC outside the limits "
          f"{_pct(apc_out)} of the time outside the jam (forces {_fmt(a['min_N_outside'])}-"
          f"{_fmt(a['max_N_outside'])} N), max {_fmt(a['max_N'])} N overall; measured forces: STD below "
          f"f_min {_pct(sm['share_any_below_f_min'])}, APC outside "
          f"{_pct(am['share_any_outside_limits_outside'])}"
          + (f", above f_max on cables {above}" if above else ", never above f_max"))
    return ClaimCheck("std_below_fmin_apc_inside", claim, bool(ok), ev, nums, crit)


_POSE_KEYS = ("position_max_m", "position_rms_m", "rotation_max_rad", "rotation_rms_rad")


def _claim_pose(handling: dict[str, Any], pose_ratio_max: float) -> ClaimCheck:
    claim = ("APC changes the preload without loss of pose accuracy: its pose errors (from the encoders) "
             "stay within the tolerance of STD operation.")
    crit = (f"APC/STD ratio of max and RMS pose errors (FK of encoders; position and rotation) "
            f"<= {pose_ratio_max:g}")
    cmp = handling.get("apc_vs_std")
    if not cmp:
        return ClaimCheck("apc_pose_within_std", claim, None, "needs both controllers", {}, crit)
    per = handling["controllers"]
    r = cmp["pose_error_fk"]
    ratios = [v for v in r.values() if v is not None]
    ok = bool(ratios) and max(ratios) <= pose_ratio_max
    s, a = per["std"]["pose_error_fk"], per["apc"]["pose_error_fk"]
    rt = cmp["pose_error_true"]["position_max_m"]
    ev = (f"position max {1e3 * a['position_max_m']:.3g} mm (APC) vs {1e3 * s['position_max_m']:.3g} mm "
          f"(STD), ratio {_fmt(r['position_max_m'], 3)}; RMS ratio {_fmt(r['position_rms_m'], 3)}; rotation "
          f"max ratio {_fmt(r['rotation_max_rad'], 3)}, RMS ratio {_fmt(r['rotation_rms_rad'], 3)}; true "
          f"pose (with cable elongation): position max ratio {_fmt(rt, 3)}")
    nums = {"ratios_fk": r, "ratios_true": cmp["pose_error_true"], "pose_ratio_max": pose_ratio_max,
            "std_fk": {k: s[k] for k in _POSE_KEYS}, "apc_fk": {k: a[k] for k in _POSE_KEYS}}
    return ClaimCheck("apc_pose_within_std", claim, ok, ev, nums, crit)


def check_claims(
    path_summary: dict[str, Any],
    handling_summary: dict[str, Any],
    *,
    cf_tol: float = 1e-6,
    std_share_min: float = 0.1,
    apc_share_max: float = 0.005,
    pose_ratio_max: float = 1.5,
) -> list[ClaimCheck]:
    """Check the paper's four claims (see the module docstring) against the two summaries.

    Parameters
    ----------
    path_summary : dict
        :func:`cablerobot.studies.path_summary.summarize_path_study` of the vertical path.
    handling_summary : dict
        :func:`cablerobot.studies.handling_summary.summarize_handling` with both controllers.
    cf_tol : float, N
    std_share_min, apc_share_max : float, share of time in [0, 1]
        The paper says STD's forces fall below f_min "often": at least a tenth of the time
        (default 0.1); APC outside the limits at most 0.5 % of the time outside the jam.
    pose_ratio_max : float

    Returns
    -------
    list of ClaimCheck, in the order of :data:`CLAIM_KEYS`
    """
    return [
        _claim_cf(path_summary, cf_tol),
        _claim_limit(path_summary),
        _claim_forces(handling_summary, std_share_min, apc_share_max),
        _claim_pose(handling_summary, pose_ratio_max),
    ]


def _verdict(c: ClaimCheck) -> str:
    return {True: "reproduced", False: "not reproduced", None: "undecided"}[c.reproduced]


def format_claims(claims: list[ClaimCheck]) -> str:
    """The claims as a markdown list: verdict, claim, criterion and evidence."""
    lines = []
    for k, c in enumerate(claims):
        lines += [f"{k + 1}. **{_verdict(c)}** (`{c.key}`): {c.claim}",
                  f"   - criterion: {c.criterion}",
                  f"   - numbers: {c.evidence}"]
    return "\n".join(lines)


# --------------------------------------------------------------------------- running


@dataclass(frozen=True)
class ReproduceSettings:
    """What :func:`run_reproduce` runs.

    Attributes
    ----------
    robot : str
        Bundled robot or robot file (default ``copacabana``).
    path_step : float, m
        Step of the vertical path z = 0..3 m (1 mm as in the paper).
    cobyla_every, slsqp_every : int
        Solve COBYLA / SLSQP at every N-th pose of the path.
    handling_duration : float or None, s
        Simulated time of the handling task (``None``: the whole scenario).
    scenario : str or None
        Scenario file (``None``: the bundled default).
    seed : int or None
        Seed of the handling simulation (``None``: the scenario's).
    tradeoff_count : int
        Poses of the preload trade-off along the vertical path.
    tradeoff_interval : float, s
        Sample spacing of the preload trade-off along the handling trajectory
        (the whole scenario, statics only).
    """

    robot: str = "copacabana"
    path_step: float = 0.001
    cobyla_every: int = 50
    slsqp_every: int = 1
    handling_duration: float | None = None
    scenario: str | None = None
    seed: int | None = None
    tradeoff_count: int = 171
    tradeoff_interval: float = 0.1

    @classmethod
    def quick(cls) -> ReproduceSettings:
        """Coarse path (1 cm), COBYLA every 100th pose, 6 s of handling: for tests."""
        return cls(path_step=0.01, cobyla_every=100, slsqp_every=1, handling_duration=6.0, tradeoff_count=35,
                   tradeoff_interval=0.5)


#: preload parameters of the trade-off; the report compares TRADEOFF_COMPARE[0] with [1]
TRADEOFF_ETAS: tuple[float, ...] = (0.0, 0.2, 0.5, 0.8, 1.0)
TRADEOFF_COMPARE: tuple[float, float] = (0.2, 0.8)

TRADEOFF_HEADER = ["path", "eta", "feasible poses", "mean stiffness kN/m", "mean force reserve N",
                   "min force reserve N", "mean payload reserve kg", "min payload reserve kg",
                   "mean f_max headroom kg", "mean usable payload kg", "mean holding power W",
                   "holding energy J"]


def _mean(values, ok):
    import numpy as np

    v = values[ok & np.isfinite(values)]
    return float(np.mean(v)) if v.size else None


def _min(values, ok):
    import numpy as np

    v = values[ok & np.isfinite(values)]
    return float(np.min(v)) if v.size else None


def _tradeoff_rows(tr, label: str) -> list[list[Any]]:
    import numpy as np

    rows = []
    for j, eta in enumerate(tr.etas):
        ok = tr.feasible[j]
        k = _mean(tr.stiffness[j], ok)
        energy = None if tr.energy is None or not np.isfinite(tr.energy[j]) else float(tr.energy[j])
        rows.append([label, float(eta), int(ok.sum()), None if k is None else k / 1e3,
                     _mean(tr.force_reserve[j], ok), _min(tr.force_reserve[j], ok),
                     _mean(tr.payload_reserve[j], ok), _min(tr.payload_reserve[j], ok),
                     _mean(tr.payload_headroom[j], ok), _mean(tr.usable_payload_reserve[j], ok),
                     _mean(tr.power[j], ok), energy])
    return rows


def _tradeoff_comparison(tr, label: str, etas: tuple[float, float] = TRADEOFF_COMPARE) -> dict[str, Any]:
    """Path means at two etas and their differences (JSON-ready; ``None`` where missing)."""
    import numpy as np

    idx = []
    for eta in etas:
        hit = np.flatnonzero(np.isclose(tr.etas, eta))
        if hit.size == 0:
            raise ValueError(f"the trade-off has no eta = {eta} (etas {tr.etas.tolist()})")
        idx.append(int(hit[0]))
    names = {"stiffness_kN_per_m": (tr.stiffness, 1e-3), "force_reserve_N": (tr.force_reserve, 1.0),
             "payload_reserve_kg": (tr.payload_reserve, 1.0),
             "payload_headroom_kg": (tr.payload_headroom, 1.0),
             "holding_power_W": (tr.power, 1.0)}
    out: dict[str, Any] = {"path": label, "etas": list(etas)}
    for name, (values, scale) in names.items():
        a, b = (_mean(values[j], tr.feasible[j]) for j in idx)
        a, b = (None if v is None else v * scale for v in (a, b))
        out[name] = [a, b]
        out[f"{name}_change"] = None if a is None or b is None else b - a
        out[f"{name}_change_rel"] = None if a is None or b is None or a == 0 else b / a - 1.0
    usable = [_mean(tr.usable_payload_reserve[j], tr.feasible[j]) for j in range(tr.etas.size)]
    best = max((v, j) for j, v in enumerate(usable) if v is not None) if any(v is not None for v in usable) \
        else None
    out["usable_payload_kg_per_eta"] = usable
    out["usable_payload_best"] = None if best is None else {"eta": float(tr.etas[best[1]]), "kg": best[0]}
    return out


def _tradeoff_text(comparisons: list[dict[str, Any]], table: str) -> str:
    """The trade-off section's prose with the numbers of the run, then the table."""
    lines = []
    for c in comparisons:
        e0, e1 = c["etas"]
        k, fr, pr, ph, pw = (c[n] for n in ("stiffness_kN_per_m", "force_reserve_N", "payload_reserve_kg",
                                            "payload_headroom_kg", "holding_power_W"))
        if None in (*k, *fr, *pr, *ph, *pw):
            lines.append(f"- {c['path']}: eta {e0:g} or {e1:g} infeasible somewhere, no comparison.")
            continue
        lines.append(
            f"- {c['path']}, eta {e0:g} vs {e1:g} (means over the path): stiffness "
            f"{k[0]:.1f} -> {k[1]:.1f} kN/m ({100 * c['stiffness_kN_per_m_change_rel']:+.1f} %); "
            f"slack reserve "
            f"{fr[0]:.0f} -> {fr[1]:.0f} N of disturbance force ({fr[1] - fr[0]:+.0f} N), payload reserve "
            f"{pr[0]:.0f} -> {pr[1]:.0f} kg ({pr[1] - pr[0]:+.0f} kg); costs: holding power "
            f"{pw[0]:.0f} -> {pw[1]:.0f} W ({pw[1] - pw[0]:+.0f} W) and headroom to f_max "
            f"{ph[0]:.0f} -> {ph[1]:.0f} kg of payload ({ph[1] - ph[0]:+.0f} kg)."
            + ("" if c["usable_payload_best"] is None else
               f" Usable payload min(reserve, headroom) largest at eta = {c['usable_payload_best']['eta']:g} "
               f"({c['usable_payload_best']['kg']:.0f} kg on average)."))
    return "\n".join([
        "Exact adaptive preload at constant eta along the vertical path z = 0.3..2 m and along the handling "
        "task's target poses (the scenario's object hanging at its hook while carried). Stiffness: "
        "translational stiffness in the worst direction, elastic plus geometric part. Slack reserve: the "
        "smallest disturbance force (worst direction, no torque) resp. the extra payload at the hook that "
        "drives the first cable to f_min, under the linear elastic response of the platform with the "
        "winches holding their angles (the force loop not acting); headroom: the payload that drives the "
        "first cable to f_max. Holding power: motor copper losses.",
        "",
        *lines,
        "",
        "With a linear cable model the stiffness gain from preload is small: the elastic part EA/l "
        "(about 3e5 N/m per cable) swamps the geometric part f/l, which is all that preload changes. "
        "What preload really buys is slack reserve, which grows strongly from eta = 0 (a cable on "
        "f_min: no reserve at all) to high preload (table). It is paid for in holding power and in "
        "headroom to f_max, so the payload the robot can take before any limit, min(reserve, headroom), "
        "is largest at the eta named above, not at full preload.",
        "",
        table,
    ])


def run_reproduce(
    out: str | Path,
    settings: ReproduceSettings | None = None,
    *,
    progress: ProgressFn | None = None,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run the studies and write the report into ``out`` (which must exist).

    Parameters
    ----------
    out : str or Path
        Output folder.
    settings : ReproduceSettings, optional
    progress : callable, optional
        ``progress(iterable, total, desc)`` around the loops (e.g. a tqdm wrapper).
    log : callable, optional
        Receives one line per stage (e.g. ``print`` to stderr).

    Returns
    -------
    dict
        The content of ``summary.json``: ``settings``, ``path_study``, ``handling``,
        ``preload_tradeoff``, ``claims``, ``timing_s``, ``files``.
    """
    from cablerobot.model.io import load_robot
    from cablerobot.studies._plotting import import_pyplot
    from cablerobot.studies.handling import run_handling_study
    from cablerobot.studies.handling_io import save_trace_npz
    from cablerobot.studies.handling_plots import plot_handling
    from cablerobot.studies.handling_summary import format_handling_summary, summarize_handling
    from cablerobot.studies.handling_tradeoff import handling_tradeoff
    from cablerobot.studies.path_plots import plot_path_study
    from cablerobot.studies.path_study import run_path_study
    from cablerobot.studies.path_summary import format_path_summary, summarize_path_study
    from cablerobot.studies.report_utils import markdown_table, write_json
    from cablerobot.studies.workspace import vertical_path_tradeoff
    from cablerobot.studies.workspace_plots import plot_preload_tradeoff

    require_markdown_it()  # a missing extra fails here, not after the studies
    s = settings or ReproduceSettings()
    out = Path(out)
    say = log or (lambda _msg: None)
    robot = load_robot(s.robot)
    plt = import_pyplot()
    timing: dict[str, float] = {}
    files: list[str] = []
    from cablerobot.viz.png import robot_picture

    robot_picture(robot, out / "robot.png")
    files.append("robot.png")

    say(f"[1/4] path study: vertical path z = 0..3 m, step {s.path_step:g} m")
    t0 = time.perf_counter()
    path_res = run_path_study(robot, [0.0] * 6, [0.0, 0.0, 3.0, 0.0, 0.0, 0.0], step=s.path_step,
                              etas=(0.2, 0.5, 0.8), cobyla_every=s.cobyla_every, slsqp_every=s.slsqp_every,
                              progress=progress)
    path_summary = summarize_path_study(path_res)
    plt.close(plot_path_study(path_res, out / "path_study.png"))
    files.append("path_study.png")
    timing["path_study"] = time.perf_counter() - t0

    dur = "whole scenario" if s.handling_duration is None else f"first {s.handling_duration:g} s"
    say(f"[2/4] handling task: STD and APC, {dur}")
    t0 = time.perf_counter()
    hres = run_handling_study(robot, s.scenario, "both", seed=s.seed, duration=s.handling_duration,
                              progress=progress)
    handling_summary = summarize_handling(hres)
    lo, hi = handling_summary["controllers"]["apc"]["limits_N"]
    plt.close(plot_handling(list(hres.traces.values()), out / "handling.png", f_min=lo, f_max=hi))
    files.append("handling.png")
    for c, tr in hres.traces.items():
        save_trace_npz(out / f"handling_{c}.npz", tr, robot=robot)
        files.append(f"handling_{c}.npz")
    timing["handling"] = time.perf_counter() - t0

    say("[3/4] preload trade-off: stiffness, slack reserve and holding power per eta")
    t0 = time.perf_counter()
    labels = ["vertical path z = 0.3..2 m", "handling trajectory"]
    trades = [vertical_path_tradeoff(robot, etas=TRADEOFF_ETAS, count=s.tradeoff_count),
              handling_tradeoff(robot, s.scenario, etas=TRADEOFF_ETAS, interval=s.tradeoff_interval)]
    fig = plot_preload_tradeoff(trades, labels=labels)
    save_figure(fig, out / "preload_tradeoff.png", dpi=100)
    plt.close(fig)
    files.append("preload_tradeoff.png")
    trade_header = TRADEOFF_HEADER
    trade_rows = [row for tr, lab in zip(trades, labels, strict=True) for row in _tradeoff_rows(tr, lab)]
    comparisons = [_tradeoff_comparison(tr, lab) for tr, lab in zip(trades, labels, strict=True)]
    timing["preload_tradeoff"] = time.perf_counter() - t0

    say("[4/4] claims and report")
    claims = check_claims(path_summary, handling_summary)
    summary = {
        "settings": asdict(s),
        "robot": robot.name,
        "path_study": path_summary,
        "handling": handling_summary,
        "preload_tradeoff": {"header": trade_header, "rows": trade_rows, "comparison": comparisons},
        "claims": [asdict(c) for c in claims],
        "timing_s": timing,
        "files": [*files, "report.md", "report.html", "summary.json"],
    }
    write_json(out / "summary.json", summary)
    write_report(out, summary, path_text=format_path_summary(path_summary),
                 handling_text=format_handling_summary(handling_summary),
                 tradeoff_text=_tradeoff_text(comparisons, markdown_table(trade_header, trade_rows)),
                 claims=claims)
    return summary


def write_report(
    out: Path,
    summary: dict[str, Any],
    *,
    path_text: str,
    handling_text: str,
    tradeoff_text: str,
    claims: list[ClaimCheck],
) -> Path:
    """Write ``report.md`` and ``report.html`` into ``out``; returns the markdown file.

    The HTML page holds its figures as data URIs (one file that can be mailed); the markdown
    file links them by name. A ``robot.png`` listed in ``summary["files"]`` goes on top.
    """
    s = summary["settings"]
    n_ok = sum(c.reproduced is True for c in claims)
    t = summary["timing_s"]
    hd = s["handling_duration"]
    dur = "the whole scenario" if hd is None else f"the first {hd:g} s"
    lines = [
        "# cablerobot: reproducing *Adaptive Preload Control of Cable-Driven Parallel Robots for "
        "Handling Task*",
        "",
        f"Robot `{summary['robot']}`, simulated (plant with model mismatch, seed "
        f"{summary['handling']['seed']}); path study on "
        f"the vertical path z = 0..3 m in {1e3 * s['path_step']:g} mm steps; handling task over {dur}. "
        f"Every number below is in `summary.json`. Run time: path study {t['path_study']:.1f} s, handling "
        f"{t['handling']:.1f} s, preload trade-off {t['preload_tradeoff']:.1f} s.",
        "",
        *([f"![the robot {summary['robot']}](robot.png)", "",
           "The robot at the middle of its default path with the exact preload at eta = 0.5 for gravity: "
           "frame anchors and pulleys with their cable numbers, cables coloured by force (`cablerobot view` "
           "draws the same scene in 3-D).", ""] if "robot.png" in summary.get("files", []) else []),
        f"## Claims of the paper ({n_ok} of {len(claims)} reproduced)",
        "",
        format_claims(claims),
        "",
        "The robot's geometry is the public 2016 COPacabana data set, not the paper's rebuilt robot, so "
        "absolute numbers (such as the height of the feasibility limit) differ; the behaviour is what is "
        "checked.",
        "",
        "## Path study (paper Fig. 3)",
        "",
        "![path study](path_study.png)",
        "",
        path_text.replace("## Path study", "### Path study", 1),
        "",
        "## Handling task (paper Fig. 5)",
        "",
        "Measured cable forces with the limits (red dashed) and APC's target forces (thin dashed), pose "
        "errors e = y_tar - y_DK from the encoders by forward kinematics (the dotted grey line is the norm "
        "of the true error, which includes cable elongation), observed wrench w_c and eta over time; STD "
        "left, APC right.",
        "",
        "![handling task](handling.png)",
        "",
        handling_text.replace("## Handling task", "### Handling task", 1),
        "",
        "Energy proxy: motor copper losses sum_i (tau_i / k_t)^2 R with tau_i = f_i R_D / i_G from the true "
        "cable forces, integrated over time.",
        "",
        "## What preload buys and what it costs",
        "",
        "![preload trade-off](preload_tradeoff.png)",
        "",
        tradeoff_text,
        "",
        "## Files",
        "",
        ", ".join(f"`{f}`" for f in summary["files"]),
        "",
    ]
    text = "\n".join(lines)
    md = out / "report.md"
    atomic_write_text(md, text)
    page = markdown_to_html(text, title="cablerobot reproduce", base=out)
    atomic_write_text(out / "report.html", page)
    return md


# --------------------------------------------------------------------------- html

_MIME = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg", ".gif": "image/gif",
         ".svg": "image/svg+xml", ".webp": "image/webp"}

_STYLE = ("body{font-family:sans-serif;max-width:80em;margin:2em auto;padding:0 1em;line-height:1.4}"
          "table{border-collapse:collapse;font-size:90%}td,th{border:1px solid #bbb;padding:2px 6px}"
          "code{background:#f3f3f3}img{max-width:100%}")


def require_markdown_it() -> Any:
    """``markdown_it.MarkdownIt``, or an ImportError that names the ``report`` extra."""
    try:
        from markdown_it import MarkdownIt
    except ImportError as exc:
        raise ImportError(
            'the HTML report needs markdown-it-py, which is not installed: pip install "cablerobot[report]" '
            "(or pip install markdown-it-py)"
        ) from exc
    return MarkdownIt


def _data_uri(src: str, base: Path) -> str | None:
    """``src`` (a file name relative to ``base``) as a base64 data URI; ``None`` if it is not a local file."""
    import base64
    from urllib.parse import unquote, urlparse

    if urlparse(src).scheme:  # http:, data:, ...: not a local file
        return None
    f = base / unquote(src)
    mime = _MIME.get(f.suffix.lower())
    if mime is None or not f.is_file():
        return None
    return f"data:{mime};base64," + base64.b64encode(f.read_bytes()).decode("ascii")


def markdown_to_html(text: str, title: str = "report", base: str | Path | None = None) -> str:
    """A standalone HTML page of a markdown text (CommonMark and tables, through markdown-it-py).

    Raw HTML in ``text`` is escaped, not passed through. With ``base``, every image whose source
    is a file in ``base`` is embedded as a base64 data URI, so that the one HTML file holds its
    figures (it can be mailed); an image that cannot be embedded gives one warning.

    Parameters
    ----------
    text : str
        Markdown.
    title : str
        The page title.
    base : str or Path, optional
        Folder the image sources are relative to (``None``: images are left as links).

    Returns
    -------
    str
        The HTML page.

    Raises
    ------
    ImportError
        If markdown-it-py (the ``report`` extra) is not installed.

    Examples
    --------
    >>> body = markdown_to_html("# T\\n\\n| a | b |\\n|---|---|\\n| 1 | `x` |", "t").split("<body>")[1]
    >>> print(body.split("</body>")[0].strip())
    <h1>T</h1>
    <table>
    <thead>
    <tr>
    <th>a</th>
    <th>b</th>
    </tr>
    </thead>
    <tbody>
    <tr>
    <td>1</td>
    <td><code>x</code></td>
    </tr>
    </tbody>
    </table>
    """
    import html
    import warnings

    md = require_markdown_it()("commonmark", {"html": False}).enable("table")
    tokens = md.parse(text)
    if base is not None:
        folder = Path(base)
        for tok in tokens:
            for child in tok.children or ():
                if child.type != "image":
                    continue
                src = str(child.attrGet("src") or "")
                uri = _data_uri(src, folder)
                if uri is None:
                    warnings.warn(f"report HTML: the image {src!r} is not a figure file in {folder}; "
                                  "left as a link", UserWarning, stacklevel=2)
                else:
                    child.attrSet("src", uri)
    body = md.renderer.render(tokens, md.options, {})
    return (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{html.escape(title)}</title>"
            f"<style>{_STYLE}</style></head><body>\n{body}</body></html>\n")
