"""Entry point of the ``cablerobot`` command."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

import cablerobot.cli as _cli_pkg
from cablerobot.errors import CableRobotError

__all__ = ["build_parser", "main"]

EXIT_USAGE = 2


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


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 success, 2 bad input or failed job).

    Errors the user can act on (bad robot file, bad pose, existing output
    folder, ...) are printed as one line ``cablerobot: error: ...`` on stderr.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (CableRobotError, ValueError, FileExistsError, FileNotFoundError, PermissionError,
            NotADirectoryError, IsADirectoryError, ImportError) as exc:
        msg = " ".join(str(exc).split())
        print(f"cablerobot: error: {msg}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("cablerobot: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
