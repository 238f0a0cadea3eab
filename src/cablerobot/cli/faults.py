"""``cablerobot faults``: each fault on the handling task with STD and APC, as a table.

Before the runs it prints one line, the estimate of its peak memory
(:func:`cablerobot.studies.handling.estimate_handling` with ``command="faults"``), and refuses a
study above ``--max-memory`` (default: half the machine's available memory) with one line naming the
estimate and the ``--log-every`` that fits.
"""

from __future__ import annotations

import argparse

from cablerobot.cli._common import add_out_arguments, add_robot_argument, prepare_out_dir, progress


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``faults`` subcommand."""
    p = subparsers.add_parser(
        "faults",
        help="inject each fault into the handling task (STD and APC) and tabulate detection and reaction",
        description=(
            "Runs every fault (sensor dropout NaN/frozen, sensor bias step, encoder glitch, drive torque "
            "saturation, long strong jam, cable loss) on the handling task with STD and APC and writes "
            "faults.csv, faults.md and summary.json. The task: copacabana's compressed handling_short "
            "(14.5 s), any other robot's generated handling task (written to --out as scenario.toml), or "
            "--scenario; the faults are timed by its phases (the first move, the unloading) and the lost "
            "cable is the one whose loss leaves the most of the plan feasible."
        ),
    )
    add_robot_argument(p, scenario=True)
    p.add_argument("--scenario", default=None,
                   help="base scenario: bundled name or TOML file (default: handling_short on copacabana, "
                        "the generated handling task on another robot); a scenario file's robot is the one "
                        "simulated, and ROBOT may only repeat it; its plan is checked first (--force runs a "
                        "plan that fails the check)")
    p.add_argument("--quick", action="store_true", help="only the sensor dropout and the cable loss")
    p.add_argument("--log-every", type=int, default=1, metavar="N",
                   help="keep every N-th sample of the scenario's log in each run (default 1: all; the "
                        "forces within limits and the max pose error are then of the kept samples)")
    p.add_argument("--max-memory", type=float, default=None, metavar="GB",
                   help="memory budget in GB: a study whose estimated peak memory (printed before it) is "
                        "above it is refused with one line (default: half the machine's available memory)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_out_arguments(p, "faults_out")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the study and write its table."""
    from cablerobot.cli._scenario import (
        check_handling_plan,
        check_memory_budget,
        check_memory_options,
        handling_setup,
        write_scenario,
    )
    from cablerobot.studies.faults import DEFAULT_FAULTS, default_faults, run_fault_study, write_fault_report

    check_memory_options(args)
    setup = handling_setup(args, "handling_short")  # validated (and derived) before touching --out
    scenario, robot = setup.scenario, setup.robot
    controllers = ("std", "apc") if robot.m > robot.n else ("std",)
    check_memory_budget(args, setup, controllers, "a scenario with a shorter duration", command="faults",
                        runs=len(controllers) * (2 if args.quick else len(DEFAULT_FAULTS)))
    faults = default_faults(scenario, robot)
    if args.quick:
        faults = {k: v for k, v in faults.items() if k in ("sensor_dropout_nan", "cable_loss")}
    check_handling_plan(setup, controllers, args.force)
    out = prepare_out_dir(args.out, args.force)
    derived = write_scenario(setup, out)
    results = []
    keep = {"log_every": args.log_every} if args.log_every != 1 else {}  # 1: the study as without the option
    for name in progress(list(faults), total=len(faults), desc="faults", enabled=not args.no_progress):
        results += run_fault_study(robot, scenario, {name: faults[name]}, **keep)
    label = args.scenario if args.scenario is not None else (derived.name if derived else "handling_short")
    paths = write_fault_report(results, out, scenario=str(label))
    if derived is not None:
        paths.insert(0, derived)
    md = next((p for p in paths if str(p).endswith(".md")), None)
    if md is not None:
        print(open(md, encoding="utf-8").read().rstrip())
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0
