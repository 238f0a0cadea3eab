"""The paper's handling task (Fig. 5): STD and APC on one scenario, each run as a trace.

:func:`run_handling_study` runs the closed-loop simulation
(:func:`cablerobot.simulation.run_handling`) once per controller and turns every
log into a :class:`HandlingTrace` (:func:`trace_from_log`), the study's fixed view
of a run (time, poses, forces, eta, observed wrench, feasibility, controller step
times). The summary figures are in :mod:`cablerobot.studies.handling_summary`,
the trace files (CSV table, ``.npz``) in :mod:`cablerobot.studies.handling_io`
and plotting in :mod:`cablerobot.studies.handling_plots`.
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
    "JAM_SETTLE",
    "LIMIT_BAND",
    "HandlingController",
    "HandlingStudyResult",
    "HandlingTrace",
    "check_controllers",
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
        log = run_handling(robot, scen, c, seed=used_seed, duration=duration, progress=callback)
        close()
        traces[c] = trace_from_log(log, jam_settle)
        limits = [min(limits[0], float(np.min(log.f_min))), max(limits[1], float(np.max(log.f_max)))]
    first = traces[names[0]]
    options = {"duration_s": first.simulated_time, "control_period_s": scen.control_period,
               "limits_N": limits, "log_interval_s": float(first.t[1] - first.t[0]),
               "jam_settle_s": jam_settle,
               "exclude_s": [list(w) for w in first.exclude], "events_s": dict(first.events),
               "scenario_source": scen.source or "bundled default"}
    return HandlingStudyResult(robot=robot, scenario_name=scen.name, seed=used_seed, traces=traces,
                               options=options)
