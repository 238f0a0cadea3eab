"""``cablerobot workspace``: wrench-feasible workspace per eta, on Dask.

Evaluates the exact preload solution for gravity (platform plus payload) on a
grid of positions times orientations, for each eta: feasibility, margin,
stiffness in the worst direction and holding power. Writes ``workspace.npz``
(and ``workspace.parquet`` with pyarrow), ``summary.json`` and per eta a slice
figure (the total orientation workspace: positions feasible at every
orientation) and, with several orientations, a figure per orientation into
``--out``, and prints a table (one row per orientation plus the total). Runs on
Dask's local threaded scheduler unless ``--scheduler ADDRESS`` (or
``--scheduler-file FILE``; TLS with ``--tls-ca-file``/``--tls-cert``/``--tls-key``)
names a running Dask scheduler; ``--timeout`` bounds the whole handshake and every
failure of the cluster is one line naming the address, with the command that
resumes once chunks are saved (:mod:`cablerobot.analysis.cluster`, docs/cluster.md).

Workspace kinds (``--kind``): ``feasible`` (default, gravity only),
``wrench-set`` (every applied external wrench of ``--wrench-box`` half-widths or
of the vertices in ``--wrench-set FILE.csv``, one vertex of ``n`` values per
row, with the capacity margin per pose) and ``closure`` (wrench closure, force
limits play no part). ``--interference`` (with ``--clearance M``) ANDs "interference-free"
(cable-cable, cable-platform, cable-obstacle with the robot's obstacles) into
any kind; the table names the positions lost to it. The options are checked
before any computation.

The default grid comes from the frame's bounding box
(:func:`cablerobot.analysis.workspace_grid.default_bounds`).

Every run is streamed and resumable: the chunks are written as they finish into
the run folder ``--out DIR/run/`` (:func:`~cablerobot.analysis.workspace_run.run_workspace`,
docs/cluster.md), so memory is bounded by the chunks in flight, not by the grid.
After Ctrl-C (exit 130, one line naming the saved chunks and the command to
resume) ``--resume`` computes only the missing or corrupt chunks and writes the
same files as an uninterrupted run; a non-empty DIR without ``--resume`` needs
``--force`` (start afresh). ``workspace.npz`` and ``workspace.parquet`` duplicate
``run/arrays/*.npy``: they are written for grids up to :data:`EXPORT_MAX_POSES`
poses, above that only with ``--export``. Grids of :data:`ESTIMATE_MIN_POSES`
poses or more get an estimate of time, memory and disk first (a timed probe
chunk); a run whose estimated peak memory exceeds ``--max-memory`` (default
:data:`~cablerobot.analysis.workspace.DEFAULT_MAX_MEMORY`, 2 GB), or that needs
more disk than is free, is refused unless ``--force-large`` is given.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from cablerobot.cli._common import add_out_arguments, add_robot_argument

__all__ = ["ESTIMATE_MIN_POSES", "EXPORT_MAX_POSES", "RUN_SUBDIR", "register", "run"]

#: grids with at least this many poses get the up-front estimate (a timed probe chunk)
ESTIMATE_MIN_POSES = 200_000
#: grids up to this many poses also get workspace.npz / workspace.parquet unless --export says otherwise
EXPORT_MAX_POSES = 1_000_000
#: the run folder (chunk files, manifest, ``arrays/*.npy``) inside ``--out``
RUN_SUBDIR = "run"  # = analysis.workspace_run.RUN_SUBDIR (not imported: keeps the CLI start-up light; tested)
#: test hook: seconds to sleep after each chunk written (makes an interrupt test deterministic)
CHUNK_DELAY_ENV = "CABLEROBOT_TEST_CHUNK_DELAY"
#: exit code after Ctrl-C (as ``cablerobot.cli.main``)
EXIT_INTERRUPTED = 130
_EXPORTS = ("npz", "parquet")

_PARSER: argparse.ArgumentParser | None = None  # the subcommand's parser (to print a resume command)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``workspace`` subcommand."""
    global _PARSER
    p = subparsers.add_parser(
        "workspace",
        help="wrench-feasible workspace per eta with margin, stiffness and energy (Dask)",
        description="Feasibility of the exact preload solution on a grid of positions (x a set of "
                    "orientations) per eta, with capacity margin, stiffness and holding power per point, "
                    "per orientation and for the total orientation workspace (positions feasible at "
                    "every orientation). The default grid comes from the frame's bounding box. Every "
                    "run streams its chunks into DIR/run/ and can be continued after Ctrl-C with "
                    "--resume. Large grids get an estimate of time, memory and disk first and are "
                    "refused above --max-memory or the free disk unless --force-large. Runs locally "
                    "on threads, or on a Dask cluster with --scheduler.",
    )
    add_robot_argument(p)
    p.add_argument("--grid", type=float, nargs="+", metavar="V", default=None,
                   help="XMIN XMAX NX YMIN YMAX NY ZMIN ZMAX NZ in m (robots moving in the x-y plane: "
                        "the x and y triples only); default: the frame's bounding box, cell-centred, "
                        "about 20 points per axis (40 in the plane)")
    p.add_argument("--eta", type=float, nargs="+", default=[0.0, 0.5, 1.0],
                   help="preload parameters in [0, 1] (default 0 0.5 1)")
    p.add_argument("--orientations", nargs="+", metavar="A,B,C", default=None,
                   help="orientations as comma-separated angles in rad (spatial alpha,beta,gamma; "
                        "planar phi); default: no rotation")
    p.add_argument("--degrees", action="store_true", help="--orientations in degrees")
    p.add_argument("--payload", type=float, default=0.0, metavar="KG", help="payload mass, kg (default 0)")
    p.add_argument("--payload-cog", type=float, nargs=3, metavar=("X", "Y", "Z"), default=None,
                   help="payload centre of gravity in platform coordinates, m (default the origin)")
    p.add_argument("--limits", type=float, nargs=2, metavar=("F_MIN", "F_MAX"), default=None,
                   help="cable force limits in N (default: the robot's)")
    _add_cluster_arguments(p)
    p.add_argument("--workers", type=int, default=None, help="local threads (default: one per core)")
    p.add_argument("--chunk", type=int, default=None,
                   help="poses per chunk: one task and one file of the run folder (default 4096)")
    p.add_argument("--kind", choices=("feasible", "wrench-set", "closure"), default="feasible",
                   help="workspace kind: wrench-feasible for gravity (default), for a set of applied "
                        "wrenches (--wrench-box or --wrench-set, with the capacity margin), or wrench "
                        "closure")
    p.add_argument("--wrench-box", type=float, nargs="+", metavar="H", default=None,
                   help="--kind wrench-set: half-widths of a box of applied wrenches centred at 0, one per "
                        "component of the robot's wrench (n values: FX FY FZ MX MY MZ in N and N m for a "
                        "spatial robot; FX FY MZ planar; FX FY FZ point mass)")
    p.add_argument("--wrench-set", metavar="FILE.csv", default=None,
                   help="--kind wrench-set: CSV file of applied wrench vertices, one vertex of n values "
                        "per row (N, N m; '#' comments and one header line allowed)")
    p.add_argument("--interference", action="store_true",
                   help="also require no cable interference (cable-cable, cable-platform, the robot file's "
                        "obstacles)")
    p.add_argument("--clearance", type=float, default=None, metavar="M",
                   help="with --interference: smallest allowed distance between two cables and between a "
                        "cable and an obstacle, m (default 0: touching or crossing)")
    p.add_argument("--section", type=float, nargs="+", metavar="V", default=None,
                   help="point the cross-sections pass through, m (x y z; planar x y; default: the centre "
                        "of the feasible region)")
    p.add_argument("--no-mesh", action="store_true",
                   help="write no hull mesh (workspace.stl/.ply) and no volumes from it")
    p.add_argument("--verify", action="store_true",
                   help="check every point against the LP oracle (slow: about a millisecond per pose)")
    p.add_argument("--no-figures", action="store_true", help="write no figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-forces", action="store_true",
                   help="do not keep the cable forces per pose (saves m float32 values per pose and eta)")
    p.add_argument("--max-memory", type=float, default=None, metavar="GB",
                   help="memory budget in GB (default 2) for the chunks in flight, the summary's masks "
                        "and writing the files: a larger run is refused unless --force-large")
    p.add_argument("--force-large", action="store_true",
                   help="run even if the estimated peak memory exceeds --max-memory or the run needs "
                        "more disk than is free")
    p.add_argument("--export", default="auto", metavar="LIST",
                   help="grid files besides run/arrays/*.npy: npz, parquet, npz,parquet or none; default "
                        f"auto: both for grids up to {EXPORT_MAX_POSES:,} poses, none above")
    add_out_arguments(p, "workspace")
    p.add_argument("--resume", action="store_true",
                   help="continue the interrupted run in --out (computes only the missing or corrupt "
                        "chunks; the same robot, grid and options are required)")
    p.set_defaults(func=run)
    _PARSER = p


def _add_cluster_arguments(p: argparse.ArgumentParser) -> None:
    """``--scheduler``/``--scheduler-file``, ``--timeout`` and the TLS files (docs/cluster.md)."""
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="address of a running Dask scheduler, e.g. tcp://127.0.0.1:8786 or "
                            "tls://HOST:8786 (default: local threads)")
    where.add_argument("--scheduler-file", metavar="FILE", default=None,
                       help="Dask scheduler file (JSON with the address, written by dask scheduler "
                            "--scheduler-file FILE) instead of --scheduler")
    p.add_argument("--timeout", type=float, default=10.0, metavar="S",
                   help="seconds for the whole handshake with the scheduler: connect, Dask's handshake and "
                        "its first answer (default 10)")
    p.add_argument("--tls-ca-file", metavar="CA.pem", default=None,
                   help="tls:// scheduler: the cluster's CA certificate (PEM); default: Dask's "
                        "distributed.comm.tls configuration")
    p.add_argument("--tls-cert", metavar="CERT.pem", default=None,
                   help="tls:// scheduler: this client's certificate (PEM; Dask's TLS is mutual)")
    p.add_argument("--tls-key", metavar="KEY.pem", default=None,
                   help="tls:// scheduler: the key of --tls-cert (PEM; not needed if the certificate file "
                        "holds it)")


def _connect(args: argparse.Namespace) -> Any:
    """The ``distributed.Client`` of ``--scheduler``/``--scheduler-file``, or None for local threads.

    Raises
    ------
    SchedulerError
        One line naming the address (or the file): unreachable, silent or not a Dask scheduler
        within ``--timeout``, an unusable protocol, bad TLS options or files.
    """
    from cablerobot.analysis.cluster import connect_scheduler
    from cablerobot.errors import SchedulerError

    tls = {"tls_ca_file": args.tls_ca_file, "tls_cert": args.tls_cert, "tls_key": args.tls_key}
    if args.scheduler is None and args.scheduler_file is None:
        if any(v is not None for v in tls.values()):
            raise SchedulerError("--tls-ca-file/--tls-cert/--tls-key need --scheduler tls://... or "
                                 "--scheduler-file")
        return None
    return connect_scheduler(args.scheduler, timeout=args.timeout, scheduler_file=args.scheduler_file, **tls)


def _cluster_errors(client: Any) -> Any:
    """A context in which a failure of the cluster is one line naming its address (none without client)."""
    import contextlib

    if client is None:
        return contextlib.nullcontext()
    from cablerobot.analysis.cluster import client_address, dask_errors

    return dask_errors(client_address(client))


def _with_resume_command(exc: Any, args: argparse.Namespace) -> Any:
    """``exc`` (a SchedulerError of a failed run) with the command that resumes, if chunks are saved."""
    if exc.saved is None or exc.address is None:
        return exc
    from cablerobot.analysis.cluster import run_error

    return run_error(exc.address, exc.reason, exc.run_dir, resume_command(args))


def _bounds(values: list[float] | None, robot: Any) -> list[tuple[float, float, float]]:
    from cablerobot.analysis.workspace_grid import _position_size, default_bounds

    k = _position_size(robot)
    if values is None:
        return [(lo, hi, float(count)) for lo, hi, count in default_bounds(robot)]
    if len(values) != 3 * k:
        raise ValueError(f"--grid expects {3 * k} numbers (min max count per axis) for a "
                         f"{robot.motion_pattern} robot, got {len(values)}")
    return [(values[3 * j], values[3 * j + 1], values[3 * j + 2]) for j in range(k)]


def _orientations(texts: list[str] | None, robot: Any, degrees: bool) -> list[list[float]] | None:
    if texts is None:
        return None
    from cablerobot.analysis.workspace_grid import _rotation_size

    r = _rotation_size(robot)
    if r == 0:
        raise ValueError(f"robot {robot.name!r} ({robot.motion_pattern}) has no orientation; "
                         "drop --orientations")
    rows = []
    for t in texts:
        try:
            row = [float(v) for v in t.split(",")]
        except ValueError as exc:
            raise ValueError(f"--orientations: cannot read {t!r} as {r} comma-separated numbers") from exc
        if len(row) != r:
            raise ValueError(f"--orientations: {t!r} has {len(row)} angles, expected {r}")
        rows.append([math.radians(v) for v in row] if degrees else row)
    return rows


def _read_wrench_csv(path: str, n: int) -> Any:
    """The vertices of ``--wrench-set FILE.csv`` as a ``(k, n)`` array (ScenarioError naming the file)."""
    from pathlib import Path

    import numpy as np

    from cablerobot.errors import ScenarioError

    p = Path(path)
    if not p.is_file():
        raise ScenarioError(f"--wrench-set: no such file {path!r}")
    text = p.read_text(encoding="utf-8", errors="replace")
    lines = [ln.split("#", 1)[0].strip() for ln in text.splitlines()]
    rows = [(k + 1, ln) for k, ln in enumerate(lines) if ln]
    if not rows:
        raise ScenarioError(f"--wrench-set {path}: no vertices (expected rows of {n} numbers)")
    out = []
    for j, (lineno, ln) in enumerate(rows):
        cells = [c.strip() for c in ln.replace(";", ",").split(",")]
        try:
            vals = [float(c) for c in cells]
        except ValueError:
            if j == 0:
                continue  # a header line
            raise ScenarioError(
                f"--wrench-set {path}, line {lineno}: cannot read {ln!r} as {n} numbers") from None
        if len(vals) != n:
            raise ScenarioError(f"--wrench-set {path}, line {lineno}: {len(vals)} values, expected {n} "
                                f"(the robot's n)")
        out.append(vals)
    if not out:
        raise ScenarioError(f"--wrench-set {path}: no vertices (expected rows of {n} numbers)")
    return np.array(out)


def _kind_options(args: argparse.Namespace, robot: Any) -> dict[str, Any]:
    """``kind``, ``wrench_set`` and ``interference`` for :func:`compute_workspace`, checked up front.

    Raises
    ------
    ScenarioError
        ``--wrench-box``/``--wrench-set`` without ``--kind wrench-set`` (or both, or
        neither with it), a wrong number of values (names the robot's n), a bad file
        or clearance.
    """
    from cablerobot.analysis.workspace import _kind_options as check
    from cablerobot.analysis.wrench_sets import WrenchSet
    from cablerobot.errors import ScenarioError

    box, path = args.wrench_box, args.wrench_set
    if args.kind != "wrench-set":
        if box is not None or path is not None:
            opt = "--wrench-box" if box is not None else "--wrench-set"
            raise ScenarioError(f"{opt} needs --kind wrench-set (got --kind {args.kind})")
        ws = None
    else:
        if (box is None) == (path is None):
            raise ScenarioError(f"--kind wrench-set needs exactly one of --wrench-box ({robot.n} half-widths "
                                f"for robot {robot.name!r}) or --wrench-set FILE.csv")
        if box is not None:
            if len(box) != robot.n:
                raise ScenarioError(f"--wrench-box expects {robot.n} half-widths (the robot's n for a "
                                    f"{robot.motion_pattern} robot), got {len(box)}")
            ws = WrenchSet.box(box, n=robot.n)
        else:
            ws = WrenchSet.from_vertices(_read_wrench_csv(path, robot.n), robot.n,
                                         source=f"--wrench-set {path}")
    if args.clearance is not None and not args.interference:
        raise ScenarioError("--clearance needs --interference")
    interference = None if not args.interference else (0.0 if args.clearance is None else args.clearance)
    kind, ws, clearance = check(robot, args.kind, ws, interference)
    return {"kind": kind, "wrench_set": ws, "interference": clearance}


class _Bar:
    """A tqdm bar in poses (rate and ETA) driven by ``run_workspace(..., progress_poses=True)``.

    The first call gives the poses reused from the run folder (the bar starts there, so rate
    and ETA count only this run's poses), the next ones the poses of each chunk written.
    Quiet without tqdm or when disabled. With the environment variable
    :data:`CHUNK_DELAY_ENV` set (a test hook) it sleeps that many seconds per chunk.
    """

    def __init__(self, total: int, enabled: bool) -> None:
        import os

        self.total, self.enabled, self.bar, self.started = int(total), enabled, None, False
        self.reused = 0
        self.delay = float(os.environ.get(CHUNK_DELAY_ENV, "0") or 0)

    def __call__(self, k: int) -> None:
        if not self.started:
            self.started, self.reused = True, int(k)
            if self.enabled:
                try:
                    from tqdm import tqdm
                except ImportError:  # progress extra not installed
                    return
                self.bar = tqdm(total=self.total, initial=int(k), desc="workspace", unit="pose",
                                unit_scale=self.total >= 100_000, leave=False, mininterval=0.5)
            return
        if self.bar is not None:
            self.bar.update(k)
        if self.delay > 0:
            import time

            time.sleep(self.delay)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _exports(text: str, poses: int) -> list[str] | None:
    """The grid files of ``--export``: None (auto, small grid: both, parquet only with pyarrow) or a list."""
    items = {t.strip().lower() for t in str(text).split(",") if t.strip()}
    allowed = {"auto", "none", *_EXPORTS}
    if not items or not items <= allowed or (len(items) > 1 and items & {"auto", "none"}):
        raise ValueError(f"--export expects npz, parquet, npz,parquet, none or auto, got {text!r}")
    if items == {"auto"}:
        return None if poses <= EXPORT_MAX_POSES else []
    return [] if items == {"none"} else sorted(items)


def _disk_bytes(robot: Any, grid: Any, n_etas: int, args: argparse.Namespace, kind_kw: dict[str, Any],
                export: list[str] | None) -> tuple[int, int]:
    """Disk a run needs (bytes): ``(run folder, exports)``. The run folder holds every result
    array twice (chunk files and ``arrays/*.npy``); ``workspace.npz`` (compressed) at most once
    more, ``workspace.parquet`` the values plus the pose columns per eta."""
    from cablerobot.analysis.workspace import result_bytes_per_pose

    n = grid.size
    per_pose = result_bytes_per_pose(robot, n_etas, not args.no_forces, args.verify,
                                     kind_kw.get("kind", "feasible"), kind_kw.get("interference"))
    chunks = math.ceil(n / (args.chunk or 4096))
    run_dir = 2 * per_pose * n + 4096 * chunks + 65536
    wanted = set(_EXPORTS) if export is None else set(export)
    extra = 0
    if "npz" in wanted:
        extra += per_pose * n
    if "parquet" in wanted:
        extra += per_pose * n + n_etas * n * 8 * (len(grid.axes) + grid.orientations.shape[1] + 2)
    return int(run_dir), int(extra)


def _free_disk(path: Any) -> int:
    """Free bytes on the file system of ``path`` (its nearest existing folder)."""
    import os
    import shutil
    from pathlib import Path

    p = Path(os.path.abspath(path))
    while not p.exists() and p != p.parent:
        p = p.parent
    return int(shutil.disk_usage(p).free)


def _saved_bytes(run_dir: Any) -> int:
    """Bytes of the chunk files a resume reuses (they need no new disk): only recorded chunks in place,
    no temporaries, foreign files or links (:func:`~cablerobot.analysis.chunk_store.saved_chunk_bytes`)."""
    from cablerobot.analysis.chunk_store import saved_chunk_bytes

    return saved_chunk_bytes(run_dir)


def _check_size(robot: Any, grid: Any, args: argparse.Namespace, chunk: int, budget: float,
                client: Any, kind_kw: dict[str, Any] | None = None, export: list[str] | None = None,
                run_dir: Any = None) -> None:
    """Print the up-front estimate for a large grid; refuse a run over the memory budget or the free disk.

    The run streams its chunks to files, so its memory is that of the chunks in flight
    (measured by a timed probe for grids of :data:`ESTIMATE_MIN_POSES` poses or more, else
    twice the float32 results of those chunks, for the float64 results being compacted),
    the bool masks of the summary and the buffers of writing the parquet file.

    Raises
    ------
    ScenarioError
        If the estimated peak memory exceeds ``budget`` (bytes), or the disk the run needs
        exceeds the free space of ``--out``, and ``--force-large`` is not given.
    """
    import dataclasses
    import sys

    from cablerobot.analysis.workspace import (
        CHUNKS_IN_FLIGHT_PER_WORKER,
        _default_workers,
        _effective_etas,
        _etas,
        estimate_workspace,
        format_bytes,
        result_bytes_per_pose,
        workspace_output_bytes,
    )
    from cablerobot.errors import ScenarioError
    from cablerobot.studies.workspace import output_memory_bytes

    etas = _effective_etas(robot, _etas(args.eta), warn=False)
    keep = not args.no_forces
    if client is not None:
        workers = max(1, sum(client.nthreads().values()))
    else:
        workers = args.workers
    kind_kw = kind_kw or {}
    wanted = set(_EXPORTS) if export is None else set(export)
    output = output_memory_bytes(grid, robot.m) if "parquet" in wanted else 0
    run_b, extra_b = _disk_bytes(robot, grid, etas.size, args, kind_kw, export)
    disk = max(0, run_b - (_saved_bytes(run_dir) if args.resume and run_dir is not None else 0)) + extra_b
    masks = (2 * etas.size + 1) * grid.size
    per_pose = result_bytes_per_pose(robot, etas.size, keep, args.verify, kind_kw.get("kind", "feasible"),
                                     kind_kw.get("interference"))
    n_chunks = math.ceil(grid.size / chunk)
    in_flight = min(n_chunks, CHUNKS_IN_FLIGHT_PER_WORKER * _default_workers(workers))
    peak = 2 * per_pose * min(chunk, grid.size) * in_flight + masks + output
    peak += sum(workspace_output_bytes(grid, etas.size, mesh=not args.no_mesh, figures=not args.no_figures))
    if grid.size >= ESTIMATE_MIN_POSES:
        f_min, f_max = (None, None) if args.limits is None else args.limits
        est = estimate_workspace(robot, grid, etas, chunk=chunk, workers=workers, keep_forces=keep,
                                 verify=args.verify, payload_mass=args.payload, payload_cog=args.payload_cog,
                                 f_min=f_min, f_max=f_max,
                                 parallel="threads" if client is None else "processes", streamed=True,
                                 mesh=not args.no_mesh, figures=not args.no_figures, **kind_kw)
        est = dataclasses.replace(est, output_bytes=output, disk_bytes=disk)
        print(est.describe(), flush=True)
        peak = est.peak_bytes
    if peak > budget:
        hint = "--force-large to go on, or a coarser --grid, fewer --eta, a smaller --chunk" + (
            "" if not keep else " or --no-forces")
        if not args.force_large:
            raise ScenarioError(
                f"workspace of {grid.size:,} poses x {etas.size} eta needs about {format_bytes(peak)} "
                f"of memory, more than --max-memory {format_bytes(budget)}: pass {hint}")
        print(f"cablerobot: note: about {format_bytes(peak)} of memory, above --max-memory "
              f"{format_bytes(budget)}; going on (--force-large)", file=sys.stderr, flush=True)
    free = _free_disk(args.out)
    if disk > free:
        what = (f"run folder {format_bytes(run_b)}" + (f", workspace.npz/.parquet {format_bytes(extra_b)}"
                                                        if extra_b else ""))
        if not args.force_large:
            raise ScenarioError(
                f"--out {args.out}: the run needs about {format_bytes(disk)} of disk ({what}), only "
                f"{format_bytes(free)} free: free some space, choose another --out, pass --export none"
                f"{'' if not keep else ', --no-forces'} or --force-large to go on")
        print(f"cablerobot: note: about {format_bytes(disk)} of disk, {format_bytes(free)} free; going on "
              f"(--force-large)", file=sys.stderr, flush=True)


def resume_command(args: argparse.Namespace) -> str:
    """The command line that resumes the run of ``args``: the same options, ``--resume``, no ``--force``."""
    import shlex

    words = ["cablerobot", "workspace"]
    if _PARSER is None:  # pragma: no cover - run() is always reached through register()
        return " ".join([*words, "...", "--resume"])
    opts: list[str] = []
    for action in _PARSER._actions:
        dest = action.dest
        if dest in ("help", "force", "resume", "func") or not hasattr(args, dest):
            continue
        value = getattr(args, dest)
        if not action.option_strings:
            if value is not None:
                words.append(str(value))
            continue
        if value == action.default and dest != "out":
            continue
        flag = action.option_strings[-1] if action.option_strings[-1].startswith("--") \
            else action.option_strings[0]
        if action.nargs == 0:
            opts.append(flag)
        elif isinstance(value, (list, tuple)):
            opts += [flag, *(str(v) for v in value)]
        else:
            opts += [flag, str(value)]
    return shlex.join(words + opts + ["--resume"])


def _geometry(result: Any) -> dict[str, Any] | None:
    """Volumes and surfaces of the result, or None (one warning) without the ``mesh`` extra."""
    import warnings

    from cablerobot.analysis.workspace_hull import MissingExtraError

    try:
        from cablerobot.studies.workspace_geometry import workspace_geometry

        return workspace_geometry(result)
    except MissingExtraError as exc:
        warnings.warn(f"{exc}; no hull volumes or meshes written", UserWarning, stacklevel=2)
        return None


def _check_section(values: list[float] | None, grid: Any) -> None:
    """--section has one value per grid axis, each inside the grid (ValueError before any work)."""
    if values is None:
        return
    names = grid.axis_names
    if len(values) != len(names):
        raise ValueError(f"--section expects {len(names)} values ({' '.join(names)} in m), got {len(values)}")
    for name, v, axis in zip(names, values, grid.axes, strict=True):
        if not (math.isfinite(v) and axis[0] - 1e-12 <= v <= axis[-1] + 1e-12):
            raise ValueError(f"--section: {name} = {v:g} m lies outside the grid "
                             f"{axis[0]:.4g}..{axis[-1]:.4g} m")


def run(args: argparse.Namespace) -> int:
    """Run the workspace evaluation; returns 0 (130 after Ctrl-C, the run folder resumable)."""
    import sys
    from pathlib import Path

    import numpy as np

    from cablerobot.analysis import DEFAULT_CHUNK, WorkspaceGrid, compute_workspace
    from cablerobot.analysis.cluster import close_client
    from cablerobot.analysis.workspace import DEFAULT_MAX_MEMORY
    from cablerobot.analysis.workspace_run import WorkspaceInterrupted
    from cablerobot.cli._common import check_resume_dir, load_cli_robot, prepare_out_dir
    from cablerobot.errors import ScenarioError, SchedulerError
    from cablerobot.studies.workspace import (
        format_workspace_table,
        save_workspace_results,
        summarize_workspace,
    )

    resume = bool(getattr(args, "resume", False))
    fresh = bool(args.force)
    if resume and fresh:
        raise ScenarioError("give --resume (continue the run in --out) or --force (start afresh), not both")
    run_dir = Path(args.out) / RUN_SUBDIR
    if resume:
        check_resume_dir(args.out, Path(RUN_SUBDIR) / "manifest.json")
    # a structure matrix rank deficient at every pose: one error line, not an empty result or a traceback
    robot = load_cli_robot(args.robot, motion_pattern=args.motion_pattern, cable_set=args.cable_set,
                           require_full_rank=True)
    grid = WorkspaceGrid.from_bounds(robot, _bounds(args.grid, robot),
                                     _orientations(args.orientations, robot, args.degrees))
    kind_kw = _kind_options(args, robot)
    _check_section(args.section, grid)
    export = _exports(args.export, grid.size)
    f_min, f_max = (None, None) if args.limits is None else args.limits
    chunk = DEFAULT_CHUNK if args.chunk is None else args.chunk
    if chunk < 1:
        raise ValueError(f"--chunk must be a positive number of poses, got {chunk}")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        raise ValueError(f"--timeout must be positive seconds, got {args.timeout}")
    budget = DEFAULT_MAX_MEMORY if args.max_memory is None else args.max_memory * 1e9
    if not (math.isfinite(budget) and budget > 0):
        raise ValueError(f"--max-memory must be a positive number of GB, got {args.max_memory}")
    client = _connect(args)  # within --timeout, or one line naming the address
    try:
        with _cluster_errors(client):
            _check_size(robot, grid, args, chunk, budget, client, kind_kw, export, run_dir)
        out = prepare_out_dir(args.out, True) if resume else prepare_out_dir(args.out, bool(args.force))
        bar = _Bar(grid.size, not args.no_progress)
        try:
            result = compute_workspace(
                robot, grid, args.eta, payload_mass=args.payload, payload_cog=args.payload_cog,
                f_min=f_min, f_max=f_max, chunk=chunk, client=client, num_workers=args.workers,
                verify=args.verify, progress=bar, keep_forces=not args.no_forces, out_dir=run_dir,
                resume=resume, force=fresh, progress_poses=True, **kind_kw,
            )
        except WorkspaceInterrupted as exc:
            bar.close()
            print(f"cablerobot: interrupted: {exc.done} of {exc.total} chunks are saved in {exc.run_dir}; "
                  f"resume with: {resume_command(args)}", file=sys.stderr, flush=True)
            return EXIT_INTERRUPTED
        except SchedulerError as exc:  # the cluster failed mid-run: the line names the command that resumes
            raise _with_resume_command(exc, args) from exc.__cause__
        finally:
            bar.close()
    finally:
        if client is not None:
            close_client(client)  # short, and nothing left for Client.__del__
    info = result.info
    pps, spp = info.get("poses_per_second"), info.get("seconds_per_pose")
    print(f"chunks: {info['chunks_computed']} computed, {info['chunks_reused']} reused, "
          f"{info['chunks_recomputed']} recomputed (corrupt or missing files) of {info['chunks']}; "
          f"{'-' if pps is None else f'{pps:,.0f}'} poses/s over {info['seconds_compute']:.3g} s; "
          f"{'-' if spp is None else f'{spp:.3g}'} s per pose (one worker, all chunks)")
    if export == [] and args.export == "auto":
        print(f"grid of {grid.size:,} poses > {EXPORT_MAX_POSES:,}: no workspace.npz/.parquet (the arrays "
              f"are {run_dir / 'arrays'}/*.npy); --export npz,parquet writes them")
    geometry = None if args.no_mesh else _geometry(result)
    from cablerobot.studies.workspace import format_interference_causes, interference_causes

    causes = interference_causes(result, robot)
    files = save_workspace_results(result, out, geometry=geometry, export=export, interference=causes)
    for name in ("workspace.npz", "workspace.parquet"):  # an earlier run's (--force), not this run's
        if out / name not in files:
            (out / name).unlink(missing_ok=True)
    if not args.no_figures:
        from cablerobot.studies.workspace_plots import save_workspace_figures

        files += save_workspace_figures(result, out)
    if geometry is not None:
        from cablerobot.studies.workspace_geometry import save_workspace_geometry

        files += save_workspace_geometry(result, out, at=args.section, robot=robot, meshes=True,
                                         figures=not args.no_figures)
    summary = summarize_workspace(result)
    if args.grid is None:
        from cablerobot.analysis.workspace_grid import suspended_frame

        axes = ", ".join(f"{n} {a[0]:.4g}..{a[-1]:.4g} m ({a.size})"
                         for n, a in zip(grid.axis_names, grid.axes, strict=True))
        below = "; z reaches below the anchors (suspended robot)" if suspended_frame(robot) else ""
        print(f"default grid from the frame box: {axes}{below}")
    kind_text = {"feasible": "wrench-feasible (gravity)", "closure": "wrench closure",
                 "wrench-set": f"wrench set ({0 if result.wrench_set is None else len(result.wrench_set)} "
                               "applied wrench vertices, capacity margin per pose)"}[result.kind]
    if result.info.get("interference_clearance") is not None:
        kind_text += f", interference-free (clearance {result.info['interference_clearance']:g} m)"
    print(f"kind: {kind_text}")
    print(f"workspace of {robot.name!r}: {grid.size} poses "
          f"({' x '.join(str(s) for s in grid.shape)} orientations x grid), payload {args.payload:g} kg, "
          f"scheduler {result.info.get('scheduler')}")
    if summary["eta_note"]:
        print(f"eta: {summary['eta_note']}")
    if grid.orientations.shape[0] > 1:
        print(f"{grid.orientations.shape[0]} orientations: one row per orientation, and the total "
              "orientation workspace = the positions feasible at every orientation")
    print(format_workspace_table(summary))
    if causes is not None:
        print(format_interference_causes(causes))
    if geometry is not None:
        from cablerobot.studies.workspace_geometry import format_geometry_table

        print(f"\nvolumes: grid = feasible points x cell; hull = inside the marching-cubes surface "
              f"({geometry['dimension']}-D grid)")
        print(format_geometry_table(geometry))
    if result.oracle is not None:
        print(f"LP oracle disagreements: {result.oracle_disagreements} of {int(np.size(result.feasible))}")
    files.append(run_dir / "arrays")
    print("wrote: " + ", ".join(str(f) for f in files))
    return 0
