"""The workspace run store trusts nothing it did not create (issue 20, part 2 and the smaller items).

- symbolic links anywhere in a run folder are refused (one line, exit 2) with ``--resume`` and with
  ``--force``, and no byte outside the run folder changes (every file of a neighbour folder hashed
  before and after);
- a forged ``chunks.jsonl`` record (naming another chunk's file, with that file's sha256) is not
  trusted: the chunk is recomputed and the arrays equal an uninterrupted run's;
- a deeply nested ``manifest.json`` / log line / ``result.json`` gives one line, no traceback;
- a full disk names the file and says that ``--resume`` continues; the resume completes and equals
  an uninterrupted run; its up-front disk check asks only for the chunks still missing;
- the imports go one way: ``chunk_store`` <- ``workspace`` <- ``workspace_run``.
"""

from __future__ import annotations

import ast
import errno
import hashlib
import json
import os
import shutil
import subprocess
import sys
import textwrap
from collections import namedtuple
from pathlib import Path

import numpy as np
import pytest

import cablerobot
import cablerobot.analysis.chunk_store as cs
import cablerobot.cli.workspace as ws_cli
from cablerobot.analysis.chunk_store import LOG, SymlinkRefusedError, chunk_name, read_run, saved_chunk_bytes
from cablerobot.cli.main import main
from cablerobot.errors import ScenarioError

# 2 orientations x 27 positions = 54 poses, 11 chunks of 5 (the last one of 4)
ARGS = ["--grid", "-0.4", "1.6", "3", "-0.4", "0.4", "3", "0.5", "1.7", "3", "--orientations", "0,0,0",
        "0,0,10", "--degrees", "--eta", "0.2", "0.8", "--payload", "1.0", "--chunk", "5", "--no-figures",
        "--no-mesh", "--export", "none", "--no-progress"]
CHUNKS = 11
REFUSED = "is a symbolic link; refused"
#: chunks written in index order (a run with more threads finishes them in any order)
ONE_WORKER = ("--workers", "1")
PACKAGE = Path(cablerobot.__file__).resolve().parent


def _cli(capsys, out: Path, *extra: str) -> tuple[int, str, str]:
    rc = main(["workspace", *ARGS, "--out", str(out), *extra])
    text, err = capsys.readouterr()
    assert "Traceback" not in err and "Traceback" not in text
    return rc, text, err


def _arrays(run: Path) -> dict[str, np.ndarray]:
    return {f.stem: np.load(f, allow_pickle=False) for f in sorted((run / "arrays").glob("*.npy"))}


def _same_arrays(a: Path, b: Path) -> None:
    x, y = _arrays(a), _arrays(b)
    assert sorted(x) == sorted(y) and x
    for name in x:
        assert x[name].dtype == y[name].dtype and x[name].shape == y[name].shape, name
        assert np.array_equal(x[name], y[name], equal_nan=x[name].dtype.kind == "f"), name


def _tree_hashes(folder: Path) -> dict[str, str]:
    """sha256 of every file under ``folder`` (links listed by target text, never followed)."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(folder):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            rel = str(p.relative_to(folder))
            if p.is_symlink():
                out[rel] = "link:" + os.readlink(p)
            elif p.is_file():
                out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
            else:
                out[rel] = "dir"
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted CLI run (``DIR/run`` complete)."""
    out = tmp_path_factory.mktemp("ref") / "ws"
    assert main(["workspace", *ARGS, "--out", str(out)]) == 0
    assert len((out / "run" / LOG).read_text().splitlines()) == CHUNKS
    return out


# ------------------------------------------------------------------ symbolic links
def _plant(kind: str, ws: Path, neighbour: Path) -> Path:
    """Replace one part of the run folder ``ws/run`` by a link into ``neighbour``; returns the link."""
    run = ws / "run"
    if kind == "run":  # the run folder itself
        shutil.move(run, neighbour / "run")
        target, link = neighbour / "run", run
    elif kind == "chunks":  # the chunk folder, over the user's own files
        shutil.move(run / "chunks", neighbour / "chunks")
        (neighbour / "chunks" / "my-notes.txt").write_text("the user's file\n")
        target, link = neighbour / "chunks", run / "chunks"
    elif kind == "chunks.jsonl":  # a log with a torn last line and missing records: tempting to repair
        lines = (run / LOG).read_text().splitlines()
        (neighbour / "log.jsonl").write_text("\n".join(lines[:6]) + "\n" + lines[6][:30])
        (run / LOG).unlink()
        target, link = neighbour / "log.jsonl", run / LOG
    elif kind == "chunk file":  # a chunk file whose target has the recorded size and sha256
        shutil.move(run / "chunks" / chunk_name(3), neighbour / "mine.npz")
        target, link = neighbour / "mine.npz", run / "chunks" / chunk_name(3)
    elif kind in ("manifest.json", "result.json"):
        shutil.move(run / kind, neighbour / kind)
        target, link = neighbour / kind, run / kind
    elif kind == "arrays":
        shutil.move(run / "arrays", neighbour / "arrays")
        target, link = neighbour / "arrays", run / "arrays"
    elif kind == "array file":
        shutil.move(run / "arrays" / "feasible.npy", neighbour / "feasible.npy")
        target, link = neighbour / "feasible.npy", run / "arrays" / "feasible.npy"
    elif kind == "lock (dangling)":  # O_CREAT through it would create a file outside
        (run / "lock").unlink()
        target, link = neighbour / "created-by-lock", run / "lock"
    else:  # pragma: no cover
        raise AssertionError(kind)
    link.symlink_to(target, target_is_directory=target.is_dir())
    return link


KINDS = ["run", "chunks", "chunks.jsonl", "chunk file", "manifest.json", "result.json", "arrays",
         "array file", "lock (dangling)"]


@pytest.mark.parametrize("mode", ["--resume", "--force"])
@pytest.mark.parametrize("kind", KINDS)
def test_symlink_in_run_folder_is_refused_and_nothing_outside_changes(reference, tmp_path, capsys, kind,
                                                                     mode):
    ws, neighbour = tmp_path / "ws", tmp_path / "neighbour"
    shutil.copytree(reference, ws, symlinks=True)
    neighbour.mkdir()
    (neighbour / "precious.txt").write_text("not yours\n")
    link = _plant(kind, ws, neighbour)
    before = _tree_hashes(neighbour)
    rc, _, err = _cli(capsys, ws, mode)
    assert rc == 2, err
    assert err.count("\n") == 1 and err.startswith("cablerobot: error: ")
    assert REFUSED in err and str(link) in err, err
    assert _tree_hashes(neighbour) == before
    assert link.is_symlink()  # not removed either: the user decides


def test_symlink_refused_by_open_workspace_run(reference, tmp_path):
    from cablerobot.analysis.workspace_run import open_workspace_run

    assert open_workspace_run(reference).grid.size == 54  # the reference opens
    for kind in ("run", "result.json", "array file", "manifest.json", "chunks.jsonl"):
        ws, neighbour = tmp_path / kind / "ws", tmp_path / kind / "neighbour"
        shutil.copytree(reference, ws, symlinks=True)
        neighbour.mkdir()
        link = _plant(kind, ws, neighbour)
        with pytest.raises(SymlinkRefusedError, match=REFUSED) as exc:
            open_workspace_run(ws)
        assert str(link) in str(exc.value) and "\n" not in str(exc.value)


def test_force_replaces_a_regular_run_but_never_a_link(reference, tmp_path, capsys):
    # control: --force on an intact copy works, so the refusals above are about the links
    ws = tmp_path / "ws"
    shutil.copytree(reference, ws)
    rc, _, err = _cli(capsys, ws, "--force")
    assert rc == 0, err
    _same_arrays(ws / "run", reference / "run")


# ------------------------------------------------------------------ forged log records
def _interrupted(capsys, out: Path, stop_after: int, monkeypatch) -> None:
    """A CLI run stopped after ``stop_after`` chunk writes (as Ctrl-C would, exit 130)."""
    real = cs.ChunkStore.write
    count = {"n": 0}

    def write(self, index, arrays, seconds=float("nan")):
        if count["n"] >= stop_after:
            raise KeyboardInterrupt
        count["n"] += 1
        return real(self, index, arrays, seconds)

    monkeypatch.setattr(cs.ChunkStore, "write", write)
    rc, _, err = _cli(capsys, out, *ONE_WORKER)
    monkeypatch.setattr(cs.ChunkStore, "write", real)
    assert rc == 130, err
    assert len(read_run(out / "run")[1]) == stop_after


def test_forged_log_record_is_recomputed(reference, tmp_path, capsys, monkeypatch):
    out = tmp_path / "ws"
    _interrupted(capsys, out, 6, monkeypatch)
    log = out / "run" / LOG
    records = [json.loads(line) for line in log.read_text().splitlines()]
    by_index = {r["index"]: r for r in records}
    victim, donor = by_index[1], by_index[4]  # equal sizes (5 poses), different values
    a = np.load(out / "run" / "chunks" / victim["name"])
    b = np.load(out / "run" / "chunks" / donor["name"])
    assert any(not np.array_equal(a[k], b[k], equal_nan=True) for k in a.files)  # the forgery would show
    forged = dict(victim, name=donor["name"], sha256=donor["sha256"], bytes=donor["bytes"])
    text = log.read_text() + json.dumps(forged) + "\n"
    # and lines that are no valid record: out of range, a range not the chunk's, a foreign object
    text += json.dumps(dict(victim, index=CHUNKS + 3, name=chunk_name(CHUNKS + 3))) + "\n"
    text += json.dumps(dict(by_index[2], start=0, stop=5)) + "\n"
    text += '{"index": "0", "name": "chunk-000000.npz"}\n[1, 2]\n'
    log.write_text(text)
    _, recs = read_run(out / "run")
    assert 1 not in recs and 2 not in recs and set(recs) == {0, 3, 4, 5}  # read-only view distrusts them
    rc, text_out, err = _cli(capsys, out, "--resume")
    assert rc == 0, err
    assert "2 recomputed" in text_out  # chunks 1 and 2: their last records did not match their index
    _same_arrays(out / "run", reference / "run")


def test_record_file_name_must_be_derived_from_index(tmp_path):
    ranges = [(0, 5), (5, 10)]
    with cs.ChunkStore.open(tmp_path, {"x": 1}, ranges, fsync=False) as store:
        r0 = store.write(0, {"v": np.arange(5.0)})
        r1 = store.write(1, {"v": np.arange(5.0, 10.0)})
        assert store.check(r0) and store.check(r1)
        # chunk 1's record naming chunk 0's file, with that file's size and sha256
        forged = cs.dataclasses.replace(r1, name=r0.name, sha256=r0.sha256, bytes=r0.bytes)
        assert not store.check(forged)
        assert not store.check(cs.dataclasses.replace(r1, start=0, stop=5))  # not chunk 1's range
        assert not store.check(cs.dataclasses.replace(r1, index=2, name=chunk_name(2)))  # out of range
        assert not store.check(cs.dataclasses.replace(r1, name="../" + r1.name))
    with open(tmp_path / LOG, "a") as fh:
        fh.write(json.dumps(cs.dataclasses.asdict(forged)) + "\n")
    with cs.ChunkStore.open(tmp_path, {"x": 1}, ranges, resume=True, fsync=False) as store:
        assert store.missing() == [1] and store.recomputed == {1}  # the later, forged record wins: distrusted


# ------------------------------------------------------------------ deeply nested JSON
DEEP = "[" * 100_000 + "]" * 100_000


def test_nested_manifest_is_one_line(reference, tmp_path, capsys):
    ws = tmp_path / "ws"
    shutil.copytree(reference, ws)
    (ws / "run" / "manifest.json").write_text(DEEP)
    rc, _, err = _cli(capsys, ws, "--resume")
    assert rc == 2 and err.count("\n") == 1
    assert str(ws / "run" / "manifest.json") in err and "corrupt" in err and "RecursionError" not in err
    from cablerobot.analysis.workspace_run import open_workspace_run

    with pytest.raises(ScenarioError, match=r"manifest\.json: corrupt"):
        open_workspace_run(ws)


def test_nested_log_line_and_result_json(reference, tmp_path, capsys):
    from cablerobot.analysis.workspace_run import open_workspace_run

    ws = tmp_path / "ws"
    shutil.copytree(reference, ws)
    with open(ws / "run" / LOG, "a") as fh:
        fh.write(DEEP + "\n")
    assert open_workspace_run(ws).grid.size == 54  # a foreign log line is skipped
    (ws / "run" / "result.json").write_text(DEEP)
    with pytest.raises(ScenarioError, match=r"result\.json: corrupt .*nested too deeply") as exc:
        open_workspace_run(ws)
    assert "\n" not in str(exc.value)
    (ws / "run" / "result.json").write_text("[1, 2]")  # valid JSON, not an object
    with pytest.raises(ScenarioError, match=r"result\.json: corrupt"):
        open_workspace_run(ws)
    rc, _, err = _cli(capsys, ws, "--resume")  # resume writes result.json again
    assert rc == 0, err
    _same_arrays(ws / "run", reference / "run")
    assert open_workspace_run(ws).grid.size == 54


# ------------------------------------------------------------------ full disk
def _full_after(monkeypatch, writes: int) -> None:
    """Make the store's low-level write fail with ENOSPC after ``writes`` successful calls."""
    real = cs._write_all
    count = {"n": 0}

    def write_all(fd, data):
        if count["n"] >= writes:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))  # as os.write does: no file name
        count["n"] += 1
        return real(fd, data)

    monkeypatch.setattr(cs, "_write_all", write_all)


def test_disk_full_names_the_file_and_resume_completes(reference, tmp_path, capsys, monkeypatch):
    out = tmp_path / "ws"
    # manifest, then per chunk: file + log line; fail on the 5th chunk file
    _full_after(monkeypatch, 1 + 2 * 4)
    rc, _, err = _cli(capsys, out, *ONE_WORKER)
    monkeypatch.undo()
    assert rc == 2 and err.count("\n") == 1, err
    assert str(out / "run" / "chunks" / chunk_name(4)) in err, err
    assert "No space left on device" in err and "--resume" in err and "4 of 11 chunks are saved" in err
    assert not any(p.name.startswith(".") for p in (out / "run" / "chunks").iterdir())  # no temporary left
    assert not (out / "run" / "result.json").exists()
    rc, text, err = _cli(capsys, out, "--resume")
    assert rc == 0, err
    assert "7 computed, 4 reused" in text
    _same_arrays(out / "run", reference / "run")


def test_disk_full_on_the_log_line(reference, tmp_path, capsys, monkeypatch):
    out = tmp_path / "ws"
    _full_after(monkeypatch, 1 + 2 * 2 + 1)  # the 3rd chunk's file is written, its log line fails
    rc, _, err = _cli(capsys, out, *ONE_WORKER)
    monkeypatch.undo()
    assert rc == 2 and err.count("\n") == 1, err
    assert f"{out / 'run' / LOG}: No space left on device" in err and "--resume" in err
    rc, _, err = _cli(capsys, out, "--resume")
    assert rc == 0, err
    _same_arrays(out / "run", reference / "run")


@pytest.mark.skipif(not hasattr(os, "setrlimit") and sys.platform != "linux", reason="needs RLIMIT_FSIZE")
def test_file_size_limit_in_a_subprocess(reference, tmp_path):
    """A real failing write (``ulimit -f``: EFBIG; Python ignores SIGXFSZ) instead of a monkeypatch."""
    import resource

    out = tmp_path / "ws"
    manifest = (reference / "run" / "manifest.json").stat().st_size
    chunk = (reference / "run" / "chunks" / chunk_name(0)).stat().st_size
    assert manifest < chunk
    limit = (manifest + chunk) // 2  # the manifest fits, the first chunk file does not

    def cap() -> None:  # pragma: no cover - runs in the child
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    cmd = [sys.executable, "-m", "cablerobot.cli.main", "workspace", *ARGS, *ONE_WORKER, "--out", str(out)]
    proc = subprocess.run(cmd,
                          preexec_fn=cap, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert err[0].startswith(f"cablerobot: error: {out / 'run' / 'chunks' / chunk_name(0)}: File too large")
    assert "0 of 11 chunks are saved" in err[0] and "--resume" in err[0]
    assert [p.name for p in (out / "run" / "chunks").iterdir()] == []  # no partial file, no temporary
    rc = main(["workspace", *ARGS, "--out", str(out), "--resume"])
    assert rc == 0
    _same_arrays(out / "run", reference / "run")


def test_saved_chunk_bytes_counts_only_recorded_chunks(tmp_path, capsys, monkeypatch):
    out = tmp_path / "ws"
    _interrupted(capsys, out, 4, monkeypatch)
    run = out / "run"
    _, recs = read_run(run)
    want = sum(r.bytes for r in recs.values())
    assert want > 0 and saved_chunk_bytes(run) == want == ws_cli._saved_bytes(run)
    # stray and foreign files need disk but are not reused: they count for nothing
    (run / "chunks" / ".chunk-000009.0123456789.cablerobot-tmp.npz").write_bytes(b"x" * 5000)
    (run / "chunks" / chunk_name(8)).write_bytes(b"y" * 5000)  # unrecorded
    (run / "chunks" / chunk_name(7)).symlink_to(tmp_path / "elsewhere")
    os.truncate(run / "chunks" / chunk_name(0), 10)  # recorded, but no longer of its size
    assert saved_chunk_bytes(run) == want - recs[0].bytes
    assert saved_chunk_bytes(tmp_path / "nothing") == 0


def test_resume_disk_check_asks_only_for_missing_chunks(tmp_path, capsys, monkeypatch):
    out = tmp_path / "ws"
    _interrupted(capsys, out, 6, monkeypatch)
    seen: dict[str, int] = {}
    real_disk_bytes = ws_cli._disk_bytes

    def spy(*a, **k):
        seen["run"], seen["extra"] = real_disk_bytes(*a, **k)
        return seen["run"], seen["extra"]

    monkeypatch.setattr(ws_cli, "_disk_bytes", spy)
    saved = saved_chunk_bytes(out / "run")
    Usage = namedtuple("Usage", "total used free")
    free = {"n": 0}
    monkeypatch.setattr(shutil, "disk_usage", lambda path: Usage(10**12, 10**12 - free["n"], free["n"]))
    # learn what a full run needs (refused with nothing free), then give a little less than that
    rc, _, err = _cli(capsys, tmp_path / "fresh")
    assert rc == 2 and "of disk" in err
    full = seen["run"] + seen["extra"]
    assert saved > 1000  # the 6 saved chunks make a visible difference
    free["n"] = full - saved + 100
    rc, _, err = _cli(capsys, tmp_path / "fresh2")
    assert rc == 2 and "of disk" in err, err  # a fresh run does not fit
    rc, text, err = _cli(capsys, out, "--resume")
    assert rc == 0, err  # the resume fits: it needs only the missing chunks (plus the assembled arrays)
    assert "5 computed, 6 reused" in text


# ------------------------------------------------------------------ import direction
def test_chunk_store_imports_nothing_of_the_engine():
    """In a fresh interpreter, without the package ``__init__`` files (which import everything)."""
    code = textwrap.dedent(f"""
        import sys, types
        for name, path in (("cablerobot", {str(PACKAGE)!r}),
                           ("cablerobot.analysis", {str(PACKAGE / "analysis")!r})):
            mod = types.ModuleType(name)
            mod.__path__ = [path]
            sys.modules[name] = mod
        import numpy as np
        import cablerobot.analysis.chunk_store as cs
        loaded = sorted(m for m in sys.modules if m.startswith("cablerobot."))
        assert "cablerobot.analysis.workspace" not in sys.modules, loaded
        assert "cablerobot.analysis.workspace_run" not in sys.modules, loaded
        # and the store works on its own
        import tempfile
        root = tempfile.mkdtemp()
        with cs.ChunkStore.open(root, {{"x": 1}}, [(0, 3)], fsync=False) as st:
            st.write(0, {{"v": np.arange(3.0)}})
            assert st.load(0)["v"].dtype == np.float32
        with cs.ChunkStore.open(root, {{"x": 1}}, [(0, 3)], resume=True, fsync=False) as st:
            assert st.missing() == []
        assert "cablerobot.analysis.workspace" not in sys.modules
        print(" ".join(loaded))
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "cablerobot.analysis.workspace_dtypes" in proc.stdout


def _analysis_imports() -> dict[str, set[str]]:
    """Module -> the ``cablerobot.analysis`` submodules it imports anywhere (also inside functions)."""
    folder = PACKAGE / "analysis"
    names = {f"cablerobot.analysis.{f.stem}" for f in folder.glob("*.py") if f.stem != "__init__"}
    graph: dict[str, set[str]] = {}
    for name in names:
        tree = ast.parse((folder / f"{name.rsplit('.', 1)[1]}.py").read_text(encoding="utf-8"))
        deps: set[str] = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                deps |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(["cablerobot", "analysis"][: 3 - node.level] + ([base] if base else []))
                deps.add(base)
                deps |= {f"{base}.{a.name}" for a in node.names}
        graph[name] = {d for d in deps if d in names and d != name}
    return graph


def _reaches(graph: dict[str, set[str]], start: str) -> set[str]:
    seen: set[str] = set()
    todo = list(graph[start])
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo += graph.get(m, ())
    return seen


def test_imports_go_one_way():
    graph = _analysis_imports()
    store, engine, runner = (f"cablerobot.analysis.{m}"
                             for m in ("chunk_store", "workspace", "workspace_run"))
    assert graph[runner] >= {store, engine}  # the runner on top uses both
    assert not _reaches(graph, store) & {engine, runner}, graph[store]  # the store at the bottom
    assert runner not in _reaches(graph, engine), graph[engine]  # the engine below the runner
    for m in (store, engine, runner):
        assert m not in _reaches(graph, m), f"{m} imports itself through a cycle"
