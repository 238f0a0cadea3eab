"""``cablerobot export-c ROBOT --out DIR``: the C real-time core for a user's controller.

Writes the core's sources, a header with the robot's parameters, the controller's gains and the
supervisor's thresholds, a host example (CSV of raw samples in; motor speed commands, status,
findings and reactions out; one ``cr_apc_cycle`` / ``cr_std_cycle`` per row), a Makefile, a
CMakeLists.txt and an integration guide (see :mod:`cablerobot.studies.export_c`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cablerobot.cli._common import add_out_arguments, add_robot_argument, load_cli_robot

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "export-c",
        help="write the C real-time core, the robot's parameters and a host example for a controller",
        description="Write into DIR the C99 real-time core (cr_core.h, cr_*.c), cr_robot_params.h (the "
        "robot's geometry, drive data, the controller's gains and force limits and the supervisor's "
        "thresholds, generated), main.c (a host example: reads a CSV of raw samples t, y_tar, eta, phi, "
        "f_meas, runs one cr_apc_cycle / cr_std_cycle per row - the supervisor's checks, APC's reactions "
        "and the control law - and writes the motor speed commands, the status and the findings and "
        "reactions of every cycle), a Makefile and CMakeLists.txt (strict C99, a sanitize target) and "
        "INTEGRATION.md (the cycle contract; TwinCAT 3 and ros2_control). The gains come from the "
        "scenario's [controller] section, kp and ki derived from the robot where it leaves them out, and "
        "the supervisor's thresholds are the controller's defaults for the robot, as the handling command "
        "uses them. Build it with: make -C DIR",
    )
    add_robot_argument(p, optional=False)
    p.add_argument(
        "--controller",
        choices=("apc", "std"),
        default="apc",
        help="apc: position + nullspace force control (needs m > n); std: position control (default: apc)",
    )
    p.add_argument(
        "--scenario",
        default=None,
        metavar="NAME|FILE",
        help="scenario whose [controller] section gives the gains and limits: a bundled name "
        "(handling_default, handling_short) or a TOML file (default: handling_short)",
    )
    add_out_arguments(p, "cr-export")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cablerobot.simulation import bundled_scenarios, load_scenario
    from cablerobot.studies.export_c import DEFAULT_SCENARIO, export_c

    name = DEFAULT_SCENARIO if args.scenario is None else args.scenario
    if name not in bundled_scenarios() and not Path(name).is_file():
        raise FileNotFoundError(
            f"--scenario {name}: no such file nor a bundled scenario ({', '.join(bundled_scenarios())})"
        )
    scenario = load_scenario(name)
    robot = load_cli_robot(args.robot, motion_pattern=args.motion_pattern, cable_set=args.cable_set)
    res = export_c(robot, args.out, controller=args.controller, scenario=scenario)
    p = res.parameters
    print(
        f"cablerobot: exported the {p.controller.upper()} core for {robot.name!r} (m={robot.m}, n={robot.n}, "
        f"dt={p.dt:g} s, scenario {p.scenario}) to {res.out_dir}/: {len(res.files)} files"
    )
    print(
        f"build and replay: make -C {res.out_dir} && {res.out_dir}/cr_host samples.csv omega.csv events.csv "
        f"(see {res.out_dir}/INTEGRATION.md)"
    )
    return 0
