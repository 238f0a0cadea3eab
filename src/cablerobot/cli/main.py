"""Entry point of the ``cablerobot`` command."""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
import warnings
from collections.abc import Sequence
from typing import Any

import cablerobot.cli as _cli_pkg
from cablerobot.cli._common import check_out_dir, missing_dirs, remove_empty_dirs
from cablerobot.errors import CableRobotError

__all__ = ["build_parser", "main"]

EXIT_USAGE = 2
#: exit code when stdout was closed early (as Python's own on EPIPE)
EXIT_BROKEN_PIPE = 1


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
    computes anything, and a folder the failed command created stays behind only
    if it holds files. A closed stdout (``cablerobot ... | head``) ends quietly
    with exit code 1.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    out = getattr(args, "out", None)
    created = missing_dirs(out) if out is not None else []
    ok = False
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        try:
            if out is not None:
                # workspace --resume continues a run in a non-empty folder (the command checks it holds one)
                check_out_dir(out, bool(getattr(args, "force", False) or getattr(args, "resume", False)))
            code = int(args.func(args) or 0)
            ok = code == 0
            sys.stdout.flush()  # a closed pipe shows here, not at interpreter exit
            return code
        except BrokenPipeError:
            _quiet_broken_pipe()
            return EXIT_BROKEN_PIPE
        except (CableRobotError, ValueError, OSError, ImportError) as exc:
            msg = _oserror_text(exc) if isinstance(exc, OSError) else str(exc)
            print(f"cablerobot: error: {' '.join(msg.split())}", file=sys.stderr)
            return EXIT_USAGE
        except KeyboardInterrupt:
            print("cablerobot: interrupted", file=sys.stderr)
            return 130
        finally:
            if not ok:
                remove_empty_dirs(created)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
