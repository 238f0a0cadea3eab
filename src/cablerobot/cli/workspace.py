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

Workspace kinds (``--kind``): ``feasible`` (default, gravity only),
``wrench-set`` (every applied external wrench of ``--wrench-box`` half-widths or
of the vertices in ``--wrench-set FILE.csv``, one vertex of ``n`` values per
row, with the capacity margin per pose) and ``closure`` (wrench closure, force
limits play no part). ``--interference`` (with ``--clearance M``) ANDs "interference-free"
(cable-cable, cable-platform, cable-obstacle with the robot's obstacles) into
any kind; the table names the positions lost to it. The options are checked
before any computation.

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
                   help="write no hull mesh (workspace_eta*.stl/.ply) and no volumes from it")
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
                client: Any, kind_kw: dict[str, Any] | None = None) -> None:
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
    kind_kw = kind_kw or {}
    peak = result_bytes_per_pose(robot, etas.size, keep, args.verify, kind_kw.get("kind", "feasible"),
                                 kind_kw.get("interference")) * grid.size
    if grid.size >= ESTIMATE_MIN_POSES:
        f_min, f_max = (None, None) if args.limits is None else args.limits
        est = estimate_workspace(robot, grid, etas, chunk=chunk, workers=workers, keep_forces=keep,
                                 verify=args.verify, payload_mass=args.payload, payload_cog=args.payload_cog,
                                 f_min=f_min, f_max=f_max,
                                 parallel="threads" if client is None else "processes", **kind_kw)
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
    kind_kw = _kind_options(args, robot)
    _check_section(args.section, grid)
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
        _check_size(robot, grid, args, chunk, budget, client, kind_kw)
        out = prepare_out_dir(args.out, args.force)
        bar = _Bar(math.ceil(grid.size / chunk), not args.no_progress)
        try:
            result = compute_workspace(
                robot, grid, args.eta, payload_mass=args.payload, payload_cog=args.payload_cog,
                f_min=f_min, f_max=f_max, chunk=chunk, client=client, num_workers=args.workers,
                verify=args.verify, progress=bar, keep_forces=not args.no_forces, **kind_kw,
            )
        finally:
            bar.close()
    finally:
        if client is not None:
            client.close()
    geometry = None if args.no_mesh else _geometry(result)
    files = save_workspace_results(result, out, geometry=geometry)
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
    if geometry is not None:
        from cablerobot.studies.workspace_geometry import format_geometry_table

        print(f"\nvolumes: grid = feasible points x cell; hull = inside the marching-cubes surface "
              f"({geometry['dimension']}-D grid)")
        print(format_geometry_table(geometry))
    if result.oracle is not None:
        print(f"LP oracle disagreements: {result.oracle_disagreements} of {int(np.size(result.feasible))}")
    print("wrote: " + ", ".join(str(f) for f in files))
    return 0
