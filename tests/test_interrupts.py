"""Nothing lost, nothing that looks complete but is not (issue 20): atomic files, output folders that are
complete or visibly incomplete, SIGINT/SIGTERM/SIGKILL at chosen moments, a full disk.

The cases run the real CLI in a subprocess (tests/interrupt_cases.py) and check: after the signal, either no
folder, or a complete folder holding the same files as an uninterrupted run, or a folder marked incomplete
that every reader refuses and that a rerun without ``--force`` completes. The suite runs a subset (every
signal and moment on ``info``, one case of each other command but ``reproduce``); scripts/interrupt_matrix.py
runs the whole matrix (every command x signal x moment, a full disk) and prints it.
"""

from __future__ import annotations

import errno
import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from cablerobot.atomic import (
    TMP_SUFFIX,
    atomic_path,
    atomic_write_text,
    remove_stale_temporaries,
    save_figure,
)
from cablerobot.cli.main import main
from cablerobot.output_folder import (
    IncompleteFolderError,
    incomplete_command,
    mark_complete,
    mark_incomplete,
    require_complete,
)

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests import interrupt_cases as ic


@pytest.fixture(scope="module")
def references(tmp_path_factory):
    """The files of an uninterrupted run of each command (computed on first use)."""
    base = tmp_path_factory.mktemp("ref")
    cache: dict[str, set[str]] = {}

    def get(command: str) -> set[str]:
        if command not in cache:
            code, err = ic.run_to_end(command, base / command)
            assert code == 0, err
            cache[command] = ic.output_files(base / command)
        return cache[command]

    return get


def _assert_ok(o: ic.Outcome) -> None:
    assert o.ok, f"{o.row()}\n{o.stderr}"


# ------------------------------------------------------------------ atomic files


def test_atomic_write_keeps_the_old_file_when_the_writer_fails(tmp_path):
    p = tmp_path / "summary.json"
    atomic_write_text(p, "old\n")
    with pytest.raises(KeyboardInterrupt), atomic_path(p) as tmp:
        tmp.write_text("half")
        raise KeyboardInterrupt
    assert p.read_text() == "old\n"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["summary.json"]  # no temporary left


def test_an_interrupt_waits_for_a_deferred_write_then_acts(tmp_path):
    import signal

    from cablerobot.atomic import deferred_interrupts

    p = tmp_path / "log.npz"
    with (pytest.raises(KeyboardInterrupt), atomic_path(p) as tmp, deferred_interrupts(),
          open(tmp, "wb") as fh):
        os.kill(os.getpid(), signal.SIGINT)  # delivered now, acted on after the block
        np.savez_compressed(fh, a=np.arange(1000))
        fh.flush()
        assert os.path.getsize(tmp) > 0  # the write went on
    assert not p.exists() and list(tmp_path.iterdir()) == []  # and the interrupted file was not renamed
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_full_disk_inside_a_writer_names_the_final_file(tmp_path):
    p = tmp_path / "workspace.parquet"
    with pytest.raises(OSError) as info, atomic_path(p):
        raise OSError(errno.ENOSPC, "No space left on device")
    assert info.value.errno == errno.ENOSPC and info.value.filename == str(p)
    assert not p.exists() and list(tmp_path.iterdir()) == []


def test_save_figure_writes_the_format_of_the_final_name(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure()
    try:
        save_figure(fig, tmp_path / "a.png", dpi=20)
        save_figure(fig, tmp_path / "a.svg")
    finally:
        plt.close(fig)
    assert (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<svg" in (tmp_path / "a.svg").read_bytes()[:400]
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.png", "a.svg"]


def test_stale_temporaries_are_removed_but_links_are_not_followed(tmp_path):
    outside = tmp_path / "outside.txt"
    outside.write_text("the user's\n")
    folder = tmp_path / "out"
    folder.mkdir()
    (folder / f".summary.abc{TMP_SUFFIX}.json").write_text("half")
    os.symlink(outside, folder / f".x.def{TMP_SUFFIX}.json")
    (folder / "keep.txt").write_text("kept")
    removed = remove_stale_temporaries(folder)
    assert [p.name for p in removed] == [f".summary.abc{TMP_SUFFIX}.json"]
    assert outside.read_text() == "the user's\n" and (folder / "keep.txt").exists()


# ------------------------------------------------------------------ the incomplete marker


def test_marker_round_trip_and_reader_refusal(tmp_path):
    mark_incomplete(tmp_path, "handling")
    assert incomplete_command(tmp_path) == "handling"
    (tmp_path / "handling_apc.npz").write_bytes(b"x")
    with pytest.raises(IncompleteFolderError, match=r"cablerobot handling started .* did not finish"):
        require_complete(tmp_path / "handling_apc.npz")
    mark_complete(tmp_path)
    require_complete(tmp_path / "handling_apc.npz")
    assert incomplete_command(tmp_path) is None


def test_another_commands_incomplete_folder_still_needs_force(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    mark_incomplete(out, "handling")
    (out / "summary.json").write_text("{}")
    assert main(["info", "copacabana", "--out", str(out)]) == 2
    assert "is not empty; pass --force" in capsys.readouterr().err
    assert incomplete_command(out) == "handling"  # untouched


def test_view_log_refuses_a_log_of_an_incomplete_folder(tmp_path, capsys):
    out = tmp_path / "h"
    assert main(["handling", "--scenario", "handling_short", "--duration", "0.3", "--controller", "apc",
                 "--no-progress", "--csv-rate", "0", "--out", str(out)]) == 0
    capsys.readouterr()
    mark_incomplete(out, "handling")
    log = str(out / "handling_apc.npz")
    rc = main(["view", "copacabana", "--log", log, "--out", str(tmp_path / "v.html")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "is incomplete" in err, err
    assert not (tmp_path / "v.html").exists()


# ------------------------------------------------------------------ real signals


@pytest.mark.parametrize("fault", ["SIGINT", "SIGTERM", "SIGKILL"])
@pytest.mark.parametrize("moment", ic.MOMENTS)
def test_info_every_signal_at_every_moment(references, tmp_path, fault, moment):
    _assert_ok(ic.interrupt("info", fault, moment, tmp_path / "o", references("info")))


@pytest.mark.parametrize(("command", "fault", "moment"), [
    ("export-c", "SIGTERM", "first-write"),
    ("handling", "SIGKILL", "last-write"),
    ("faults", "SIGINT", "compute"),
    ("study", "SIGKILL", "first-write"),
])
def test_commands_interrupted(references, tmp_path, command, fault, moment):
    _assert_ok(ic.interrupt(command, fault, moment, tmp_path / "o", references(command)))


@pytest.mark.slow
def test_workspace_killed_during_its_exports(references, tmp_path):
    o = ic.interrupt("workspace", "SIGKILL", "last-write", tmp_path / "o", references("workspace"))
    _assert_ok(o)
    assert o.state == "incomplete" and "reading its run folder" in o.refused


def test_an_interrupt_in_the_users_folder_keeps_their_file_and_marks_it(references, tmp_path):
    o = ic.interrupt("handling", "SIGINT", "first-write", tmp_path / "o", references("handling"),
                     existing=True)
    _assert_ok(o)
    assert o.state == "incomplete" and o.rerun == "complete"


# ------------------------------------------------------------------ a full disk


def test_a_full_disk_is_one_line_naming_the_file_and_leaves_nothing_complete(tmp_path):
    out = tmp_path / "h"
    code, err = ic.disk_full("handling", out, 100_000)
    assert code == 2, err
    assert err.strip().splitlines()[-1].startswith(f"cablerobot: error: {out}/"), err
    assert "Traceback" not in err and ic.state(out) == "absent"
    code, err = ic.run_to_end("handling", out)  # space freed: the rerun completes
    assert code == 0 and ic.state(out) == "complete", err


def test_a_full_disk_in_the_users_folder_marks_it_incomplete_until_rerun(tmp_path):
    out = tmp_path / "h"
    out.mkdir()
    (out / "mine.txt").write_text("the user's\n")
    code, err = ic.disk_full("handling", out, 100_000, "--force")
    assert code == 2 and "Traceback" not in err, err
    assert ic.state(out) == "incomplete" and (out / "mine.txt").read_text() == "the user's\n"
    assert not ic.temporaries(out)
    assert ic.reader_refusal("handling", out)
    code, err = ic.run_to_end("handling", out)  # no --force needed for the same command's incomplete folder
    assert code == 0 and ic.state(out) == "complete", err
    summary = json.loads((out / "summary.json").read_text())
    assert "controllers" in summary and np.isfinite(summary["controllers"]["apc"]["limits_N"][1])


def test_view_workspace_reads_the_run_store_of_an_incomplete_export_and_refuses_a_truncated_npz(
        tmp_path, capsys):
    out = tmp_path / "ws"
    assert main(["workspace", *ic.WORKSPACE_ARGS, "--no-figures", "--no-progress", "--out", str(out)]) == 0
    html = tmp_path / "v.html"
    npz = out / "workspace.npz"
    data = npz.read_bytes()
    npz.write_bytes(data[: len(data) // 2])  # as an older version's interrupted export left it
    capsys.readouterr()
    assert main(["view", "copacabana", "--workspace", str(out), "--out", str(html)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot read it as a workspace result" in err and "Traceback" not in err
    mark_incomplete(out, "workspace")  # this version's interrupted export: the complete run store is read
    assert main(["view", "copacabana", "--workspace", str(out), "--out", str(html)]) == 0
    err = capsys.readouterr().err
    assert "the output folder is incomplete" in err and "reading its run folder" in err
    assert html.is_file()
