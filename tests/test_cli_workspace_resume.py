"""``cablerobot workspace`` streamed and resumable (issue 13): SIGINT + ``--resume``, corrupt chunks,
run-key mismatch, ``--resume`` without a run, the large-grid export rule, the free-disk check.

Reference: an uninterrupted run of the same command into another folder; every array of
``workspace.npz`` must be equal (dtype, shape, values, NaN equal to NaN) and ``summary.json``
equal but for the timing and bookkeeping fields of ``info``.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from collections import namedtuple
from pathlib import Path

import numpy as np
import pytest

import cablerobot.cli.workspace as ws_cli
from cablerobot.cli.main import main

# 2 orientations x 27 positions = 54 poses, 11 chunks of 5 (the last one of 4)
ARGS = ["--grid", "-0.4", "1.6", "3", "-0.4", "0.4", "3", "0.5", "1.7", "3", "--orientations", "0,0,0",
        "0,0,10", "--degrees", "--eta", "0.2", "0.8", "--payload", "1.0", "--chunk", "5", "--no-figures"]
CHUNKS = 11
#: info fields that differ between an interrupted + resumed run and an uninterrupted one
RUN_FIELDS = {"seconds_compute", "seconds_assemble", "poses_per_second", "seconds_per_pose",
              "chunks_computed", "chunks_reused", "chunks_recomputed", "poses_computed", "run_dir"}


def _main(capsys, *argv):
    rc = main(["workspace", *argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return rc, out, err


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "ws"
    assert main(["workspace", *ARGS, "--no-progress", "--out", str(out)]) == 0
    return out


def _summary(path: Path) -> dict:
    s = json.loads((path / "summary.json").read_text())
    s["info"] = {k: v for k, v in s["info"].items() if k not in RUN_FIELDS}
    return s


def _same_outputs(a: Path, b: Path) -> None:
    with np.load(a / "workspace.npz") as za, np.load(b / "workspace.npz") as zb:
        assert sorted(za.files) == sorted(zb.files)
        for k in za.files:
            x, y = za[k], zb[k]
            assert x.dtype == y.dtype and x.shape == y.shape, k
            assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), k
    assert _summary(a) == _summary(b)
    for f in sorted(p.name for p in a.glob("*.stl")):
        assert (a / f).read_bytes() == (b / f).read_bytes(), f


def test_sigint_then_resume_equals_uninterrupted(reference, tmp_path, capsys):
    out = tmp_path / "ws"
    env = dict(os.environ, **{ws_cli.CHUNK_DELAY_ENV: "0.4"})
    proc = subprocess.Popen([sys.executable, "-m", "cablerobot.cli.main", "workspace", *ARGS, "--no-progress",
                             "--out", str(out)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    log = out / "run" / "chunks.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if log.is_file() and log.read_text().count("\n") >= 2:
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert err.startswith("cablerobot: interrupted: ") and f"of {CHUNKS} chunks are saved in" in err
    saved = int(err.split("interrupted: ")[1].split(" of ")[0])
    assert 2 <= saved < CHUNKS and log.read_text().count("\n") == saved
    assert not (out / "workspace.npz").exists()
    cmd = shlex.split(err.split("resume with: ")[1].strip())
    assert cmd[:2] == ["cablerobot", "workspace"] and cmd[-1] == "--resume" and "--force" not in cmd
    rc, text, err = _main(capsys, *cmd[2:])
    assert rc == 0, err
    assert f"chunks: {CHUNKS - saved} computed, {saved} reused, 0 recomputed" in text
    _same_outputs(reference, out)


def test_corrupt_chunk_is_recomputed_on_resume(reference, tmp_path, capsys):
    out = tmp_path / "ws"
    shutil.copytree(reference, out)
    chunk = out / "run" / "chunks" / "chunk-000004.npz"
    data = bytearray(chunk.read_bytes())
    data[len(data) // 2] ^= 0xFF
    chunk.write_bytes(bytes(data))
    rc, text, err = _main(capsys, *ARGS, "--no-progress", "--out", str(out), "--resume")
    assert rc == 0, err
    assert f"chunks: 1 computed, {CHUNKS - 1} reused, 1 recomputed" in text
    _same_outputs(reference, out)


def test_resume_with_other_options_is_one_line_error(reference, tmp_path, capsys):
    out = tmp_path / "ws"
    shutil.copytree(reference, out)
    argv = [*ARGS, "--no-progress", "--out", str(out), "--resume"]
    argv[argv.index("--eta") + 1:argv.index("--eta") + 3] = ["0.3"]
    rc, _, err = _main(capsys, *argv)
    assert rc == 2 and err.count("\n") == 1
    assert "cannot resume" in err and "etas ([0.3] now, [0.2, 0.8] in the folder)" in err


def test_resume_needs_a_run_and_excludes_force(reference, tmp_path, capsys):
    missing = tmp_path / "missing"
    rc, _, err = _main(capsys, *ARGS, "--out", str(missing), "--resume")
    assert rc == 2 and err.count("\n") == 1 and "no run to continue" in err and not missing.exists()
    empty = tmp_path / "empty"
    empty.mkdir()
    rc, _, err = _main(capsys, *ARGS, "--out", str(empty), "--resume")
    assert rc == 2 and "is empty" in err
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("x")
    rc, _, err = _main(capsys, *ARGS, "--out", str(other), "--resume")
    assert rc == 2 and err.count("\n") == 1 and "holds no resumable run" in err
    rc, _, err = _main(capsys, *ARGS, "--out", str(reference), "--resume", "--force")
    assert rc == 2 and "not both" in err
    rc, _, err = _main(capsys, *ARGS, "--out", str(reference))  # a run there: name both ways out
    assert rc == 2 and "--resume" in err and "--force" in err


def test_large_grid_writes_only_npy_unless_exported(reference, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(ws_cli, "EXPORT_MAX_POSES", 20)
    out = tmp_path / "big"
    rc, text, err = _main(capsys, *ARGS, "--no-progress", "--no-mesh", "--out", str(out))
    assert rc == 0, err
    assert not (out / "workspace.npz").exists() and not (out / "workspace.parquet").exists()
    assert (out / "summary.json").is_file() and "--export npz,parquet" in text
    ref = np.load(reference / "workspace.npz")
    for name in ("feasible", "margin", "forces", "valid"):
        arr = np.load(out / "run" / "arrays" / f"{name}.npy", mmap_mode="r")
        assert np.array_equal(arr, ref[name], equal_nan=arr.dtype.kind == "f"), name
    assert _summary(out)["per_eta"] == _summary(reference)["per_eta"]
    out2 = tmp_path / "big2"
    rc, text, err = _main(capsys, *ARGS, "--no-progress", "--no-mesh", "--export", "npz", "--out", str(out2))
    assert rc == 0, err
    assert (out2 / "workspace.npz").is_file() and not (out2 / "workspace.parquet").exists()
    rc, _, err = _main(capsys, *ARGS, "--export", "csv", "--out", str(tmp_path / "bad"))
    assert rc == 2 and "--export" in err


def test_free_disk_check_refuses_before_work(tmp_path, capsys, monkeypatch):
    Usage = namedtuple("Usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda path: Usage(10**6, 10**6 - 1000, 1000))
    out = tmp_path / "ws"
    rc, _, err = _main(capsys, *ARGS, "--no-progress", "--out", str(out))
    assert rc == 2 and err.count("\n") == 1
    assert "of disk" in err and "1 kB free" in err and "--force-large" in err and not out.exists()
    rc, _, err = _main(capsys, *ARGS, "--no-progress", "--no-mesh", "--force-large", "--out", str(out))
    assert rc == 0 and "of disk" in err and (out / "run" / "arrays" / "feasible.npy").is_file()


def test_estimate_names_chunks_memory_and_disk(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(ws_cli, "ESTIMATE_MIN_POSES", 10)
    rc, text, err = _main(capsys, *ARGS, "--no-progress", "--no-mesh", "--out", str(tmp_path / "ws"))
    assert rc == 0, err
    line = text.splitlines()[0]
    assert line.startswith(f"estimate: 54 poses x 2 eta in {CHUNKS} chunks of 5")
    assert "memory-mapped" in line and "disk about" in line and "chunks in flight" in line


def test_compute_workspace_out_dir_equals_in_memory(tmp_path):
    from cablerobot import load_robot
    from cablerobot.analysis import WorkspaceGrid, compute_workspace
    from cablerobot.analysis.workspace_run import WorkspaceInterrupted

    robot = load_robot("copacabana")
    grid = WorkspaceGrid.from_bounds(robot, [(-0.5, 1.5, 4), (-0.5, 0.5, 3), (0.5, 2.0, 3)])
    kw = {"kind": "wrench-set", "wrench_set": np.array([[5.0, 0, 0, 0, 0, 0], [-5.0, 0, 0, 0, 0, 1.0]]),
          "interference": 0.0, "chunk": 7}
    ref = compute_workspace(robot, grid, [0.0, 0.5], **kw)
    with pytest.raises(WorkspaceInterrupted):
        compute_workspace(robot, grid, [0.0, 0.5], out_dir=tmp_path, **kw, progress=_stop_after(2))
    seen: list[int] = []
    res = compute_workspace(robot, grid, [0.0, 0.5], out_dir=tmp_path, resume=True, progress=seen.append,
                            progress_poses=True, **kw)
    # the reused poses first (2 chunks), then each computed chunk's poses
    assert len(seen) == 1 + res.info["chunks"] - 2 and sum(seen) == grid.size and seen[0] >= 2
    assert res.kind == ref.kind and np.array_equal(res.wrench_set, ref.wrench_set)
    assert {k: res.info[k] for k in ref.info} == ref.info
    assert res.info["chunks_reused"] == 2
    for name in ("valid", "feasible", "margin", "stiffness", "power", "forces", "set_feasible",
                 "capacity_margin", "interference_free", "feasible_without_interference"):
        a, b = getattr(ref, name), getattr(res, name)
        assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), name


def _stop_after(n: int):
    count = [0]

    def progress(k: int) -> None:
        count[0] += 1
        if count[0] >= n:
            raise KeyboardInterrupt  # as Ctrl-C would, after n chunks
    return progress
