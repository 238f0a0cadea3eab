"""``cablerobot export-c ROBOT --out DIR``: the C real-time core for a user's controller.

Writes the core's sources, a header with the robot's parameters, the controller's gains and the
supervisor's thresholds, a host example (CSV of raw samples in; motor speed commands, status,
findings and reactions out; one ``cr_apc_cycle`` / ``cr_std_cycle`` per row), a Makefile, a
CMakeLists.txt and an integration guide (see :mod:`cablerobot.deploy`).

The force limits are the robot's own, ``kp`` / ``ki`` derived from its drive data
(:func:`cablerobot.control.tuning.suggest_gains`), the other gains documented defaults or rules on
the robot's data (the table in :mod:`cablerobot.deploy.parameters`); ``--scenario S`` takes the values
S's ``[controller]`` section sets, and S must be written for this robot (its ``robot`` field; exit 2
otherwise, also for scenario limits outside the robot's rating). The summary printed names each
limit and gain written and where it came from (robot, tuning, default or the scenario).

It also writes ``samples.csv`` (the raw readings of every control cycle of a simulated closed-loop run
of the exported controller on this robot: the host command of INTEGRATION.md runs as written) and
``samples_expected.csv`` (that controller's commands), see :mod:`cablerobot.deploy.samples`; a robot
without a handling task (planar, point-mass, or none can be derived) is exported without them, and
the summary says why. ``--check`` then builds the folder, replays the samples through ``cr_host`` and
compares its commands with Python's within 1e-9 (:mod:`cablerobot.deploy.check`): exit 0 and "check
passed", or exit 2 with one line naming the first differing cycle and cable.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from cablerobot.cli._common import add_out_arguments, add_robot_argument, load_cli_robot

if TYPE_CHECKING:
    from cablerobot.deploy.parameters import ControllerParameters

__all__ = ["register", "run", "summary_lines"]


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
        "INTEGRATION.md (the cycle contract; TwinCAT 3 and ros2_control). The force limits are the "
        "robot's own, kp and ki derived from its drive data (control.tuning.suggest_gains), kv, kd, "
        "output_limit, force_margin and dt documented defaults or rules on the robot's data, the "
        "supervisor's thresholds the controller's defaults for the robot; --scenario takes the values "
        "of a scenario's [controller] section written for this robot. The summary names where each "
        "value came from. It also writes samples.csv (the raw encoder angles and force readings, target pose "
        "and eta of every control cycle of a simulated closed-loop run of this controller on the robot: "
        "handling_short on copacabana, the generated handling task on another spatial robot; none for "
        "planar and point-mass robots, the summary says why) and samples_expected.csv (the Python "
        "controller's commands of those cycles). Build and replay it with: cd DIR && make && ./cr_host "
        "samples.csv omega.csv events.csv; --check does that and compares the commands.",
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
        help="scenario whose [controller] section (and control_period) gives the gains and limits it "
        "sets, the robot's rules the rest: a bundled name (handling_default, handling_short: written for "
        "copacabana) or a TOML file; its robot must be ROBOT, its force limits inside the robot's; "
        "samples.csv is simulated in it too (default: no scenario, every value from the robot)",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="after writing: build DIR (make, needs a C compiler), replay samples.csv through cr_host and "
        "compare its commands with the Python controller's (samples_expected.csv) within 1e-9 relative; "
        "prints the largest difference and 'check passed' (exit 0), or the first differing cycle and "
        "cable (exit 2)",
    )
    add_out_arguments(p, "cr-export")
    p.set_defaults(func=run)


#: (label, unit) of the summary's lines, in order
_SUMMARY = (
    ("f_min", "N"), ("f_max", "N"), ("kv", "1/s"), ("kp", "(rad/s)/N"), ("ki", "(rad/s)/(N s)"),
    ("kd", "(rad/s) s/N"), ("output_limit", "rad/s"), ("force_margin", "N"), ("dt", "s"),
)  # fmt: skip


def summary_lines(p: ControllerParameters) -> list[str]:
    """The limits and gains written, one line each with where it came from.

    ``f_min`` / ``f_max`` show their range over the cables.
    """
    import numpy as np

    from cablerobot.deploy.parameters import source_text

    out = []
    for name, unit in _SUMMARY:
        v = getattr(p, name)
        if name in ("f_min", "f_max"):
            lo, hi = float(np.min(v)), float(np.max(v))
            text = f"{lo:.6g} {unit} (every cable)" if lo == hi else f"{lo:.6g} .. {hi:.6g} {unit}, per cable"
        else:
            text = f"{float(v):.6g} {unit}"
        out.append(f"  {name:<13} {text:<30} {source_text(p, name)}")
    out.append(f"  {'supervisor':<13} {'thresholds in crp_fill_sup':<30} {source_text(p, 'supervision')}")
    return out


def run(args: argparse.Namespace) -> int:
    from cablerobot.deploy.export import export_c_with_samples
    from cablerobot.simulation import bundled_scenarios, load_scenario

    scenario = None
    if args.scenario is not None:
        name = args.scenario
        if name not in bundled_scenarios() and not Path(name).is_file():
            raise FileNotFoundError(
                f"--scenario {name}: no such file nor a bundled scenario ({', '.join(bundled_scenarios())})"
            )
        scenario = load_scenario(name)
    robot = load_cli_robot(args.robot, motion_pattern=args.motion_pattern, cable_set=args.cable_set)
    if args.check:
        from cablerobot.deploy.check import host_compiler

        host_compiler()  # no make / compiler: one line before anything is written
    from cablerobot.cli._common import prepare_out_dir

    out = prepare_out_dir(args.out, args.force)  # the folder is marked incomplete until main() ends
    res = export_c_with_samples(robot, out, controller=args.controller, scenario=scenario)
    p = res.parameters
    print(
        f"cablerobot: exported the {p.controller.upper()} core for {robot.name!r} (m={robot.m}, n={robot.n}"
        + (f", scenario {p.scenario}" if p.scenario else "")
        + f") to {res.out_dir}/: {len(res.files)} files; limits and gains written:"
    )
    for line in summary_lines(p):
        print(line)
    if res.samples is not None:
        print(f"{res.samples_note} (made in {res.samples_time:.2f} s)")
    else:
        print(res.samples_note)
    replay = "samples.csv" if res.samples is not None else "YOUR_SAMPLES.csv"
    print(
        f"build and replay: cd {res.out_dir} && make && ./cr_host {replay} omega.csv events.csv "
        f"(see {res.out_dir}/INTEGRATION.md)"
    )
    if not args.check:
        return 0
    from cablerobot.deploy.check import ExportCheckError, check_export

    if res.samples is None:
        raise ExportCheckError(f"--check: nothing to replay ({res.samples_note}); the export is written")
    chk = check_export(res.out_dir)
    if not chk.passed:
        print(f"cablerobot: error: {chk.line()}", file=sys.stderr)
        return 2
    print(f"check: built in {chk.build_time:.2f} s, replayed in {chk.run_time:.2f} s; {chk.line()}")
    return 0
