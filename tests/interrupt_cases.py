"""Interrupting cablerobot's commands: a real signal at a chosen moment, then what is left and whether a rerun
completes it (used by tests/test_interrupts.py and scripts/interrupt_matrix.py).

A case runs one command in a subprocess, sends SIGINT, SIGTERM or SIGKILL at one of these moments:

- ``compute``: just after the command has started (:data:`cablerobot.cli.main.READY_FILE_ENV`), before it
  writes (a signal while the interpreter is still importing the package is Python's own: see the note);
- ``first-write``: the first output file is being written (its temporary file exists);
- ``last-write``: the last output file is being written.

The write moments are exact: :data:`cablerobot.atomic.WRITE_DELAY_ENV` makes every atomic write wait between
the temporary file and its rename, and the case polls for the temporary names. Then it classifies the output:
``absent`` (no folder), ``complete`` (no incomplete marker; must hold the same files as an uninterrupted run)
or ``incomplete`` (the marker: every reader must refuse it, and a rerun without ``--force`` must complete it).
"""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from cablerobot.atomic import TMP_SUFFIX, WRITE_DELAY_ENV
from cablerobot.cli.main import READY_FILE_ENV
from cablerobot.output_folder import INCOMPLETE_MARKER

#: a small workspace (2 orientations x 27 positions, 11 chunks) with its figures and mesh
WORKSPACE_ARGS = ["copacabana", "--grid", "-0.4", "1.6", "3", "-0.4", "0.4", "3", "0.5", "1.7", "3",
                  "--orientations", "0,0,0", "0,0,10", "--degrees", "--eta", "0.2", "0.8", "--chunk", "5"]

#: each command as a user runs it (``--out`` added by the case), short enough for a test
COMMANDS: dict[str, list[str]] = {
    "info": ["info", "copacabana"],
    "export-c": ["export-c", "copacabana"],
    "handling": ["handling", "--scenario", "handling_short", "--duration", "2", "--controller", "apc",
                 "--no-progress"],
    "faults": ["faults", "--quick", "--no-progress"],
    "study": ["study", "--step", "0.05", "--methods", "exact", "--no-progress"],
    "reproduce": ["reproduce", "--quick", "--no-progress"],
    "workspace": ["workspace", *WORKSPACE_ARGS, "--no-progress"],
}
SIGNALS = {"SIGINT": signal.SIGINT, "SIGTERM": signal.SIGTERM, "SIGKILL": signal.SIGKILL}
MOMENTS = ("compute", "first-write", "last-write")
EXIT_CODES = {"SIGINT": 130, "SIGTERM": 143, "SIGKILL": -9}


def command_line(command: str, out: Path, *extra: str) -> list[str]:
    """``python -m cablerobot.cli.main COMMAND ... --out OUT``."""
    return [sys.executable, "-m", "cablerobot.cli.main", *COMMANDS[command], "--out", str(out), *extra]


def output_files(folder: Path) -> set[str]:
    """The files a command left in ``folder`` (relative names; no marker, no temporary files)."""
    try:
        return {str(p.relative_to(folder)) for p in folder.rglob("*")
                if p.is_file() and p.name != INCOMPLETE_MARKER and TMP_SUFFIX not in p.name}
    except FileNotFoundError:  # no folder, or the command removed it while we looked (it failed)
        return set()


def temporaries(folder: Path) -> list[str]:
    """Temporary files of atomic writes directly in ``folder``."""
    try:
        return sorted(e.name for e in os.scandir(folder) if TMP_SUFFIX in e.name)
    except OSError:
        return []


def state(folder: Path) -> str:
    """``absent``, ``incomplete`` (the marker) or ``complete``."""
    if not folder.exists():
        return "absent"
    if (folder / INCOMPLETE_MARKER).exists():
        return "incomplete"
    # SIGKILL between creating the folder and marking it: nothing in it (a rerun needs no --force)
    return "complete" if output_files(folder) - {"mine.txt"} else "absent"


@dataclass
class Outcome:
    """What an interrupted command left and what followed."""

    command: str
    fault: str
    moment: str
    returncode: int
    stderr: str
    state: str
    files: set[str] = field(default_factory=set)
    refused: str = ""  # a reader's one line on an incomplete folder
    rerun: str = ""  # state after a rerun without --force (incomplete folders)
    rerun_files: set[str] = field(default_factory=set)
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    def row(self) -> str:
        after = {"absent": "no folder", "complete": "complete, as uninterrupted",
                 "incomplete": f"marked incomplete; reader refuses; rerun {self.rerun or '-'}"}[self.state]
        return (f"| {self.command} | {self.fault} at {self.moment} | {self.returncode} | {after} | "
                f"{'ok' if self.ok else '; '.join(self.problems)} |")


def _default_sigint() -> None:
    """In the child: SIGINT as a terminal delivers it (a shell's background job inherits it ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def run_to_end(command: str, out: Path, *extra: str, env: dict | None = None, timeout: float = 300) -> tuple:
    """Run a command uninterrupted; ``(returncode, stderr)``."""
    p = subprocess.run(command_line(command, out, *extra), capture_output=True, text=True, timeout=timeout,
                       env=env)
    return p.returncode, p.stderr


def interrupt(command: str, fault: str, moment: str, out: Path, reference: set[str], *,
              compute_delay: float = 0.05, write_delay: float = 0.25, timeout: float = 300,
              existing: bool = False) -> Outcome:
    """Run ``command`` into ``out``, send ``fault`` at ``moment``, classify and check what is left.

    Parameters
    ----------
    reference : set of str
        The files of an uninterrupted run (:func:`output_files`).
    existing : bool
        ``out`` exists before the run (holding a file of the user's; the command runs with ``--force``).
    """
    extra: list[str] = []
    if existing:
        out.mkdir(parents=True, exist_ok=True)
        (out / "mine.txt").write_text("the user's file\n")
        extra = ["--force"]
    ready = out.parent / f".{out.name}.ready"
    env = dict(os.environ, **{WRITE_DELAY_ENV: str(write_delay), READY_FILE_ENV: str(ready)})
    proc = subprocess.Popen(command_line(command, out, *extra), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env=env, preexec_fn=_default_sigint)
    t0 = time.monotonic()
    sent = False
    while proc.poll() is None and time.monotonic() - t0 < timeout:
        if moment == "compute":
            if ready.exists() and time.time() - ready.stat().st_mtime >= compute_delay:
                sent = True
        else:
            now = temporaries(out)
            # the first write, or the last one: all the reference's top-level files but one are in place
            done = {p for p in output_files(out) if "/" not in p} - {"mine.txt"}
            top = {p for p in reference if "/" not in p}
            if now and (moment == "first-write" or len(done) >= len(top) - 1):
                sent = True
        if sent:
            proc.send_signal(SIGNALS[fault])
            break
        time.sleep(0.01)
    _, err = proc.communicate(timeout=timeout)
    res = Outcome(command, fault, moment, proc.returncode, err, state(out), output_files(out) - {"mine.txt"})
    if not sent:
        res.problems.append(f"the command ended (exit {proc.returncode}) before the {moment} moment")
        return res
    _check(res, out, reference, existing)
    return res


def _check(res: Outcome, out: Path, reference: set[str], existing: bool) -> None:
    err = res.stderr
    if "Traceback" in err:
        res.problems.append("a traceback: " + err.strip().splitlines()[-1])
    if res.fault != "SIGKILL":
        # a shell reports 130/143 for both the exit code and a death by the signal (-2/-15); Python itself
        # ends by the signal when it arrives again while the interpreter shuts down
        if res.returncode not in (EXIT_CODES[res.fault], -SIGNALS[res.fault], 0):
            res.problems.append(f"exit {res.returncode}, expected {EXIT_CODES[res.fault]}")
        last = [ln for ln in err.splitlines() if ln.startswith("cablerobot: ")][-1:] or [""]
        said = last[0].startswith(("cablerobot: interrupted", "cablerobot: terminated"))
        if res.returncode > 0 and not said:
            res.problems.append(f"last line {last[0]!r} does not say it was interrupted")
    if existing and not (out / "mine.txt").is_file():
        res.problems.append("the user's file in --out is gone")
    if res.state == "complete":
        if res.files != reference:
            res.problems.append(f"looks complete but holds {sorted(res.files ^ reference)} differently")
        return
    if res.state == "absent":
        if existing:
            res.problems.append("the user's folder is gone")
        return
    if res.returncode == 0:
        res.problems.append("exit 0 but the folder is marked incomplete")
    res.refused = reader_refusal(res.command, out)
    if not res.refused:
        res.problems.append("a reader accepted the incomplete folder")
    code, err2 = run_to_end(res.command, out, *(["--resume"] if res.command == "workspace" else []))
    res.rerun = state(out)
    res.rerun_files = output_files(out) - {"mine.txt"}
    if code != 0 or res.rerun != "complete" or res.rerun_files != reference or temporaries(out):
        res.problems.append(f"the rerun without --force: exit {code}, {res.rerun}, "
                            f"{sorted(res.rerun_files ^ reference)} differ, temporaries {temporaries(out)}; "
                            f"{err2.strip()[-200:]}")


def reader_refusal(command: str, out: Path) -> str:
    """The one line a reader gives for the incomplete ``out`` ('' if it read it)."""
    from cablerobot.output_folder import IncompleteFolderError, require_complete

    if command == "workspace":
        import warnings

        from cablerobot.viz.workspace import _source

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                kind, _ = _source(out)
            except Exception as exc:  # the refusal is the point
                return str(exc)
        if kind == "run" and caught:
            return str(caught[0].message)  # the export is not read: the complete run store is
        return ""
    try:
        require_complete(out)
    except IncompleteFolderError as exc:
        return str(exc)
    return ""


def disk_full(command: str, out: Path, limit_bytes: int, *extra: str, timeout: float = 300) -> tuple:
    """Run ``command`` with every file limited to ``limit_bytes`` (RLIMIT_FSIZE: writes beyond fail with
    EFBIG, as on a full disk); ``(returncode, stderr)``."""
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    p = subprocess.run(command_line(command, out, *extra), capture_output=True, text=True, timeout=timeout,
                       preexec_fn=limit)
    return p.returncode, p.stderr
