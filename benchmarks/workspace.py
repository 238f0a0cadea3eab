"""Workspace throughput: poses per second on one core and the Dask speed-up from 1 to 2 workers.

Run from the project root::

    .venv/bin/python benchmarks/workspace.py            # about a minute
    .venv/bin/python benchmarks/workspace.py --quick    # a few seconds

Rows (copacabana, gravity only, eta = 0.5, poses in the interior box
x, y in [-0.5, 0.5], z in [0.3, 2.0], zero orientation):

1. exact feasibility + margin: ``preload_forces(method="exact")`` on batches of
   ``--chunk`` poses (geometry, structure matrix, nullspace and projection);
2. full point: :func:`cablerobot.analysis.evaluate_poses` (also stiffness and
   holding power);
3. ``compute_workspace`` on a ``distributed.LocalCluster`` of 1 and of 2
   single-threaded worker processes (wall time including scheduling, not
   cluster start-up).

BLAS threads are pinned to one (``OMP_NUM_THREADS=1`` etc.) so that "one core"
means one core. Prints a markdown table.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from cablerobot import load_robot  # noqa: E402
from cablerobot.analysis import WorkspaceGrid, compute_workspace, evaluate_poses  # noqa: E402
from cablerobot.statics import gravity_wrench, preload_forces  # noqa: E402

TARGET_POSES_PER_S = 100_000


def _best(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--poses", type=int, default=100_000, help="poses per single-core measurement")
    p.add_argument("--chunk", type=int, default=4096, help="poses per batch / Dask task")
    p.add_argument("--grid", type=int, default=40, help="grid points per axis of the Dask run (N^3 poses)")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--quick", action="store_true", help="small sizes for a smoke run")
    args = p.parse_args(argv)
    if args.quick:
        args.poses, args.grid, args.repeat = 8192, 16, 1
    robot = load_robot("copacabana")
    rng = np.random.default_rng(0)
    poses = np.zeros((args.poses, 6))
    poses[:, :2] = rng.uniform(-0.5, 0.5, (args.poses, 2))
    poses[:, 2] = rng.uniform(0.3, 2.0, args.poses)
    chunks = [poses[i:i + args.chunk] for i in range(0, args.poses, args.chunk)]
    # warm-up (numba compilation, imports)
    w0 = gravity_wrench(robot, chunks[0], 0.0, None)
    preload_forces(robot, chunks[0], w0, 0.5)
    evaluate_poses(robot, chunks[0][:64], [0.5])

    def feasibility() -> None:
        for c in chunks:
            res = preload_forces(robot, c, gravity_wrench(robot, c, 0.0, None), 0.5)
            _ = res.feasible, res.margin

    def full() -> None:
        for c in chunks:
            evaluate_poses(robot, c, [0.5])

    rows = []
    t_feas = _best(feasibility, args.repeat)
    rows.append(("exact feasibility + margin, 1 core", args.poses, t_feas))
    t_full = _best(full, args.repeat)
    rows.append(("full point (+ stiffness, power), 1 core", args.poses, t_full))

    import distributed

    grid = WorkspaceGrid.from_bounds(robot, [(-0.5, 0.5, args.grid), (-0.5, 0.5, args.grid),
                                             (0.3, 2.0, args.grid)])
    dask_times = {}
    for workers in (1, 2):
        cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                           dashboard_address=None)
        with cluster, distributed.Client(cluster) as client:
            warm = WorkspaceGrid.from_bounds(robot, [(0, 0, 1), (0, 0, 1), (0.5, 1.0, 64)])
            compute_workspace(robot, warm, [0.5], client=client, chunk=16)  # imports, numba in the workers
            dask_times[workers] = _best(
                lambda c=client: compute_workspace(robot, grid, [0.5], client=c, chunk=args.chunk),
                args.repeat)
        rows.append((f"compute_workspace, Dask LocalCluster {workers} worker(s)", grid.size,
                     dask_times[workers]))

    print("| measurement | poses | time (s) | poses/s | us/pose |")
    print("|---|---:|---:|---:|---:|")
    for name, n, t in rows:
        print(f"| {name} | {n} | {t:.3f} | {n / t:,.0f} | {1e6 * t / n:.2f} |")
    speedup = dask_times[1] / dask_times[2]
    print(f"\nDask speed-up 1 -> 2 workers: {speedup:.2f}x (machine has {os.cpu_count()} cores)")
    rate = args.poses / t_feas
    verdict = "meets" if rate >= TARGET_POSES_PER_S else "misses"
    print(f"exact feasibility + margin: {rate:,.0f} poses/s, {verdict} the target "
          f"{TARGET_POSES_PER_S:,} poses/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
