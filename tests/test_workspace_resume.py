"""Streamed, resumable workspace runs (issue 13): interrupt + resume, corrupt chunks, run keys, memory.

Reference: an uninterrupted in-memory :func:`compute_workspace` with the same chunk
size; every array must be exactly equal (NaN equal to NaN).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from cablerobot import load_robot
from cablerobot.analysis import WorkspaceGrid, compute_workspace
from cablerobot.analysis.chunk_store import LOG, ChunkStore
from cablerobot.analysis.workspace_run import WorkspaceInterrupted, run_workspace
from cablerobot.errors import ScenarioError

FIELDS = ("valid", "feasible", "margin", "stiffness", "power", "forces", "oracle", "oracle_margin")
ETAS = [0.0, 0.5, 1.0]
CHUNK = 17


@pytest.fixture(scope="module")
def setup():
    robot = load_robot("copacabana")
    # crosses the workspace border (x up to 1.6 m), two orientations; 144 poses = 9 chunks of 17
    grid = WorkspaceGrid.from_bounds(robot, [(-0.4, 1.6, 6), (-0.5, 0.5, 3), (0.4, 2.2, 4)],
                                     [[0.0, 0.0, 0.0], [0.15, 0.0, -0.2]])
    ref = compute_workspace(robot, grid, ETAS, chunk=CHUNK, payload_mass=2.0, scheduler="sync")
    assert ref.feasible.any() and not ref.feasible.all()
    return robot, grid, ref


def _same(a, b) -> None:
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        if x is None or y is None:
            assert x is None and y is None, name
            continue
        assert x.shape == y.shape and x.dtype == y.dtype, name
        assert np.array_equal(x, y, equal_nan=True), name
    assert np.array_equal(a.etas, b.etas) and a.payload_mass == b.payload_mass
    assert np.array_equal(a.f_min, b.f_min) and np.array_equal(a.f_max, b.f_max)


def test_interrupt_then_resume_equals_uninterrupted(setup, tmp_path):
    robot, grid, ref = setup
    n_chunks = -(-grid.size // CHUNK)
    calls: list[int] = []
    with pytest.raises(WorkspaceInterrupted, match=r"3 of 9 chunks are saved .*--resume") as exc:
        run_workspace(robot, grid, ETAS, tmp_path, chunk=CHUNK, payload_mass=2.0, stop_after=3,
                      progress=calls.append)
    assert isinstance(exc.value, KeyboardInterrupt) and exc.value.done == 3
    assert len((tmp_path / LOG).read_text().splitlines()) == 3
    res = run_workspace(robot, grid, ETAS, tmp_path, chunk=CHUNK, payload_mass=2.0, resume=True,
                        progress=calls.append)
    assert sum(calls) == n_chunks + 3  # 3 written, then 3 reused + 6 written
    stats = (res.info["chunks_reused"], res.info["chunks_computed"], res.info["chunks_recomputed"])
    assert stats == (3, 6, 0)
    assert res.info["poses_computed"] == grid.size - 3 * CHUNK
    assert res.info["seconds_per_pose"] > 0 and res.info["poses_per_second"] > 0
    json.dumps(res.info)  # goes into summary.json as it is
    _same(ref, res)
    assert isinstance(res.feasible, np.memmap) and not res.feasible.flags.writeable
    assert res.total_orientation_feasible.shape == (3, *grid.shape[1:])
    # a finished run resumed again reuses everything and gives the same arrays
    again = run_workspace(robot, grid, ETAS, tmp_path, chunk=CHUNK, payload_mass=2.0, resume=True)
    assert (again.info["chunks_reused"], again.info["chunks_computed"]) == (n_chunks, 0)
    _same(ref, again)


def test_open_field_set_without_forces_with_oracle(setup, tmp_path):
    robot, grid, _ = setup
    ref = compute_workspace(robot, grid, [0.5], chunk=40, keep_forces=False, verify=True)
    res = run_workspace(robot, grid, [0.5], tmp_path, chunk=40, keep_forces=False, verify=True, num_workers=1)
    assert res.forces is None and res.oracle is not None
    _same(ref, res)


@pytest.mark.parametrize("sig", ["SIGKILL", "SIGINT"])
def test_killed_process_resumes(setup, tmp_path, sig):
    """A real ``kill -9`` (or Ctrl-C: SIGINT) of the computing process in the middle of the run."""
    robot, grid, ref = setup
    script = textwrap.dedent(f"""
        import os, signal, sys
        from cablerobot import load_robot
        from cablerobot.analysis import WorkspaceGrid
        from cablerobot.analysis.workspace_run import WorkspaceInterrupted, run_workspace
        robot = load_robot("copacabana")
        grid = WorkspaceGrid.from_bounds(robot, [(-0.4, 1.6, 6), (-0.5, 0.5, 3), (0.4, 2.2, 4)],
                                         [[0.0, 0.0, 0.0], [0.15, 0.0, -0.2]])
        done = []
        def progress(n):
            done.append(n)
            if sum(done) == 4:
                os.kill(os.getpid(), signal.{sig})
        try:
            run_workspace(robot, grid, {ETAS!r}, {str(tmp_path)!r}, chunk={CHUNK}, payload_mass=2.0,
                          progress=progress, num_workers=1)
        except WorkspaceInterrupted as exc:
            print(exc)
            sys.exit(130)
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    if sig == "SIGKILL":
        assert proc.returncode == -9, proc.stderr
    else:
        assert proc.returncode == 130, proc.stderr
        assert "of 9 chunks are saved" in proc.stdout and "--resume" in proc.stdout
    res = run_workspace(robot, grid, ETAS, tmp_path, chunk=CHUNK, payload_mass=2.0, resume=True)
    assert res.info["chunks_reused"] >= 4
    _same(ref, res)


def test_corrupt_chunk_and_torn_log_are_recomputed(setup, tmp_path):
    robot, grid, ref = setup
    with pytest.raises(WorkspaceInterrupted):
        run_workspace(robot, grid, ETAS, tmp_path, chunk=CHUNK, payload_mass=2.0, stop_after=5, num_workers=1)
    log = tmp_path / LOG
    lines = log.read_text().splitlines()
    records = [json.loads(line) for line in lines]
    # flip bytes in the middle of the second recorded chunk file (size unchanged)
    bad = tmp_path / "chunks" / records[1]["name"]
    data = bytearray(bad.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 8] = bytes(b ^ 0xFF for b in data[mid:mid + 8])
    bad.write_bytes(bytes(data))
    # tear the last log line as a kill during its write would
    log.write_text("\n".join(lines[:-1]) + "\n" + lines[-1][: len(lines[-1]) // 2])
    # a stray temporary file and an unrecorded chunk file (killed between rename and log) are ignored
    (tmp_path / "chunks" / ".chunk-000008.npz.tmp-1-abc").write_bytes(b"partial")
    (tmp_path / "chunks" / "chunk-000008.npz").write_bytes(b"not a chunk")
    res = run_workspace(robot, grid, ETAS, tmp_path, chunk=CHUNK, payload_mass=2.0, resume=True)
    assert res.info["chunks_recomputed"] == 1  # the corrupted one
    assert res.info["chunks_reused"] == 3  # 5 written, 1 corrupt, 1 torn record
    assert res.info["chunks_computed"] == res.info["chunks"] - 3
    _same(ref, res)
    assert log.read_text().endswith("\n")  # the torn line was cut off, the new records are whole lines
    assert all(json.loads(line) for line in log.read_text().splitlines())


def test_run_key_mismatch_and_force_rule(setup, tmp_path):
    robot, grid, _ = setup
    with pytest.raises(WorkspaceInterrupted):
        run_workspace(robot, grid, ETAS, tmp_path, chunk=CHUNK, stop_after=1)
    etas_differ = r"differs .* in etas \(\[0\.5\] now, \[0\.0, 0\.5, 1\.0\] in the folder\)"
    with pytest.raises(ScenarioError, match=etas_differ):
        run_workspace(robot, grid, [0.5], tmp_path, chunk=CHUNK, resume=True)
    with pytest.raises(ScenarioError, match=r"in chunk \(20 now, 17 in the folder\)"):
        run_workspace(robot, grid, ETAS, tmp_path, chunk=20, resume=True)
    other = WorkspaceGrid.from_bounds(robot, [(-0.4, 1.6, 6), (-0.5, 0.5, 3), (0.4, 2.2, 5)])
    with pytest.raises(ScenarioError, match=r"in grid \(shape \(1, 6, 3, 5\) now, shape \(2, 6, 3, 4\)"):
        run_workspace(robot, other, ETAS, tmp_path, chunk=CHUNK, resume=True)
    with pytest.raises(ScenarioError, match=r"in options"):
        run_workspace(robot, grid, ETAS, tmp_path, chunk=CHUNK, resume=True, payload_mass=1.0)
    planar = load_robot("planar4")
    pgrid = WorkspaceGrid.from_bounds(planar, [(-0.5, 0.5, 4), (-0.5, 0.5, 4)])
    with pytest.raises(ScenarioError, match=r"in grid .*, robot \('planar4', m=4 now, 'copacabana', m=8"):
        run_workspace(planar, pgrid, ETAS, tmp_path, chunk=CHUNK, resume=True)
    # a folder holding a run: refused without resume, started over with force
    held = r"holds a workspace run \(1 chunk\(s\) recorded\).*--resume.*--force"
    with pytest.raises(ScenarioError, match=held):
        run_workspace(robot, grid, ETAS, tmp_path, chunk=CHUNK)
    res = run_workspace(planar, pgrid, [0.5], tmp_path, chunk=CHUNK, force=True)
    assert res.info["chunks_reused"] == 0 and res.info["chunks_computed"] == res.info["chunks"]
    # two runs in one folder at once are refused
    store = ChunkStore.open(tmp_path / "x", {"a": 1}, [(0, 1)])
    try:
        with pytest.raises(ScenarioError, match="another workspace run"):
            ChunkStore.open(tmp_path / "x", {"a": 1}, [(0, 1)], resume=True)
    finally:
        store.close()


_MEMORY_SCRIPT = """
import json, resource, sys, tempfile
from cablerobot import load_robot
from cablerobot.analysis import WorkspaceGrid
from cablerobot.analysis.workspace_run import run_workspace
def peak_rss():
    # peak RSS of this process (bytes): VmHWM (reset by clear_refs, not inherited), else ru_maxrss
    try:
        for line in open("/proc/self/status"):
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
n, chunk = int(sys.argv[1]), int(sys.argv[2])
robot = load_robot("pointmass4")
k = round(n ** (1 / 3))
grid = WorkspaceGrid.from_bounds(robot, [(-0.9, 0.9, k), (-0.9, 0.9, k), (0.1, 0.9, n // (k * k))])
etas = [0.0, 0.5, 1.0]
small = WorkspaceGrid.from_bounds(robot, [(-0.5, 0.5, 8), (0, 0, 1), (0.5, 0.5, 1)])
with tempfile.TemporaryDirectory() as d:
    run_workspace(robot, small, etas, d + "/warm", chunk=chunk, num_workers=1)  # imports, caches
    try:  # Linux: reset the peak to the current RSS, so that a transient peak of the imports hides nothing
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
    except OSError:
        pass
    base = peak_rss()
    res = run_workspace(robot, grid, etas, d + "/run", chunk=chunk, num_workers=1)
    res.feasible.sum()  # a summary reads the memory maps
    peak = peak_rss()
print(json.dumps({"poses": grid.size, "chunks": res.info["chunks"], "rise": peak - base}))
"""


def test_memory_bounded_by_chunks_not_grid():
    """Peak RSS above the post-import baseline: a fixed bound for >= 20 chunks, flat for 4x more poses.

    Peak RSS is the kernel's high-water mark (``VmHWM``, reset to the current RSS after the
    warm-up through ``/proc/self/clear_refs``; elsewhere ``ru_maxrss``).

    The reference is what an in-memory run must hold: the grid-sized result arrays
    (88 B per pose for pointmass4 with 3 etas): the 4x grid's extra poses alone would
    need about 11 MB; the streamed run may grow by at most 2.5 MB.
    """
    chunk = 2048
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    procs = [subprocess.Popen([sys.executable, "-c", _MEMORY_SCRIPT, str(n), str(chunk)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
             for n in (20 * chunk, 80 * chunk)]
    out = []
    for p in procs:
        stdout, stderr = p.communicate(timeout=120)
        assert p.returncode == 0, stderr
        out.append(json.loads(stdout.strip().splitlines()[-1]))
    small, large = out
    assert small["chunks"] >= 20 and large["poses"] >= 3.9 * small["poses"]
    result_bytes = 88 * (large["poses"] - small["poses"])
    assert small["rise"] < 24e6, small  # a few chunks in flight + fixed overhead (measured about 8 MB)
    assert large["rise"] - small["rise"] < 2.5e6 < 0.25 * result_bytes, (small, large)


def test_chunk_store_paths_are_inside_the_folder(tmp_path):
    """A log line naming a file outside ``chunks/`` is ignored (never read or trusted)."""
    store = ChunkStore.open(tmp_path, {"a": 1}, [(0, 2)])
    store.write(0, {"valid": np.array([True, False])})
    store.close()
    rec = json.loads((tmp_path / LOG).read_text())
    (tmp_path / LOG).write_text(json.dumps({**rec, "name": "../manifest.json"}) + "\n")
    store = ChunkStore.open(tmp_path, {"a": 1}, [(0, 2)], resume=True)
    try:
        assert store.missing() == [0]
    finally:
        store.close()
    assert Path(tmp_path / "manifest.json").exists()


def test_every_returned_array_is_stored(setup, tmp_path, monkeypatch):
    """The field set is open: an array the evaluation returns beyond today's fields is stored and assembled
    (pose axis last, or last but one for ``forces``), listed in ``info["extra_arrays"]``."""
    import cablerobot.analysis.workspace_run as wr

    robot, grid, ref = setup
    real = wr._evaluate_range

    def with_extra(robot, grid, start, stop, etas, **kw):
        out = real(robot, grid, start, stop, etas, **kw)
        idx = np.arange(start, stop, dtype=np.int64)
        out["pose_index"] = np.stack([idx, -idx])  # (2, N): int64 kept as it is
        return out

    monkeypatch.setattr(wr, "_evaluate_range", with_extra)
    res = run_workspace(robot, grid, ETAS, tmp_path, chunk=CHUNK, payload_mass=2.0)
    _same(ref, res)
    extra = np.load(res.info["extra_arrays"]["pose_index"])
    expect = np.arange(grid.size).reshape(grid.shape)
    assert extra.dtype == np.int64 and np.array_equal(extra, np.stack([expect, -expect]))
