"""``cablerobot workspace``: wrench-feasible workspace per eta, on Dask.

Evaluates the exact preload solution for gravity (platform plus payload) on a
grid of positions times orientations, for each eta: feasibility, margin,
stiffness in the worst direction and holding power. Writes ``workspace.npz``
(and ``workspace.parquet`` with pyarrow), ``summary.json`` and per eta a slice
figure (the total orientation workspace: positions feasible at every
orientation) and, with several orientations, a figure per orientation into
``--out``, and prints a table (one row per orientation plus the total). Runs on
Dask's local threaded scheduler unless ``--scheduler ADDRESS`` names a running
Dask scheduler.

The default grid comes from the frame's bounding box
(:func:`cablerobot.analysis.workspace_grid.default_bounds`). Grids of
:data:`ESTIMATE_MIN_POSES` poses or more get an estimate of time and memory
first; a run whose peak memory exceeds ``--max-memory`` (default
:data:`~cablerobot.analysis.workspace.DEFAULT_MAX_MEMORY`, 2 GB) is refused
unless ``--force-large`` is given.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from cablerobot.cli._common import add_out_arguments, add_robot_argument

__all__ = ["ESTIMATE_MIN_POSES", "register", "run"]

#: grids with at least this many poses get the up-front estimate (a timed probe chunk)
ESTIMATE_MIN_POSES = 200_000


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``workspace`` subcommand."""
    p = subparsers.add_parser(
        "workspace",
        help="wrench-feasible workspace per eta with margin, stiffness and energy (Dask)",
        description="Feasibility of the exact preload solution on a grid of positions (x a set of "
                    "orientations) per eta, with capacity margin, stiffness and holding power per point, "
                    "per orientation and for the total orientation workspace (positions feasible at "
                    "every orientation). The default grid comes from the frame's bounding box. Large "
                    "grids get an estimate of time and memory first and are refused above --max-memory "
                    "unless --force-large. Runs locally on Dask threads, or on a Dask cluster with "
                    "--scheduler.",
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
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="address of a running Dask scheduler, e.g. tcp://127.0.0.1:8786 "
                        "(default: local threads)")
    p.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for --scheduler (default 10)")
    p.add_argument("--workers", type=int, default=None, help="local threads (default: one per core)")
    p.add_argument("--chunk", type=int, default=None, help="poses per Dask task (default 4096)")
    p.add_argument("--verify", action="store_true",
                   help="check every point against the LP oracle (slow: about a millisecond per pose)")
    p.add_argument("--no-figures", action="store_true", help="write no figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-forces", action="store_true",
                   help="do not keep the cable forces per pose (saves m float32 values per pose and eta)")
    p.add_argument("--max-memory", type=float, default=None, metavar="GB",
                   help="memory budget in GB (default 2): a larger run is refused unless --force-large")
    p.add_argument("--force-large", action="store_true",
                   help="run even if the estimated peak memory exceeds --max-memory")
    add_out_arguments(p, "workspace")
    p.set_defaults(func=run)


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


class _Bar:
    """A tqdm bar driven by a counter callback (quiet without tqdm or when disabled)."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.bar = None
        if enabled:
            try:
                from tqdm import tqdm
            except ImportError:  # progress extra not installed
                return
            self.bar = tqdm(total=total, desc="workspace chunks", leave=False, mininterval=0.5)

    def __call__(self, k: int) -> None:
        if self.bar is not None:
            self.bar.update(k)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _check_size(robot: Any, grid: Any, args: argparse.Namespace, chunk: int, budget: float,
                client: Any) -> None:
    """Print the up-front estimate for a large grid; refuse a run over the memory budget.

    Raises
    ------
    ScenarioError
        If the estimated peak memory exceeds ``budget`` (bytes) and ``--force-large`` is not given.
    """
    import dataclasses
    import sys

    from cablerobot.analysis.workspace import (
        _effective_etas,
        _etas,
        estimate_workspace,
        format_bytes,
        result_bytes_per_pose,
    )
    from cablerobot.errors import ScenarioError
    from cablerobot.studies.workspace import output_memory_bytes

    etas = _effective_etas(robot, _etas(args.eta), warn=False)
    keep = not args.no_forces
    if client is not None:
        workers = max(1, sum(client.nthreads().values()))
    else:
        workers = args.workers
    peak = result_bytes_per_pose(robot, etas.size, keep, args.verify) * grid.size
    if grid.size >= ESTIMATE_MIN_POSES:
        f_min, f_max = (None, None) if args.limits is None else args.limits
        est = estimate_workspace(robot, grid, etas, chunk=chunk, workers=workers, keep_forces=keep,
                                 verify=args.verify, payload_mass=args.payload, payload_cog=args.payload_cog,
                                 f_min=f_min, f_max=f_max,
                                 parallel="threads" if client is None else "processes")
        est = dataclasses.replace(est, output_bytes=output_memory_bytes(grid, robot.m))
        print(est.describe(), flush=True)
        peak = est.peak_bytes
    if peak > budget:
        hint = "--force-large to go on, or a coarser --grid, fewer --eta" + ("" if not keep else
                                                                             " or --no-forces")
        if not args.force_large:
            raise ScenarioError(
                f"workspace of {grid.size:,} poses x {etas.size} eta needs about {format_bytes(peak)} "
                f"of memory, more than --max-memory {format_bytes(budget)}: pass {hint}")
        print(f"cablerobot: note: about {format_bytes(peak)} of memory, above --max-memory "
              f"{format_bytes(budget)}; going on (--force-large)", file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    """Run the workspace evaluation; returns 0."""
    import numpy as np

    from cablerobot.analysis import DEFAULT_CHUNK, WorkspaceGrid, compute_workspace, connect_scheduler
    from cablerobot.analysis.workspace import DEFAULT_MAX_MEMORY
    from cablerobot.cli._common import load_cli_robot, prepare_out_dir
    from cablerobot.studies.workspace import (
        format_workspace_table,
        save_workspace_results,
        summarize_workspace,
    )

    robot = load_cli_robot(args.robot, motion_pattern=args.motion_pattern, cable_set=args.cable_set)
    grid = WorkspaceGrid.from_bounds(robot, _bounds(args.grid, robot),
                                     _orientations(args.orientations, robot, args.degrees))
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
    client = connect_scheduler(args.scheduler, timeout=args.timeout) if args.scheduler else None
    try:
        _check_size(robot, grid, args, chunk, budget, client)
        out = prepare_out_dir(args.out, args.force)
        bar = _Bar(math.ceil(grid.size / chunk), not args.no_progress)
        try:
            result = compute_workspace(
                robot, grid, args.eta, payload_mass=args.payload, payload_cog=args.payload_cog,
                f_min=f_min, f_max=f_max, chunk=chunk, client=client, num_workers=args.workers,
                verify=args.verify, progress=bar, keep_forces=not args.no_forces,
            )
        finally:
            bar.close()
    finally:
        if client is not None:
            client.close()
    files = save_workspace_results(result, out)
    if not args.no_figures:
        from cablerobot.studies.workspace_plots import save_workspace_figures

        files += save_workspace_figures(result, out)
    summary = summarize_workspace(result)
    if args.grid is None:
        from cablerobot.analysis.workspace_grid import suspended_frame

        axes = ", ".join(f"{n} {a[0]:.4g}..{a[-1]:.4g} m ({a.size})"
                         for n, a in zip(grid.axis_names, grid.axes, strict=True))
        below = "; z reaches below the anchors (suspended robot)" if suspended_frame(robot) else ""
        print(f"default grid from the frame box: {axes}{below}")
    print(f"workspace of {robot.name!r}: {grid.size} poses "
          f"({' x '.join(str(s) for s in grid.shape)} orientations x grid), payload {args.payload:g} kg, "
          f"scheduler {result.info.get('scheduler')}")
    if summary["eta_note"]:
        print(f"eta: {summary['eta_note']}")
    if grid.orientations.shape[0] > 1:
        print(f"{grid.orientations.shape[0]} orientations: one row per orientation, and the total "
              "orientation workspace = the positions feasible at every orientation")
    print(format_workspace_table(summary))
    if result.oracle is not None:
        print(f"LP oracle disagreements: {result.oracle_disagreements} of {int(np.size(result.feasible))}")
    print("wrote: " + ", ".join(str(f) for f in files))
    return 0
