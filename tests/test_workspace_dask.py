"""The workspace on Dask: local threads, the synchronous scheduler and a distributed cluster agree exactly."""

from __future__ import annotations

import numpy as np
import pytest

from cablerobot import load_robot
from cablerobot.analysis import SchedulerError, WorkspaceGrid, compute_workspace, connect_scheduler

distributed = pytest.importorskip("distributed")

FIELDS = ("valid", "feasible", "margin", "stiffness", "power", "forces")


@pytest.fixture(scope="module")
def setup():
    robot = load_robot("copacabana")
    # reaches outside the feasible region on purpose (x up to 1.6 m), two orientations
    grid = WorkspaceGrid.from_bounds(robot, [(-0.4, 1.6, 6), (-0.5, 0.5, 3), (0.4, 2.2, 4)],
                                     [[0.0, 0.0, 0.0], [0.15, 0.0, -0.2]])
    return robot, grid


def _same(a, b):
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        assert np.array_equal(x, y, equal_nan=True), name


def test_local_schedulers_agree_and_report_progress(setup):
    robot, grid = setup
    calls = []
    a = compute_workspace(robot, grid, [0.0, 1.0], chunk=17, progress=calls.append)
    assert sum(calls) == a.info["chunks"] == -(-grid.size // 17)
    b = compute_workspace(robot, grid, [0.0, 1.0], chunk=17, scheduler="sync")
    _same(a, b)
    assert a.feasible.any() and not a.feasible.all()  # the grid crosses the workspace border


@pytest.mark.parametrize("processes", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_distributed_cluster_gives_identical_results(setup, processes):
    robot, grid = setup
    local = compute_workspace(robot, grid, [0.0, 0.5, 1.0], payload_mass=2.0, chunk=29)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=processes,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        calls = []
        remote = compute_workspace(robot, grid, [0.0, 0.5, 1.0], payload_mass=2.0, chunk=29, client=client,
                                   progress=calls.append)
        assert sum(calls) == remote.info["chunks"]
        assert remote.info["workers"] == 2
        _same(local, remote)
        by_address = compute_workspace(robot, grid, [0.0, 0.5, 1.0], payload_mass=2.0, chunk=29,
                                       client=cluster.scheduler_address)
        _same(local, by_address)


def test_unreachable_scheduler_is_a_clear_error(setup):
    robot, grid = setup
    with pytest.raises(SchedulerError, match=r"cannot reach the Dask scheduler at 'tcp://127.0.0.1:9'"):
        connect_scheduler("tcp://127.0.0.1:9", timeout=0.5)
    with pytest.raises(SchedulerError, match="cannot reach"):
        compute_workspace(robot, grid, [0.5], client="tcp://127.0.0.1:9", connect_timeout=0.5)


def test_bad_options(setup):
    robot, grid = setup
    with pytest.raises(ValueError, match="scheduler must be one of"):
        compute_workspace(robot, grid, [0.5], scheduler="processes")
    with pytest.raises(ValueError, match="chunk must be a positive integer"):
        compute_workspace(robot, grid, [0.5], chunk=0)
    with pytest.raises(ValueError, match=r"eta must lie in \[0, 1\]"):
        compute_workspace(robot, grid, [1.5])
    with pytest.raises(ValueError, match="non-empty"):
        compute_workspace(robot, grid, [])
    with pytest.raises(ValueError, match=r"f_min=700.0 N must be below f_max=50.0 N"):
        compute_workspace(robot, grid, [0.5], f_min=700.0, f_max=50.0)
    with pytest.raises(ValueError, match="payload mass"):
        compute_workspace(robot, grid, [0.5], payload_mass=-1.0)
