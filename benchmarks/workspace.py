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
3. the GIL check (load-independent): how freely a second Python thread runs while one thread is
   inside the batch projection kernel (this tree's C kernel, the baseline's numba kernel);
   ``compute_workspace`` on Dask's local threaded scheduler with 1 and 2
   threads (``--threads``; the C batch kernels release the GIL, the numpy
   parts only partly), for this tree and, in a subprocess on the same grid,
   for the baseline (``--baseline``, default ``/tmp/baseline``: numba kernels,
   which hold the GIL); and the statics alone (``preload_forces`` on the
   chunks) in 1 and 2 threads;
4. ``compute_workspace`` on a ``distributed.LocalCluster`` of 1 and of 2
   single-threaded worker processes (wall time including scheduling, not
   cluster start-up).

``--threads-only`` runs only row 3.

BLAS threads are pinned to one (``OMP_NUM_THREADS=1`` etc.) so that "one core"
means one core. Prints a markdown table.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ThreadPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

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


def gil_share() -> float:
    """How freely another Python thread runs while this one is inside the batch projection kernel:
    its loop rate during the call over its rate while this thread sleeps (1: the kernel releases
    the GIL; 0: it holds it). Load-independent, unlike the speed-up (switch interval raised to 0.5 s,
    so a GIL holder starves the other thread)."""
    import threading

    rng = np.random.default_rng(0)
    B, m, r = 60_000, 9, 3
    N = np.ascontiguousarray(np.linalg.qr(rng.normal(size=(B, m, m)))[0][..., :r])
    fp = rng.uniform(100, 300, (B, m))
    fref, lo, hi = np.full((B, m), 200.0), np.full((B, m), 50.0), np.full((B, m), 700.0)
    try:  # this tree: the C core's batch kernel
        from cablerobot.statics import _cbatch

        def run() -> None:
            _cbatch.project(N, fp, fref, lo, hi, 7e-7, 20 * m)
    except ImportError:  # the baseline: its numba kernel
        from cablerobot.statics._jit import kernels

        k = kernels("numba")
        lam, f = np.empty((B, r)), np.empty((B, m))
        st, it = np.empty(B, dtype=np.int64), np.empty(B, dtype=np.int64)

        def run() -> None:
            k["project_batch"](N, fp, fref, lo, hi, 7e-7, 20 * m, lam, f, st, it)

    run()
    old = sys.getswitchinterval()
    sys.setswitchinterval(0.5)
    count, stop = [0], [False]

    def spin() -> None:
        while not stop[0]:
            count[0] += 1

    th = threading.Thread(target=spin)
    th.start()
    try:
        def rate(fn) -> float:
            c0, t0 = count[0], time.perf_counter()
            fn()
            return (count[0] - c0) / (time.perf_counter() - t0)

        free = rate(lambda: time.sleep(0.2))
        busy = float(np.median([rate(run) for _ in range(5)]))
    finally:
        stop[0] = True
        th.join()
        sys.setswitchinterval(old)
    return busy / free


def thread_scaling(robot, poses: np.ndarray, chunk: int, grid_n: int, repeat: int) -> dict[str, float]:
    """Seconds of compute_workspace on local Dask threads (1, 2) and of the statics in 1, 2 threads."""
    grid = WorkspaceGrid.from_bounds(robot, [(-0.5, 0.5, grid_n), (-0.5, 0.5, grid_n), (0.3, 2.0, grid_n)])
    out = {"gil share": gil_share()}
    compute_workspace(robot, grid, [0.5], scheduler="threads", num_workers=1, chunk=chunk)  # warm-up
    for k in (1, 2):
        def run(k: int = k) -> None:
            compute_workspace(robot, grid, [0.5], scheduler="threads", num_workers=k, chunk=chunk)

        out[f"dask threads {k}"] = _best(run, repeat)
    chunks = [poses[i:i + chunk] for i in range(0, len(poses), chunk)]
    wrenches = [gravity_wrench(robot, c, 0.0, None) for c in chunks]

    def statics(idx: range) -> None:
        for i in idx:
            preload_forces(robot, chunks[i], wrenches[i], 0.5)

    statics(range(1))
    out["statics threads 1"] = _best(lambda: statics(range(len(chunks))), repeat)
    with ThreadPoolExecutor(2) as pool:
        halves = [range(0, len(chunks), 2), range(1, len(chunks), 2)]
        out["statics threads 2"] = _best(lambda: list(pool.map(statics, halves)), repeat)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--poses", type=int, default=100_000, help="poses per single-core measurement")
    p.add_argument("--chunk", type=int, default=4096, help="poses per batch / Dask task")
    p.add_argument("--grid", type=int, default=40, help="grid points per axis of the Dask run (N^3 poses)")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--quick", action="store_true", help="small sizes for a smoke run")
    p.add_argument("--threads", type=int, default=30, help="grid points per axis of the thread-scaling run")
    p.add_argument("--threads-only", action="store_true", help="only the local-thread scaling rows")
    p.add_argument("--baseline", type=Path, default=Path("/tmp/baseline"), help="baseline tree (numba)")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.quick:
        args.poses, args.grid, args.repeat = 8192, 16, 1
    robot = load_robot("copacabana")
    rng = np.random.default_rng(0)
    poses = np.zeros((args.poses, 6))
    poses[:, :2] = rng.uniform(-0.5, 0.5, (args.poses, 2))
    poses[:, 2] = rng.uniform(0.3, 2.0, args.poses)
    chunks = [poses[i:i + args.chunk] for i in range(0, args.poses, args.chunk)]
    if args.worker:  # thread scaling of the code base on sys.path, as JSON
        print(json.dumps(thread_scaling(robot, poses, args.chunk, args.threads, args.repeat)))
        return 0
    scaling = {"tree": thread_scaling(robot, poses, args.chunk, args.threads, args.repeat)}
    if (args.baseline / "src" / "cablerobot").is_dir():
        env = {**os.environ, "PYTHONPATH": str(args.baseline / "src")}
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--poses", str(args.poses),
               "--chunk", str(args.chunk), "--threads", str(args.threads), "--repeat", str(args.repeat)]
        res = subprocess.run(cmd, cwd=args.baseline, env=env, capture_output=True, text=True, check=True)
        scaling["baseline (numba)"] = json.loads(res.stdout.strip().splitlines()[-1])
    print(f"| local threads ({args.threads}^3 grid / {args.poses} poses, chunk {args.chunk}) | 1 thread (s) "
          "| 2 threads (s) | speed-up |")
    print("|---|---:|---:|---:|")
    for who, sc in scaling.items():
        for what in ("dask threads", "statics threads"):
            t1, t2 = sc[f"{what} 1"], sc[f"{what} 2"]
            name = "compute_workspace, Dask local threads" if what == "dask threads" else \
                "preload_forces on the chunks (statics only)"
            print(f"| {name}: {who} | {t1:.3f} | {t2:.3f} | {t1 / t2:.2f}x |")
    print()
    print("Share of its free-running speed another Python thread keeps while one thread is inside the "
          "batch projection kernel (1 = GIL released, 0 = held): "
          + ", ".join(f"{who} {sc['gil share']:.2f}" for who, sc in scaling.items()))
    load = ""
    if os.name != "nt":
        load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    print(f"machine: {os.cpu_count()} cores; {load}\n")
    if args.threads_only:
        return 0
    # warm-up (imports, caches)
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
            compute_workspace(robot, warm, [0.5], client=client, chunk=16)  # imports in the workers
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
