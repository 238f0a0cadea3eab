"""``cablerobot faults``: each fault on the handling task with STD and APC, as a table."""

from __future__ import annotations

import argparse

from cablerobot.cli._common import (
    add_out_arguments,
    add_robot_argument,
    load_cli_robot,
    prepare_out_dir,
    progress,
    robot_for_scenario,
)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``faults`` subcommand."""
    p = subparsers.add_parser(
        "faults",
        help="inject each fault into the handling task (STD and APC) and tabulate detection and reaction",
        description=(
            "Runs every fault (sensor dropout NaN/frozen, sensor bias step, encoder glitch, drive torque "
            "saturation, long strong jam, cable loss) on the compressed handling scenario handling_short "
            "(14.5 s; --scenario for another) with STD and APC and writes faults.csv, faults.md and "
            "summary.json."
        ),
    )
    add_robot_argument(p, scenario=True)
    p.add_argument("--scenario", default="handling_short",
                   help="base scenario: bundled name or TOML file (default handling_short); a scenario "
                        "file's robot is the one simulated, and ROBOT may only repeat it")
    p.add_argument("--quick", action="store_true", help="only the sensor dropout and the cable loss")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_out_arguments(p, "faults_out")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the study and write its table."""
    from cablerobot.simulation import load_scenario
    from cablerobot.studies.faults import DEFAULT_FAULTS, run_fault_study, write_fault_report

    scenario = load_scenario(args.scenario)  # validate robot and scenario before touching --out
    robot = load_cli_robot(robot_for_scenario(args.robot, scenario), motion_pattern=args.motion_pattern,
                           cable_set=args.cable_set)
    out = prepare_out_dir(args.out, args.force)
    faults = DEFAULT_FAULTS
    if args.quick:
        faults = {k: v for k, v in DEFAULT_FAULTS.items() if k in ("sensor_dropout_nan", "cable_loss")}
    results = []
    for name in progress(list(faults), total=len(faults), desc="faults", enabled=not args.no_progress):
        results += run_fault_study(robot, scenario, {name: faults[name]})
    paths = write_fault_report(results, out, scenario=str(args.scenario))
    md = next((p for p in paths if str(p).endswith(".md")), None)
    if md is not None:
        print(open(md, encoding="utf-8").read().rstrip())
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0
