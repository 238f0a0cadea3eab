"""Fault study: each fault of :data:`DEFAULT_FAULTS` on the handling task with STD and APC.

Every fault is injected through the scenario's ``[[faults]]`` (see
docs/scenario-format.md) into the compressed handling task
``handling_short`` (14.5 s: loading, rotated carry, unloading with the jam),
and each run is scored:

- detected: the first controller event of the kind that answers this fault
  (:data:`DETECTING_EVENTS`) at or after the fault's start, and its delay;
- within limits: share of the log samples from the fault's start on where every
  cable still in the plan (a lost cable is left out) carries a true force inside
  ``[f_min - tol, f_max + tol]`` (``tol`` 5 N allows for the sensor bias);
- max pose error: largest position error (true pose against target) from the
  fault's start on;
- task completed: the run finished and that error stayed below
  ``completion_tolerance`` (50 mm; the fault-free runs stay near 13 mm).

Cables are numbered from 1 (``cable = 5`` is the fifth cable, row 4 in code), as in
scenario files. The lost cable is cable 5, a lower cable: losing any other cable of
the bundled robot leaves no force distribution inside [50, 700] N at most poses
(checked with the exact solver), so the platform would not be held whatever the
controller does.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cablerobot.atomic import atomic_path, atomic_write_text
from cablerobot.model.robot import Robot
from cablerobot.simulation import SimulationLog, load_scenario, run_handling
from cablerobot.simulation.scenario import Scenario

__all__ = [
    "DEFAULT_FAULTS",
    "DETECTING_EVENTS",
    "FaultResult",
    "default_faults",
    "run_fault_study",
    "score_fault_run",
    "write_fault_report",
]

#: name -> ``[[faults]]`` entry, timed for the ``handling_short`` scenario; ``cable`` is the
#: 1-based cable number (or name) as in the scenario file
DEFAULT_FAULTS: dict[str, dict[str, Any]] = {
    "sensor_dropout_nan": dict(kind="sensor_dropout", cable=3, t_start=3.0, duration=1.0, mode="nan"),
    "sensor_dropout_freeze": dict(kind="sensor_dropout", cable=3, t_start=3.0, duration=1.0, mode="freeze"),
    "sensor_bias": {"kind": "sensor_bias", "cable": 3, "t_start": 3.0, "duration": 2.0, "magnitude": 80.0},
    "encoder_glitch": {"kind": "encoder_glitch", "cable": 3, "t_start": 3.0, "duration": 0.02},
    "torque_saturation": dict(kind="torque_saturation", cable=3, t_start=3.0, duration=3.0, magnitude=0.25),
    "jam_long": {"kind": "jam", "t_start": 11.9, "duration": 1.0, "magnitude": 600.0},
    "cable_loss": {"kind": "cable_loss", "cable": 5, "t_start": 3.0},
}

#: a travel fault starts this share into the first move (handling_short: 1.0 + 0.7 x 2.87 s = 3.0 s)
TRAVEL_FAULT_SHARE = 0.7


def default_faults(scenario: Scenario, robot: Robot) -> dict[str, dict[str, Any]]:
    """:data:`DEFAULT_FAULTS` timed for ``scenario``'s phases and chosen for ``robot``.

    The bundled ``handling_short`` on copacabana gets :data:`DEFAULT_FAULTS` itself. Any other
    scenario: the sensor, encoder and drive faults start :data:`TRAVEL_FAULT_SHARE` into the first move
    (a scenario without a move: that share into the run) on cable 3 (or the last cable of a robot with
    fewer), the long jam at the unload time (as long as the unload ramp allows, at most 1 s; left out
    without an object), and the lost cable is the one whose loss leaves a force distribution within the
    limits at most poses of the planned trajectory (every 20 ms, with the object while it hangs; ties:
    the lowest-numbered). On ``handling_short``'s phases the rule gives :data:`DEFAULT_FAULTS`.
    """
    if scenario.source == "<bundled handling_short>" and robot.name == "copacabana":
        return DEFAULT_FAULTS
    moves = [ph for ph in scenario.build_trajectory().phases if not ph.is_dwell]
    o = scenario.object
    if moves:
        t_travel = round(moves[0].t_start + TRAVEL_FAULT_SHARE * moves[0].duration, 3)
    else:
        t_travel = round(TRAVEL_FAULT_SHARE * scenario.total_duration(), 3)
    cable = min(3, robot.m)
    out: dict[str, dict[str, Any]] = {}
    for name, spec in DEFAULT_FAULTS.items():
        s = dict(spec)
        if s["kind"] == "jam":
            if o is None:
                continue
            s.update(t_start=float(o.unload_time), duration=min(1.0, float(o.unload_ramp)))
        elif s["kind"] == "cable_loss":
            s.update(t_start=t_travel, cable=_cable_to_lose(scenario, robot) + 1)
        else:
            s.update(t_start=t_travel, cable=cable)
        out[name] = s
    return out


#: poses of the cable-loss choice evaluated at a time
_LOSS_CHUNK = 4096


def _cable_to_lose(scenario: Scenario, robot: Robot) -> int:
    """The 0-based cable whose loss leaves the most of the planned trajectory feasible (see above)."""
    from cablerobot.errors import PoseError
    from cablerobot.statics import gravity_wrench, preload_forces

    total = scenario.total_duration()
    t = np.arange(0.0, total, 0.02)
    traj = scenario.build_trajectory()
    o = scenario.object
    load = (o.load_time, o.unload_time + o.unload_ramp) if o is not None else (np.inf, np.inf)
    cog = None if o is None else np.asarray(o.hook_point) - np.array([0.0, 0.0, o.hook_length])
    best, best_share = robot.m - 1, -1.0
    for i in range(robot.m):
        rest = robot.select_cables([j for j in range(robot.m) if j != i], name=robot.name)
        held = 0  # poses with a distribution, counted _LOSS_CHUNK poses at a time (bounded memory)
        try:
            for a in range(0, t.size, _LOSS_CHUNK):
                tc = t[a : a + _LOSS_CHUNK]
                poses = traj.poses(tc)
                mass = np.where((tc >= load[0]) & (tc <= load[1]), 0.0 if o is None else o.mass, 0.0)
                res = preload_forces(rest, poses, gravity_wrench(rest, poses, mass, cog), 0.5)
                held += int(np.count_nonzero(res.feasible))
        except (PoseError, ValueError):
            continue
        share = held / t.size if t.size else float("nan")
        if share > best_share + 1e-12:
            best, best_share = i, share
    return best


#: fault kind -> event kinds that count as its detection (per controller)
DETECTING_EVENTS: dict[str, dict[str, tuple[str, ...]]] = {
    "sensor_dropout": {"std": ("sensor_fault",), "apc": ("sensor_fault",)},
    "sensor_bias": {"std": ("sensor_fault",), "apc": ("sensor_fault",)},
    "encoder_glitch": {"std": ("encoder_glitch",), "apc": ("encoder_glitch",)},
    "torque_saturation": {"std": ("drive_saturation",), "apc": ("drive_saturation",)},
    "jam": {"std": ("wrench_anomaly",), "apc": ("wrench_anomaly", "infeasible")},
    "cable_loss": {"std": ("sensor_fault",), "apc": ("cable_loss",)},
}


@dataclass(frozen=True)
class FaultResult:
    """Score of one run (see the module docstring); times in s, errors in m."""

    fault: str
    kind: str
    controller: str
    cable: int | None
    t_start: float
    detected: bool
    delay: float | None
    reaction: str
    within_limits_share: float
    max_pose_error: float
    completed: bool
    events: int


def score_fault_run(
    name: str,
    spec: dict[str, Any],
    log: SimulationLog | None,
    controller: str,
    *,
    force_tolerance: float = 5.0,
    completion_tolerance: float = 0.05,
    redundancy: int | None = None,
) -> FaultResult:
    """Score one run (``log`` None: the simulation failed, e.g. the platform left its workspace).

    ``FaultResult.cable`` is the 1-based cable number (None for a fault on no cable).
    ``redundancy`` (the robot's ``m - n``, if given) makes a cable loss honest about
    what is left: with no redundancy left APC can only run as STD, and with fewer
    cables than degrees of freedom the platform is not held at all; the reaction
    says so (``no redundancy left: ...``).
    """
    from cablerobot.simulation.scenario import FaultSpec

    kind = spec["kind"]
    fs = FaultSpec.model_validate(spec)
    t0 = float(spec["t_start"])
    if log is None:
        number = fs.cable if isinstance(fs.cable, int) else None
        return FaultResult(name, kind, controller, number, t0, False, None, "", 0.0, float("inf"), False, 0)
    cable = fs.cable_index(log.cable_names)  # 0-based row, -1: none
    number = None if cable < 0 else cable + 1
    want = DETECTING_EVENTS[kind][controller]
    hit = next(
        (e for e in log.events if e.kind in want and e.t >= t0 - 1e-9 and (cable < 0 or e.cable == cable)),
        None,
    )
    reactions = sorted(
        {e.kind for e in log.events if e.t >= t0 - 1e-9 and not e.kind.startswith(("inject_", "end_"))}
    )
    after = log.t >= t0
    f = log.forces_true[after]
    keep = np.ones(f.shape[1], dtype=bool)
    if kind == "cable_loss":
        keep[cable] = False
    lo, hi = log.f_min[keep] - force_tolerance, log.f_max[keep] + force_tolerance
    ok = np.all((f[:, keep] >= lo) & (f[:, keep] <= hi), axis=1)
    err = np.linalg.norm(log.true_pose[after, :3] - log.target_pose[after, :3], axis=1)
    max_err = float(err.max()) if err.size else 0.0
    reaction = ", ".join(reactions)
    if kind == "cable_loss" and redundancy is not None and redundancy - 1 <= 0 and (
        controller == "apc" or redundancy - 1 < 0
    ):  # STD knows nothing of redundancy: only a platform no controller can hold concerns its row
        left = f"{f.shape[1] - 1} cables left for n = {f.shape[1] - redundancy}"
        what = "APC runs as STD" if redundancy - 1 == 0 else "the platform is not held by any controller"
        reaction = f"no redundancy left ({left}): {what}" + (f"; {reaction}" if reaction else "")
    return FaultResult(
        name,
        kind,
        controller,
        number,
        t0,
        hit is not None,
        None if hit is None else float(hit.t - t0),
        reaction,
        float(ok.mean()) if ok.size else 1.0,
        max_err,
        bool(max_err <= completion_tolerance),
        len(log.events),
    )


def run_fault_study(
    robot: Robot | str | None = None,
    scenario: Scenario | str | Path | None = "handling_short",
    faults: dict[str, dict[str, Any]] | None = None,
    controllers: tuple[str, ...] = ("std", "apc"),
    *,
    progress: Callable[[str], None] | None = None,
    log_every: int = 1,
) -> list[FaultResult]:
    """Run every fault with every controller and score it.

    Parameters
    ----------
    robot : str, optional
        Robot name or file (default: the scenario's).
    scenario : Scenario, path or bundled name
        Base scenario (its own ``[[faults]]`` are replaced); default the compressed
        ``handling_short``.
    faults : dict, optional
        Name -> ``[[faults]]`` entry (default :func:`default_faults` for the scenario and robot).
    controllers : tuple of {"std", "apc"}
    progress : callable, optional
        Called with ``"<fault> <controller>"`` before each run.
    log_every : int
        Keep every ``log_every``-th sample of the scenario's log
        (:func:`cablerobot.simulation.run_handling`; 1: all): the scores' forces within limits and max
        pose error are then of the kept samples (a peak between them is missed), the detection and
        its delay of the controller's events (every cycle).

    Returns
    -------
    list of FaultResult
        A run whose platform left its workspace (a :class:`~cablerobot.errors.PoseError`) is
        scored as failed (``max_pose_error`` inf).

    Raises
    ------
    PlantDivergedError
        If a run's plant diverged numerically (its sub-step too long for the robot): one line naming
        the fault, the controller, the sub-step and the stable bound, instead of a row of inf.
    """
    import warnings

    from cablerobot.control.controllers import apc_redundancy_message
    from cablerobot.errors import ModelError, PlantDivergedError, PoseError
    from cablerobot.model.io import load_robot

    base = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    model = robot if isinstance(robot, Robot) else load_robot(base.robot if robot is None else robot)
    faults = default_faults(base, model) if faults is None else faults
    controllers = tuple(controllers)
    if "apc" in controllers and model.redundancy <= 0:
        if controllers == ("apc",):
            raise ModelError(apc_redundancy_message(model))
        warnings.warn(f"fault study without APC: {apc_redundancy_message(model)}", UserWarning, stacklevel=2)
        controllers = tuple(c for c in controllers if c != "apc")
    out = []
    for name, spec in faults.items():
        sc = base.with_changes(faults=[spec])
        for c in controllers:
            if progress is not None:
                progress(f"{name} {c}")
            try:
                log = run_handling(model, sc, c, log_every=log_every)
            except PlantDivergedError as exc:  # a numerical failure, not a result: no table of inf
                raise PlantDivergedError(f"fault run {name} ({c}): {exc}") from None
            except PoseError:  # the platform left its workspace: the run failed (scored as such)
                log = None
            out.append(score_fault_run(name, spec, log, c, redundancy=model.redundancy))
    return out


_COLUMNS = (
    ("fault", "fault"),
    ("controller", "controller"),
    ("detected", "detected"),
    ("delay", "delay s"),
    ("within_limits_share", "forces within limits after"),
    ("max_pose_error", "max pose error mm"),
    ("completed", "task completed"),
    ("reaction", "reactions (events)"),
    ("cable", "cable"),
)


def _cell(key: str, r: FaultResult) -> str:
    v = getattr(r, key)
    if key == "detected" or key == "completed":
        return "yes" if v else "no"
    if key == "delay":
        return "-" if v is None else f"{v:.3f}"
    if key == "within_limits_share":
        return f"{100 * v:.1f} %"
    if key == "max_pose_error":
        return f"{1e3 * v:.1f}"
    if key == "cable":
        return "-" if v is None else f"cable {v}"
    return str(v)


def write_fault_report(results: list[FaultResult], out_dir: str | Path, *, scenario: str = "") -> list[Path]:
    """Write ``faults.csv``, ``faults.md`` and ``summary.json`` (last) into ``out_dir``, each atomically;
    return the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    p_csv, p_md, p_json = out / "faults.csv", out / "faults.md", out / "summary.json"
    with atomic_path(p_csv) as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([k for k, _ in _COLUMNS] + ["kind", "cable_number", "t_start"])
        for r in results:
            number = "" if r.cable is None else r.cable
            w.writerow([_cell(k, r) for k, _ in _COLUMNS] + [r.kind, number, r.t_start])
    lines = [
        f"# Fault study ({scenario or 'handling task'})",
        "",
        "Each fault is injected once per controller; forces within limits: share of samples after the fault "
        "with every remaining cable inside [f_min - 5 N, f_max + 5 N]; pose error: true position against "
        "the target after the fault; task completed: finished with that error <= 50 mm.",
        "",
        "| " + " | ".join(h for _, h in _COLUMNS) + " |",
        "|" + "---|" * len(_COLUMNS),
    ]
    lines += ["| " + " | ".join(_cell(k, r) for k, _ in _COLUMNS) + " |" for r in results]
    atomic_write_text(p_md, "\n".join(lines) + "\n")
    rows = []
    for r in results:
        d = asdict(r)
        if not np.isfinite(d["max_pose_error"]):
            d["max_pose_error"] = None  # the run failed
        rows.append(d)
    atomic_write_text(p_json, json.dumps({"scenario": scenario, "results": rows}, indent=2))
    return [p_csv, p_md, p_json]
