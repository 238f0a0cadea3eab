"""Workspace maps at scale (issue 13): throughput, peak memory vs grid size, resume and worker-loss cost.

Run from the project root::

    .venv/bin/python benchmarks/workspace_scale.py            # about 8 min (up to 10^7 poses)
    .venv/bin/python benchmarks/workspace_scale.py --quick    # under a minute (up to 10^6 poses)

Rows (copacabana, gravity only, ``--eta`` 0.5, interior box x, y in [-0.5, 0.5],
z in [0.3, 2.0], zero orientation, chunks of 4096 poses, all through
:func:`cablerobot.analysis.run_workspace` into a temporary folder):

1. poses/s on 1 and 2 local threads, with and without fsync per chunk, and on a
   ``distributed.LocalCluster`` of 1 and 2 single-threaded worker processes
   (cluster start-up and the workers' first import excluded);
2. peak memory vs grid size, ``--no-forces`` (``keep_forces=False``): one fresh
   process per size; the rise of the peak RSS (``ru_maxrss``) over the baseline
   after imports and a warm-up, next to what the in-memory ``compute_workspace``
   needs (its result arrays; measured up to 10^6 poses);
3. resume: a run interrupted at half (``stop_after``) and resumed, against one
   uninterrupted run; and resuming a finished run (verification + assembly only);
4. worker loss: a cluster started as a user would (``dask scheduler`` + two
   ``dask worker --no-nanny`` processes), one worker killed with SIGKILL after a
   quarter of the chunks, against the same run without a kill.

BLAS threads are pinned to one. Prints a markdown table.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from cablerobot import load_robot  # noqa: E402
from cablerobot.analysis import WorkspaceGrid, run_workspace  # noqa: E402
from cablerobot.analysis.workspace import format_bytes, result_bytes_per_pose  # noqa: E402
from cablerobot.analysis.workspace_run import WorkspaceInterrupted  # noqa: E402

CHUNK = 4096


def make_grid(robot, n: int) -> WorkspaceGrid:
    """About ``n`` poses in the interior box (x, y: k points, z: n / k^2)."""
    k = max(2, round((n / 2.0) ** (1 / 3)))  # z axis twice as long as x, y
    kz = max(2, round(n / k**2))
    return WorkspaceGrid.from_bounds(robot, [(-0.5, 0.5, k), (-0.5, 0.5, k), (0.3, 2.0, kz)])


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


_MEMORY_SCRIPT = r"""
import json, os, resource, sys, tempfile, time
sys.path.insert(0, sys.argv[4])
from workspace_scale import make_grid
from cablerobot import load_robot
from cablerobot.analysis import WorkspaceGrid, compute_workspace, run_workspace
def peak_rss():
    # peak RSS of this process (bytes): VmHWM (reset by clear_refs, not inherited), else ru_maxrss
    try:
        for line in open("/proc/self/status"):
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
n, mode, eta = int(sys.argv[1]), sys.argv[2], float(sys.argv[3])
robot = load_robot("copacabana")
grid = make_grid(robot, n)
with tempfile.TemporaryDirectory(dir=sys.argv[5]) as d:
    run_workspace(robot, make_grid(robot, 5000), [eta], d + "/warm", keep_forces=False, num_workers=2)
    compute_workspace(robot, make_grid(robot, 5000), [eta], keep_forces=False, num_workers=2)
    try:  # Linux: reset the peak RSS to the current one (a transient peak of the imports hides nothing)
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
    except OSError:
        pass
    base = peak_rss()
    t0 = time.perf_counter()
    if mode == "stream":
        res = run_workspace(robot, grid, [eta], d + "/run", keep_forces=False, num_workers=2)
        disk = sum(f.stat().st_size for f in os.scandir(d + "/run/chunks")) + sum(
            f.stat().st_size for f in os.scandir(d + "/run/arrays"))
    else:
        res = compute_workspace(robot, grid, [eta], keep_forces=False, num_workers=2)
        disk = 0
    dt = time.perf_counter() - t0
    share = float(res.feasible.mean())
    peak = peak_rss()
print(json.dumps({"poses": grid.size, "base": base, "peak": peak, "seconds": dt, "disk": disk,
                  "share": share}))
"""


def memory_row(n: int, mode: str, eta: float, tmp: str) -> dict:
    out = subprocess.run([sys.executable, "-c", _MEMORY_SCRIPT, str(n), mode, str(eta),
                          str(Path(__file__).parent), tmp], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _cluster(tmp: Path, n_workers: int):
    tmp.mkdir(parents=True, exist_ok=True)
    sched_file = tmp / "scheduler.json"
    def dask(*args):
        return subprocess.Popen([sys.executable, "-m", "dask", *args], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, start_new_session=True)
    procs = [dask("scheduler", "--scheduler-file", str(sched_file), "--host", "127.0.0.1", "--port", "0",
                  "--no-dashboard")]
    while True:  # until the scheduler has written its address (the file is not written atomically)
        try:
            if json.loads(sched_file.read_text()).get("address"):
                break
        except (OSError, ValueError):
            pass
        time.sleep(0.05)
    procs += [dask("worker", "--scheduler-file", str(sched_file), "--nthreads", "1", "--no-nanny",
                   "--no-dashboard", "--host", "127.0.0.1") for _ in range(n_workers)]
    return sched_file, procs


def _stop(procs) -> None:
    for p in reversed(procs):
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=3)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def worker_loss(robot, grid, eta: float, tmp: Path, kill: bool) -> dict:
    import distributed

    sched_file, procs = _cluster(tmp / ("kill" if kill else "nokill"), 2)
    try:
        with distributed.Client(scheduler_file=str(sched_file), timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
            pids = client.run(os.getpid)
            run_workspace(robot, make_grid(robot, 2 * CHUNK), [eta], tmp / "warm", client=client, force=True)
            n_chunks = -(-grid.size // CHUNK)
            state = {"done": 0, "lost": None}

            def progress(k: int) -> None:
                state["done"] += k
                if kill and state["lost"] is None and state["done"] >= n_chunks // 4:
                    processing = client.processing()
                    busy = [a for a, keys in processing.items() if keys and a in pids]
                    if busy:
                        state["lost"] = len(processing[busy[0]])
                        os.kill(pids[busy[0]], signal.SIGKILL)

            res, dt = _timed(lambda: run_workspace(robot, grid, [eta], tmp / "run", client=client, force=True,
                                                   progress=progress))
            client.shutdown()
        return {"seconds": dt, "in_flight_lost": state["lost"], "workers_end": res.info["workers"]}
    finally:
        _stop(procs)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller grids, up to 10^6 poses")
    ap.add_argument("--eta", type=float, default=0.5)
    ap.add_argument("--sizes", type=float, nargs="*", help="grid sizes for the memory rows")
    ap.add_argument("--only", choices=("throughput", "resume", "loss", "memory"), default=None,
                    help="run one group of rows only")
    ap.add_argument("--tmp", default=None, help="folder for the run directories (default: the system's)")
    args = ap.parse_args(argv)
    robot = load_robot("copacabana")
    eta = args.eta
    n_tp = 50_000 if args.quick else 200_000
    sizes = [int(s) for s in (args.sizes or ([1e5, 1e6] if args.quick else [1e5, 1e6, 1e7]))]
    tmp = Path(tempfile.mkdtemp(prefix="cr-scale-", dir=args.tmp))
    rows: list[tuple[str, str]] = []
    try:
        grid = make_grid(robot, n_tp)
        run_workspace(robot, make_grid(robot, 2 * CHUNK), [eta], tmp / "warm", num_workers=2)
        want = (lambda group: args.only in (None, group))  # noqa: E731
        for w in ((1, 2) if want("throughput") else ()):
            for fs in (True, False):
                _, dt = _timed(lambda w=w, fs=fs: run_workspace(robot, grid, [eta], tmp / "t", num_workers=w,
                                                                force=True, fsync=fs))
                rows.append((f"threads: {w} worker(s), fsync {'on' if fs else 'off'}, {grid.size:,} poses",
                             f"{grid.size / dt:,.0f} poses/s ({dt:.2f} s)"))
        import distributed

        for w in ((1, 2) if want("throughput") else ()):
            with distributed.LocalCluster(n_workers=w, threads_per_worker=1, processes=True,
                                          dashboard_address=None) as cl, distributed.Client(cl) as client:
                run_workspace(robot, make_grid(robot, 2 * CHUNK * w), [eta], tmp / "warm", client=client,
                              force=True)
                _, dt = _timed(lambda c=client: run_workspace(robot, grid, [eta], tmp / "t", client=c,
                                                              force=True))
            rows.append((f"LocalCluster: {w} worker process(es), {grid.size:,} poses",
                         f"{grid.size / dt:,.0f} poses/s ({dt:.2f} s)"))
        if want("resume"):
            rows += resume_rows(robot, grid, eta, tmp)
        if want("loss"):
            base = worker_loss(robot, grid, eta, tmp, kill=False)
            lost = worker_loss(robot, grid, eta, tmp, kill=True)
            rows.append((f"worker loss: 2 `dask worker`, no kill / one killed at 25 % ({grid.size:,} poses)",
                         f"{base['seconds']:.2f} s / {lost['seconds']:.2f} s, {lost['in_flight_lost']} "
                         f"chunk(s) in flight on the killed worker, {lost['workers_end']} worker(s) at the "
                         "end"))
        for n in (sizes if want("memory") else ()):
            s = memory_row(n, "stream", eta, str(tmp))
            need = result_bytes_per_pose(robot, 1, keep_forces=False) * s["poses"]
            text = (f"rise {format_bytes(s['peak'] - s['base'])} (peak {format_bytes(s['peak'])}), "
                    f"{s['poses'] / s['seconds']:,.0f} poses/s, disk {format_bytes(s['disk'])}")
            if n <= 1_000_000:
                m = memory_row(n, "memory", eta, str(tmp))
                text += (f"; in-memory compute_workspace: rise {format_bytes(m['peak'] - m['base'])} "
                         f"(its result arrays {format_bytes(need)})")
            rows.append((f"peak memory, {s['poses']:,} poses, --no-forces, 2 threads", text))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print("| case | figure |\n|---|---|")
    for a, b in rows:
        print(f"| {a} | {b} |")


def resume_rows(robot, grid, eta: float, tmp: Path) -> list[tuple[str, str]]:
    rows = []
    half = -(-grid.size // CHUNK) // 2
    _, t_full = _timed(lambda: run_workspace(robot, grid, [eta], tmp / "r0", num_workers=2))

    def interrupted() -> None:
        try:
            run_workspace(robot, grid, [eta], tmp / "r1", num_workers=2, stop_after=half)
        except WorkspaceInterrupted:
            pass
        run_workspace(robot, grid, [eta], tmp / "r1", num_workers=2, resume=True)

    _, t_split = _timed(interrupted)
    _, t_again = _timed(lambda: run_workspace(robot, grid, [eta], tmp / "r1", num_workers=2, resume=True))
    rows.append((f"resume: uninterrupted / interrupted at half + resumed ({grid.size:,} poses)",
                 f"{t_full:.2f} s / {t_split:.2f} s (overhead {100 * (t_split / t_full - 1):+.0f} %)"))
    rows.append(("resume of a finished run (verify + assemble only)",
                 f"{t_again:.2f} s ({100 * t_again / t_full:.0f} % of the run)"))
    return rows


if __name__ == "__main__":
    main()
