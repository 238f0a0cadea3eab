"""``cablerobot handling``: the paper's handling task (Fig. 5) in the closed-loop simulation.

Runs STD (position control) and/or APC (adaptive preload control) on a handling
scenario (default: the bundled one: load 15.2 kg at ~22 s, move with rotations,
unload with a 0.5 s jam at ~55.4 s, return) and writes into ``--out``:
``handling.png`` (Fig. 5 style), ``handling_<ctrl>.npz`` (the full logs),
``handling_<ctrl>.csv`` (the logs at ``--csv-rate``), ``summary.json``, and prints the
summary table.

Before the plan check and the run it prints one line, the estimate of its peak memory
(:func:`cablerobot.studies.handling.estimate_handling`: the plan check, the logs, the run, the
summary, CSV tables and figure over the process's memory now), and refuses a run above
``--max-memory`` (default: half the machine's available memory,
:data:`~cablerobot.studies.handling.DEFAULT_MEMORY_FRACTION`) with one line naming the estimate and
the ``--log-every`` that fits. ``--log-every N`` keeps every N-th sample of the scenario's log
(the summary is then of the kept samples; its step times are of every cycle).
"""

from __future__ import annotations

import argparse
import math

from cablerobot.cli._common import add_out_arguments, add_robot_argument

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``handling`` subcommand."""
    p = subparsers.add_parser(
        "handling",
        help="handling task: STD and APC in the closed-loop simulation (paper Fig. 5)",
        description="Simulate the handling task (load an object, move it with rotations, unload it with a "
                    "jam) under STD position control and/or adaptive preload control; write logs, a "
                    "Fig. 5 style figure and summary.json.",
    )
    add_robot_argument(p, scenario=True)
    p.add_argument("--scenario", default=None, metavar="FILE",
                   help="scenario TOML file or bundled name (handling_default, handling_short: written "
                        "for copacabana); a scenario file's robot (relative to the file) is the one "
                        "simulated, and ROBOT may only repeat it; a file that leaves the task out "
                        "(trajectory, object, eta, duration) gets it derived for its robot. Default: "
                        "copacabana runs handling_default (the paper's task), any other robot the handling "
                        "task generated for it (written to --out as scenario.toml). The plan is checked "
                        "before the run: a pose the cables cannot hold or a drive too slow stops it with one "
                        "line (--force runs it anyway)")
    p.add_argument("--controller", choices=("std", "apc", "both"), default="both",
                   help="controller(s) to run (default: both)")
    p.add_argument("--seed", type=int, default=None,
                   help="seed of model mismatch and sensor noise (default: the scenario's)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="simulate only the first S seconds (default: the whole scenario)")
    p.add_argument("--csv-rate", type=float, default=100.0, metavar="HZ",
                   help="sample rate of the CSV logs in Hz, 0 for none (default 100; the .npz has every "
                        "sample)")
    p.add_argument("--log-every", type=int, default=1, metavar="N",
                   help="keep every N-th sample of the scenario's log (log_interval, 10 ms bundled) in the "
                        "logs, the CSV and the summary (default 1: all; the summary's figures are then of "
                        "the kept samples, its step times of every control cycle)")
    p.add_argument("--max-memory", type=float, default=None, metavar="GB",
                   help="memory budget in GB: a run whose estimated peak memory (printed before it) is "
                        "above it is refused with one line (default: half the machine's available memory)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_out_arguments(p, "handling")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the handling task; returns 0."""
    import sys

    from cablerobot.cli._common import prepare_out_dir, progress
    from cablerobot.cli._scenario import (
        check_handling_plan,
        check_memory_budget,
        check_memory_options,
        handling_setup,
        write_scenario,
    )

    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise ValueError(f"--duration must be a positive number of seconds, got {args.duration:g}")
    if args.seed is not None and args.seed < 0:
        raise ValueError(f"--seed must be an integer >= 0, got {args.seed}")
    if not (math.isfinite(args.csv_rate) and args.csv_rate >= 0):
        raise ValueError(f"--csv-rate must be >= 0 Hz, got {args.csv_rate:g}")
    check_memory_options(args)
    from cablerobot.studies.handling import check_controllers

    setup = handling_setup(args, "handling_default")  # validated (and derived) before touching --out
    scenario, robot = setup.scenario, setup.robot
    controllers = check_controllers(args.controller)
    if robot.m <= robot.n:
        controllers = tuple(c for c in controllers if c != "apc") or controllers
    check_memory_budget(args, setup, controllers, "a shorter --duration",
                        "a scenario file with a shorter duration (the plan check covers all of it, "
                        "--duration or not)", duration=args.duration, csv_rate=args.csv_rate)
    plan = check_handling_plan(setup, controllers, args.force)
    out = prepare_out_dir(args.out, args.force)

    from cablerobot.studies.handling import run_handling_study
    from cablerobot.studies.handling_io import save_trace_npz, trace_table
    from cablerobot.studies.handling_plots import plot_handling
    from cablerobot.studies.handling_summary import format_handling_summary, summarize_handling
    from cablerobot.studies.report_utils import write_csv, write_json

    def bar(items, total, desc):
        return progress(items, total=total, desc=desc, enabled=not args.no_progress)

    print(f"cablerobot: simulating {args.controller} on {robot.name!r} (scenario {scenario.name!r}) ...",
          file=sys.stderr)
    res = run_handling_study(robot, scenario, controllers, seed=args.seed, duration=args.duration,
                             progress=bar, log_every=args.log_every)
    summary = summarize_handling(res)
    written = []
    derived = write_scenario(setup, out, controllers[-1])
    if derived is not None:
        written.append(derived)
        summary["scenario_file"] = derived.name
        summary["derived"] = setup.notes
    summary["plan_check"] = plan
    for c, tr in res.traces.items():
        written.append(save_trace_npz(out / f"handling_{c}.npz", tr, robot=robot))
        if args.csv_rate > 0:
            dt = float(tr.t[1] - tr.t[0])
            every = max(1, round(1.0 / (args.csv_rate * dt)))
            header, rows = trace_table(tr, every=every)
            written.append(write_csv(out / f"handling_{c}.csv", header, rows, digits=9))
    written.append(write_json(out / "summary.json", summary))
    lo, hi = summary["controllers"][next(iter(res.traces))]["limits_N"]
    fig = plot_handling(list(res.traces.values()), out / "handling.png", f_min=lo, f_max=hi)
    import matplotlib.pyplot as plt

    plt.close(fig)
    written.append(out / "handling.png")
    print(format_handling_summary(summary))
    print("\nwrote " + ", ".join(str(p) for p in written))
    return 0
