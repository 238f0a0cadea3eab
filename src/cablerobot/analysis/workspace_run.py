"""Workspace maps at scale: streamed to chunk files, resumable, surviving a lost Dask worker.

:func:`run_workspace` evaluates the same chunks as
:func:`~cablerobot.analysis.workspace.compute_workspace` (same chunk ranges, same
unit of work ``_evaluate_range``, so the same numbers), but writes every chunk to
a run directory as soon as it is finished
(:class:`~cablerobot.analysis.chunk_store.ChunkStore`: ``manifest.json``,
``chunks/chunk-NNNNNN.npz``, the append-only ``chunks.jsonl``) instead of
keeping grid-sized arrays in memory:

- **bounded memory**: at most a few chunks are in flight (local threads or Dask
  futures, :data:`~cablerobot.analysis.workspace.CHUNKS_IN_FLIGHT_PER_WORKER`
  per worker); each is written on arrival. At the end the chunk files are
  streamed into one ``.npy`` file per result array (``arrays/NAME.npy``,
  grid-shaped, created with :func:`numpy.lib.format.open_memmap` and filled with
  plain positioned writes, so the written pages count against the page cache,
  not the process), and the returned
  :class:`~cablerobot.analysis.workspace.WorkspaceResult` holds read-only
  memory maps of them: summaries and figures work unchanged while the process
  memory stays bounded by a few chunks plus a fixed overhead;
- **resume**: ``resume=True`` on the same directory computes only the chunks not
  recorded, or recorded but failing their checksum (run key and verification in
  :mod:`~cablerobot.analysis.chunk_store`); a different robot, grid, etas,
  options or chunk size is refused with the parts named. Ctrl-C raises
  :class:`WorkspaceInterrupted` (a ``KeyboardInterrupt``) saying how to resume;
- **Dask**: with ``client`` (a ``distributed.Client`` or a scheduler address)
  the chunks are submitted as futures (``pure=False``, ``retries``), a bounded
  number at a time, and written on the client side as they complete. A lost
  worker's tasks are recomputed by Dask on the remaining workers; robot and grid
  are scattered to every worker (``broadcast=True``).

``result.info`` holds ``chunks``, ``chunk``, ``chunks_computed`` (this call),
``chunks_reused`` (verified from an earlier call), ``chunks_recomputed``
(recorded but failing verification), ``poses_computed``, ``seconds_compute``
(wall time of the evaluation), ``seconds_assemble``, ``poses_per_second`` (this
call's computed poses over ``seconds_compute``), ``seconds_per_pose`` (summed
task time of all chunks, run and resumed, per pose: one worker's time per pose; None
where unknown),
``scheduler``, ``workers``, ``run_dir`` and ``run_key``, besides the keys of
:func:`~cablerobot.analysis.workspace.compute_workspace`. Result arrays of the
evaluation that :class:`~cablerobot.analysis.workspace.WorkspaceResult` has no
field for are listed in ``info["extra_arrays"]`` (name -> ``.npy`` path).

The run folder trusts nothing it did not create (:mod:`~cablerobot.analysis.chunk_store`): no
symbolic link in it is followed (the folder, its files, ``chunks/``, ``arrays/`` and every file in
them; refused with one line, with ``resume`` and ``force`` alike), every log record must name the
file of its own chunk, and a full disk is one :class:`OSError` naming the file and saying that
``resume=True`` continues once space is freed. The modules import one way: the store
(``chunk_store``) at the bottom, the engine (``workspace``) above it, this module on top
(:func:`~cablerobot.analysis.workspace.compute_workspace` reaches :func:`run_workspace` through
the runner this module registers, not an import).

Once the arrays are assembled, ``result.json`` (written atomically, last) records
what rebuilds the result without the robot file (grid axes and orientations,
etas, limits, payload, kind, wrench-set vertices, interference clearance,
``keep_forces``/``verify``, the robot's name, the array layout and ``info``):
:func:`open_workspace_run` reopens a finished run from it.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from cablerobot.analysis.chunk_store import (
    CHUNK_FORMAT,
    DISK_FULL_ERRNOS,
    ChunkStore,
    canonical_json,
    compact,
    create_npy,
    disk_full_error,
    open_npy,
    read_file,
    refuse_link,
)
from cablerobot.analysis.workspace import (
    CHUNKS_IN_FLIGHT_PER_WORKER,
    DEFAULT_CHUNK,
    DEFAULT_CONNECT_TIMEOUT,
    DEFAULT_RETRIES,
    WorkspaceResult,
    _check_chunk,
    _default_workers,
    _effective_etas,
    _etas,
    _evaluate_range,
    _limits,
    _payload,
    _register_streamed_runner,
    connect_scheduler,
)
from cablerobot.analysis.workspace_dtypes import RESULT_DTYPE
from cablerobot.analysis.workspace_grid import WorkspaceGrid
from cablerobot.model.robot import Robot

__all__ = ["DEFAULT_RETRIES", "RUN_SUBDIR", "WorkspaceInterrupted", "open_workspace_run", "pose_axis",
           "run_workspace"]

ProgressFn = Callable[[int], None]


class WorkspaceInterrupted(KeyboardInterrupt):
    """A workspace run stopped early (Ctrl-C or the ``stop_after`` hook); the folder is resumable.

    Attributes
    ----------
    run_dir : Path
    done, total : int
        Chunks saved and chunks of the run.
    """

    def __init__(self, run_dir: Path, done: int, total: int) -> None:
        self.run_dir, self.done, self.total = Path(run_dir), int(done), int(total)
        super().__init__(
            f"workspace run interrupted: {done} of {total} chunks are saved in {run_dir}; run the same "
            f"command again with --resume (Python: run_workspace(..., resume=True)) to compute only the "
            f"{total - done} missing")


def pose_axis(name: str, ndim: int) -> int:
    """Index of the pose axis of an array of :func:`~cablerobot.analysis.workspace.evaluate_poses`:
    the last axis, the last but one for ``forces`` (``(E, N, m)``)."""
    return ndim - 2 if name == "forces" else ndim - 1


def _timed_range(robot: Robot, grid: WorkspaceGrid, start: int, stop: int, etas: np.ndarray,
                 kwargs: dict[str, Any]) -> tuple[dict[str, np.ndarray], float]:
    """One task: the compacted arrays of poses ``start .. stop - 1`` and the seconds it took."""
    t0 = time.perf_counter()
    out = _evaluate_range(robot, grid, start, stop, etas, **kwargs)
    return compact(out), time.perf_counter() - t0


def _key_parts(robot: Robot, grid: WorkspaceGrid, etas: np.ndarray, kwargs: dict[str, Any],
               chunk: int) -> tuple[dict[str, Any], dict[str, Any]]:
    from cablerobot import __version__
    from cablerobot.model.schema import robot_to_dict

    parts = {
        "layout": {"format": CHUNK_FORMAT, "package": __version__,
                   "result_dtype": np.dtype(RESULT_DTYPE).name},
        "robot": robot_to_dict(robot),
        "grid": {"axes": [a.tolist() for a in grid.axes], "orientations": grid.orientations.tolist()},
        "etas": etas.tolist(),
        "options": kwargs,
        "chunk": chunk,
    }
    opts = canonical_json(kwargs)
    describe = {
        "layout": f"cablerobot {__version__}, format {CHUNK_FORMAT}",
        "robot": f"{robot.name!r}, m={robot.m}",
        "grid": f"shape {tuple(grid.shape)}",
        "etas": str([float(e) for e in etas]),
        "options": opts if len(opts) <= 120 else opts[:117] + "...",
        "chunk": str(chunk),
    }
    return parts, describe


def run_workspace(
    robot: Robot,
    grid: WorkspaceGrid,
    etas: Any,
    out_dir: str | Path,
    *,
    resume: bool = False,
    force: bool = False,
    chunk: int = DEFAULT_CHUNK,
    client: Any = None,
    num_workers: int | None = None,
    progress: ProgressFn | None = None,
    progress_poses: bool = False,
    stop_after: int | None = None,
    retries: int = DEFAULT_RETRIES,
    fsync: bool = True,
    connect_timeout: float = DEFAULT_CONNECT_TIMEOUT,
    **evaluate_kwargs: Any,
) -> WorkspaceResult:
    """Evaluate the workspace chunk by chunk into ``out_dir``; resumable, bounded memory.

    Parameters
    ----------
    robot : Robot
    grid : WorkspaceGrid
    etas : float or sequence of float
        Preload parameters in ``[0, 1]`` (one only for a robot without redundancy, with a warning).
    out_dir : path
        Run directory (created; see :mod:`~cablerobot.analysis.chunk_store`).
    resume : bool
        Continue the run in ``out_dir``: verified chunks are reused, the others computed.
    force : bool
        Without ``resume``: start over in a folder that holds a run (its files are deleted).
    chunk : int
        Poses per chunk (part of the run key).
    client : distributed.Client or str, optional
        Dask client or scheduler address (then connected and closed here). Default:
        local threads.
    num_workers : int, optional
        Local threads (default: the number of cores).
    progress : callable, optional
        Called with a number of chunks finished: once with the reused chunks on resume,
        then with 1 per chunk written.
    progress_poses : bool
        Call ``progress`` with numbers of poses instead: first exactly once with the
        poses of the reused chunks (0 on a fresh run), then with each written chunk's poses.
    stop_after : int, optional
        Test hook: raise :class:`WorkspaceInterrupted` once this many chunks have been
        written by this call (as Ctrl-C would).
    retries : int
        Dask retries of a failing task.
    fsync : bool
        fsync chunk files and log lines (crash safety against power loss).
    connect_timeout : float, s
        How long to wait for a scheduler given by address.
    **evaluate_kwargs
        Options of :func:`~cablerobot.analysis.workspace.evaluate_poses`
        (``payload_mass``, ``payload_cog``, ``f_min``, ``f_max``, ``verify``,
        ``keep_forces``, ...); every array it returns is stored.

    Returns
    -------
    WorkspaceResult
        Over read-only memory maps of ``out_dir/arrays/*.npy``; ``info`` as in the module docstring.

    Raises
    ------
    WorkspaceInterrupted
        On Ctrl-C or ``stop_after`` (the folder stays resumable).
    ScenarioError
        A folder holding a run without ``resume``/``force``; a run key that differs on resume;
        a symbolic link in the run folder
        (:class:`~cablerobot.analysis.chunk_store.SymlinkRefusedError`, nothing written).
    OSError
        A full disk: one line naming the file, the chunks saved and that ``resume`` continues
        once space is freed (:func:`~cablerobot.analysis.chunk_store.disk_full_error`).
    ValueError
        Bad etas, limits, payload or chunk.
    SchedulerError
        If ``client`` is an address that cannot be reached.
    """
    chunk = _check_chunk(chunk)
    requested = _etas(etas)
    etas = _effective_etas(robot, requested, warn=True)
    kwargs = dict(evaluate_kwargs)
    pm, pc = _payload(kwargs.pop("payload_mass", 0.0), kwargs.pop("payload_cog", None))
    lo, hi = _limits(robot, kwargs.pop("f_min", None), kwargs.pop("f_max", None))
    kwargs = {"payload_mass": pm, "payload_cog": pc, "f_min": lo, "f_max": hi,
              "verify": bool(kwargs.pop("verify", False)),
              "keep_forces": bool(kwargs.pop("keep_forces", True)), **kwargs}
    total = grid.size
    ranges = [(s, min(s + chunk, total)) for s in range(0, total, chunk)]
    parts, describe = _key_parts(robot, grid, etas, kwargs, chunk)
    store = ChunkStore.open(out_dir, parts, ranges, describe=describe, resume=resume, force=force,
                            fsync=fsync)
    try:
        reused = len(store.records)
        todo = store.missing()
        info: dict[str, Any] = {
            "chunks": len(ranges), "chunk": chunk, "eta_has_effect": bool(robot.redundancy > 0),
            "etas_requested": requested.tolist(), "result_dtype": np.dtype(RESULT_DTYPE).name,
            "chunks_reused": reused, "chunks_recomputed": len(store.recomputed),
            "chunks_computed": 0, "run_dir": str(store.root), "run_key": store.run_key,
        }
        step: Callable[[int], None] | None = None  # called with the index of each chunk written
        if progress is not None:
            step = ((lambda i: progress(ranges[i][1] - ranges[i][0])) if progress_poses
                    else (lambda i: progress(1)))
        if progress is not None and progress_poses:
            progress(sum(b - a for a, b in (ranges[i] for i in store.records)))
        elif progress is not None and reused:
            progress(reused)
        t0 = time.perf_counter()
        try:
            if client is None:
                w = _default_workers(num_workers)
                info["scheduler"], info["workers"] = "threads", w
                _run_threads(store, robot, grid, etas, kwargs, todo, w, step, stop_after, info)
            else:
                from cablerobot.analysis.cluster import client_address, close_client, dask_errors

                own = isinstance(client, str)
                cl = connect_scheduler(client, connect_timeout) if own else client
                try:
                    info["scheduler"] = str(cl.scheduler.address) if getattr(cl, "scheduler", None) \
                        else "distributed"
                    # a lost scheduler or a failed task: one line with the saved chunks and --resume
                    with dask_errors(client if own else client_address(cl), run_dir=store.root):
                        _run_dask(store, cl, robot, grid, etas, kwargs, todo, step, stop_after, retries, info)
                        info["workers"] = len(cl.scheduler_info().get("workers", {}))
                finally:
                    if own:
                        close_client(cl)
            info["seconds_compute"] = time.perf_counter() - t0
            t1 = time.perf_counter()
            arrays = _assemble(store, grid)
            info["seconds_assemble"] = time.perf_counter() - t1
        except KeyboardInterrupt as exc:
            if isinstance(exc, WorkspaceInterrupted):
                raise
            raise WorkspaceInterrupted(store.root, len(store.records), len(ranges)) from exc
        except OSError as exc:
            if exc.errno not in DISK_FULL_ERRNOS:
                raise
            raise disk_full_error(exc, len(store.records), len(ranges), store.root) from None
        poses_done = sum(b - a for a, b in (ranges[i] for i in todo))
        info["poses_computed"] = poses_done
        info["poses_per_second"] = poses_done / info["seconds_compute"] if poses_done else None
        task_s = [r.seconds for r in store.records.values()]
        info["seconds_per_pose"] = (float(np.sum(task_s)) / total
                                    if all(math.isfinite(s) for s in task_s) else None)
        kind, _, clearance = _kind_of(kwargs)
        info["kind"], info["interference_clearance"] = kind, clearance
        try:
            store.write_result(_describe_result(robot, grid, requested, etas, pm, pc, lo, hi, kwargs,
                                                arrays, info, store.run_key))
        except OSError as exc:
            raise disk_full_error(exc, len(store.records), len(ranges), store.root) from None
    finally:
        store.close()
    return _result(grid, etas, pm, pc, lo, hi, arrays, kwargs, info)


#: version of ``result.json`` (what :func:`open_workspace_run` reads)
RESULT_FORMAT = 1


def _kind_of(kwargs: dict[str, Any]) -> tuple[str, np.ndarray | None, float | None]:
    """Kind, wrench-set vertices ``(k, n)`` and interference clearance of the evaluation options."""
    ws = kwargs.get("wrench_set")
    vertices = None if ws is None else np.asarray(getattr(ws, "vertices", ws), dtype=float)
    clearance = kwargs.get("interference")
    clearance = None if clearance is None or clearance is False else (
        0.0 if clearance is True else float(clearance))
    return str(kwargs.get("kind", "feasible")), vertices, clearance


def _describe_result(robot: Robot, grid: WorkspaceGrid, requested: np.ndarray, etas: np.ndarray, pm: float,
                     pc: np.ndarray, lo: np.ndarray, hi: np.ndarray, kwargs: dict[str, Any],
                     arrays: dict[str, np.ndarray], info: dict[str, Any], run_key: str) -> dict[str, Any]:
    """The content of ``result.json``: everything :func:`open_workspace_run` needs besides the arrays."""
    kind, vertices, clearance = _kind_of(kwargs)
    return {
        "format": RESULT_FORMAT, "run_key": run_key,
        "robot": {"name": robot.name, "m": int(robot.m), "n": int(robot.n),
                  "motion_pattern": str(robot.motion_pattern)},
        "grid": {"axis_names": list(grid.axis_names), "axes": [a.tolist() for a in grid.axes],
                 "orientations": grid.orientations.tolist(), "shape": list(grid.shape)},
        "etas": etas.tolist(), "etas_requested": requested.tolist(),
        "payload_mass": float(pm), "payload_cog": pc.tolist(), "f_min": lo.tolist(), "f_max": hi.tolist(),
        "kind": kind, "wrench_set": None if vertices is None else vertices.tolist(),
        "interference_clearance": clearance,
        "keep_forces": bool(kwargs.get("keep_forces", True)), "verify": bool(kwargs.get("verify", False)),
        "arrays": {name: {"shape": list(a.shape), "dtype": a.dtype.str} for name, a in arrays.items()},
        "info": info,
    }


def _run_folder(path: str | Path) -> Path:
    """``path`` if it holds a manifest, else ``path/run`` if that does (an output folder of the CLI)."""
    from cablerobot.analysis.chunk_store import MANIFEST
    from cablerobot.errors import ScenarioError

    p = Path(path)
    for root in (p, p / RUN_SUBDIR):
        if os.path.lexists(root / MANIFEST):  # a link is found here and refused by read_run
            return root
    if not p.exists():
        raise ScenarioError(f"{p}: no such folder (expected a workspace run folder or an output folder of "
                            f"cablerobot workspace)")
    raise ScenarioError(f"{p}: not a workspace run folder (no {MANIFEST} in it or in {p / RUN_SUBDIR})")


#: the run folder inside an output folder of ``cablerobot workspace --out DIR`` (``DIR/run``)
RUN_SUBDIR = "run"


def open_workspace_run(path: str | Path) -> WorkspaceResult:
    """Reopen a finished streamed workspace run as a :class:`~cablerobot.analysis.workspace.WorkspaceResult`.

    No robot file is needed: the grid, etas, limits, payload, kind, wrench set and
    interference clearance are read from the run's ``result.json``, the arrays are
    read-only memory maps of ``arrays/*.npy`` (nothing grid-sized is read into memory).
    The result equals the one :func:`run_workspace` (or
    :func:`~cablerobot.analysis.workspace.compute_workspace` with ``out_dir``) returned.

    Parameters
    ----------
    path : path
        The run folder (holding ``manifest.json``) or an output folder of
        ``cablerobot workspace --out DIR`` (then ``DIR/run``).

    Returns
    -------
    WorkspaceResult
        ``info`` as the run returned it, with ``run_dir`` (and ``extra_arrays``) pointing
        at the folder opened.

    Raises
    ------
    ScenarioError
        Not a run folder; an incomplete run (says how many chunks are missing and to
        resume); a run without ``result.json`` (written by an older version or
        interrupted while assembling: resuming it reuses every chunk); missing or
        mismatching arrays.
    """
    from cablerobot.analysis.chunk_store import RESULT, read_run
    from cablerobot.errors import ScenarioError

    root = _run_folder(path)
    manifest, records = read_run(root)
    total = len(manifest["chunks"])
    missing = total - len(records)
    resume = ("run the same cablerobot workspace command with --resume "
              "(Python: run_workspace(..., resume=True))")
    if missing:
        raise ScenarioError(f"{root}: incomplete workspace run: {missing} of {total} chunks missing; "
                            f"to finish it, {resume}")
    rpath = root / RESULT
    if refuse_link(rpath, "file") is None:
        raise ScenarioError(f"{root}: no {RESULT} (written by an older version of cablerobot, or interrupted "
                            f"while assembling the arrays); rerun: {resume}, which reuses every chunk "
                            f"(--force instead if another cablerobot version wrote them)")
    import json

    try:
        d = json.loads(read_file(rpath).decode("utf-8"))
        if not isinstance(d, dict):
            raise ValueError(f"a JSON {type(d).__name__}, expected an object")
        if d.get("format") != RESULT_FORMAT:
            raise ValueError(f"format {d.get('format')!r}, expected {RESULT_FORMAT}")
        if d.get("run_key") != manifest.get("run_key"):
            raise ValueError("its run key differs from the manifest's (a stale file)")
        g = d["grid"]
        axes = tuple(np.asarray(a, dtype=float) for a in g["axes"])
        ori = np.asarray(g["orientations"], dtype=float).reshape(int(g["shape"][0]), -1)
        layout = d["arrays"]
        info = dict(d["info"])
    except ScenarioError:
        raise
    except (OSError, ValueError, KeyError, TypeError, IndexError, AttributeError, RecursionError) as exc:
        why = "nested too deeply" if isinstance(exc, RecursionError) else str(exc)
        raise ScenarioError(f"{rpath}: corrupt or unreadable ({why}); {resume} to write it again") from None
    for a in (*axes, ori):
        a.setflags(write=False)
    grid = WorkspaceGrid(axes, ori)
    arrays: dict[str, np.ndarray] = {}
    refuse_link(root / "arrays", "dir")
    for name, spec in layout.items():
        f = root / "arrays" / f"{name}.npy"
        try:
            arr = open_npy(f)
        except ScenarioError:
            raise
        except (OSError, ValueError) as exc:
            raise ScenarioError(f"{f}: cannot read it ({exc}); the arrays are not assembled: "
                                f"{resume}") from None
        if list(arr.shape) != list(spec["shape"]) or arr.dtype.str != spec["dtype"]:
            raise ScenarioError(f"{f}: shape {arr.shape} {arr.dtype}, expected {tuple(spec['shape'])} "
                                f"{np.dtype(spec['dtype'])} ({RESULT}); {resume}")
        arrays[name] = arr
    info["run_dir"] = str(root)
    info.pop("extra_arrays", None)
    options: dict[str, Any] = {"kind": d["kind"]}
    if d.get("wrench_set") is not None:
        options["wrench_set"] = np.asarray(d["wrench_set"], dtype=float)
    if d.get("interference_clearance") is not None:
        options["interference"] = float(d["interference_clearance"])
    return _result(grid, np.asarray(d["etas"], dtype=float), float(d["payload_mass"]),
                   np.asarray(d["payload_cog"], dtype=float), np.asarray(d["f_min"], dtype=float),
                   np.asarray(d["f_max"], dtype=float), arrays, options, info)


def _written(store: ChunkStore, index: int, part: dict[str, np.ndarray], seconds: float,
             step: ProgressFn | None, stop_after: int | None, info: dict[str, Any]) -> None:
    store.write(index, part, seconds)
    info["chunks_computed"] += 1
    if step is not None:
        step(index)
    if stop_after is not None and info["chunks_computed"] >= stop_after:
        raise WorkspaceInterrupted(store.root, len(store.records), len(store.ranges))


def _run_threads(store, robot, grid, etas, kwargs, todo, workers, progress, stop_after, info) -> None:
    from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

    limit = max(2, CHUNKS_IN_FLIGHT_PER_WORKER * workers)
    queue = iter(todo)
    pending: dict[Any, int] = {}
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="cablerobot-workspace") as pool:
        def fill() -> None:
            while len(pending) < limit:
                i = next(queue, None)
                if i is None:
                    return
                a, b = store.ranges[i]
                pending[pool.submit(_timed_range, robot, grid, a, b, etas, kwargs)] = i

        try:
            fill()
            while pending:
                done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
                for fut in sorted(done, key=pending.__getitem__):
                    i = pending.pop(fut)
                    part, seconds = fut.result()
                    _written(store, i, part, seconds, progress, stop_after, info)
                fill()
        except BaseException:
            for fut in pending:
                fut.cancel()
            raise


def _run_dask(store, client, robot, grid, etas, kwargs, todo, progress, stop_after, retries, info) -> None:
    import uuid

    import distributed

    if not todo:
        return
    _check_worker_versions(client)
    [robot_f] = client.scatter([robot], broadcast=True, hash=False)
    [grid_f] = client.scatter([grid], broadcast=True, hash=False)
    nthreads = sum(client.nthreads().values()) if hasattr(client, "nthreads") else 1
    limit = max(2, CHUNKS_IN_FLIGHT_PER_WORKER * max(1, nthreads))
    queue = iter(todo)
    tag = uuid.uuid4().hex[:8]
    where: dict[Any, int] = {}

    def submit() -> Any:
        i = next(queue, None)
        if i is None:
            return None
        a, b = store.ranges[i]
        fut = client.submit(_timed_range, robot_f, grid_f, a, b, etas, kwargs, pure=False,
                            retries=int(retries), key=f"workspace-chunk-{i}-{tag}")
        where[fut.key] = i
        return fut

    live = [f for f in (submit() for _ in range(limit)) if f is not None]
    try:
        ac = distributed.as_completed(list(live), loop=client.loop)
        for fut in ac:
            i = where.pop(fut.key)
            part, seconds = fut.result()
            live.remove(fut)
            fut.release()
            nxt = submit()
            if nxt is not None:
                live.append(nxt)
                ac.add(nxt)
            _written(store, i, part, seconds, progress, stop_after, info)
    finally:
        if live:
            client.cancel(live)
        for f in (robot_f, grid_f):
            f.release()


def _package_version() -> str:
    from cablerobot import __version__

    return __version__


def _check_worker_versions(client: Any) -> None:
    """One warning if a worker runs another cablerobot version (its chunks could differ)."""
    import warnings

    here = _package_version()
    try:
        versions = client.run(_package_version)
    except Exception as exc:  # e.g. cablerobot not importable on a worker
        from cablerobot.errors import ScenarioError

        raise ScenarioError(f"a Dask worker cannot run cablerobot ({type(exc).__name__}: {exc}); install "
                            f"cablerobot {here} on every worker") from exc
    other = sorted({v for v in versions.values() if v != here})
    if other:
        warnings.warn(f"Dask workers run cablerobot {', '.join(other)}, this process {here}: install the "
                      f"same version everywhere", UserWarning, stacklevel=4)


def _assemble(store: ChunkStore, grid: WorkspaceGrid) -> dict[str, np.ndarray]:
    """Stream the chunk files into grid-shaped ``.npy`` files; read-only memory maps of them."""
    import uuid

    from cablerobot.atomic import TMP_SUFFIX, fsync_dir

    G, N = tuple(grid.shape), grid.size
    out_dir = store.make_array_dir()
    first = store.load(0)
    layout: dict[str, tuple[tuple[int, ...], tuple[int, ...], np.dtype]] = {}
    files: dict[str, Any] = {}
    offsets: dict[str, int] = {}
    tmp: dict[str, Path] = {}
    try:
        for name, a in first.items():
            ax = pose_axis(name, a.ndim)
            lead, trail = tuple(a.shape[:ax]), tuple(a.shape[ax + 1:])
            layout[name] = (lead, trail, a.dtype)
            # a new file (O_EXCL, O_NOFOLLOW) under a temporary name, renamed into place when complete
            tmp[name] = out_dir / f".{name}.{uuid.uuid4().hex[:10]}{TMP_SUFFIX}.npy"
            files[name], offsets[name] = create_npy(tmp[name], a.dtype, lead + G + trail)  # closed below
        for i, (a0, b0) in enumerate(store.ranges):
            part = first if i == 0 else store.load(i)
            if set(part) != set(layout):
                raise _layout_error(store, i, f"arrays {sorted(part)}, expected {sorted(layout)}")
            n = b0 - a0
            for name, arr in part.items():
                lead, trail, dt = layout[name]
                if arr.shape != (*lead, n, *trail) or arr.dtype != dt:
                    raise _layout_error(store, i, f"{name} of shape {arr.shape} {arr.dtype}, expected "
                                                  f"{(*lead, n, *trail)} {dt}")
                L, T = math.prod(lead), math.prod(trail)
                flat = np.ascontiguousarray(arr).reshape(L, n * T)
                fh, off, size = files[name], offsets[name], dt.itemsize
                try:
                    for j in range(L):
                        fh.seek(off + (j * N + a0) * T * size)
                        view = memoryview(flat[j]).cast("B")
                        while view:
                            view = view[fh.write(view):]
                except OSError as exc:  # e.g. no space left: name the array file
                    raise OSError(exc.errno, exc.strerror or str(exc), str(out_dir / f"{name}.npy")) from None
        for name, fh in files.items():
            if store.fsync:
                os.fsync(fh.fileno())
            fh.close()
            os.replace(tmp[name], out_dir / f"{name}.npy")  # replaces a name, never writes through a link
        files = {}
        if store.fsync:
            fsync_dir(out_dir)
    finally:
        for fh in files.values():
            fh.close()
        for p in tmp.values():
            p.unlink(missing_ok=True)
    return {name: open_npy(out_dir / f"{name}.npy") for name in layout}


def _layout_error(store: ChunkStore, index: int, what: str) -> Exception:
    from cablerobot.errors import ScenarioError

    return ScenarioError(f"{store.chunk_path(index)}: {what}; start over with --force")


def _result(grid, etas, pm, pc, lo, hi, arrays, kwargs, info) -> WorkspaceResult:
    fields = dataclasses.fields(WorkspaceResult)
    names = {f.name for f in fields}
    kw: dict[str, Any] = {"grid": grid, "etas": etas, "payload_mass": pm, "payload_cog": pc,
                          "f_min": lo, "f_max": hi, "info": info}
    extra = {}
    for name, arr in arrays.items():
        if name in names and name not in kw:
            kw[name] = arr
        else:
            extra[name] = str(Path(info["run_dir"]) / "arrays" / f"{name}.npy")
    for f in fields:
        if f.name in kw:
            continue
        value = kwargs.get(f.name)
        if isinstance(value, str):  # e.g. the workspace kind
            kw[f.name] = value
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            kw[f.name] = None  # e.g. forces without keep_forces
    if extra:
        info["extra_arrays"] = extra
    _, vertices, _ = _kind_of(kwargs)
    if vertices is not None:
        kw["wrench_set"] = vertices.copy()
    return WorkspaceResult(**kw)


_register_streamed_runner(run_workspace)  # compute_workspace(out_dir=...) runs it (see workspace.py)
