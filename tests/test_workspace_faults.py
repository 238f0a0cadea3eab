"""A Dask worker killed (``kill -9``) in the middle of a streamed workspace run costs only its chunks.

The test starts a real cluster as a user would (``dask scheduler --scheduler-file``
and two ``dask worker --no-nanny`` processes), kills the worker that is busy once
the first chunks are written, and compares the finished result with the
single-process in-memory run: exactly equal.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from cablerobot import load_robot
from cablerobot.analysis import WorkspaceGrid, compute_workspace
from cablerobot.analysis.workspace_run import run_workspace

distributed = pytest.importorskip("distributed")

FIELDS = ("valid", "feasible", "margin", "stiffness", "power", "forces")


def _dask(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "dask", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)


def _wait_for_scheduler_file(path, timeout: float = 30.0) -> None:
    """Until the scheduler has written its address (the file is not written atomically)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            if json.loads(path.read_text()).get("address"):
                return
        except (OSError, ValueError):
            pass
        time.sleep(0.05)
    raise TimeoutError(f"no scheduler address in {path} after {timeout} s")


@pytest.mark.slow
def test_worker_killed_mid_run_result_unchanged(tmp_path):
    robot = load_robot("copacabana")
    grid = WorkspaceGrid.from_bounds(robot, [(-0.4, 1.6, 20), (-0.5, 0.5, 10), (0.4, 2.2, 12)],
                                     [[0.0, 0.0, 0.0], [0.15, 0.0, -0.2]])  # 4800 poses, 30 chunks
    etas, chunk = [0.0, 1.0], 160
    ref = compute_workspace(robot, grid, etas, chunk=chunk, payload_mass=2.0, scheduler="sync")
    sched_file = tmp_path / "scheduler.json"
    procs = [_dask("scheduler", "--scheduler-file", str(sched_file), "--host", "127.0.0.1", "--port", "0",
                   "--no-dashboard")]
    try:
        _wait_for_scheduler_file(sched_file)
        workers = [_dask("worker", "--scheduler-file", str(sched_file), "--nthreads", "1", "--no-nanny",
                         "--no-dashboard", "--host", "127.0.0.1", "--name", f"w{i}") for i in range(2)]
        procs += workers
        with distributed.Client(scheduler_file=str(sched_file), timeout=30) as client:
            client.wait_for_workers(2, timeout=30)
            pids = client.run(os.getpid)  # worker address -> pid
            by_pid = {p.pid: p for p in workers}
            assert set(pids.values()) == set(by_pid)
            written: list[int] = []
            killed: dict[str, int] = {}

            def progress(n: int) -> None:
                written.append(n)
                if killed or sum(written) < 2:
                    return
                processing = client.processing()  # one snapshot: worker -> its tasks
                busy = [a for a, keys in processing.items() if keys and a in pids]
                if busy:
                    victim = busy[0]
                    killed["tasks"] = len(processing[victim])
                    os.kill(pids[victim], signal.SIGKILL)
                    killed["pid"] = pids[victim]

            res = run_workspace(robot, grid, etas, tmp_path / "run", chunk=chunk, payload_mass=2.0,
                                client=client, progress=progress)
            client.shutdown()  # scheduler and the remaining worker close
        assert killed and killed["tasks"] >= 1, "no worker was busy when the first chunks arrived"
        assert by_pid[killed["pid"]].wait(timeout=10) == -signal.SIGKILL
        assert sum(written) == res.info["chunks"] == res.info["chunks_computed"] == 30
        assert res.info["workers"] == 1
        for name in FIELDS:
            assert np.array_equal(getattr(ref, name), getattr(res, name), equal_nan=True), name
    finally:  # our own processes: SIGTERM, then SIGKILL after 2 s (a worker may wait for the scheduler)
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=2)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)
