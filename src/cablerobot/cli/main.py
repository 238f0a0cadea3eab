"""Entry point of the ``cablerobot`` command."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import pkgutil
import signal
import sys
import warnings
from collections.abc import Sequence
from typing import Any

import cablerobot.cli as _cli_pkg
from cablerobot.cli._common import check_out_dir, discard_failed_output, missing_dirs, set_current_command
from cablerobot.errors import CableRobotError
from cablerobot.output_folder import incomplete_command, mark_complete

__all__ = ["Terminated", "build_parser", "main"]

EXIT_USAGE = 2
#: exit code when stdout was closed early (as Python's own on EPIPE)
EXIT_BROKEN_PIPE = 1
#: exit codes after SIGINT (Ctrl-C) and SIGTERM (128 + the signal number, as a shell reports them)
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143
#: test hook: a file that main() creates once its signal handling is in place and the command starts
READY_FILE_ENV = "CABLEROBOT_TEST_READY_FILE"


class Terminated(KeyboardInterrupt):
    """SIGTERM during a command: handled as Ctrl-C (what was saved stays saved), exit 143."""


_SIGTERM_SEEN: list[bool] = []


def _on_sigterm(signum: int, frame: Any) -> None:
    _SIGTERM_SEEN.append(True)  # a command that turns the interrupt into exit 130 still ends with 143
    raise Terminated("SIGTERM")


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Any:
    """Within the block SIGTERM raises :class:`Terminated` (main thread only); the old handler after it."""
    _SIGTERM_SEEN.clear()
    try:
        old = signal.signal(signal.SIGTERM, _on_sigterm)
    except (ValueError, OSError):  # not the main thread (an embedding application): leave it alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with one subcommand per module of :mod:`cablerobot.cli`."""
    from cablerobot import __version__

    parser = argparse.ArgumentParser(
        prog="cablerobot",
        description=(
            "Cable-driven parallel robots: kinematics, adaptive preload control, simulation, studies."
        ),
    )
    parser.add_argument("--version", action="version", version=f"cablerobot {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for info in sorted(pkgutil.iter_modules(_cli_pkg.__path__), key=lambda i: i.name):
        if info.name.startswith("_") or info.name == "main":
            continue
        module = importlib.import_module(f"cablerobot.cli.{info.name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(sub)
    return parser


def _show_warning(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                  file: Any = None, line: str | None = None) -> None:
    """Warnings during a command: one line each on stderr (replaces :func:`warnings.showwarning`)."""
    print(f"cablerobot: warning: {' '.join(str(message).split())}", file=sys.stderr)


def _oserror_text(exc: OSError) -> str:
    """One readable line for an ``OSError``: ``file: reason`` when the error names both."""
    if exc.strerror and exc.filename is not None:
        other = f" -> {exc.filename2}" if exc.filename2 is not None else ""
        return f"{exc.filename}{other}: {exc.strerror}"
    return str(exc) or type(exc).__name__


def _quiet_broken_pipe() -> None:
    """The reader of stdout went away (``... | head``): send what is left to devnull.

    As the Python docs advise (signal module, note on SIGPIPE), so that the
    flush at exit does not raise a second ``BrokenPipeError``.
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout is not a real file (tests): nothing to do
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 success, 2 bad input or failed job).

    Errors the user can act on (bad robot file, bad pose, existing or unwritable
    output folder, any other ``OSError``, ...) are printed as one line
    ``cablerobot: error: ...`` on stderr, warnings as one line
    ``cablerobot: warning: ...`` each. ``--out`` is checked before the command
    computes anything. A closed stdout (``cablerobot ... | head``) ends quietly
    with exit code 1.

    Output folders are complete or visibly incomplete (:mod:`cablerobot.output_folder`): the
    incomplete marker a command put into ``--out`` is removed once the command has finished
    (also when it reports a failed check with a non-zero code); after an exception or an interrupt
    the folder stays marked, or, if the command created it, is removed (a workspace run with saved
    chunks stays for ``--resume``). SIGTERM is handled like Ctrl-C: one line, exit 143 (130 for
    Ctrl-C).
    """
    out: str | None = None
    created: list = []
    finished = False
    with warnings.catch_warnings(), _sigterm_as_interrupt():
        warnings.showwarning = _show_warning
        try:
            args = build_parser().parse_args(argv)  # imports every command: an interrupt here is one line too
            if os.environ.get(READY_FILE_ENV):  # test hook: signal handling is in place, the command starts
                open(os.environ[READY_FILE_ENV], "w").close()
            set_current_command(str(getattr(args, "command", "") or ""))
            out = getattr(args, "out", None)
            created = missing_dirs(out) if out is not None else []
            if out is not None:
                # workspace --resume continues a run in a non-empty folder (the command checks it holds one)
                check_out_dir(out, bool(getattr(args, "force", False) or getattr(args, "resume", False)))
            try:
                code = int(args.func(args) or 0)
            except KeyboardInterrupt:
                if _SIGTERM_SEEN:
                    raise Terminated("SIGTERM") from None
                raise
            if code == EXIT_INTERRUPTED and _SIGTERM_SEEN:
                code = EXIT_TERMINATED
            finished = code not in (EXIT_INTERRUPTED, EXIT_TERMINATED)
            sys.stdout.flush()  # a closed pipe shows here, not at interpreter exit
            return code
        except BrokenPipeError:
            _quiet_broken_pipe()
            return EXIT_BROKEN_PIPE
        except (CableRobotError, ValueError, OSError, ImportError) as exc:
            msg = _oserror_text(exc) if isinstance(exc, OSError) else str(exc)
            print(f"cablerobot: error: {' '.join(msg.split())}", file=sys.stderr)
            return EXIT_USAGE
        except Terminated:
            print("cablerobot: terminated (SIGTERM)", file=sys.stderr)
            return EXIT_TERMINATED
        except KeyboardInterrupt:
            print("cablerobot: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
        finally:
            _finish_out(out, created, finished)


def _finish_out(out: str | None, created: list, finished: bool) -> None:
    """The folder's last step: complete (marker removed) or, after a failure, discarded if created."""
    if out is None:
        return
    try:
        if finished:
            if incomplete_command(out) is not None:
                mark_complete(out)
        else:
            discard_failed_output(created)
    except OSError as exc:  # a disk that fails at the very end: say so, keep the exit code
        print(f"cablerobot: warning: --out {out}: {_oserror_text(exc)}", file=sys.stderr)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
