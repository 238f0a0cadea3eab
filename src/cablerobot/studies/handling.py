"""The paper's handling task (Fig. 5): STD and APC on one scenario, each run as a trace.

:func:`run_handling_study` runs the closed-loop simulation
(:func:`cablerobot.simulation.run_handling`) once per controller and turns every
log into a :class:`HandlingTrace` (:func:`trace_from_log`), the study's fixed view
of a run (time, poses, forces, eta, observed wrench, feasibility, controller step
times). The summary figures are in :mod:`cablerobot.studies.handling_summary`,
the trace files (CSV table, ``.npz``) in :mod:`cablerobot.studies.handling_io`
and plotting in :mod:`cablerobot.studies.handling_plots`.

:func:`estimate_handling` sizes a run up front (nothing is allocated: a run of 1e9 s is
sized, not tried): the plan check, the logs, the run's reference, the summary, the CSV
tables and the figure over the process's current memory (:class:`HandlingEstimate`);
``cablerobot handling`` and ``cablerobot faults`` print it and refuse a run above
``--max-memory`` (default :func:`default_max_memory`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np

from cablerobot.model.robot import Robot

__all__ = [
    "CONTROLLERS",
    "DEFAULT_MEMORY_FRACTION",
    "JAM_SETTLE",
    "LIMIT_BAND",
    "HandlingController",
    "HandlingEstimate",
    "HandlingStudyResult",
    "HandlingTrace",
    "check_controllers",
    "default_max_memory",
    "estimate_handling",
    "run_handling_study",
    "trace_from_log",
]

HandlingController = Literal["std", "apc"]
#: the controllers of the handling task, in the paper's order
CONTROLLERS: tuple[str, ...] = get_args(HandlingController)

_FULL_POSE_NAMES = ("x", "y", "z", "alpha", "beta", "gamma")

#: default margin of the ``*_band`` limit shares, N
#: (see :func:`cablerobot.studies.handling_summary.summarize_trace`)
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
    motor_angles : (k, m) ndarray or None, rad
        The encoder angles the controller got (quantised, with the injected encoder faults;
        :attr:`cablerobot.simulation.SimulationLog.motor_angles`); None in traces written
        without them.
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
    motor_angles: np.ndarray | None = None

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
        if self.motor_angles is not None:
            checks["motor_angles"] = (k, None)
        m = np.shape(self.forces_true)[-1] if np.ndim(self.forces_true) == 2 else None
        per_cable = ("forces_true", "forces_measured", "forces_target", "motor_angles")
        for name, shape in checks.items():
            a = np.asarray(getattr(self, name))
            want = tuple(m if (s is None and name in per_cable) else s for s in shape)
            ok = a.ndim == len(want) and all(w is None or w == d for w, d in zip(want, a.shape, strict=True))
            if not ok:
                raise ValueError(f"trace `{name}` must have shape {want} (k = {k} samples), got {a.shape}")
            # a reading may be NaN (a force sensor that dropped out, an encoder frame lost); everything
            # else must be finite
            if name not in ("feasible", "forces_measured", "motor_angles") and not np.all(np.isfinite(a)):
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
        motor_angles=np.asarray(log.motor_angles, dtype=float) if hasattr(log, "motor_angles") else None,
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
    log_every: int = 1,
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
    log_every : int
        Keep every ``log_every``-th sample of the scenario's log in the traces
        (:func:`cablerobot.simulation.run_handling`; 1: all). The summary of such traces is
        computed from the kept samples (``options["log_every"]`` records it), the step times
        from every control cycle.

    Returns
    -------
    HandlingStudyResult

    Raises
    ------
    ModelError
        APC asked for on a robot without redundant cables (``m = n``): one line
        naming the redundancy (STD alone runs on such robots).
    """
    from cablerobot.simulation import Scenario, load_scenario, run_handling

    names = check_controllers(controllers)
    if "apc" in names and isinstance(robot, Robot) and robot.m <= robot.n:
        from cablerobot.control.controllers import apc_redundancy_message
        from cablerobot.errors import ModelError

        raise ModelError(apc_redundancy_message(robot))  # before any run, not after STD's
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
    scen = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    traces: dict[str, HandlingTrace] = {}
    used_seed = scen.seed if seed is None else int(seed)
    limits = [math.inf, -math.inf]
    for c in names:
        callback, close = _fraction_bar(progress, f"handling {c.upper()}")
        log = run_handling(robot, scen, c, seed=used_seed, duration=duration, progress=callback,
                           log_every=log_every)
        close()
        traces[c] = trace_from_log(log, jam_settle)
        limits = [min(limits[0], float(np.min(log.f_min))), max(limits[1], float(np.max(log.f_max)))]
    first = traces[names[0]]
    options = {"duration_s": first.simulated_time, "control_period_s": scen.control_period,
               "limits_N": limits, "log_interval_s": float(first.t[1] - first.t[0]),
               "jam_settle_s": jam_settle,
               "exclude_s": [list(w) for w in first.exclude], "events_s": dict(first.events),
               "scenario_source": scen.source or "bundled default"}
    if log_every != 1:  # the summary is of the kept samples (1: every sample of the scenario's log)
        options["log_every"] = int(log_every)
    return HandlingStudyResult(robot=robot, scenario_name=scen.name, seed=used_seed, traces=traces,
                               options=options)


# --------------------------------------------------------------------------- memory estimate

#: share of the machine's available memory (``MemAvailable``) ``handling`` and ``faults`` may use by
#: default (``--max-memory``)
DEFAULT_MEMORY_FRACTION = 0.5
#: memory budget where the available memory is unknown, bytes
FALLBACK_MAX_MEMORY = 2e9
#: the figure: matplotlib (imported for it) and the Fig. 5 canvas, bytes (measured: 46 MB)
FIGURE_BYTES = 50_000_000
#: poses of the plan check's probe (:func:`plan_check_bytes`)
PLAN_PROBE_POSES = 500
#: plan check bytes per pose and cable where the probe fails (measured: 348 on copacabana)
_PLAN_BYTES_PER_POSE_CABLE = 400


def default_max_memory() -> float:
    """Default ``--max-memory`` of ``handling`` and ``faults``, bytes: :data:`DEFAULT_MEMORY_FRACTION` of
    the machine's available memory (``MemAvailable`` of ``/proc/meminfo``, else the free physical pages),
    :data:`FALLBACK_MAX_MEMORY` where it is unknown."""
    import os

    avail = 0.0
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    avail = float(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        avail = 0.0
    if avail <= 0:
        try:
            avail = float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (AttributeError, ValueError, OSError):
            avail = 0.0
    return DEFAULT_MEMORY_FRACTION * avail if avail > 0 else FALLBACK_MAX_MEMORY


def process_memory() -> int:
    """Resident memory of this process now, bytes (``VmRSS`` of ``/proc/self/status``; elsewhere its peak
    so far, :func:`resource.getrusage`; 0 where unknown)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        import resource
        import sys

        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return int(rss if sys.platform == "darwin" else rss * 1024)
    except (ImportError, OSError, ValueError):  # pragma: no cover - platform dependent
        return 0


def plan_check_bytes(robot: Robot, scenario: Any, controller: str = "apc",
                     probe_poses: int = PLAN_PROBE_POSES) -> tuple[int, int]:  # fmt: skip
    """Peak memory of the plan check (:func:`cablerobot.simulation.precheck.check_plan`, every control
    cycle of the scenario's whole duration up to its ``PLAN_MAX_POSES``, then at a stride) and its number of
    poses.

    Measured: the check of every ``k``-th cycle (about ``probe_poses`` poses) under :mod:`tracemalloc`,
    scaled by ``k`` (its arrays are per pose). Where the probe fails, :data:`_PLAN_BYTES_PER_POSE_CABLE`
    per pose and cable.
    """

    from cablerobot._memory import traced_peak
    from cablerobot.simulation.precheck import check_plan, plan_stride

    dt = float(scenario.control_period)
    cycles = round(scenario.total_duration() / dt) + 1
    stride = plan_stride(scenario, robot)  # what the real check holds: every stride-th cycle
    poses = len(range(0, cycles, stride))
    every = stride * max(1, -(-poses // max(1, int(probe_poses))))
    probe = len(range(0, cycles, every))
    try:
        _, peak = traced_peak(lambda: check_plan(robot, scenario, controller, every=every))
    except Exception:  # the check itself reports its errors later; size it from the cable count
        peak = _PLAN_BYTES_PER_POSE_CABLE * robot.m * probe
    return int(peak * poses / probe), poses


def _csv_row_bytes(floats: int, cells: int) -> int:
    """A CSV row of :func:`~cablerobot.studies.handling_io.trace_table` in memory: a list of ``cells``
    entries (over-allocated as CPython does), ``floats`` of them float objects (24 bytes)."""
    return 56 + 8 * (cells + (cells >> 3) + 6) + 24 * floats


def _handling_parts(steps: int, rows: int, m: int, controllers: Sequence[str], csv_rate: float,
                    log_interval: float, figure: bool) -> dict[str, int]:  # fmt: skip
    """What ``cablerobot handling`` holds after its runs, over the logs: the summary's temporaries, the
    ``.npz`` buffers, the CSV tables and the figure (the largest of them counts)."""
    p, nw = 6, 6
    summary = 16 * steps + rows * (8 * (4 * m + 3 * p + 4) + 4 * m)  # step-time copies; masks, errors
    largest = 8 * max(steps, rows * m)
    npz = 1_500_000 + 2 * min(largest, 16 << 20)
    tables = []
    every = max(1, round(1.0 / (csv_rate * log_interval))) if csv_rate > 0 else 0
    csv_rows = -(-rows // every) if every else 0
    for c in controllers:
        floats = 1 + 3 * p + 2 * m + (m if c == "apc" else 0) + 1 + nw
        cells = floats + (1 if c == "apc" else 0) + m
        tables.append((csv_rows * _csv_row_bytes(floats + m, cells), 8 * floats * csv_rows))
    csv = sum(t for t, _ in tables[-2:]) + (tables[-1][1] if tables else 0)  # the last two tables alive
    last = tables[-1][0] if tables else 0  # the last table stays alive while the figure is drawn
    fig = FIGURE_BYTES + last if figure else 0
    return {"summary": summary, "npz": npz, "csv": csv, "figure": fig}


def _fault_parts(rows: int, m: int) -> dict[str, int]:
    """What a fault run's score holds over its log: the forces after the fault, their masks, the errors."""
    return {"score": rows * (8 * m + 3 * m + 8 * 3 * 3 + 16)}


@dataclass(frozen=True)
class HandlingEstimate:
    """Up-front memory estimate of ``cablerobot handling`` / ``faults`` (:func:`estimate_handling`).

    The peak is what the process holds now (``base_bytes``) plus the larger of the plan check
    (``plan_bytes``) and the simulations with their outputs: the run going on (``run_bytes``: its
    reference, step times and chunk buffers; held in the heap afterwards too), the logs kept
    (``logs_held`` logs of ``log_bytes``) and the largest output step (``output_bytes``: summary,
    ``.npz`` buffers, CSV tables, figure; a fault run's score).

    Attributes
    ----------
    command : str
        ``"handling"`` or ``"faults"``.
    runs : int
        Simulations of the command.
    duration : float, s
        Simulated time of each.
    steps, rows, log_every : int
        Control cycles and log rows per run; the log keeps every ``log_every``-th sample.
    plan_poses : int
        Poses of the plan check (every cycle of the scenario's whole duration).
    base_bytes, plan_bytes, log_bytes, run_bytes, output_bytes : int
    logs_held : int
        Logs alive at once.
    parts : dict
        The output steps (bytes), the largest is ``output_bytes``.
    """

    command: str
    runs: int
    duration: float
    steps: int
    rows: int
    log_every: int
    plan_poses: int
    base_bytes: int
    plan_bytes: int
    log_bytes: int
    run_bytes: int
    output_bytes: int
    logs_held: int
    parts: dict[str, int] = field(default_factory=dict)
    rebuild: Callable[[int], HandlingEstimate] | None = field(default=None, repr=False, compare=False)

    @property
    def sim_bytes(self) -> int:
        """The simulations and their outputs over ``base_bytes``."""
        return self.run_bytes + self.logs_held * self.log_bytes + self.output_bytes

    @property
    def peak_bytes(self) -> int:
        """Expected peak resident memory of the process (bytes)."""
        return self.base_bytes + max(self.plan_bytes, self.sim_bytes)

    def describe(self) -> str:
        """One line for the user."""
        from cablerobot.analysis.workspace import format_bytes as fb

        out = ", ".join(f"{k} {fb(v)}" for k, v in self.parts.items() if v)
        return (f"estimate: {self.runs} run(s) of {self.duration:g} s ({self.steps:,} control cycles, "
                f"{self.rows:,} log rows each, --log-every {self.log_every}), peak memory about "
                f"{fb(self.peak_bytes)} (process now {fb(self.base_bytes)}; plan check of "
                f"{self.plan_poses:,} poses {fb(self.plan_bytes)}; logs {self.logs_held} x "
                f"{fb(self.log_bytes)}; run {fb(self.run_bytes)}"
                + (f"; outputs (the largest counts): {out}" if out else "") + ")")

    def fitting_log_every(self, budget: float, limit: int = 1 << 40) -> int | None:
        """The smallest ``--log-every`` whose estimate fits ``budget`` bytes (the same run otherwise);
        None if none does (the parts that do not shrink with it are over the budget already)."""
        if self.rebuild is None or self.rebuild(limit).peak_bytes > budget:
            return None
        lo, hi = self.log_every, limit  # the peak falls as log_every grows
        while lo < hi:
            mid = (lo + hi) // 2
            if self.rebuild(mid).peak_bytes <= budget:
                hi = mid
            else:
                lo = mid + 1
        return lo

    def check(self, budget: float, shorter: str, shorter_scenario: str | None = None) -> None:
        """Raise :class:`~cablerobot.errors.ScenarioError` (one line) if the peak exceeds ``budget``
        bytes: it names the estimate and what brings it down (``--log-every``, ``shorter``: how to
        shorten the run; ``shorter_scenario`` instead when the plan check alone, which covers the
        scenario's whole duration, is over the budget; a larger ``--max-memory``)."""
        from cablerobot.analysis.workspace import format_bytes as fb
        from cablerobot.errors import ScenarioError

        if self.peak_bytes <= budget:
            return
        if shorter_scenario is not None and self.base_bytes + self.plan_bytes > budget:
            shorter = shorter_scenario
        head = (f"{self.command}: {self.runs} run(s) of {self.duration:g} s need about {fb(self.peak_bytes)} "
                f"of memory (estimate; plan check {fb(self.plan_bytes)}, logs {self.logs_held} x "
                f"{fb(self.log_bytes)}, run {fb(self.run_bytes)}), more than --max-memory {fb(budget)}: ")
        n = self.fitting_log_every(budget)
        if n is not None:
            raise ScenarioError(head + f"pass --log-every {n} or more (keeps every N-th log sample), "
                                       f"{shorter} or a larger --max-memory")
        raise ScenarioError(head + f"--log-every N cannot bring it below (the plan check, the reference and "
                                   f"the step times grow with every control cycle): {shorter} or a larger "
                                   f"--max-memory")


def estimate_handling(
    robot: Robot,
    scenario: Any,
    controllers: str | Sequence[str] = "both",
    *,
    duration: float | None = None,
    log_every: int = 1,
    csv_rate: float = 100.0,
    figure: bool = True,
    plan_controller: str | None = None,
    command: str = "handling",
    runs: int | None = None,
) -> HandlingEstimate:
    """Estimate the peak memory of ``cablerobot handling`` (``command="faults"``: of the fault study)
    before it runs (:class:`HandlingEstimate`).

    From the scenario's duration (and ``duration``), the control and log rate, ``log_every`` and the
    robot's cable count: the bytes of every logged array (:func:`cablerobot.simulation.runner.run_memory`),
    the summary's temporaries, the CSV tables at ``csv_rate`` (Hz, 0: none), the ``.npz`` buffers and
    the figure (:data:`FIGURE_BYTES`, ``figure``); the plan check measured by a probe
    (:func:`plan_check_bytes`, for ``plan_controller``, default APC if run); the process's memory now
    (:func:`process_memory`, after importing what the run imports). Nothing of the run's size is
    allocated (a run of 1e9 s is sized in milliseconds).

    The fault study runs one simulation after the other (``runs`` of them, for the line; default
    one per controller) and keeps two logs at a time (the last one's and the next one's); its
    outputs are a run's score, no figure.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> est = estimate_handling(load_robot("copacabana"), "handling_short", "std", log_every=10)
    >>> est.steps, est.rows, est.log_every
    (14500, 145, 10)
    """
    from cablerobot.simulation import Scenario, load_scenario
    from cablerobot.simulation.runner import run_memory

    names = check_controllers(controllers)
    scen = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    run_memory(scen, robot.m, duration=duration, log_every=log_every)  # checks the arguments first
    kind = plan_controller or ("apc" if "apc" in names and robot.m > robot.n else "std")
    plan, poses = plan_check_bytes(robot, scen, kind)
    base = process_memory()

    def build(n: int) -> HandlingEstimate:
        mem = run_memory(scen, robot.m, duration=duration, log_every=n)
        if command == "faults":
            parts, held = _fault_parts(mem.rows, robot.m), 2
        else:
            log_dt = n * float(scen.log_interval)
            parts = _handling_parts(mem.steps, mem.rows, robot.m, names, csv_rate, log_dt, figure)
            held = len(names)
        return HandlingEstimate(
            command=command, runs=len(names) if runs is None else int(runs),
            duration=mem.steps * float(scen.control_period), steps=mem.steps, rows=mem.rows, log_every=n,
            plan_poses=poses, base_bytes=base, plan_bytes=plan,
            log_bytes=mem.log_bytes, run_bytes=mem.run_bytes, output_bytes=max(parts.values()),
            logs_held=held, parts=parts, rebuild=build,
        )

    return build(int(log_every))
