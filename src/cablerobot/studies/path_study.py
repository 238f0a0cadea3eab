"""The paper's path study (Fig. 3): force distributions along a straight path.

The platform moves on a straight line in pose space from ``start`` to ``end``;
at every pose the wrench ``w_c`` of gravity (platform plus an optional payload)
is distributed to the cables by adaptive preload control (``preload_forces``,
one series per solver and ``eta``) and by the closed-form baselines
(``closed_form_forces``, plain and improved). The study returns data only;
:mod:`cablerobot.studies.path_plots` draws it and
:mod:`cablerobot.studies.path_summary` condenses it (first infeasible pose per
series, eta = 0.5 against CF, largest force jump between neighbouring poses,
agreement of the solvers, time per pose) and tabulates it.

Path discretisation: ``k = ceil(max_j |end_j - start_j| / step)`` intervals, so
that no pose component (m or rad) changes by more than ``step`` between
neighbouring poses; the paper's vertical path z = 0..3 m with ``step = 0.001``
gives 3001 poses.

Poses where the pulley kinematics is undefined (a platform anchor inside a
pulley or on its swivel axis) are not solved; they carry the status
``"kinematics"`` and the kinematics' message instead of crashing the study.

The pulley kinematics (``A^T``) and the wrench are computed once per pose and shared
by all methods; the times per pose in the summary are those of the force
distribution alone (the kinematics' time is reported separately). SLSQP and
COBYLA start from their default (``lam = 0``, no warm start), so each solve is
independent of its neighbours.

SLSQP and COBYLA are slow (COBYLA 16-40 ms per solve on an idle machine, about 100
iterations of scipy's COBYLA; several times that under load), so they can be run
on every ``slsqp_every``-th / ``cobyla_every``-th pose only (path indices
``0, every, 2 every, ...``; default: COBYLA on every 100th pose, 31 poses of the
paper's path per eta, SLSQP on every pose); every other series is computed at
every pose.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np

from cablerobot.errors import PoseError
from cablerobot.kinematics import cable_geometry, structure_matrix
from cablerobot.model.robot import Robot

__all__ = [
    "MAX_PATH_POSES",
    "PATH_METHODS",
    "PathMethod",
    "PathSeries",
    "PathStudyResult",
    "path_poses",
    "run_path_study",
]

PathMethod = Literal["exact", "slsqp", "cobyla", "cf", "icf"]
#: all methods of the study, in the order of the paper's discussion
PATH_METHODS: tuple[str, ...] = get_args(PathMethod)
#: methods that take ``eta`` (adaptive preload); ``cf``/``icf`` do not
ETA_METHODS: tuple[str, ...] = ("exact", "slsqp", "cobyla")
#: largest number of poses a study accepts (guards against a mistyped ``step``)
MAX_PATH_POSES = 1_000_000

_FULL_NAMES = ("x", "y", "z", "alpha", "beta", "gamma")

ProgressFn = Callable[[Iterable[Any], int, str], Iterable[Any]]


@dataclass(frozen=True)
class PathSeries:
    """One force-distribution method (and ``eta``) along the path.

    Attributes
    ----------
    method : str
        ``"exact"``, ``"slsqp"``, ``"cobyla"`` (adaptive preload) or ``"cf"``, ``"icf"``
        (closed form, improved closed form).
    eta : float or None
        Preload parameter; ``None`` for the closed-form methods.
    indices : (k,) ndarray of int
        Path indices of the poses this series was computed at (ascending).
    forces : (k, m) ndarray, N
        Cable forces at those poses (for an infeasible pose: the solver's best
        effort, see ``feasible``).
    feasible : (k,) ndarray of bool
    status : (k,) ndarray of str
        The solver's status per pose.
    violation : (k,) ndarray, N
        Largest limit violation of ``forces`` (0 where feasible).
    seconds : float
        Wall time of all solves of this series, s.
    every : int
        Subsampling of the path (1: every pose).
    """

    method: str
    eta: float | None
    indices: np.ndarray
    forces: np.ndarray
    feasible: np.ndarray
    status: np.ndarray
    violation: np.ndarray
    seconds: float
    every: int = 1

    @property
    def label(self) -> str:
        """Short name, e.g. ``"exact eta=0.5"`` or ``"cf"``."""
        return self.method if self.eta is None else f"{self.method} eta={self.eta:g}"

    @property
    def key(self) -> str:
        """Column-safe name, e.g. ``"exact_eta0.5"`` or ``"cf"``."""
        return self.method if self.eta is None else f"{self.method}_eta{self.eta:g}"

    @property
    def seconds_per_pose(self) -> float | None:
        """Mean wall time per solve, s (``None`` if nothing was solved)."""
        return self.seconds / len(self.indices) if len(self.indices) else None


@dataclass(frozen=True)
class PathStudyResult:
    """Result of :func:`run_path_study`.

    Attributes
    ----------
    robot_name : str
    m : int
        Number of cables.
    poses : (P, pose_size) ndarray
        The path, in the robot's pose convention (m, rad).
    axis_name : str
        Name of the pose component that varies along the path (``"z"`` for the paper's
        path), or ``"s"`` (path fraction 0..1) if several vary.
    axis_values : (P,) ndarray
        That component (or the path fraction) at every pose.
    step : float
        Actual step: largest change of a pose component between neighbours (m or rad).
    kinematics_ok : (P,) ndarray of bool
        Whether the pulley kinematics is defined at the pose.
    kinematics_messages : tuple of str, length P
        Why not (empty where defined).
    f_min, f_max : float, N
    etas : tuple of float
    payload_mass : float, kg
    series : tuple of PathSeries
    """

    robot_name: str
    m: int
    poses: np.ndarray
    axis_name: str
    axis_values: np.ndarray
    step: float
    kinematics_ok: np.ndarray
    kinematics_messages: tuple[str, ...]
    f_min: float
    f_max: float
    etas: tuple[float, ...]
    payload_mass: float
    series: tuple[PathSeries, ...]
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def n_poses(self) -> int:
        """Number of poses on the path."""
        return int(self.poses.shape[0])

    def get(self, method: str, eta: float | None = None) -> PathSeries:
        """The series of ``method`` (and ``eta``, for the adaptive methods).

        Raises
        ------
        KeyError
            If the study did not compute it.
        """
        for s in self.series:
            if s.method == method and (s.eta is None or eta is None or math.isclose(s.eta, eta)):
                if (s.eta is None) == (eta is None):
                    return s
        raise KeyError(f"no series for method={method!r}, eta={eta!r} in this study")

    def has(self, method: str, eta: float | None = None) -> bool:
        """Whether :meth:`get` would find the series."""
        try:
            self.get(method, eta)
        except KeyError:
            return False
        return True


def _pose_names(robot: Robot) -> tuple[str, ...]:
    names = tuple(_FULL_NAMES[i] for i in robot.pose_indices)
    if robot.motion_pattern == "1R2T":
        names = tuple("phi" if n == "gamma" else n for n in names)
    return names


def path_poses(robot: Robot, start: Sequence[float], end: Sequence[float], step: float) -> np.ndarray:
    """Poses on the straight line from ``start`` to ``end``.

    Parameters
    ----------
    robot : Robot
    start, end : (pose_size,) array_like
        End poses in the robot's convention (m, rad).
    step : float
        Largest change of any pose component between neighbouring poses (m or rad).

    Returns
    -------
    (P, pose_size) ndarray
        ``P = ceil(max_j |end_j - start_j| / step) + 1`` poses, ``start`` and ``end`` included.

    Raises
    ------
    ValueError
        On a wrong shape, non-finite values, ``step <= 0``, equal end poses or more than
        :data:`MAX_PATH_POSES` poses.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> path_poses(load_robot("copacabana"), [0, 0, 0, 0, 0, 0], [0, 0, 3, 0, 0, 0], 0.001).shape
    (3001, 6)
    """
    size = robot.pose_size
    a = np.asarray(start, dtype=float)
    b = np.asarray(end, dtype=float)
    for name, v in (("start", a), ("end", b)):
        if v.shape != (size,):
            raise ValueError(f"{name} pose must have {size} components for robot {robot.name!r}, "
                             f"got shape {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{name} pose must be finite, got {v.tolist()}")
    if not (math.isfinite(step) and step > 0.0):
        raise ValueError(f"step must be a positive number (m or rad), got {step}")
    span = float(np.max(np.abs(b - a)))
    if span == 0.0:
        raise ValueError("start and end pose are equal: the path is empty")
    k = math.ceil(span / step - 1e-9)
    if k + 1 > MAX_PATH_POSES:
        raise ValueError(f"step {step} gives {k + 1} poses, more than the limit {MAX_PATH_POSES}")
    t = np.linspace(0.0, 1.0, k + 1)
    return a + t[:, None] * (b - a)


def _kinematics_status(robot: Robot, poses: np.ndarray) -> tuple[np.ndarray, tuple[str, ...]]:
    """Per pose: is the pulley kinematics defined, and if not, why."""
    try:
        cable_geometry(robot, poses)
    except PoseError:
        pass
    else:
        return np.ones(len(poses), dtype=bool), ("",) * len(poses)
    ok = np.ones(len(poses), dtype=bool)
    msgs = [""] * len(poses)
    for k, pose in enumerate(poses):
        try:
            cable_geometry(robot, pose)
        except PoseError as exc:
            ok[k] = False
            msgs[k] = str(exc)
    return ok, tuple(msgs)


def _check_options(
    robot: Robot,
    etas: Sequence[float],
    f_min: float | None,
    f_max: float | None,
    payload_mass: float,
    methods: Sequence[str],
    cobyla_every: int,
    slsqp_every: int,
) -> tuple[tuple[float, ...], float, float, tuple[str, ...]]:
    etas_t = tuple(float(e) for e in etas)
    if not etas_t:
        raise ValueError("etas must hold at least one value in [0, 1]")
    for e in etas_t:
        if not (math.isfinite(e) and 0.0 <= e <= 1.0):
            raise ValueError(f"eta must lie in [0, 1], got {e}")
    if len(set(etas_t)) != len(etas_t):
        raise ValueError(f"etas must be distinct, got {list(etas_t)}")
    lo = float(np.min(robot.f_min)) if f_min is None else float(f_min)
    hi = float(np.max(robot.f_max)) if f_max is None else float(f_max)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo < hi):
        raise ValueError(f"force limits must satisfy 0 <= f_min < f_max (N), got f_min={lo}, f_max={hi}")
    if not (math.isfinite(payload_mass) and payload_mass >= 0.0):
        raise ValueError(f"payload_mass must be >= 0 kg, got {payload_mass}")
    meths = tuple(str(m) for m in methods)
    if not meths:
        raise ValueError(f"methods must name at least one of {list(PATH_METHODS)}")
    for m in meths:
        if m not in PATH_METHODS:
            raise ValueError(f"unknown method {m!r}; choose from {list(PATH_METHODS)}")
    if len(set(meths)) != len(meths):
        raise ValueError(f"methods must be distinct, got {list(meths)}")
    for name, v in (("cobyla_every", cobyla_every), ("slsqp_every", slsqp_every)):
        if int(v) != v or v < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {v}")
    return etas_t, lo, hi, meths


def _chunk_size(method: str) -> int:
    return {"slsqp": 50, "cobyla": 5}.get(method, 1000)


def run_path_study(
    robot: Robot,
    start: Sequence[float],
    end: Sequence[float],
    step: float = 0.001,
    etas: Sequence[float] = (0.2, 0.5, 0.8),
    f_min: float | None = None,
    f_max: float | None = None,
    payload_mass: float = 0.0,
    methods: Sequence[str] = PATH_METHODS,
    cobyla_every: int = 100,
    slsqp_every: int = 1,
    progress: ProgressFn | None = None,
) -> PathStudyResult:
    """Force distributions of every method along a straight path.

    Parameters
    ----------
    robot : Robot
    start, end : (pose_size,) array_like
        End poses of the path (m, rad); the paper: ``[0, 0, 0, 0, 0, 0]`` to ``[0, 0, 3, 0, 0, 0]``.
    step : float
        Largest change of a pose component between neighbouring poses (m or rad); default 1 mm.
    etas : sequence of float
        Preload parameters in [0, 1] for the adaptive methods.
    f_min, f_max : float, optional
        Force limits, N (default: the robot's, [50, 700] N for the bundled copacabana as in the paper).
    payload_mass : float
        Payload at the platform's centre of gravity, kg.
    methods : sequence of {"exact", "slsqp", "cobyla", "cf", "icf"}
    cobyla_every, slsqp_every : int
        Solve COBYLA / SLSQP only at path indices ``0, every, 2 every, ...``.
    progress : callable, optional
        ``progress(items, total, desc)`` wrapping an iterable (e.g. a tqdm bar), called once.

    Returns
    -------
    PathStudyResult

    Raises
    ------
    ValueError
        On invalid options (see :func:`path_poses`; etas outside [0, 1], bad limits,
        unknown methods, negative payload, ``*_every < 1``).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> res = run_path_study(load_robot("copacabana"), [0, 0, 1, 0, 0, 0], [0, 0, 1.2, 0, 0, 0],
    ...                      step=0.1, methods=("exact", "cf"))
    >>> res.n_poses, [s.label for s in res.series]
    (3, ['exact eta=0.2', 'exact eta=0.5', 'exact eta=0.8', 'cf'])
    """
    from cablerobot.statics import closed_form_forces, gravity_wrench, preload_forces

    etas_t, lo, hi, meths = _check_options(
        robot, etas, f_min, f_max, payload_mass, methods, cobyla_every, slsqp_every
    )
    poses = path_poses(robot, start, end, step)
    n_poses = len(poses)
    ok, msgs = _kinematics_status(robot, poses)
    varying = np.flatnonzero(np.abs(poses[-1] - poses[0]) > 0.0)
    if len(varying) == 1:
        axis_name = _pose_names(robot)[int(varying[0])]
        # rounded to 12 decimals so that summaries read z = 2.959, not 2.9589999999999996
        axis_values = np.round(poses[:, int(varying[0])], 12)
    else:
        axis_name = "s"
        axis_values = np.linspace(0.0, 1.0, n_poses)
    actual_step = round(float(np.max(np.abs(poses[-1] - poses[0]))) / max(n_poses - 1, 1), 15)

    valid_idx = np.flatnonzero(ok)
    w_all = np.zeros((n_poses, robot.n))
    AT_all = np.zeros((n_poses, robot.n, robot.m))
    t0 = time.perf_counter()
    if len(valid_idx):
        AT_all[valid_idx] = structure_matrix(robot, poses[valid_idx])
        w_all[valid_idx] = gravity_wrench(robot, poses[valid_idx], payload_mass=payload_mass)
    kin_seconds = time.perf_counter() - t0

    every = {"cobyla": int(cobyla_every), "slsqp": int(slsqp_every)}
    plan: list[tuple[str, float | None, int]] = []
    for meth in meths:
        if meth in ETA_METHODS:
            plan.extend((meth, e, every.get(meth, 1)) for e in etas_t)
        else:
            plan.append((meth, None, 1))

    tasks: list[tuple[int, np.ndarray]] = []
    series_idx: list[np.ndarray] = []
    for j, (meth, _eta, ev) in enumerate(plan):
        idx = valid_idx[valid_idx % ev == 0]
        series_idx.append(idx)
        size = _chunk_size(meth)
        tasks.extend((j, idx[a : a + size]) for a in range(0, len(idx), size))
    it: Iterable[tuple[int, np.ndarray]] = tasks
    if progress is not None:
        it = progress(tasks, len(tasks), "path study")

    def solve(meth: str, eta: float | None, chunk: np.ndarray) -> Any:
        if meth in ETA_METHODS:
            return preload_forces(robot, None, w_all[chunk], eta, f_min=lo, f_max=hi, method=meth,
                                  AT=AT_all[chunk])
        return closed_form_forces(robot, None, w_all[chunk], f_min=lo, f_max=hi,
                                  improved=(meth == "icf"), AT=AT_all[chunk])

    # one untimed solve per method first, so that JIT compilation is not counted as solve time
    if len(valid_idx):
        for meth in meths:
            solve(meth, etas_t[0] if meth in ETA_METHODS else None, valid_idx[:2])

    parts: list[list[Any]] = [[] for _ in plan]
    seconds = [0.0] * len(plan)
    for j, chunk in it:
        meth, eta, _ev = plan[j]
        t0 = time.perf_counter()
        res = solve(meth, eta, chunk)
        seconds[j] += time.perf_counter() - t0
        parts[j].append((res, len(chunk)))

    series = []
    for j, (meth, eta, ev) in enumerate(plan):
        idx = series_idx[j]
        k = len(idx)
        if parts[j]:
            forces = np.concatenate([np.asarray(r.forces, dtype=float).reshape(n, robot.m)
                                     for r, n in parts[j]])
            feas = np.concatenate([_per_pose(r.feasible, n, bool) for r, n in parts[j]])
            status = np.concatenate([_per_pose(np.asarray(r.status).astype(str), n, None)
                                     for r, n in parts[j]])
            viol = np.concatenate([_per_pose(r.violation, n, float) for r, n in parts[j]])
        else:
            forces = np.zeros((0, robot.m))
            feas = np.zeros(0, dtype=bool)
            status = np.zeros(0, dtype=str)
            viol = np.zeros(0)
        if forces.shape != (k, robot.m) or not np.all(np.isfinite(forces)):
            raise RuntimeError(f"{meth} returned forces of shape {forces.shape} or non-finite values "
                               f"for {k} poses")
        series.append(PathSeries(meth, eta, idx, forces, feas.copy(), status.copy(), viol.copy(),
                                 seconds[j], ev))
    return PathStudyResult(
        robot_name=robot.name,
        m=robot.m,
        poses=poses,
        axis_name=axis_name,
        axis_values=axis_values,
        step=actual_step,
        kinematics_ok=ok,
        kinematics_messages=msgs,
        f_min=lo,
        f_max=hi,
        etas=etas_t,
        payload_mass=float(payload_mass),
        series=tuple(series),
        options={"methods": list(meths), "cobyla_every": int(cobyla_every), "slsqp_every": int(slsqp_every),
                 "pose_names": list(_pose_names(robot)),
                 "kinematics_seconds_per_pose": kin_seconds / max(len(valid_idx), 1)},
    )


def _per_pose(values: Any, n: int, dtype: Any) -> np.ndarray:
    """A result field as a ``(n,)`` array (a scalar field is broadcast)."""
    a = np.asarray(values) if dtype is None else np.asarray(values, dtype=dtype)
    return np.broadcast_to(a.reshape(-1) if a.size == n else a, (n,))
