"""``cablerobot reproduce``: the paper's studies and claims in one report.

Runs the path study (vertical path z = 0..3 m, 1 mm steps, eta 0.2/0.5/0.8, all
solvers), the handling task (STD and APC on the bundled scenario) and the preload
trade-off, then writes ``report.md``, ``report.html``, ``summary.json``, the figures
(a picture of the robot on top) and the logs into ``--out`` (default ``reproduce-report``).
``report.html`` holds its figures (one file to mail; needs the ``report`` extra,
markdown-it-py). ``--quick`` runs a coarse path (1 cm) and a short handling task (for
tests and a first look).
"""

from __future__ import annotations

import argparse

from cablerobot.cli._common import add_out_arguments

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``reproduce`` subcommand."""
    p = subparsers.add_parser(
        "reproduce",
        help="run the paper's studies and write a report with its claims checked",
        description="Path study (Fig. 3), handling task with STD and APC (Fig. 5) and the preload "
                    "trade-off; writes report.md/report.html with a picture of the robot, the figures, "
                    "the tables and a claims section, plus summary.json. report.html embeds its figures "
                    "(one file to mail).",
    )
    p.add_argument("--quick", action="store_true",
                   help="coarse path (1 cm steps) and the first 6 s of the handling task")
    p.add_argument("--seed", type=int, default=None,
                   help="seed of the handling simulation (default: the scenario's)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    add_out_arguments(p, "reproduce-report")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run everything; returns 0."""
    import dataclasses
    import sys
    import time

    from cablerobot.cli._common import prepare_out_dir, progress
    from cablerobot.studies.reproduce import require_markdown_it
    from cablerobot.viz._deps import require_matplotlib

    require_matplotlib()  # a missing extra fails before the long run, not after it
    require_markdown_it()
    if args.seed is not None and args.seed < 0:  # before the long path study, and before --out
        raise ValueError(f"--seed must be an integer >= 0, got {args.seed}")
    out = prepare_out_dir(args.out, args.force)
    from cablerobot.studies.reproduce import ReproduceSettings, format_claims, run_reproduce

    settings = ReproduceSettings.quick() if args.quick else ReproduceSettings()
    settings = dataclasses.replace(settings, seed=args.seed)

    def bar(items, total, desc):
        return progress(items, total=total, desc=desc, enabled=not args.no_progress)

    def say(msg: str) -> None:
        print(f"cablerobot: {msg}", file=sys.stderr, flush=True)

    start = time.perf_counter()
    summary = run_reproduce(out, settings, progress=bar, log=say)
    from cablerobot.studies.reproduce import ClaimCheck

    claims = [ClaimCheck(**c) for c in summary["claims"]]
    print(format_claims(claims))
    print(f"\nwrote {out / 'report.md'}, {out / 'report.html'}, {out / 'summary.json'} "
          f"({time.perf_counter() - start:.0f} s)")
    return 0
