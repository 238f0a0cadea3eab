"""Wrench-feasible workspace per eta: feasibility, margin, stiffness and energy on a grid.

At every pose of a :class:`~cablerobot.analysis.workspace_grid.WorkspaceGrid`
the wrench of gravity (platform plus payload, ``gravity_wrench``) is
distributed to the cables by the exact preload solver
(``preload_forces(..., method="exact")``) for each ``eta``. Per pose and eta
the result holds

- ``feasible``: a force distribution inside ``[f_min, f_max]`` exists (the
  set of feasible preloads is not empty; this does not depend on eta, so the
  feasible region is the same for every eta; only the figures below change);
- ``margin`` (N): the solver's capacity margin (distance of the forces to the
  nearer force limit; its sign and meaning for infeasible poses are the
  solver's);
- ``stiffness`` (N/m): the translational stiffness in the worst direction
  (:func:`~cablerobot.analysis.stiffness_figures.translational_stiffness`);
- ``power`` (W): the holding power as copper losses
  (:func:`~cablerobot.analysis.energy.copper_losses`);
- ``forces`` (N): the cable forces.

Where a pose is infeasible, ``stiffness``, ``power`` and ``forces`` are NaN
(and ``feasible`` says so); poses where the pulley kinematics is undefined
have ``valid == False``, are infeasible and have NaN margin. NaN appears in
no other place.

Workspace kinds (``kind``; the grid, orientations and engine are the same for each):

- ``"feasible"`` (default): the wrench-feasible workspace for the one nominal
  wrench (gravity), as above;
- ``"wrench-set"``: the wrench-feasible workspace for a set of applied external
  wrenches (:class:`~cablerobot.analysis.wrench_sets.WrenchSet`, e.g. process
  forces; the cables must exert ``w_c = gravity part - v``): ``feasible`` needs the
  nominal distribution and every vertex of the set to be feasible
  (:func:`~cablerobot.analysis.wrench_sets.wrench_set_feasible`; where the
  capacity margin's sign is clear it decides, see
  :func:`~cablerobot.analysis.wrench_sets.set_feasible_from_margin`). Per pose also
  ``set_feasible`` (bool) and ``capacity_margin`` (N, mixed N / N m in 6-D;
  :func:`~cablerobot.analysis.wrench_sets.capacity_margin`; positive: the required
  set lies inside the available one);
- ``"closure"``: the wrench-closure workspace (``A^T`` of rank ``n`` and a strictly
  positive nullspace vector; force limits play no part): ``feasible`` is the
  closure flag for every eta; per pose ``closure`` and ``closure_measure``
  (:func:`~cablerobot.analysis.wrench_sets.wrench_closure`, dimensionless).
  ``stiffness``, ``power`` and ``forces`` are those of the nominal distribution,
  NaN unless it is feasible too.

``interference=CLEARANCE`` (m) ANDs "interference-free"
(:func:`~cablerobot.analysis.interference.check_interference` with the robot's
obstacles) into any kind: per pose ``interference_free``, and per eta
``feasible_without_interference`` (the kind's result before the AND, for the
share lost to interference). In every kind ``stiffness``, ``power`` and
``forces`` are NaN where ``feasible`` is False.

Orientations: ``feasible`` is per orientation of the grid (axis 1); the
*total orientation workspace* (:attr:`WorkspaceResult.total_orientation_feasible`)
holds the positions feasible at every orientation of the grid.

Robots without redundancy (``m = n``): the force distribution is unique, so
feasibility means that it lies inside the limits and ``eta`` has no effect;
:func:`compute_workspace` warns once and evaluates a single eta (the first),
which stands for all (``info["eta_has_effect"] is False``).

Memory: :func:`evaluate_poses` works in float64 on one chunk; the grid-sized
arrays kept by :func:`compute_workspace` are compact (``bool`` flags,
:data:`RESULT_DTYPE` = float32 values, about 7 significant digits), written
chunk by chunk into preallocated arrays, and the poses are generated per chunk
(:meth:`~cablerobot.analysis.workspace_grid.WorkspaceGrid.flat_poses`), so the
peak memory is the result arrays (:func:`result_bytes_per_pose` times the poses)
plus a bounded number of chunks in flight. :func:`estimate_workspace` predicts
time and peak memory from a probe chunk; ``max_memory`` (bytes) refuses larger runs.

Scale-out: the poses are cut into chunks of ``chunk`` poses, each evaluated by
the pure function :func:`evaluate_poses`. By default the chunks run on Dask's
local threaded scheduler (no set-up); with ``client`` (a
``distributed.Client`` or a scheduler address) they run on a Dask cluster.
The chunks and their order are the same either way, so the results are
identical.
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from cablerobot._memory import traced_peak
from cablerobot.analysis.cluster import (  # the cluster code lives there; re-exported for compatibility
    DEFAULT_CONNECT_TIMEOUT,
    SchedulerError,  # noqa: F401 - importable from here as before
    client_address,
    close_client,
    connect_scheduler,
    dask_errors,
)
from cablerobot.analysis.energy import copper_losses
from cablerobot.analysis.stiffness import stiffness_matrix_from_geometry
from cablerobot.analysis.stiffness_figures import translational_stiffness
from cablerobot.analysis.workspace_dtypes import RESULT_DTYPE
from cablerobot.analysis.workspace_grid import WorkspaceGrid
from cablerobot.errors import PoseError, ScenarioError
from cablerobot.kinematics import cable_geometry, structure_matrix_from_geometry
from cablerobot.kinematics.poses import check_poses
from cablerobot.model.robot import Robot

# RESULT_DTYPE, SchedulerError and connect_scheduler are importable from here as before; they are documented
# where they are defined (analysis/workspace_dtypes.py, errors.py, analysis/cluster.py)
__all__ = [
    "DEFAULT_CHUNK",
    "DEFAULT_MAX_MEMORY",
    "DEFAULT_RETRIES",
    "KINDS",
    "LocalScheduler",
    "WorkspaceEstimate",
    "WorkspaceResult",
    "compute_workspace",
    "estimate_workspace",
    "evaluate_poses",
    "format_bytes",
    "result_bytes_per_pose",
]

#: poses per Dask task (large enough to amortise Python overhead, small enough for a progress bar)
DEFAULT_CHUNK = 4096
# DEFAULT_CONNECT_TIMEOUT (10 s, the whole handshake with a scheduler given by address), SchedulerError and
# connect_scheduler live in analysis/cluster.py (connection, security, one-line errors)
#: default memory budget of the ``workspace`` command (bytes): larger runs need an explicit go-ahead
DEFAULT_MAX_MEMORY = 2e9
# RESULT_DTYPE (float32), the dtype of the grid-sized value arrays kept (margin, stiffness, power,
# forces), lives in analysis/workspace_dtypes.py: the run store below this module needs it too
#: chunks submitted at a time per worker (bounds the results in flight)
CHUNKS_IN_FLIGHT_PER_WORKER = 4
#: Dask retries of a chunk whose task raised (a lost worker's tasks are recomputed regardless)
DEFAULT_RETRIES = 3

#: workspace kinds of :func:`compute_workspace` / :func:`evaluate_poses`
KINDS: tuple[str, ...] = ("feasible", "wrench-set", "closure")
WorkspaceKind = Literal["feasible", "wrench-set", "closure"]

LocalScheduler = Literal["threads", "sync"]
_LOCAL = ("threads", "sync")

ProgressFn = Callable[[int], None]


@dataclass(frozen=True, eq=False)
class WorkspaceResult:
    """Workspace evaluation on a grid (``E`` etas, grid shape ``G = grid.shape = (O, *P)``:
    ``O`` orientations times the positions ``P``).

    Attributes
    ----------
    grid : WorkspaceGrid
    etas : (E,) ndarray
        The etas evaluated (one only for a robot without redundancy, see ``info``).
    payload_mass : float, kg
    payload_cog : (3,) ndarray, m (platform coordinates)
    f_min, f_max : (m,) ndarray, N
        Limits used.
    valid : ``(*G,)`` ndarray of bool
        Pulley kinematics defined at the pose.
    feasible : ``(E, *G)`` ndarray of bool
        Per eta and per orientation.
    margin : ``(E, *G)`` ndarray of float32, N
    stiffness : ``(E, *G)`` ndarray of float32, N/m (NaN where infeasible)
    power : ``(E, *G)`` ndarray of float32, W (NaN where infeasible)
    forces : ``(E, *G, m)`` ndarray of float32, N (NaN where infeasible), or None if not kept
    oracle : ``(*G,)`` ndarray of bool or None
        LP oracle (``force_distribution_exists``) if computed (``verify=True``).
    oracle_margin : ``(*G,)`` ndarray of float32, N, or None
        The LP's capacity margin (largest achievable smallest distance of the
        forces to their limits; negative: smallest achievable violation), NaN
        where the kinematics is invalid.
    info : dict
        ``chunks``, ``chunk``, ``scheduler``, ``eta_has_effect`` (False for
        ``m = n``), ``etas_requested``, ``kind``, ``interference_clearance`` (m or None).
    kind : {"feasible", "wrench-set", "closure"}
        Workspace kind (module docstring).
    wrench_set : (k, n) ndarray or None, N and N m
        Vertices of the applied wrench set (kind ``"wrench-set"``).
    set_feasible : ``(*G,)`` ndarray of bool or None
        Every vertex of the wrench set feasible (kind ``"wrench-set"``).
    capacity_margin : ``(*G,)`` ndarray of float32 or None, N (mixed N / N m)
        Capacity margin of the wrench set (kind ``"wrench-set"``; NaN where the kinematics is invalid).
    closure : ``(*G,)`` ndarray of bool or None
        Wrench closure (kind ``"closure"``).
    closure_measure : ``(*G,)`` ndarray of float32 or None
        Closure measure in ``[0, 1]`` (kind ``"closure"``; 0 where the kinematics is invalid).
    interference_free : ``(*G,)`` ndarray of bool or None
        No cable interference (with ``interference``).
    feasible_without_interference : ``(E, *G)`` ndarray of bool or None
        ``feasible`` before the interference condition (with ``interference``).
    """

    grid: WorkspaceGrid
    etas: np.ndarray
    payload_mass: float
    payload_cog: np.ndarray
    f_min: np.ndarray
    f_max: np.ndarray
    valid: np.ndarray
    feasible: np.ndarray
    margin: np.ndarray
    stiffness: np.ndarray
    power: np.ndarray
    forces: np.ndarray | None
    oracle: np.ndarray | None = None
    oracle_margin: np.ndarray | None = None
    info: dict[str, Any] = field(default_factory=dict)
    kind: str = "feasible"
    wrench_set: np.ndarray | None = None
    set_feasible: np.ndarray | None = None
    capacity_margin: np.ndarray | None = None
    closure: np.ndarray | None = None
    closure_measure: np.ndarray | None = None
    interference_free: np.ndarray | None = None
    feasible_without_interference: np.ndarray | None = None

    @property
    def total_orientation_feasible(self) -> np.ndarray:
        """``(E, *P)`` bool: the total orientation workspace, positions feasible at every orientation."""
        return np.all(self.feasible, axis=1)

    @property
    def eta_has_effect(self) -> bool:
        """False for a robot without redundancy (the force distribution is unique)."""
        return bool(self.info.get("eta_has_effect", True))

    @property
    def oracle_disagreements(self) -> int | None:
        """Number of (eta, pose) pairs where ``feasible`` differs from the LP oracle (None if not run)."""
        if self.oracle is None:
            return None
        return int(np.sum(self.feasible != self.oracle[None]))


def _limits(robot: Robot, f_min: Any, f_max: Any) -> tuple[np.ndarray, np.ndarray]:
    lo = np.broadcast_to(np.asarray(robot.f_min if f_min is None else f_min, dtype=float), (robot.m,)).copy()
    hi = np.broadcast_to(np.asarray(robot.f_max if f_max is None else f_max, dtype=float), (robot.m,)).copy()
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ValueError("force limits f_min, f_max must be finite")
    if np.any(lo >= hi):
        i = int(np.argmax(lo >= hi))
        raise ValueError(f"{robot.cable_label(i)}: f_min={lo[i]} N must be below f_max={hi[i]} N")
    return lo, hi


def _etas(etas: Any) -> np.ndarray:
    e = np.atleast_1d(np.asarray(etas, dtype=float))
    if e.ndim != 1 or e.size == 0:
        raise ValueError(f"etas must be a non-empty list of numbers, got shape {e.shape}")
    if not np.all(np.isfinite(e)) or np.any((e < 0.0) | (e > 1.0)):
        raise ValueError(f"every eta must lie in [0, 1], got {e.tolist()}")
    return e


def _payload(payload_mass: float, payload_cog: Any) -> tuple[float, np.ndarray]:
    pm = float(payload_mass)
    if not (np.isfinite(pm) and pm >= 0.0):
        raise ValueError(f"payload mass must be >= 0 kg, got {payload_mass}")
    pc = np.zeros(3) if payload_cog is None else np.asarray(payload_cog, dtype=float)
    if pc.shape != (3,) or not np.all(np.isfinite(pc)):
        raise ValueError(f"payload centre of gravity must be 3 finite numbers (m), got {payload_cog!r}")
    return pm, pc


def _kind_options(robot: Robot, kind: Any, wrench_set: Any, interference: Any
                  ) -> tuple[str, Any, float | None]:
    """Check the kind and its options: ``(kind, WrenchSet or None, clearance or None)``.

    Raises
    ------
    ScenarioError
        Unknown kind, a wrench set without kind ``"wrench-set"`` or the other way
        round, a set of the wrong size for the robot's ``n``, a bad clearance.
    """
    from cablerobot.analysis.wrench_sets import WrenchSet

    if kind not in KINDS:
        raise ScenarioError(f"workspace kind: expected one of {', '.join(KINDS)}, got {kind!r}")
    ws = None
    if kind == "wrench-set":
        if wrench_set is None:
            raise ScenarioError("workspace kind 'wrench-set' needs a wrench set (a box or vertices) "
                                f"of {robot.n} values per wrench for robot {robot.name!r}")
        ws = wrench_set if isinstance(wrench_set, WrenchSet) else WrenchSet.from_vertices(wrench_set, robot.n)
        ws.check(robot.n)
    elif wrench_set is not None:
        raise ScenarioError(f"a wrench set is only used by workspace kind 'wrench-set', not {kind!r}")
    clearance = None
    if interference is not None and interference is not False:
        try:
            clearance = 0.0 if interference is True else float(interference)
        except (TypeError, ValueError) as exc:
            raise ScenarioError(
                f"interference clearance: expected a distance in m, got {interference!r}") from exc
        if not (np.isfinite(clearance) and clearance >= 0.0):
            raise ScenarioError(
                f"interference clearance: expected a finite distance >= 0 m, got {clearance!r}")
    return kind, ws, clearance


def _extra_fields(kind: str, clearance: float | None) -> dict[str, tuple[Any, bool]]:
    """Extra result arrays of a kind: name -> (dtype kept, per eta)."""
    extra: dict[str, tuple[Any, bool]] = {}
    if kind == "wrench-set":
        extra |= {"set_feasible": (bool, False), "capacity_margin": (RESULT_DTYPE, False)}
    elif kind == "closure":
        extra |= {"closure": (bool, False), "closure_measure": (RESULT_DTYPE, False)}
    if clearance is not None:
        extra |= {"interference_free": (bool, False), "feasible_without_interference": (bool, True)}
    return extra


def _valid_mask(robot: Robot, poses: np.ndarray) -> np.ndarray:
    """True where the pulley kinematics is defined: one C batch call (``cr_batch_ik``) with the
    compiled core if it takes the robot (``m <= CR_MAX_CABLES``), else the numpy geometry (per-pose
    check only when the batch fails)."""
    from cablerobot import _ccore

    if robot.m <= _ccore.max_cables():
        from cablerobot.kinematics.fast import FastRobot, fast_kinematics_batch

        *_, code = fast_kinematics_batch(FastRobot.from_robot(robot), poses, "c", errors="mark")
        return code == 0
    try:
        cable_geometry(robot, poses)
        return np.ones(poses.shape[0], dtype=bool)
    except PoseError:
        ok = np.ones(poses.shape[0], dtype=bool)
        for i in range(poses.shape[0]):
            try:
                cable_geometry(robot, poses[i])
            except PoseError:
                ok[i] = False
        return ok


def evaluate_poses(
    robot: Robot,
    poses: np.ndarray,
    etas: np.ndarray,
    payload_mass: float = 0.0,
    payload_cog: np.ndarray | None = None,
    f_min: np.ndarray | None = None,
    f_max: np.ndarray | None = None,
    verify: bool = False,
    keep_forces: bool = True,
    kind: WorkspaceKind = "feasible",
    wrench_set: Any = None,
    interference: float | None = None,
) -> dict[str, np.ndarray]:
    """Evaluate a flat batch of poses for every eta (the unit of work of one Dask task).

    Parameters
    ----------
    robot : Robot
    poses : (N, pose_size) array_like
    etas : (E,) array_like
        Preload parameters in ``[0, 1]``.
    payload_mass : float, kg
    payload_cog : (3,) array_like, m, optional
        Payload centre of gravity in platform coordinates (default origin).
    f_min, f_max : float or (m,) array_like, N, optional
        Force limits (default the robot's).
    verify : bool
        Also run the LP oracle ``force_distribution_exists`` per pose (slow).
    keep_forces : bool
        Return the cable forces (they are computed either way).
    kind : {"feasible", "wrench-set", "closure"}
        Workspace kind (module docstring).
    wrench_set : WrenchSet or (k, n) array_like, optional
        Applied external wrenches, N and N m (kind ``"wrench-set"`` only).
    interference : float, m, optional
        Clearance of the interference condition (None: not checked).

    Returns
    -------
    dict
        ``valid (N,)``, ``feasible, margin, stiffness, power (E, N)``,
        ``forces (E, N, m)`` (with ``keep_forces``) and, with ``verify``,
        ``oracle, oracle_margin (N,)``; kind ``"wrench-set"``: ``set_feasible,
        capacity_margin (N,)``; kind ``"closure"``: ``closure, closure_measure (N,)``;
        with ``interference``: ``interference_free (N,)``,
        ``feasible_without_interference (E, N)``. See the module docstring for the
        NaN convention.
    """
    from cablerobot.statics import force_distribution_exists, gravity_wrench, preload_forces

    poses = check_poses(robot, poses)
    if poses.ndim != 2:
        raise ValueError(f"evaluate_poses expects a flat batch (N, {robot.pose_size}), got {poses.shape}")
    kind, ws, clearance = _kind_options(robot, kind, wrench_set, interference)
    etas = _etas(etas)
    pm, pc = _payload(payload_mass, payload_cog)
    lo, hi = _limits(robot, f_min, f_max)
    N, E, m = poses.shape[0], etas.size, robot.m
    valid = _valid_mask(robot, poses)
    feasible = np.zeros((E, N), dtype=bool)
    margin = np.full((E, N), np.nan)
    stiffness = np.full((E, N), np.nan)
    power = np.full((E, N), np.nan)
    forces = np.full((E, N, m), np.nan)
    out = {"valid": valid, "feasible": feasible, "margin": margin, "stiffness": stiffness, "power": power}
    if keep_forces:  # the same array the loop below fills
        out["forces"] = forces
    if verify:
        out["oracle"] = np.zeros(N, dtype=bool)
        out["oracle_margin"] = np.full(N, np.nan)
    for name, (dtype, per_eta) in _extra_fields(kind, clearance).items():
        shape = (E, N) if per_eta else (N,)
        out[name] = np.zeros(shape, dtype=bool) if dtype is bool else np.full(shape, np.nan)
    if kind == "closure":
        out["closure_measure"][:] = 0.0
    vi = np.flatnonzero(valid)
    if vi.size == 0:
        return out
    geo = cable_geometry(robot, poses[vi])
    AT = structure_matrix_from_geometry(robot, geo)
    w_c = gravity_wrench(robot, poses[vi], payload_mass=pm, payload_cog=pc)

    def solve(a: np.ndarray, w: np.ndarray, eta: np.ndarray) -> Any:
        return preload_forces(robot, None, w, eta, f_min=lo, f_max=hi, method="exact", AT=a)

    # all etas at once: eta (E, 1) broadcasts with the (Nv,) batch of poses
    try:
        res = solve(AT, w_c, etas[:, None])
    except PoseError:  # a rank-deficient A^T somewhere: find it, mark it invalid, solve the rest
        ok = np.ones(vi.size, dtype=bool)
        for j in range(vi.size):
            try:
                solve(AT[j], w_c[j], etas[0])
            except PoseError:
                ok[j] = False
        valid[vi[~ok]] = False
        vi = vi[ok]
        if vi.size == 0:
            return out
        geo, AT, w_c = _geometry_subset(geo, np.flatnonzero(ok)), AT[ok], w_c[ok]
        res = solve(AT, w_c, etas[:, None])
    feas = np.asarray(res.feasible, dtype=bool).reshape(E, vi.size)
    nominal = feas
    if kind == "wrench-set":
        from cablerobot.analysis.wrench_sets import capacity_margin, set_feasible_from_margin

        cm = capacity_margin(AT, w_c, ws, lo, hi)
        ok = set_feasible_from_margin(AT, w_c, ws, lo, hi, cm)  # = wrench_set_feasible, faster
        out["set_feasible"][vi] = ok
        out["capacity_margin"][vi] = cm
        feas = feas & ok[None]
    elif kind == "closure":
        from cablerobot.analysis.wrench_sets import wrench_closure

        closed, measure = wrench_closure(AT)
        out["closure"][vi] = closed
        out["closure_measure"][vi] = measure
        feas = np.broadcast_to(closed[None], (E, vi.size))
    if clearance is not None:
        from cablerobot.analysis.interference import check_interference

        free = np.asarray(check_interference(robot, poses[vi], clearance=clearance,
                                             obstacles=getattr(robot, "obstacles", ())).free, dtype=bool)
        out["interference_free"][vi] = free
        out["feasible_without_interference"][:, vi] = feas
        feas = feas & free[None]
    feasible[:, vi] = feas
    feas = feas & nominal  # where stiffness, power and forces are kept
    mg = np.asarray(res.margin, dtype=float).reshape(E, vi.size)
    margin[:, vi] = np.where(np.isfinite(mg), mg, np.nan)
    f_all = np.asarray(res.forces, dtype=float).reshape(E, vi.size, m)
    for e in range(E):
        fi = np.flatnonzero(feas[e])
        if fi.size == 0:
            continue
        f = f_all[e, fi]
        forces[e, vi[fi]] = f
        power[e, vi[fi]] = copper_losses(robot, f)
        K = stiffness_matrix_from_geometry(robot, _geometry_subset(geo, fi), f)
        try:
            stiffness[e, vi[fi]] = translational_stiffness(robot, K)[0]
        except ValueError as exc:  # name the pose, not the index inside this chunk
            raise ValueError(f"{exc} (chunk starting at pose {poses[0].tolist()})") from exc
    if verify:
        exists, lp_margin = force_distribution_exists(AT, w_c, lo, hi)
        out["oracle"][vi] = np.asarray(exists, dtype=bool)
        out["oracle_margin"][vi] = np.asarray(lp_margin, dtype=float)
    return out


def _evaluate_range(robot: Robot, grid: WorkspaceGrid, start: int, stop: int, etas: np.ndarray,
                    **kwargs: Any) -> dict[str, np.ndarray]:
    """:func:`evaluate_poses` on the flat poses ``start .. stop - 1`` of ``grid`` (one task)."""
    return evaluate_poses(robot, grid.flat_poses(start, stop), etas, **kwargs)


def _geometry_subset(geo: Any, idx: np.ndarray) -> Any:
    import dataclasses

    return dataclasses.replace(geo, **{f.name: getattr(geo, f.name)[idx] for f in dataclasses.fields(geo)})


def result_bytes_per_pose(robot: Robot, n_etas: int, keep_forces: bool = True, verify: bool = False,
                          kind: str = "feasible", interference: float | None = None) -> int:
    """Bytes of the grid-sized result arrays per pose (the floor of the memory a run needs).

    ``valid`` (bool) plus per eta ``feasible`` (bool) and ``margin``, ``stiffness``,
    ``power`` and, with ``keep_forces``, ``m`` forces in :data:`RESULT_DTYPE`
    (float32), plus ``oracle`` (bool) and ``oracle_margin`` with ``verify``, plus
    the kind's arrays (a flag and a float32 value per pose for ``"wrench-set"`` and
    ``"closure"``; with ``interference`` a flag per pose and one per eta).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> result_bytes_per_pose(load_robot("copacabana"), 3)  # 1 + 3 * (1 + 4 * (3 + 8))
    136
    """
    item = np.dtype(RESULT_DTYPE).itemsize
    per_eta = 1 + item * (3 + (robot.m if keep_forces else 0))
    extra = sum((int(n_etas) if per_eta else 1) * np.dtype(dtype).itemsize
                for dtype, per_eta in _extra_fields(kind, interference).values())
    return 1 + int(n_etas) * per_eta + ((1 + item) if verify else 0) + extra


def format_bytes(n: float) -> str:
    """``"1.5 GB"``-style text (powers of 1000)."""
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} B"


def _format_seconds(s: float) -> str:
    if s < 60:
        return f"{s:.2g} s" if s < 10 else f"{s:.0f} s"
    if s < 3600:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.1f} h"


@dataclass(frozen=True)
class WorkspaceEstimate:
    """Up-front estimate of a workspace run (from a timed probe chunk).

    Attributes
    ----------
    poses, chunks, chunk : int
        Grid poses, number of chunks and poses per chunk.
    etas : int
        Etas evaluated (1 for a robot without redundancy).
    workers : int
        Parallel workers.
    speedup : float
        Parallel speed-up assumed for the time (measured for local threads).
    seconds : float, s
        Expected wall time of the evaluation (probe rate times poses over workers).
    result_bytes : int
        Grid-sized arrays kept (:func:`result_bytes_per_pose` times poses).
    working_bytes : int
        Memory of the chunks in flight: the probe's working memory (:mod:`tracemalloc`)
        scaled to a chunk, times the workers, plus the float64 results of the finished
        chunks not yet copied.
    base_bytes : int
        Peak resident memory of the process before the run (interpreter, libraries).
    output_bytes : int
        Buffers of writing the result files (0 unless the caller sets it).
    streamed : bool
        The run streams its chunks to files (``compute_workspace(..., out_dir=...)``):
        the result arrays live in memory-mapped files, not in the process, and do
        not count towards ``peak_bytes``; ``mask_bytes`` do instead.
    mask_bytes : int
        Streamed runs: grid-sized bool temporaries of the summary and figures
        (one flag per pose and eta, twice).
    disk_bytes : int
        Disk the run needs (the run folder and exports; 0 unless the caller sets it).
    probe_poses : int
        Poses of the probe.
    keep_forces : bool
    """

    poses: int
    chunks: int
    chunk: int
    etas: int
    workers: int
    seconds: float
    result_bytes: int
    working_bytes: int
    probe_poses: int
    keep_forces: bool
    speedup: float = 1.0
    base_bytes: int = 0
    output_bytes: int = 0
    streamed: bool = False
    mask_bytes: int = 0
    disk_bytes: int = 0

    @property
    def peak_bytes(self) -> int:
        """Expected peak memory of the process: what it holds already (``base_bytes``, its peak
        resident memory so far), the results (in memory; streamed runs: the bool masks of the
        summary instead), and the larger of the chunks in flight and the buffers of writing
        the files (``output_bytes``, set by the caller that writes them)."""
        held = self.mask_bytes if self.streamed else self.result_bytes
        return self.base_bytes + held + max(self.working_bytes, self.output_bytes)

    def describe(self) -> str:
        """One line for the user."""
        kept = "bool flags, float32 values" + ("" if self.keep_forces else ", no forces")
        where = (f"results {format_bytes(self.result_bytes)} on disk, memory-mapped: {kept}; summary masks "
                 f"{format_bytes(self.mask_bytes)}" if self.streamed
                 else f"results {format_bytes(self.result_bytes)}: {kept}")
        disk = f", disk about {format_bytes(self.disk_bytes)}" if self.disk_bytes else ""
        return (f"estimate: {self.poses:,} poses x {self.etas} eta in {self.chunks:,} chunks of "
                f"{self.chunk}, about {_format_seconds(self.seconds)} on {self.workers} worker(s) "
                f"(speed-up {self.speedup:.1f}x), "
                f"peak memory about {format_bytes(self.peak_bytes)} ({where}; chunks in flight "
                f"{format_bytes(self.working_bytes)}; writing files {format_bytes(self.output_bytes)}; "
                f"process so far {format_bytes(self.base_bytes)}){disk}")


def _effective_etas(robot: Robot, etas: np.ndarray, warn: bool) -> np.ndarray:
    """A robot without redundancy: eta cannot change the forces; one eta stands for all."""
    if robot.redundancy > 0 or etas.size == 1:
        return etas
    if warn:
        warnings.warn(
            f"robot {robot.name!r} has no redundancy (m = n = {robot.n}): the force distribution is "
            f"unique and eta has no effect; one result stands for every eta "
            f"({', '.join(f'{e:g}' for e in etas)})", UserWarning, stacklevel=3)
    return etas[:1]


def _default_workers(num_workers: int | None) -> int:
    return max(1, int(num_workers) if num_workers is not None else (os.cpu_count() or 1))


def estimate_workspace(
    robot: Robot,
    grid: WorkspaceGrid,
    etas: Any,
    *,
    chunk: int = DEFAULT_CHUNK,
    workers: int | None = None,
    keep_forces: bool = True,
    verify: bool = False,
    payload_mass: float = 0.0,
    payload_cog: Any = None,
    f_min: Any = None,
    f_max: Any = None,
    probe_poses: int = 1024,
    parallel: Literal["threads", "processes", "sync"] = "threads",
    kind: WorkspaceKind = "feasible",
    wrench_set: Any = None,
    interference: float | None = None,
    streamed: bool = False,
    mesh: bool = False,
    figures: bool = False,
) -> WorkspaceEstimate:
    """Estimate time and peak memory of :func:`compute_workspace` from a timed probe.

    The probe evaluates up to ``probe_poses`` poses spread evenly over the grid
    (once to warm up, once timed, once under :mod:`tracemalloc` for the working
    memory of a chunk). With ``mesh`` or ``figures`` (what ``cablerobot workspace`` writes after
    the run) the estimate also counts the hull meshes and the figures
    (:func:`workspace_output_bytes`) and, for a streamed run, the memory-mapped results they and
    the exports read back (their pages count in the resident memory): the peak then bounds the
    whole command (:attr:`WorkspaceEstimate.peak_bytes` of the returned estimate).

    Parameters
    ----------
    robot, grid, etas, chunk, keep_forces, verify, payload_mass, payload_cog, f_min, f_max
        As for :func:`compute_workspace`.
    kind, wrench_set, interference
        As for :func:`compute_workspace`.
    workers : int, optional
        Parallel workers (default: the number of cores).
    probe_poses : int
        Size of the probe.
    parallel : {"threads", "processes", "sync"}
        How the workers run: local threads (the speed-up is measured by running
        the probe in ``workers`` threads at once: the C kernels release the GIL, the
        numpy parts only partly), separate processes (a Dask cluster: assumed to scale with
        the workers) or one after the other.
    streamed : bool
        The run streams to a run folder (``compute_workspace(..., out_dir=...)``): the
        result arrays are memory-mapped files and the peak memory is bounded by the chunks
        in flight plus the bool masks of the summary (:attr:`WorkspaceEstimate.streamed`).
    mesh, figures : bool
        The hull meshes (marching cubes, STL and PLY: ``save_workspace_geometry``) and the
        figures (``save_workspace_figures``, the sections) are made after the run.

    Returns
    -------
    WorkspaceEstimate
        With ``mesh`` or ``figures``: one that counts them too (``mesh_bytes``, ``figure_bytes``,
        ``read_bytes``; see :func:`workspace_output_bytes`).
    """

    etas = _effective_etas(robot, _etas(etas), warn=False)
    chunk = _check_chunk(chunk)
    w = _default_workers(workers)
    total = grid.size
    n_probe = max(1, min(int(probe_poses), total, chunk))
    idx = np.unique(np.linspace(0, total - 1, n_probe).round().astype(np.int64))
    probe = grid.poses_at(idx)
    kind, ws, clearance = _kind_options(robot, kind, wrench_set, interference)
    kw = {"payload_mass": payload_mass, "payload_cog": payload_cog, "f_min": f_min, "f_max": f_max,
          "verify": verify, "keep_forces": keep_forces}
    kw |= _kind_kwargs(kind, ws, clearance)
    evaluate_poses(robot, probe[:8], etas, **kw)  # warm-up: imports, caches
    t0 = time.perf_counter()
    evaluate_poses(robot, probe, etas, **kw)
    t1 = time.perf_counter() - t0
    per_pose = t1 / probe.shape[0]
    speedup = 1.0
    if parallel == "processes":
        speedup = float(min(w, total // max(1, chunk) + 1))
    elif parallel == "threads" and w > 1:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(w) as pool:
            t0 = time.perf_counter()
            list(pool.map(lambda _: evaluate_poses(robot, probe, etas, **kw), range(w)))
            t_par = time.perf_counter() - t0
        speedup = float(np.clip(w * t1 / max(t_par, 1e-9), 1.0, w))
    _, peak = traced_peak(lambda: evaluate_poses(robot, probe, etas, **kw))
    chunks = -(-total // chunk)
    size = min(chunk, total)
    per_chunk = peak * size / probe.shape[0]  # working memory of one chunk being evaluated
    # float64 results of one finished chunk waiting to be copied into the compact arrays
    part = size * (1 + etas.size * (1 + 8 * (3 + (robot.m if keep_forces else 0))))
    working = per_chunk * min(w, chunks) + part * min(chunks, CHUNKS_IN_FLIGHT_PER_WORKER * w)
    kw_est = {
        "poses": total, "chunks": chunks, "chunk": chunk, "etas": int(etas.size), "workers": w,
        "seconds": per_pose * total / speedup, "probe_poses": int(probe.shape[0]), "speedup": speedup,
        "result_bytes": result_bytes_per_pose(robot, etas.size, keep_forces, verify, kind, clearance) * total,
        "working_bytes": int(working), "keep_forces": keep_forces, "base_bytes": _process_peak_bytes(),
        "streamed": bool(streamed), "mask_bytes": int(streamed) * (2 * int(etas.size) + 1) * total,
    }
    if not (mesh or figures):
        return WorkspaceEstimate(**kw_est)
    mesh_b, fig_b = workspace_output_bytes(grid, int(etas.size), mesh=mesh, figures=figures)
    return _OutputsEstimate(**kw_est, mesh_bytes=mesh_b, figure_bytes=fig_b,
                            read_bytes=kw_est["result_bytes"] if streamed else 0)


#: the hull meshes: scikit-image and trimesh imported (resident memory; measured 22 MB), bytes
MESH_IMPORT_BYTES = 25_000_000
#: the mesh per grid position: the padded float32 mask and the bool masks it is made from, bytes
MESH_BYTES_PER_POSITION = 16
#: the mesh per triangle: marching cubes' vertices and faces, trimesh's volume, area, watertightness
#: and bodies, the STL/PLY bytes (measured: about 680), bytes
MESH_BYTES_PER_FACE = 800
#: triangles of a hull, at most about: this many per cell face of the grid box's surface (a compact
#: region as large as the grid; a ragged one has more)
MESH_FACES_PER_BOX_CELL = 4
#: the figures: matplotlib imported (measured 21 MB) and one canvas drawn at a time (10 MB), bytes
FIGURE_BYTES = 40_000_000
#: the figures per pose: the slices' values and colour masks, bytes
FIGURE_BYTES_PER_POSE = 16


def workspace_output_bytes(grid: WorkspaceGrid, etas: int, *, mesh: bool = True,
                           figures: bool = True) -> tuple[int, int]:  # fmt: skip
    """Memory of the hull meshes and of the figures that ``cablerobot workspace`` makes after a run
    of ``grid`` (bytes each; 0 for what is not made).

    The mesh (3-D grids: one marching-cubes surface at a time, per eta and orientation):
    :data:`MESH_IMPORT_BYTES` plus :data:`MESH_BYTES_PER_POSITION` per grid position plus
    :data:`MESH_BYTES_PER_FACE` per triangle, the triangles bounded by :data:`MESH_FACES_PER_BOX_CELL`
    per cell face of the grid box's surface (2-D and 1-D grids: outlines, per position only). The
    figures: :data:`FIGURE_BYTES` plus :data:`FIGURE_BYTES_PER_POSE` per pose. ``etas`` does not
    change them (one eta after the other).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> g = WorkspaceGrid.from_bounds(load_robot("copacabana"), [(-0.5, 0.5, 10)] * 2 + [(0.5, 1.5, 10)])
    >>> workspace_output_bytes(g, 1)
    (26936000, 40016000)
    """
    del etas  # one eta after the other: the peak is one eta's
    sizes = [int(a.size) for a in grid.axes]
    positions = int(np.prod(sizes))
    mesh_b = 0
    if mesh:
        active = [k for k in sizes if k > 1]
        faces = 0
        if len(active) == 3:
            kx, ky, kz = active
            faces = MESH_FACES_PER_BOX_CELL * 2 * (kx * ky + ky * kz + kx * kz)
        mesh_b = MESH_IMPORT_BYTES + MESH_BYTES_PER_POSITION * positions + MESH_BYTES_PER_FACE * faces
    fig_b = FIGURE_BYTES + FIGURE_BYTES_PER_POSE * grid.size if figures else 0
    return int(mesh_b), int(fig_b)


@dataclass(frozen=True)
class _OutputsEstimate(WorkspaceEstimate):
    """A :class:`WorkspaceEstimate` of the whole ``workspace`` command: the run plus the hull meshes
    (``mesh_bytes``), the figures (``figure_bytes``) and, for a streamed run, the memory-mapped results
    read back by them, the summary and the exports (``read_bytes``: their pages count in the resident
    memory). These stay: the libraries imported for them and the pages read."""

    mesh_bytes: int = 0
    figure_bytes: int = 0
    read_bytes: int = 0

    @property
    def peak_bytes(self) -> int:
        """:attr:`WorkspaceEstimate.peak_bytes` plus the meshes, figures and results read back."""
        return super().peak_bytes + self.mesh_bytes + self.figure_bytes + self.read_bytes

    def describe(self) -> str:
        """One line for the user (:meth:`WorkspaceEstimate.describe`, with the meshes and figures)."""
        line = super().describe()
        extra = [f"{name} {format_bytes(v)}" for name, v in (
            ("mesh", self.mesh_bytes), ("figures", self.figure_bytes), ("results read back", self.read_bytes))
            if v]  # fmt: skip
        so_far = f"; process so far {format_bytes(self.base_bytes)})"
        if not extra or so_far not in line:
            return line
        return line.replace(so_far, "; " + "; ".join(extra) + so_far)


def _kind_kwargs(kind: str, ws: Any, clearance: float | None) -> dict[str, Any]:
    """The keyword arguments of :func:`evaluate_poses` for a kind (none for the default)."""
    kw: dict[str, Any] = {}
    if kind != "feasible":
        kw["kind"] = kind
    if ws is not None:
        kw["wrench_set"] = ws
    if clearance is not None:
        kw["interference"] = clearance
    return kw


def _process_peak_bytes() -> int:
    """Peak resident memory of this process so far (bytes; 0 where unknown)."""
    try:
        import resource
        import sys

        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return int(rss if sys.platform == "darwin" else rss * 1024)
    except (ImportError, OSError, ValueError):  # pragma: no cover - platform dependent
        return 0


def _check_chunk(chunk: Any) -> int:
    if isinstance(chunk, bool) or int(chunk) != chunk or chunk < 1:
        raise ValueError(f"chunk must be a positive integer number of poses, got {chunk!r}")
    return int(chunk)


def compute_workspace(
    robot: Robot,
    grid: WorkspaceGrid,
    etas: Any,
    *,
    payload_mass: float = 0.0,
    payload_cog: Any = None,
    f_min: Any = None,
    f_max: Any = None,
    chunk: int = DEFAULT_CHUNK,
    client: Any = None,
    scheduler: LocalScheduler = "threads",
    num_workers: int | None = None,
    verify: bool = False,
    progress: ProgressFn | None = None,
    connect_timeout: float = DEFAULT_CONNECT_TIMEOUT,
    keep_forces: bool = True,
    max_memory: float | None = None,
    kind: WorkspaceKind = "feasible",
    wrench_set: Any = None,
    interference: float | None = None,
    out_dir: Any = None,
    resume: bool = False,
    force: bool = False,
    retries: int = DEFAULT_RETRIES,
    progress_poses: bool = False,
) -> WorkspaceResult:
    """Evaluate the workspace on a grid for each eta, chunked through Dask.

    With ``out_dir`` the run is streamed, chunk by chunk, into that run folder by
    :func:`~cablerobot.analysis.workspace_run.run_workspace` (bounded memory,
    resumable with ``resume=True``, see docs/cluster.md): the same chunks and numbers,
    and a result equal to the in-memory one (the same ``kind``, ``wrench_set`` and
    arrays, held as read-only memory maps of ``out_dir/arrays/*.npy``; ``info`` has
    the run's keys besides these).

    Parameters
    ----------
    robot : Robot
    grid : WorkspaceGrid
    etas : float or sequence of float
        Preload parameters in ``[0, 1]``. A robot without redundancy (``m = n``)
        evaluates only the first (eta has no effect there) and warns once.
    payload_mass : float, kg
        Payload carried by the platform (default none).
    payload_cog : (3,) array_like, m, optional
        Payload centre of gravity in platform coordinates.
    f_min, f_max : float or (m,) array_like, N, optional
        Force limits (default the robot's).
    chunk : int
        Poses per Dask task.
    client : distributed.Client or str, optional
        A Dask client, or the address of a running scheduler to connect to
        (then closed afterwards). Default: Dask's local scheduler.
    scheduler : {"threads", "sync"}
        Local scheduler when no client is given.
    num_workers : int, optional
        Threads of the local threaded scheduler (default: Dask's choice).
    verify : bool
        Also compute the LP oracle per pose (``result.oracle``).
    progress : callable, optional
        Called with the number of chunks just finished (for a progress bar).
    connect_timeout : float, s
        Deadline for the whole handshake with a scheduler given by address
        (:func:`~cablerobot.analysis.cluster.connect_scheduler`).
    keep_forces : bool
        Keep the cable forces per pose (``m`` float32 values per pose and eta;
        ``result.forces`` is None without them).
    max_memory : float, optional
        Budget in bytes for the result arrays (:func:`result_bytes_per_pose`);
        a larger grid raises :class:`~cablerobot.errors.ScenarioError` before any work.
    kind : {"feasible", "wrench-set", "closure"}
        Workspace kind (module docstring; default the wrench-feasible workspace for gravity).
    wrench_set : WrenchSet or (k, n) array_like, optional
        Applied external wrenches, N and N m (kind ``"wrench-set"`` only, required there).
    interference : float, m, optional
        AND "interference-free" with this clearance into the kind (None: not checked).
    out_dir : path, optional
        Run folder: stream the chunks there (see above); ``max_memory`` is then not
        applied (the result arrays are files, not process memory).
    resume : bool
        With ``out_dir``: continue the run in it, computing only the missing or corrupt chunks.
    force : bool
        With ``out_dir`` and without ``resume``: delete a previous run in it and start over.
    retries : int
        Dask retries of a chunk whose task raised (with ``client``).
    progress_poses : bool
        With ``out_dir``: call ``progress`` with numbers of poses, first once with the
        poses reused from the folder (0 on a fresh run), then per chunk written.

    Returns
    -------
    WorkspaceResult

    Raises
    ------
    ValueError
        For bad etas, limits, payload, chunk or scheduler names.
    ScenarioError
        If the result arrays would exceed ``max_memory``; bad kind options; with
        ``out_dir``: a folder holding another run (resume) or a run without
        ``resume``/``force``.
    SchedulerError
        If ``client`` is an address that cannot be reached within ``connect_timeout`` (or is no
        Dask scheduler), or the run on the cluster fails (scheduler lost, a task failed on a
        worker): one line naming the address and, with ``out_dir``, the chunks saved there and
        that ``resume=True`` continues (:mod:`cablerobot.analysis.cluster`).
    WorkspaceInterrupted
        With ``out_dir``, on Ctrl-C (a ``KeyboardInterrupt``; the folder stays resumable).
    """
    if scheduler not in _LOCAL:
        raise ValueError(f"scheduler must be one of {_LOCAL}, got {scheduler!r}")
    chunk = _check_chunk(chunk)
    kind, ws, clearance = _kind_options(robot, kind, wrench_set, interference)
    requested = _etas(etas)
    etas = _effective_etas(robot, requested, warn=True)
    pm, pc = _payload(payload_mass, payload_cog)
    lo, hi = _limits(robot, f_min, f_max)
    total = grid.size
    if out_dir is not None:
        options = {"resume": resume, "force": force, "chunk": chunk,
                   "num_workers": 1 if scheduler == "sync" and client is None else num_workers,
                   "progress": progress, "progress_poses": progress_poses, "retries": retries,
                   "connect_timeout": connect_timeout, "payload_mass": pm, "payload_cog": pc, "f_min": lo,
                   "f_max": hi, "verify": verify, "keep_forces": keep_forces}
        if client is None:
            return _streamed(robot, grid, requested, out_dir, kind, ws, clearance, client=None, **options)
        own = isinstance(client, str)  # connected and closed here: a hard deadline, a short close
        cl = connect_scheduler(client, connect_timeout) if own else client
        try:
            # a lost scheduler or a failed task: one line naming the address and the chunks saved
            with dask_errors(client if own else client_address(cl), run_dir=out_dir):
                return _streamed(robot, grid, requested, out_dir, kind, ws, clearance, client=cl, **options)
        finally:
            if own:
                close_client(cl)
    need = result_bytes_per_pose(robot, etas.size, keep_forces, verify, kind, clearance) * total
    if max_memory is not None and need > max_memory:
        raise ScenarioError(
            f"workspace grid of {total:,} poses x {etas.size} eta needs {format_bytes(need)} for its "
            f"results, more than the budget {format_bytes(max_memory)}")
    ranges = [(s, min(s + chunk, total)) for s in range(0, total, chunk)]
    kwargs = {"payload_mass": pm, "payload_cog": pc, "f_min": lo, "f_max": hi, "verify": verify,
              "keep_forces": keep_forces}
    kwargs |= _kind_kwargs(kind, ws, clearance)
    store = _Store(robot, grid, etas.size, keep_forces, verify, _extra_fields(kind, clearance))
    info: dict[str, Any] = {"chunks": len(ranges), "chunk": chunk,
                            "eta_has_effect": bool(robot.redundancy > 0),
                            "etas_requested": requested.tolist(), "result_dtype": np.dtype(RESULT_DTYPE).name,
                            "kind": kind, "interference_clearance": clearance}
    if client is None:
        _run_local(robot, grid, ranges, etas, kwargs, scheduler, num_workers, progress, store)
        info["scheduler"] = scheduler
    else:
        own = isinstance(client, str)
        cl = connect_scheduler(client, connect_timeout) if own else client
        try:
            with dask_errors(client if own else client_address(cl)):  # one line naming the address
                _run_distributed(cl, robot, grid, ranges, etas, kwargs, progress, store, retries)
                info["scheduler"] = str(cl.scheduler.address) if getattr(cl, "scheduler", None) \
                    else "distributed"
                info["workers"] = len(cl.scheduler_info().get("workers", {}))
        finally:
            if own:
                close_client(cl)
    res = store.result(etas, pm, pc, lo, hi, info)
    import dataclasses

    return dataclasses.replace(res, kind=kind, wrench_set=None if ws is None else ws.vertices.copy())


#: the streamed runner behind ``compute_workspace(out_dir=...)``:
#: :func:`~cablerobot.analysis.workspace_run.run_workspace`, which registers itself when its module is
#: imported (``cablerobot.analysis`` imports it). That module imports this one, so this one does not
#: import it: the imports go one way (chunk_store <- workspace <- workspace_run).
_STREAMED_RUNNER: Callable[..., WorkspaceResult] | None = None


def _register_streamed_runner(runner: Callable[..., WorkspaceResult]) -> None:
    """Set the function :func:`compute_workspace` calls with ``out_dir`` (see :data:`_STREAMED_RUNNER`)."""
    global _STREAMED_RUNNER
    _STREAMED_RUNNER = runner


def _streamed(robot: Robot, grid: WorkspaceGrid, etas: np.ndarray, out_dir: Any, kind: str, ws: Any,
              clearance: float | None, **options: Any) -> WorkspaceResult:
    """:func:`compute_workspace` with ``out_dir``: :func:`run_workspace` plus the fields it leaves out."""
    import dataclasses

    run_workspace = _STREAMED_RUNNER
    if run_workspace is None:  # pragma: no cover - importing cablerobot.analysis registers it
        raise RuntimeError("compute_workspace(out_dir=...) needs cablerobot.analysis.workspace_run "
                           "imported (import cablerobot.analysis)")
    with warnings.catch_warnings():  # compute_workspace has warned already (m = n)
        warnings.filterwarnings("ignore", message=".*has no redundancy.*", category=UserWarning)
        res = run_workspace(robot, grid, etas, out_dir, **options, **_kind_kwargs(kind, ws, clearance))
    res.info.update({"kind": kind, "interference_clearance": clearance})
    return dataclasses.replace(res, kind=kind, wrench_set=None if ws is None else ws.vertices.copy())


class _Store:
    """Preallocated compact result arrays, filled chunk by chunk (flat pose axis)."""

    def __init__(self, robot: Robot, grid: WorkspaceGrid, E: int, keep_forces: bool, verify: bool,
                 extra: dict[str, tuple[Any, bool]] | None = None) -> None:
        P, m = grid.size, robot.m
        self.grid = grid
        self.valid = np.zeros(P, dtype=bool)
        self.feasible = np.zeros((E, P), dtype=bool)
        self.values = {name: np.empty((E, P), dtype=RESULT_DTYPE)
                       for name in ("margin", "stiffness", "power")}
        self.forces = np.empty((E, P, m), dtype=RESULT_DTYPE) if keep_forces else None
        self.oracle = np.zeros(P, dtype=bool) if verify else None
        self.oracle_margin = np.empty(P, dtype=RESULT_DTYPE) if verify else None
        self.extra = {name: np.empty((E, P) if per_eta else (P,), dtype=dtype)
                      for name, (dtype, per_eta) in (extra or {}).items()}

    def put(self, start: int, stop: int, part: dict[str, np.ndarray]) -> None:
        sl = slice(start, stop)
        self.valid[sl] = part["valid"]
        self.feasible[:, sl] = part["feasible"]
        for name, arr in self.values.items():
            arr[:, sl] = part[name]
        if self.forces is not None:
            self.forces[:, sl] = part["forces"]
        if self.oracle is not None:
            self.oracle[sl] = part["oracle"]
            self.oracle_margin[sl] = part["oracle_margin"]
        for name, arr in self.extra.items():
            arr[..., sl] = part[name]

    def result(self, etas, pm, pc, lo, hi, info) -> WorkspaceResult:
        G, E = self.grid.shape, etas.size
        v = {k: a.reshape(E, *G) for k, a in self.values.items()}
        forces = None if self.forces is None else self.forces.reshape(E, *G, -1)
        oracle = None if self.oracle is None else self.oracle.reshape(G)
        om = None if self.oracle_margin is None else self.oracle_margin.reshape(G)
        extra = {name: a.reshape(*a.shape[:-1], *G) for name, a in self.extra.items()}
        return WorkspaceResult(self.grid, etas, pm, pc, lo, hi, self.valid.reshape(G),
                               self.feasible.reshape(E, *G), v["margin"], v["stiffness"], v["power"], forces,
                               oracle, om, info, **extra)


def _run_local(robot, grid, ranges, etas, kwargs, scheduler, num_workers, progress, store) -> None:
    import dask
    from dask.callbacks import Callback

    class _Count(Callback):
        def _posttask(self, key, result, dsk, state, worker_id):  # dask's signature
            name = key[0] if isinstance(key, tuple) else key
            if progress is not None and str(name).startswith("_evaluate_range"):
                progress(1)

    opts: dict[str, Any] = {"scheduler": scheduler}
    if scheduler == "threads" and num_workers is not None:
        opts["num_workers"] = int(num_workers)
    # waves of a bounded number of chunks: results are copied into the store as each wave ends
    threads = _default_workers(num_workers) if scheduler == "threads" else 1
    wave = max(1, CHUNKS_IN_FLIGHT_PER_WORKER * threads)
    with _Count():
        for w0 in range(0, len(ranges), wave):
            part_ranges = ranges[w0:w0 + wave]
            tasks = [dask.delayed(_evaluate_range, pure=False)(robot, grid, a, b, etas, **kwargs)
                     for a, b in part_ranges]
            for (a, b), part in zip(part_ranges, dask.compute(*tasks, **opts), strict=True):
                store.put(a, b, part)


def _run_distributed(client, robot, grid, ranges, etas, kwargs, progress, store,
                     retries: int = DEFAULT_RETRIES) -> None:
    import distributed

    [robot_f] = client.scatter([robot], broadcast=True, hash=False)  # own key: no clash with a release
    [grid_f] = client.scatter([grid], broadcast=True, hash=False)
    nthreads = sum(client.nthreads().values()) if hasattr(client, "nthreads") else 1
    limit = max(2, CHUNKS_IN_FLIGHT_PER_WORKER * max(1, nthreads))
    todo = iter(ranges)
    where: dict[Any, tuple[int, int]] = {}

    def submit() -> Any:
        r = next(todo, None)
        if r is None:
            return None
        fut = client.submit(_evaluate_range, robot_f, grid_f, r[0], r[1], etas, **kwargs, pure=False,
                            retries=int(retries))
        where[fut.key] = r
        return fut

    first = [f for f in (submit() for _ in range(limit)) if f is not None]
    live = list(first)
    try:
        queue = distributed.as_completed(first, loop=client.loop)
        for fut in queue:
            a, b = where.pop(fut.key)
            store.put(a, b, fut.result())
            fut.release()
            live.remove(fut)
            if progress is not None:
                progress(1)
            nxt = submit()
            if nxt is not None:
                live.append(nxt)
                queue.add(nxt)
    finally:
        for fut in live:
            fut.release()
