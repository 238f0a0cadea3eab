"""Summary figures of the handling task, per run and STD against APC, and their markdown text.

:func:`summarize_trace` condenses one :class:`~cablerobot.studies.handling.HandlingTrace`
into the figures of the summary table:

- share of time each cable's **measured** force is below ``f_min`` / above ``f_max``
  (as the experiment sees it; the true forces are summarised too), over the whole run
  and outside the excluded windows (the jam), and min/max force per cable;
- RMS and max force tracking error ``f_tar - f_meas`` (APC only);
- max and RMS pose error ``e = y_tar - y`` from the encoders (``y_DK``, forward
  kinematics of the encoder angles, as in the paper) and from the true pose (which
  includes cable elongation, which the experiment could not measure); translation
  as the Euclidean norm of the position error (m), rotation as the norm of the
  Euler-angle error (rad, wrapped to ``(-pi, pi]``);
- energy proxy: motor copper losses ``sum_i (tau_i / k_t)^2 R`` with
  ``tau_i = f_i R_D / i_G`` from the true cable forces, integrated over time (J);
- real-time factor (simulated time / wall time) and controller step times.

Time shares and RMS values weight every sample by the time it holds
(``t[k+1] - t[k]``, the last sample the previous interval), so they do not depend
on how densely the log was written. :func:`compare_controllers` sets APC against
STD, :func:`summarize_handling` summarises a whole
:class:`~cablerobot.studies.handling.HandlingStudyResult` and
:func:`format_handling_summary` writes it as markdown.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from cablerobot.model.robot import Robot
from cablerobot.studies.handling import LIMIT_BAND, HandlingStudyResult, HandlingTrace, _is_angle

__all__ = [
    "compare_controllers",
    "format_handling_summary",
    "summarize_handling",
    "summarize_trace",
]


# --------------------------------------------------------------------------- summary


def _time_weights(t: np.ndarray) -> np.ndarray:
    """Weight of each sample: the time it holds (sample and hold)."""
    dt = np.diff(t)
    return np.append(dt, dt[-1])


def _wshare(mask: np.ndarray, w: np.ndarray) -> float:
    """Time-weighted share of ``mask`` (samples on axis 0)."""
    total = w.sum()
    return float((mask * w.reshape((-1,) + (1,) * (mask.ndim - 1))).sum(axis=0) / total) if mask.ndim == 1 \
        else (mask * w[:, None]).sum(axis=0) / total


def _wrms(values: np.ndarray, w: np.ndarray) -> float | None:
    """Time-weighted RMS over samples (axis 0) and any trailing axes; NaN entries (a dropped-out
    sensor) are left out, None if nothing is left."""
    v = np.asarray(values, dtype=float).reshape(len(w), -1)
    ok = np.isfinite(v)
    ww = np.broadcast_to(w[:, None], v.shape)[ok]
    if ww.sum() <= 0:
        return None
    return float(np.sqrt((v[ok] ** 2 * ww).sum() / ww.sum()))


def _nan_extreme(f: np.ndarray, fn, axis=None):
    """``fn`` (np.min or np.max) over the finite entries; None where there are none."""
    ok = np.isfinite(f)
    if axis is None:
        return float(fn(f[ok])) if ok.any() else None
    return [float(fn(col[np.isfinite(col)])) if np.isfinite(col).any() else None for col in f.T]


def _force_block(f: np.ndarray, w: np.ndarray, outside: np.ndarray, f_min: float, f_max: float,
                 tol: float, band: float) -> dict[str, Any]:
    below = f < f_min - tol
    above = f > f_max + tol
    below_band = f < f_min - band
    above_band = f > f_max + band
    wo = w[outside]
    out = {
        "share_below_f_min": _wshare(below, w),
        "share_above_f_max": _wshare(above, w),
        "share_any_below_f_min": _wshare(below.any(axis=1), w),
        "share_any_above_f_max": _wshare(above.any(axis=1), w),
        "min_force_N": _nan_extreme(f, np.min, axis=0),
        "max_force_N": _nan_extreme(f, np.max, axis=0),
        "min_N": _nan_extreme(f, np.min),
        "max_N": _nan_extreme(f, np.max),
        "band_N": band,
        "share_any_below_f_min_band": _wshare(below_band.any(axis=1), w),
        "share_any_above_f_max_band": _wshare(above_band.any(axis=1), w),
    }
    if wo.size and wo.sum() > 0:
        out.update({
            "share_below_f_min_outside": _wshare(below[outside], wo),
            "share_above_f_max_outside": _wshare(above[outside], wo),
            "share_any_below_f_min_outside": _wshare(below[outside].any(axis=1), wo),
            "share_any_above_f_max_outside": _wshare(above[outside].any(axis=1), wo),
            "share_any_outside_limits_outside": _wshare((below | above)[outside].any(axis=1), wo),
            "share_any_outside_limits_outside_band":
                _wshare((below_band | above_band)[outside].any(axis=1), wo),
            "min_N_outside": _nan_extreme(f[outside], np.min),
            "max_N_outside": _nan_extreme(f[outside], np.max),
        })
    else:
        out.update({k: None for k in (
            "share_below_f_min_outside", "share_above_f_max_outside", "share_any_below_f_min_outside",
            "share_any_above_f_max_outside", "share_any_outside_limits_outside",
            "share_any_outside_limits_outside_band", "min_N_outside",
            "max_N_outside")})
    return out


def _pose_block(e: np.ndarray, names: Sequence[str], w: np.ndarray) -> dict[str, Any]:
    trans = [j for j, n in enumerate(names) if not _is_angle(n)]
    rot = [j for j, n in enumerate(names) if _is_angle(n)]
    out: dict[str, Any] = {"max_abs": {n: float(np.abs(e[:, j]).max()) for j, n in enumerate(names)},
                           "rms": {n: _wrms(e[:, j], w) for j, n in enumerate(names)}}
    for label, idx, unit in (("position", trans, "m"), ("rotation", rot, "rad")):
        if idx:
            norm = np.linalg.norm(e[:, idx], axis=1)
            out[f"{label}_max_{unit}"] = float(norm.max())
            out[f"{label}_rms_{unit}"] = _wrms(norm, w)
        else:
            out[f"{label}_max_{unit}"] = None
            out[f"{label}_rms_{unit}"] = None
    return out


def _step_block(step_times: np.ndarray | None) -> dict[str, Any]:
    if step_times is None or len(step_times) == 0:
        return {"steps": 0, "median_s": None, "p99_s": None, "max_s": None}
    s = np.asarray(step_times, dtype=float)
    return {"steps": int(s.size), "median_s": float(np.median(s)), "p99_s": float(np.percentile(s, 99)),
            "max_s": float(s.max())}


def summarize_trace(
    robot: Robot,
    trace: HandlingTrace,
    *,
    f_min: float | None = None,
    f_max: float | None = None,
    tol: float = 1e-9,
    band: float = LIMIT_BAND,
) -> dict[str, Any]:
    """The summary figures of one run (see the module docstring), JSON-ready.

    Parameters
    ----------
    robot : Robot
        The controller's model: drum radii, gear ratios, ``motor_torque_constant``
        and ``motor_resistance`` give the energy proxy; its limits are the default ones.
    trace : HandlingTrace
    f_min, f_max : float, N, optional
        Force limits (default: the smallest ``robot.f_min`` and largest ``robot.f_max``).
    tol : float, N
        A force counts as below ``f_min`` if ``f < f_min - tol`` (above likewise).
    band : float, N
        The ``*_band`` shares count only forces more than ``band`` outside the limits
        (sensor noise and bias, a few newtons, put measured forces of a cable held at a
        limit on both sides of it half of the time).

    Returns
    -------
    dict
        ``controller``, ``duration_s``, ``samples``, ``limits_N``, ``exclude_s``,
        ``forces`` (measured; per-cable lists have length m; ``*_outside`` leave out the
        excluded windows), ``forces_true`` (same for the true forces),
        ``force_tracking`` (``rms_N``, ``max_N``, ``rms_N_outside``; ``None`` without
        target forces), ``feasible_share`` (APC), ``pose_error_fk`` / ``pose_error_true``
        (``position_max_m``, ``position_rms_m``, ``rotation_max_rad``,
        ``rotation_rms_rad``, per component ``max_abs`` and ``rms``),
        ``energy_J``, ``mean_copper_loss_W``, ``wall_time_s``, ``real_time_factor``,
        ``step_time`` (``steps``, ``median_s``, ``p99_s``, ``max_s``).

    Raises
    ------
    ValueError
        If the trace has another number of cables than the robot or the limits are bad.
    """
    from cablerobot.analysis.energy import copper_losses, path_energy
    from cablerobot.studies.report_utils import to_jsonable

    if trace.m != robot.m:
        raise ValueError(f"trace has {trace.m} cables, robot {robot.name!r} has {robot.m}")
    lo = float(np.min(robot.f_min)) if f_min is None else float(f_min)
    hi = float(np.max(robot.f_max)) if f_max is None else float(f_max)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
        raise ValueError(f"force limits must satisfy 0 <= f_min < f_max, got {lo:g}, {hi:g}")
    t = np.asarray(trace.t, dtype=float)
    w = _time_weights(t)
    outside = trace.outside_mask()
    fm = np.asarray(trace.forces_measured, dtype=float)
    ft = np.asarray(trace.forces_true, dtype=float)
    tracking: dict[str, Any] = {"rms_N": None, "max_N": None, "rms_N_outside": None, "rms_per_cable_N": None}
    if trace.forces_target is not None:
        err = np.asarray(trace.forces_target, dtype=float) - fm
        tracking = {
            "rms_N": _wrms(err, w),
            "max_N": _nan_extreme(np.abs(err), np.max),
            "rms_N_outside": _wrms(err[outside], w[outside]) if outside.any() else None,
            "rms_per_cable_N": [_wrms(err[:, i], w) for i in range(trace.m)],
        }
    power = copper_losses(robot, np.clip(ft, 0.0, None))
    energy = float(path_energy(power, t))
    wall = float(trace.wall_time)
    sim = float(trace.simulated_time) if math.isfinite(trace.simulated_time) else trace.duration
    return to_jsonable({
        "controller": trace.controller,
        "duration_s": trace.duration,
        "samples": int(t.size),
        "limits_N": [lo, hi],
        "exclude_s": [list(x) for x in trace.exclude],
        "forces": _force_block(fm, w, outside, lo, hi, tol, band),
        "forces_true": _force_block(ft, w, outside, lo, hi, tol, band),
        "force_tracking": tracking,
        "feasible_share": None if trace.feasible is None else _wshare(np.asarray(trace.feasible, bool), w),
        "pose_error_fk": _pose_block(trace.pose_error_fk, trace.pose_names, w),
        "pose_error_true": _pose_block(trace.pose_error_true, trace.pose_names, w),
        "energy_J": energy,
        "mean_copper_loss_W": energy / trace.duration,
        "wall_time_s": wall if math.isfinite(wall) else None,
        "simulated_time_s": sim,
        "real_time_factor": sim / wall if math.isfinite(wall) and wall > 0 else None,
        "step_time": _step_block(trace.step_times),
        "control_events": _events_block(trace.control_events),
    })


#: controller events listed one by one in a summary (all are counted)
MAX_LISTED_EVENTS = 50


def _events_block(events: tuple[tuple[float, str, int, str], ...]) -> dict[str, Any]:
    counts: dict[str, int] = {}
    for _, kind, _, _ in events:
        counts[kind] = counts.get(kind, 0) + 1
    listed = [{"t_s": float(t), "kind": k, "cable": int(c) + 1 if c >= 0 else None, "reason": r}
              for t, k, c, r in events[:MAX_LISTED_EVENTS]]
    return {"count": len(events), "by_kind": counts, "listed": listed}


def _ratio(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or b <= 0:
        return None
    return a / b


def compare_controllers(std: dict[str, Any], apc: dict[str, Any]) -> dict[str, Any]:
    """APC against STD from two :func:`summarize_trace` dictionaries.

    Returns ratios APC/STD of the max and RMS position and rotation errors (encoders and
    true), of the energy, and the difference of the time shares below ``f_min``.
    """
    out: dict[str, Any] = {}
    for src in ("pose_error_fk", "pose_error_true"):
        out[src] = {key: _ratio(apc[src][key], std[src][key])
                    for key in ("position_max_m", "position_rms_m", "rotation_max_rad", "rotation_rms_rad")}
    out["energy_ratio"] = _ratio(apc["energy_J"], std["energy_J"])
    out["share_any_below_f_min"] = {"std": std["forces"]["share_any_below_f_min"],
                                    "apc": apc["forces"]["share_any_below_f_min"]}
    return out


def summarize_handling(res: HandlingStudyResult) -> dict[str, Any]:
    """Summary per controller and, with both, the APC/STD comparison (JSON-ready)."""
    lo, hi = res.options.get("limits_N", (None, None))  # the controller's limits (scenario's or robot's)
    per = {c: summarize_trace(res.robot, tr, f_min=lo, f_max=hi) for c, tr in res.traces.items()}
    out: dict[str, Any] = {
        "robot": res.robot.name,
        "scenario": res.scenario_name,
        "seed": res.seed,
        "options": res.options,
        "controllers": per,
    }
    if "std" in per and "apc" in per:
        out["apc_vs_std"] = compare_controllers(per["std"], per["apc"])
    return out


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.2f}%"


def _mm(x: float | None) -> str:
    return "-" if x is None else f"{1e3 * x:.3g}"


def _mrad(x: float | None) -> str:
    return "-" if x is None else f"{1e3 * x:.3g}"


def _us(x: float | None) -> str:
    return "-" if x is None else f"{1e6 * x:.1f}"


def format_handling_summary(summary: dict[str, Any]) -> str:
    """The summary of :func:`summarize_handling` as markdown tables."""
    from cablerobot.studies.report_utils import format_number, markdown_table

    per = summary["controllers"]
    names = list(per)
    first = per[names[0]]
    lo, hi = first["limits_N"]
    lines = [f"## Handling task: {summary['robot']}, scenario {summary['scenario']!r}, "
             f"seed {summary['seed']}, {first['duration_s']:.2f} s simulated, limits {lo:g}-{hi:g} N", ""]
    lines += [f"Measured forces; 'beyond band' counts only forces more than {first['forces']['band_N']:g} N "
              "outside the limits (sensor noise and bias).", ""]
    if first["exclude_s"]:
        windows = ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in first["exclude_s"])
        lines += [f"'outside jam' leaves out {windows}", ""]
    rows = []
    for c in names:
        s = per[c]
        f = s["forces"]
        ft = s["force_tracking"]
        fk, tr = s["pose_error_fk"], s["pose_error_true"]
        rows.append([
            c.upper(), _pct(f["share_any_below_f_min"]), _pct(f["share_any_above_f_max"]),
            f"{_pct(f['share_any_outside_limits_outside'])} / "
            f"{_pct(f['share_any_outside_limits_outside_band'])}",
            format_number(f["min_N"]), format_number(f["max_N"]),
            format_number(ft["rms_N"]),
            f"{_mm(fk['position_max_m'])} / {_mm(fk['position_rms_m'])}",
            f"{_mrad(fk['rotation_max_rad'])} / {_mrad(fk['rotation_rms_rad'])}",
            f"{_mm(tr['position_max_m'])} / {_mm(tr['position_rms_m'])}",
            f"{_mrad(tr['rotation_max_rad'])} / {_mrad(tr['rotation_rms_rad'])}",
            format_number(s["energy_J"]), format_number(s["real_time_factor"], 3),
            _us(s["step_time"]["median_s"]), _us(s["step_time"]["p99_s"]),
        ])
    lines.append(markdown_table(
        ["ctrl", "any cable < f_min", "any cable > f_max",
         "outside limits, outside jam (strict / beyond band)", "min f N", "max f N", "RMS f_tar-f_meas N",
         "pos err FK max/RMS mm", "rot err FK max/RMS mrad",
         "pos err true max/RMS mm", "rot err true max/RMS mrad", "copper loss J",
         "real-time factor", "step median us", "step p99 us"],
        rows))
    m = len(first["forces"]["share_below_f_min"])
    lines += ["", "Per cable (measured forces): share of time below f_min / above f_max; min / max force N",
              ""]
    header = ["ctrl"] + [f"cable {i + 1}" for i in range(m)]
    crow = []
    for c in names:
        f = per[c]["forces"]
        crow.append([c.upper()] + [
            f"{_pct(f['share_below_f_min'][i])} / {_pct(f['share_above_f_max'][i])}; "
            f"{format_number(f['min_force_N'][i], 3)} / {format_number(f['max_force_N'][i], 3)}"
            for i in range(m)])
    lines.append(markdown_table(header, crow))
    cmp = summary.get("apc_vs_std")
    if cmp:
        r = cmp["pose_error_fk"]
        lines += ["", "APC / STD pose error ratio (encoders): position max "
                  f"{format_number(r['position_max_m'], 3)}, RMS {format_number(r['position_rms_m'], 3)}; "
                  f"rotation max {format_number(r['rotation_max_rad'], 3)}, "
                  f"RMS {format_number(r['rotation_rms_rad'], 3)}; energy ratio "
                  f"{format_number(cmp['energy_ratio'], 3)}"]
    for c in names:
        ev = per[c].get("control_events")
        if not ev or not ev["count"]:
            continue
        kinds = ", ".join(f"{k} x{n}" for k, n in ev["by_kind"].items())
        lines += ["", f"Controller events ({c.upper()}): {ev['count']} ({kinds})", ""]
        rows = [[f"{e['t_s']:.3f}", e["kind"], "-" if e["cable"] is None else str(e["cable"]), e["reason"]]
                for e in ev["listed"]]
        lines.append(markdown_table(["t s", "event", "cable", "reason"], rows))
        if ev["count"] > len(ev["listed"]):
            lines.append(f"(first {len(ev['listed'])} of {ev['count']} listed; summary.json counts all)")
    return "\n".join(lines)
