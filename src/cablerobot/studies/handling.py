"""The paper's handling task (Fig. 5): STD and APC on one scenario, and its summary figures.

:func:`run_handling_study` runs the closed-loop simulation
(:func:`cablerobot.simulation.run_handling`) once per controller and turns every
log into a :class:`HandlingTrace`, the study's fixed view of a run (time, poses,
forces, eta, observed wrench, feasibility, controller step times).
:func:`summarize_trace` condenses one trace into the figures of the summary table:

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
on how densely the log was written. Plotting is in
:mod:`cablerobot.studies.handling_plots`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np

from cablerobot.model.robot import Robot

__all__ = [
    "CONTROLLERS",
    "JAM_SETTLE",
    "LIMIT_BAND",
    "HandlingController",
    "HandlingStudyResult",
    "HandlingTrace",
    "check_controllers",
    "compare_controllers",
    "format_handling_summary",
    "load_trace_npz",
    "run_handling_study",
    "save_trace_npz",
    "summarize_handling",
    "summarize_trace",
    "trace_from_log",
    "trace_table",
]

HandlingController = Literal["std", "apc"]
#: the controllers of the handling task, in the paper's order
CONTROLLERS: tuple[str, ...] = get_args(HandlingController)

_FULL_POSE_NAMES = ("x", "y", "z", "alpha", "beta", "gamma")

#: default margin of the ``*_band`` limit shares, N (see :func:`summarize_trace`)
LIMIT_BAND = 10.0

ProgressFn = Callable[[Iterable[Any], int, str], Iterable[Any]]


def check_controllers(controllers: str | Sequence[str]) -> tuple[str, ...]:
    """Validate controller names; ``"both"`` means ``("std", "apc")``.

    Examples
    --------
    >>> check_controllers("both")
    ('std', 'apc')
    >>> check_controllers(["apc"])
    ('apc',)
    """
    names = list(CONTROLLERS) if controllers == "both" else [controllers] if isinstance(controllers, str) \
        else list(controllers)
    if not names:
        raise ValueError("controllers must name at least one of 'std', 'apc'")
    for c in names:
        if c not in CONTROLLERS:
            raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)} or 'both', got {c!r}")
    if len(set(names)) != len(names):
        raise ValueError(f"controllers listed twice: {names}")
    return tuple(names)


# --------------------------------------------------------------------------- trace


@dataclass(frozen=True)
class HandlingTrace:
    """One closed-loop run as arrays (the study's view of a simulation log).

    ``k`` samples, ``m`` cables, ``p`` pose components (the robot's pose size),
    ``n`` wrench components (the robot's degrees of freedom).

    Attributes
    ----------
    controller : {"std", "apc"}
    t : (k,) ndarray, s
        Strictly increasing sample times.
    pose_target : (k, p) ndarray, m and rad
        Target pose ``y_tar``.
    pose_fk : (k, p) ndarray
        Pose from the encoders by forward kinematics (``y_DK`` in the paper).
    pose_true : (k, p) ndarray
        True pose of the simulated platform.
    forces_true : (k, m) ndarray, N
        True cable forces.
    forces_measured : (k, m) ndarray, N
        Force sensor readings.
    forces_target : (k, m) ndarray or None, N
        APC target forces ``f_tar``; ``None`` for STD.
    eta : (k,) ndarray
        Preload parameter of the schedule (also logged for STD, which ignores it).
    wrench_observed : (k, n) ndarray, N and N m
        Observed wrench ``w_obs = A^T(y_tar) f_meas``.
    feasible : (k,) ndarray of bool or None
        Whether the preload optimisation found a feasible distribution (APC).
    step_times : (c,) ndarray or None, s
        Wall time of every controller step of the run.
    wall_time : float, s
        Wall time of the whole run.
    simulated_time : float, s
        Simulated time of the run (default: ``t[-1] - t[0]``); the real-time factor is
        ``simulated_time / wall_time``.
    pose_names : tuple of str
        Names of the pose components, e.g. ``("x", "y", "z", "alpha", "beta", "gamma")``.
    exclude : tuple of (float, float)
        Time windows the "outside" figures leave out (the jam), s.
    events : dict of str to float
        Named instants for the figure (e.g. ``{"load": 22.0, "unload": 55.4}``), s.
    control_events : tuple of (float, str, int, str)
        The controller's reactions ``(t, kind, cable, reason)`` (cable -1: none in
        particular), from :attr:`cablerobot.simulation.SimulationLog.events`.
    """

    controller: str
    t: np.ndarray
    pose_target: np.ndarray
    pose_fk: np.ndarray
    pose_true: np.ndarray
    forces_true: np.ndarray
    forces_measured: np.ndarray
    forces_target: np.ndarray | None
    eta: np.ndarray
    wrench_observed: np.ndarray
    feasible: np.ndarray | None = None
    step_times: np.ndarray | None = None
    wall_time: float = math.nan
    simulated_time: float = math.nan
    pose_names: tuple[str, ...] = _FULL_POSE_NAMES
    exclude: tuple[tuple[float, float], ...] = ()
    events: dict[str, float] = field(default_factory=dict)
    control_events: tuple[tuple[float, str, int, str], ...] = ()

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"trace `t` must be 1-D with at least 2 samples, got shape {t.shape}")
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise ValueError("trace `t` must be finite and strictly increasing")
        k = t.size
        p = len(self.pose_names)
        checks = {
            "pose_target": (k, p), "pose_fk": (k, p), "pose_true": (k, p),
            "forces_true": (k, None), "forces_measured": (k, None), "eta": (k,), "wrench_observed": (k, None),
        }
        if self.forces_target is not None:
            checks["forces_target"] = (k, None)
        if self.feasible is not None:
            checks["feasible"] = (k,)
        m = np.shape(self.forces_true)[-1] if np.ndim(self.forces_true) == 2 else None
        for name, shape in checks.items():
            a = np.asarray(getattr(self, name))
            want = tuple(m if (s is None and name.startswith("forces")) else s for s in shape)
            ok = a.ndim == len(want) and all(w is None or w == d for w, d in zip(want, a.shape, strict=True))
            if not ok:
                raise ValueError(f"trace `{name}` must have shape {want} (k = {k} samples), got {a.shape}")
            # a measured force may be NaN (a sensor that dropped out); everything else must be finite
            if name not in ("feasible", "forces_measured") and not np.all(np.isfinite(a)):
                bad = np.argwhere(~np.isfinite(a))[0]
                raise ValueError(f"trace `{name}` has a non-finite value at sample {int(bad[0])} "
                                 f"(t = {t[bad[0]]:.4f} s)")
        if self.controller not in CONTROLLERS:
            raise ValueError(f"trace controller must be one of {CONTROLLERS}, got {self.controller!r}")

    @property
    def m(self) -> int:
        """Number of cables."""
        return int(np.shape(self.forces_true)[1])

    @property
    def duration(self) -> float:
        """Simulated time ``t[-1] - t[0]``, s."""
        return float(self.t[-1] - self.t[0])

    @property
    def pose_error_fk(self) -> np.ndarray:
        """``y_tar - y_DK`` (k, p), angles wrapped to (-pi, pi]."""
        return _pose_error(self.pose_target, self.pose_fk, self.pose_names)

    @property
    def pose_error_true(self) -> np.ndarray:
        """``y_tar - y_true`` (k, p), angles wrapped to (-pi, pi]."""
        return _pose_error(self.pose_target, self.pose_true, self.pose_names)

    def outside_mask(self) -> np.ndarray:
        """(k,) bool: samples outside every excluded window."""
        inside = np.zeros(self.t.shape, dtype=bool)
        for a, b in self.exclude:
            inside |= (self.t >= a) & (self.t <= b)
        return ~inside


def _is_angle(name: str) -> bool:
    return name in ("alpha", "beta", "gamma", "phi")


def _pose_error(target: np.ndarray, actual: np.ndarray, names: Sequence[str]) -> np.ndarray:
    e = np.asarray(target, dtype=float) - np.asarray(actual, dtype=float)
    for j, name in enumerate(names):
        if _is_angle(name):
            e[:, j] = np.mod(e[:, j] + np.pi, 2 * np.pi) - np.pi
    return e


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


# --------------------------------------------------------------------------- study


@dataclass(frozen=True)
class HandlingStudyResult:
    """Result of :func:`run_handling_study`: one trace per controller.

    Attributes
    ----------
    robot : Robot
    scenario_name : str
    seed : int
    traces : dict of str to HandlingTrace
        Keyed by controller, in the order run.
    options : dict
        Scenario and run options worth reporting (duration, jam window, ...).
    """

    robot: Robot
    scenario_name: str
    seed: int
    traces: dict[str, HandlingTrace]
    options: dict[str, Any] = field(default_factory=dict)


def summarize_handling(res: HandlingStudyResult) -> dict[str, Any]:
    """Summary per controller and, with both, the APC/STD comparison (JSON-ready)."""
    per = {c: summarize_trace(res.robot, tr) for c, tr in res.traces.items()}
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


# --------------------------------------------------------------------------- files


def trace_table(trace: HandlingTrace, every: int = 1) -> tuple[list[str], list[list[Any]]]:
    """The trace as a CSV table, one row per sample (every ``every``-th sample).

    Columns: ``t``, ``<pose>_tar``, ``<pose>_fk``, ``<pose>_true``, ``f{i}_true``,
    ``f{i}_meas``, ``f{i}_tar`` (APC only), ``eta``, ``w0..w{n-1}``, ``feasible`` (APC only),
    cables numbered from 1 as in the paper.
    """
    names = trace.pose_names
    m = trace.m
    header = ["t", *(f"{n}_tar" for n in names), *(f"{n}_fk" for n in names), *(f"{n}_true" for n in names),
              *(f"f{i + 1}_true" for i in range(m)), *(f"f{i + 1}_meas" for i in range(m))]
    cols = [trace.t[:, None], trace.pose_target, trace.pose_fk, trace.pose_true, trace.forces_true,
            trace.forces_measured]
    if trace.forces_target is not None:
        header += [f"f{i + 1}_tar" for i in range(m)]
        cols.append(trace.forces_target)
    header.append("eta")
    cols.append(np.asarray(trace.eta)[:, None])
    nw = np.shape(trace.wrench_observed)[1]
    header += [f"w{j}" for j in range(nw)]
    cols.append(trace.wrench_observed)
    if int(every) != every or every < 1:
        raise ValueError(f"every must be a positive integer, got {every!r}")
    data = np.hstack([np.asarray(c, dtype=float) for c in cols])[:: int(every)]
    rows = data.tolist()
    if trace.feasible is not None:
        header.append("feasible")
        for row, f in zip(rows, np.asarray(trace.feasible, bool)[:: int(every)], strict=True):
            row.append(bool(f))
    return header, rows


_NPZ_ARRAYS = ("t", "pose_target", "pose_fk", "pose_true", "forces_true", "forces_measured", "forces_target",
               "eta", "wrench_observed", "feasible", "step_times")


def save_trace_npz(path: str | Path, trace: HandlingTrace) -> Path:
    """Write the trace as a compressed ``.npz`` (arrays as in :class:`HandlingTrace`); returns the path."""
    p = Path(path)
    arrays: dict[str, Any] = {k: np.asarray(getattr(trace, k)) for k in _NPZ_ARRAYS
                              if getattr(trace, k) is not None}
    arrays["controller"] = np.array(trace.controller)
    arrays["pose_names"] = np.array(trace.pose_names)
    arrays["wall_time"] = np.array(float(trace.wall_time))
    arrays["simulated_time"] = np.array(float(trace.simulated_time))
    arrays["exclude"] = np.array(trace.exclude, dtype=float).reshape(-1, 2)
    arrays["event_names"] = np.array(list(trace.events), dtype=str)
    arrays["event_times"] = np.array(list(trace.events.values()), dtype=float)
    ce = trace.control_events
    arrays["control_event_t"] = np.array([e[0] for e in ce], dtype=float)
    arrays["control_event_kind"] = np.array([e[1] for e in ce], dtype=str)
    arrays["control_event_cable"] = np.array([e[2] for e in ce], dtype=np.int64)
    arrays["control_event_reason"] = np.array([e[3] for e in ce], dtype=str)
    with p.open("wb") as fh:
        np.savez_compressed(fh, **arrays)
    return p


def load_trace_npz(path: str | Path) -> HandlingTrace:
    """Read a trace written by :func:`save_trace_npz`."""
    with np.load(Path(path), allow_pickle=False) as z:
        kw: dict[str, Any] = {k: (z[k] if k in z.files else None) for k in _NPZ_ARRAYS}
        return HandlingTrace(
            controller=str(z["controller"]), pose_names=tuple(str(s) for s in z["pose_names"]),
            wall_time=float(z["wall_time"]), simulated_time=float(z["simulated_time"]),
            exclude=tuple((float(a), float(b)) for a, b in z["exclude"]),
            events={str(n): float(v) for n, v in zip(z["event_names"], z["event_times"], strict=True)},
            control_events=tuple(
                (float(t), str(k), int(c), str(r))
                for t, k, c, r in zip(z["control_event_t"], z["control_event_kind"], z["control_event_cable"],
                                      z["control_event_reason"], strict=True)
            ) if "control_event_t" in z.files else (), **kw)


# --------------------------------------------------------------------------- running

#: time after the jam's end still counted as "around the jam", s
JAM_SETTLE = 0.5


def trace_from_log(log: Any, jam_settle: float = JAM_SETTLE) -> HandlingTrace:
    """The :class:`HandlingTrace` of a :class:`cablerobot.simulation.SimulationLog`.

    The excluded window is the log's jam window extended by ``jam_settle`` seconds
    (the forces settle after the object comes free); the events are the starts of
    loading and unloading.
    """
    if not (math.isfinite(jam_settle) and jam_settle >= 0):
        raise ValueError(f"jam_settle must be >= 0 s, got {jam_settle!r}")
    a, b = log.jam_window
    exclude = ((float(a), float(b) + jam_settle),) if math.isfinite(a) and math.isfinite(b) else ()
    events = {}
    for name, win in (("load", log.load_window), ("unload", log.unload_window)):
        if math.isfinite(win[0]):
            events[name] = float(win[0])
    ftar = np.asarray(log.forces_target, dtype=float)
    apc = log.controller == "apc"
    return HandlingTrace(
        controller=log.controller, t=log.t, pose_target=log.target_pose, pose_fk=log.encoder_pose,
        pose_true=log.true_pose, forces_true=log.forces_true, forces_measured=log.forces_measured,
        forces_target=ftar if apc else None, eta=log.eta, wrench_observed=log.observed_wrench,
        feasible=np.asarray(log.feasible, dtype=bool) if apc else None, step_times=log.step_times,
        wall_time=float(log.wall_time), simulated_time=float(log.duration), exclude=exclude, events=events,
        control_events=tuple((float(e.t), str(e.kind), int(e.cable), str(e.reason))
                             for e in getattr(log, "events", ())),
    )


def _fraction_bar(progress: ProgressFn | None, desc: str):
    """A ``callback(fraction)`` that advances ``progress(range(100), 100, desc)``, and a closer."""
    if progress is None:
        return None, lambda: None
    it = iter(progress(range(100), 100, desc))
    done = [0]

    def callback(frac: float) -> None:
        while done[0] < int(100 * frac):
            next(it, None)
            done[0] += 1

    def close() -> None:
        for _ in it:
            pass

    return callback, close


def run_handling_study(
    robot: Robot,
    scenario: Any = None,
    controllers: str | Sequence[str] = "both",
    *,
    seed: int | None = None,
    duration: float | None = None,
    progress: ProgressFn | None = None,
    jam_settle: float = JAM_SETTLE,
) -> HandlingStudyResult:
    """Run the handling task once per controller.

    Parameters
    ----------
    robot : Robot
        The controller's model (the plant differs by the scenario's mismatch).
    scenario : Scenario, str, Path or None
        A scenario, a scenario TOML file, or ``None`` for the bundled default.
    controllers : "both", "std", "apc" or sequence of them
    seed : int, optional
        Seed of the plant's mismatch and sensor noise (default: the scenario's);
        the same seed gives the same run, bit for bit.
    duration : float, s, optional
        Simulate only the first ``duration`` seconds (default: the whole scenario).
    progress : callable, optional
        ``progress(iterable, total, desc)`` (e.g. a tqdm wrapper); one bar per controller.
    jam_settle : float, s
        See :func:`trace_from_log`.

    Returns
    -------
    HandlingStudyResult
    """
    from cablerobot.simulation import Scenario, load_scenario, run_handling

    names = check_controllers(controllers)
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
    scen = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    traces: dict[str, HandlingTrace] = {}
    used_seed = scen.seed if seed is None else int(seed)
    for c in names:
        callback, close = _fraction_bar(progress, f"handling {c.upper()}")
        log = run_handling(robot, scen, c, seed=used_seed, duration=duration, progress=callback)
        close()
        traces[c] = trace_from_log(log, jam_settle)
    first = traces[names[0]]
    options = {"duration_s": first.simulated_time, "control_period_s": scen.control_period,
               "log_interval_s": float(first.t[1] - first.t[0]), "jam_settle_s": jam_settle,
               "exclude_s": [list(w) for w in first.exclude], "events_s": dict(first.events),
               "scenario_source": scen.source or "bundled default"}
    return HandlingStudyResult(robot=robot, scenario_name=scen.name, seed=used_seed, traces=traces,
                               options=options)
