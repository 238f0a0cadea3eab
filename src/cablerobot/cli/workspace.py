"""``cablerobot workspace``: wrench-feasible workspace per eta, on Dask.

Evaluates the exact preload solution for gravity (platform plus payload) on a
grid of positions times orientations, for each eta: feasibility, margin,
stiffness in the worst direction and holding power. Writes ``workspace.npz``
(and ``workspace.parquet`` with pyarrow), ``summary.json`` and one slice figure
per eta into ``--out`` and prints a table. Runs on Dask's local threaded
scheduler unless ``--scheduler ADDRESS`` names a running Dask scheduler.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from cablerobot.cli._common import add_out_arguments, add_robot_argument

__all__ = ["DEFAULT_GRID", "register", "run"]

#: default grid (copacabana's interior and its border): x, y in [-1, 1] (21 each), z in [0.2, 2.6] (25)
DEFAULT_GRID = (-1.0, 1.0, 21, -1.0, 1.0, 21, 0.2, 2.6, 25)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``workspace`` subcommand."""
    p = subparsers.add_parser(
        "workspace",
        help="wrench-feasible workspace per eta with margin, stiffness and energy (Dask)",
        description="Feasibility of the exact preload solution on a grid of positions (x a set of "
                    "orientations) per eta, with capacity margin, stiffness and holding power per point. "
                    "Runs locally on Dask threads, or on a Dask cluster with --scheduler.",
    )
    add_robot_argument(p)
    p.add_argument("--grid", type=float, nargs="+", metavar="V", default=None,
                   help="XMIN XMAX NX YMIN YMAX NY ZMIN ZMAX NZ in m (planar robots: the x and y triples "
                        "only); default -1 1 21 -1 1 21 0.2 2.6 25 (copacabana's interior and border)")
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
    add_out_arguments(p, "workspace")
    p.set_defaults(func=run)


def _bounds(values: list[float] | None, robot: Any) -> list[tuple[float, float, float]]:
    k = 2 if robot.motion_pattern == "1R2T" else 3
    if values is None:
        if robot.name != "copacabana":
            raise ValueError(f"--grid is required for robot {robot.name!r} ({3 * k} numbers)")
        values = list(DEFAULT_GRID)
    if len(values) != 3 * k:
        raise ValueError(f"--grid expects {3 * k} numbers (min max count per axis) for a "
                         f"{robot.motion_pattern} robot, got {len(values)}")
    return [(values[3 * j], values[3 * j + 1], values[3 * j + 2]) for j in range(k)]


def _orientations(texts: list[str] | None, robot: Any, degrees: bool) -> list[list[float]] | None:
    if texts is None:
        return None
    r = {"3R3T": 3, "1R2T": 1, "3T": 0}[robot.motion_pattern]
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


def run(args: argparse.Namespace) -> int:
    """Run the workspace evaluation; returns 0."""
    import numpy as np

    from cablerobot import load_robot
    from cablerobot.analysis import DEFAULT_CHUNK, WorkspaceGrid, compute_workspace, connect_scheduler
    from cablerobot.cli._common import prepare_out_dir
    from cablerobot.studies.workspace import (
        format_workspace_table,
        save_workspace_results,
        summarize_workspace,
    )

    robot = load_robot(args.robot)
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
    client = connect_scheduler(args.scheduler, timeout=args.timeout) if args.scheduler else None
    try:
        out = prepare_out_dir(args.out, args.force)
        bar = _Bar(math.ceil(grid.size / chunk), not args.no_progress)
        try:
            result = compute_workspace(
                robot, grid, args.eta, payload_mass=args.payload, payload_cog=args.payload_cog,
                f_min=f_min, f_max=f_max, chunk=chunk, client=client, num_workers=args.workers,
                verify=args.verify, progress=bar,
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
    print(f"workspace of {robot.name!r}: {grid.size} poses "
          f"({' x '.join(str(s) for s in grid.shape)} orientations x grid), payload {args.payload:g} kg, "
          f"scheduler {result.info.get('scheduler')}")
    print(format_workspace_table(summary))
    if result.oracle is not None:
        print(f"LP oracle disagreements: {result.oracle_disagreements} of {int(np.size(result.feasible))}")
    print("wrote: " + ", ".join(str(f) for f in files))
    return 0
