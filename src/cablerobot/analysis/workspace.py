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

Scale-out: the poses are cut into chunks of ``chunk`` poses, each evaluated by
the pure function :func:`evaluate_poses`. By default the chunks run on Dask's
local threaded scheduler (no set-up); with ``client`` (a
``distributed.Client`` or a scheduler address) they run on a Dask cluster.
The chunks and their order are the same either way, so the results are
identical.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from cablerobot.analysis.energy import copper_losses
from cablerobot.analysis.stiffness import stiffness_matrix_from_geometry
from cablerobot.analysis.stiffness_figures import translational_stiffness
from cablerobot.analysis.workspace_grid import WorkspaceGrid
from cablerobot.errors import CableRobotError, PoseError
from cablerobot.kinematics import cable_geometry, structure_matrix_from_geometry
from cablerobot.kinematics.poses import check_poses
from cablerobot.model.robot import Robot

__all__ = [
    "DEFAULT_CHUNK",
    "LocalScheduler",
    "SchedulerError",
    "WorkspaceResult",
    "compute_workspace",
    "connect_scheduler",
    "evaluate_poses",
]

#: poses per Dask task (large enough to amortise Python overhead, small enough for a progress bar)
DEFAULT_CHUNK = 4096
#: seconds to wait for a scheduler given by address
DEFAULT_CONNECT_TIMEOUT = 10.0

LocalScheduler = Literal["threads", "sync"]
_LOCAL = ("threads", "sync")

ProgressFn = Callable[[int], None]


class SchedulerError(CableRobotError, ConnectionError):
    """A Dask scheduler cannot be reached (names the address)."""


@dataclass(frozen=True, eq=False)
class WorkspaceResult:
    """Workspace evaluation on a grid (``E`` etas, grid shape ``G = grid.shape``).

    Attributes
    ----------
    grid : WorkspaceGrid
    etas : (E,) ndarray
    payload_mass : float, kg
    payload_cog : (3,) ndarray, m (platform coordinates)
    f_min, f_max : (m,) ndarray, N
        Limits used.
    valid : (*G,) ndarray of bool
        Pulley kinematics defined at the pose.
    feasible : (E, *G) ndarray of bool
    margin : (E, *G) ndarray, N
    stiffness : (E, *G) ndarray, N/m (NaN where infeasible)
    power : (E, *G) ndarray, W (NaN where infeasible)
    forces : (E, *G, m) ndarray, N (NaN where infeasible)
    oracle : (*G,) ndarray of bool or None
        LP oracle (``force_distribution_exists``) if computed (``verify=True``).
    oracle_margin : (*G,) ndarray, N, or None
        The LP's capacity margin (largest achievable smallest distance of the
        forces to their limits; negative: smallest achievable violation), NaN
        where the kinematics is invalid.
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
    forces: np.ndarray
    oracle: np.ndarray | None = None
    oracle_margin: np.ndarray | None = None
    info: dict[str, Any] = field(default_factory=dict)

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


def _valid_mask(robot: Robot, poses: np.ndarray) -> np.ndarray:
    """True where the pulley kinematics is defined (per-pose check only when the batch fails)."""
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

    Returns
    -------
    dict
        ``valid (N,)``, ``feasible, margin, stiffness, power (E, N)``,
        ``forces (E, N, m)`` and, with ``verify``, ``oracle, oracle_margin (N,)``; see the
        module docstring for the NaN convention.
    """
    from cablerobot.statics import force_distribution_exists, gravity_wrench, preload_forces

    poses = check_poses(robot, poses)
    if poses.ndim != 2:
        raise ValueError(f"evaluate_poses expects a flat batch (N, {robot.pose_size}), got {poses.shape}")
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
    out = {"valid": valid, "feasible": feasible, "margin": margin, "stiffness": stiffness,
           "power": power, "forces": forces}
    if verify:
        out["oracle"] = np.zeros(N, dtype=bool)
    if verify:
        out["oracle_margin"] = np.full(N, np.nan)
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
    feasible[:, vi] = feas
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


def _geometry_subset(geo: Any, idx: np.ndarray) -> Any:
    import dataclasses

    return dataclasses.replace(geo, **{f.name: getattr(geo, f.name)[idx] for f in dataclasses.fields(geo)})


def connect_scheduler(address: str, timeout: float = DEFAULT_CONNECT_TIMEOUT) -> Any:
    """Connect to a running Dask scheduler.

    Parameters
    ----------
    address : str
        Scheduler address, e.g. ``"tcp://127.0.0.1:8786"``.
    timeout : float, s

    Returns
    -------
    distributed.Client

    Raises
    ------
    ImportError
        If ``distributed`` is not installed (extra ``cablerobot[distributed]``).
    SchedulerError
        If the scheduler cannot be reached within ``timeout``.
    """
    try:
        import distributed
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "--scheduler needs the 'distributed' package: pip install 'cablerobot[distributed]'"
        ) from exc
    try:
        return distributed.Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        msg = " ".join(str(exc).split()) or type(exc).__name__
        raise SchedulerError(
            f"cannot reach the Dask scheduler at {address!r} within {timeout:g} s: {msg}"
        ) from exc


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
) -> WorkspaceResult:
    """Evaluate the workspace on a grid for each eta, chunked through Dask.

    Parameters
    ----------
    robot : Robot
    grid : WorkspaceGrid
    etas : float or sequence of float
        Preload parameters in ``[0, 1]``.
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
        How long to wait for a scheduler given by address.

    Returns
    -------
    WorkspaceResult

    Raises
    ------
    ValueError
        For bad etas, limits, payload, chunk or scheduler names.
    SchedulerError
        If ``client`` is an address that cannot be reached.
    """
    if scheduler not in _LOCAL:
        raise ValueError(f"scheduler must be one of {_LOCAL}, got {scheduler!r}")
    if isinstance(chunk, bool) or int(chunk) != chunk or chunk < 1:
        raise ValueError(f"chunk must be a positive integer number of poses, got {chunk!r}")
    chunk = int(chunk)
    etas = _etas(etas)
    pm, pc = _payload(payload_mass, payload_cog)
    lo, hi = _limits(robot, f_min, f_max)
    poses = grid.poses().reshape(-1, robot.pose_size)
    pieces = [poses[i:i + chunk] for i in range(0, poses.shape[0], chunk)]
    kwargs = {"payload_mass": pm, "payload_cog": pc, "f_min": lo, "f_max": hi, "verify": verify}
    info: dict[str, Any] = {"chunks": len(pieces), "chunk": chunk}
    if client is None:
        parts = _run_local(robot, pieces, etas, kwargs, scheduler, num_workers, progress)
        info["scheduler"] = scheduler
    else:
        own = isinstance(client, str)
        cl = connect_scheduler(client, connect_timeout) if own else client
        try:
            parts = _run_distributed(cl, robot, pieces, etas, kwargs, progress)
            info["scheduler"] = str(cl.scheduler.address) if getattr(cl, "scheduler", None) else "distributed"
            info["workers"] = len(cl.scheduler_info().get("workers", {}))
        finally:
            if own:
                cl.close()
    return _assemble(robot, grid, etas, pm, pc, lo, hi, parts, verify, info)


def _run_local(robot, pieces, etas, kwargs, scheduler, num_workers, progress):
    import dask
    from dask.callbacks import Callback

    if scheduler == "threads" and pieces:
        # compile the solver's numba kernels once here, not concurrently in every thread
        evaluate_poses(robot, pieces[0][:1], etas[:1], **{**kwargs, "verify": False})
    tasks = [dask.delayed(evaluate_poses, pure=False)(robot, p, etas, **kwargs) for p in pieces]

    class _Count(Callback):
        def _posttask(self, key, result, dsk, state, worker_id):  # dask's signature
            name = key[0] if isinstance(key, tuple) else key
            if progress is not None and str(name).startswith("evaluate_poses"):
                progress(1)

    opts: dict[str, Any] = {"scheduler": scheduler}
    if scheduler == "threads" and num_workers is not None:
        opts["num_workers"] = int(num_workers)
    with _Count():
        return list(dask.compute(*tasks, **opts))


def _run_distributed(client, robot, pieces, etas, kwargs, progress):
    import distributed

    [robot_f] = client.scatter([robot], broadcast=True, hash=False)  # own key: no clash with a release
    futures = [client.submit(evaluate_poses, robot_f, p, etas, **kwargs, pure=False) for p in pieces]
    try:
        for _ in distributed.as_completed(futures, loop=client.loop):
            if progress is not None:
                progress(1)
        return client.gather(futures)
    finally:
        for fut in futures:
            fut.release()


def _assemble(robot, grid, etas, pm, pc, lo, hi, parts, verify, info) -> WorkspaceResult:
    G = grid.shape
    E = etas.size

    def cat(name: str, axis: int) -> np.ndarray:
        return np.concatenate([p[name] for p in parts], axis=axis)

    valid = cat("valid", 0).reshape(G)
    feasible = cat("feasible", 1).reshape(E, *G)
    margin = cat("margin", 1).reshape(E, *G)
    stiffness = cat("stiffness", 1).reshape(E, *G)
    power = cat("power", 1).reshape(E, *G)
    forces = cat("forces", 1).reshape(E, *G, robot.m)
    oracle = cat("oracle", 0).reshape(G) if verify else None
    oracle_margin = cat("oracle_margin", 0).reshape(G) if verify else None
    return WorkspaceResult(grid, etas, pm, pc, lo, hi, valid, feasible, margin, stiffness, power, forces,
                           oracle, oracle_margin, info)
