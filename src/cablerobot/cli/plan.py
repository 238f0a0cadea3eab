"""``cablerobot plan ROBOT (--gcode F | --waypoints F | --csv F) --out DIR``: a programmed path, timed.

The path comes from G-code (:mod:`cablerobot.motion.gcode`), a TOML waypoint file or a CSV of timed poses
(:mod:`cablerobot.motion.waypoints_file`, ``docs/trajectories.md``). ``--time-optimal`` gives it the fastest
timing under the cable force limits (with ``--eta``: APC's exact preload inside the limits with
``--margin``), the drives' speed and torque limits and the platform's dynamics (payload included,
:func:`cablerobot.studies.plan.time_optimal_trajectory`); otherwise the program's own jerk-limited
timing (feeds, the waypoint file's limits, or ``--v-max/--a-max/--j-max``). Either way the forces along
the timed path are evaluated at every sample (the dynamic wrench and the preload distribution). Writes
``plan.npz`` and ``plan.csv`` (t, pose, velocity, acceleration, eta), ``forces.csv`` (forces, the
limiting cable and limit, its distance to it), ``plan.png`` and ``summary.json`` (written last).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from cablerobot.cli._common import add_out_arguments, add_robot_argument

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``plan`` subcommand."""
    p = subparsers.add_parser(
        "plan",
        help="time a programmed path (G-code, waypoints, CSV): time-optimal under the cable limits, forces",
        description=__doc__.split("\n", 2)[2].strip(),
    )
    add_robot_argument(p)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--gcode", metavar="FILE",
                     help="G-code program (mm, G0/G1/G2/G3/G4, F, A/B/C, M100 eta)")
    src.add_argument("--waypoints", metavar="FILE", help="TOML waypoint file (docs/trajectories.md)")
    src.add_argument("--csv", metavar="FILE", help="CSV of timed poses (t and the pose columns)")
    p.add_argument("--time-optimal", action="store_true",
                   help="the fastest timing under the force, speed and torque limits (not for --csv)")
    p.add_argument("--eta", type=float, default=None,
                   help="preload parameter in [0, 1]: APC's exact preload must stay inside the limits "
                        "(default: the program's own eta, else any distribution)")
    p.add_argument("--margin", type=float, default=5.0, metavar="N",
                   help="distance kept from the force limits by the time-optimal timing (default 5 N)")
    p.add_argument("--payload", type=float, default=0.0, metavar="KG",
                   help="payload mass rigidly at the platform's centre of gravity (default 0)")
    p.add_argument("--points", type=int, default=300, metavar="N",
                   help="grid points of the time-optimal parameterisation over the path (default 300)")
    p.add_argument("--rate", type=float, default=1000.0, metavar="HZ",
                   help="sample rate of the written trajectory (default 1000 Hz, the control rate)")
    p.add_argument("--blend", type=float, default=0.0, metavar="M",
                   help="G-code: blend radius at corners (default 0: stop at every corner)")
    for name, default, unit in (("v-max", 1.0, "m/s"), ("a-max", 2.0, "m/s^2"), ("j-max", 20.0, "m/s^3")):
        p.add_argument(f"--{name}", type=float, default=default, metavar=unit.split("/")[0].upper(),
                       help=f"G-code without --time-optimal: path {name.split('-')[0]} limit "
                            f"(default {default:g} {unit})")
    add_out_arguments(p, "plan")
    p.set_defaults(func=run)


def _check(args: argparse.Namespace) -> None:
    if args.eta is not None and not (0.0 <= args.eta <= 1.0):
        raise ValueError(f"--eta must lie in [0, 1], got {args.eta:g}")
    for name in ("margin", "payload"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v >= 0.0):
            raise ValueError(f"--{name} must be a number >= 0, got {v:g}")
    for name in ("rate", "v_max", "a_max", "j_max"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v > 0.0):
            raise ValueError(f"--{name.replace('_', '-')} must be a positive number, got {v:g}")
    if args.points < 10:
        raise ValueError(f"--points must be at least 10, got {args.points}")
    if args.csv and args.time_optimal:
        raise ValueError("--time-optimal needs a path (--gcode or --waypoints); a CSV of timed poses keeps "
                         "its timing")
    for opt in ("gcode", "waypoints", "csv"):
        f = getattr(args, opt)
        if f is not None and not Path(f).is_file():
            raise FileNotFoundError(f"--{opt} {f}: no such file")


def run(args: argparse.Namespace) -> int:
    """Plan and write; returns 0."""
    import numpy as np

    from cablerobot.cli._common import load_cli_robot, prepare_out_dir
    from cablerobot.motion import (
        PathLimits,
        TimedTrajectory,
        load_pose_csv,
        load_waypoints,
        read_gcode,
        time_path,
    )
    from cablerobot.studies.plan import forces_along, time_optimal_trajectory

    _check(args)
    robot = load_cli_robot(args.robot, motion_pattern=args.motion_pattern, cable_set=args.cable_set)
    planned = None
    if args.csv:
        traj: TimedTrajectory = load_pose_csv(args.csv, robot)
        source, path = f"csv {args.csv}", None
    elif args.gcode:
        program = read_gcode(args.gcode, robot)
        path = program.path(blend=args.blend)
        limits = PathLimits(args.v_max, args.a_max, args.j_max)
        source = f"gcode {args.gcode}"
    else:
        wp = load_waypoints(args.waypoints, robot)
        path, limits = wp.path, wp.limits
        source = f"waypoints {args.waypoints}"
    if path is not None and args.time_optimal:
        planned = time_optimal_trajectory(robot, path, eta=args.eta, margin=args.margin, points=args.points,
                                          payload_mass=args.payload, rate_hz=args.rate)
        traj = planned.trajectory
    elif path is not None:
        traj = time_path(path, limits, args.rate)
    check = planned.check if planned is not None else forces_along(robot, traj, eta=args.eta,
                                                                    payload_mass=args.payload)
    out = prepare_out_dir(args.out, args.force)
    files = [traj.save_npz(out / "plan.npz"), traj.save_csv(out / "plan.csv"), _forces_csv(out, robot, check)]
    files.append(_figure(out / "plan.png", robot, traj, check, source))
    summary = _summary(robot, source, traj, check, planned, args)
    from cablerobot.studies.report_utils import write_json

    files.append(write_json(out / "summary.json", summary))
    inside = 100.0 * float(np.mean(check.slack >= -1e-6))
    how = "time-optimal" if planned is not None else ("as given" if args.csv else "jerk-limited")
    print(f"plan of robot {robot.name!r} from {source}: {how}, {traj.duration:.3f} s, {len(traj)} samples; "
          f"forces inside the limits at {inside:.1f} % of them (smallest distance {check.slack.min():.3g} N)")
    if planned is not None:
        print(f"margin kept {planned.margin:.3g} N after {planned.rounds} parameterisation(s); "
              f"{len(planned.sections)} section(s) between stops: "
              + ", ".join(f"{s.duration:.3f} s" for s in planned.sections))
    print(f"wrote {len(files)} files to {out}/")
    return 0


def _forces_csv(out: Path, robot: Any, check: Any) -> Path:
    from cablerobot.studies.report_utils import write_csv

    header = ["t", *[f"f{i + 1}" for i in range(robot.m)], "feasible", "limiting_cable", "limit", "slack"]
    rows = ([t, *f, bool(ok), int(c) + 1, side, s] for t, f, ok, c, side, s in zip(
        check.t, check.forces, check.feasible, check.limiting_cable, check.limiting_side, check.slack,
        strict=True))
    return write_csv(out / "forces.csv", header, rows, digits=9)


def _summary(robot: Any, source: str, traj: Any, check: Any, planned: Any, args: argparse.Namespace) -> dict:
    import numpy as np

    s: dict[str, Any] = {
        "robot": robot.name,
        "source": source,
        "timing": "time-optimal" if planned is not None else ("given" if args.csv else "jerk-limited"),
        "duration_s": traj.duration,
        "samples": len(traj),
        "rate_hz": args.rate,
        "eta": args.eta,
        "payload_kg": args.payload,
        "limits_N": [float(np.min(robot.f_min)), float(np.max(robot.f_max))],
        "share_inside": float(np.mean(check.slack >= -1e-6)),
        "smallest_distance_to_limits_N": float(check.slack.min()),
        "limiting_cable_at_smallest": int(check.limiting_cable[int(np.argmin(check.slack))]) + 1,
    }
    if planned is not None:
        s["margin_N"] = args.margin
        s["margin_planned_N"] = planned.margin
        s["share_within_margin"] = planned.share_within_margin
        s["rounds"] = planned.rounds
        s["sections"] = []
        for r in planned.sections:
            names, counts = np.unique(np.array(r.active), return_counts=True)
            s["sections"].append({"duration_s": r.duration, "grid_points": int(r.s.size),
                                  "active": {str(k): int(v) for k, v in zip(names, counts, strict=True)}})
    return s


def _figure(path: Path, robot: Any, traj: Any, check: Any, source: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from cablerobot.atomic import save_figure

    pos = [k for k, i in enumerate(robot.pose_indices) if i < 3]
    speed = np.linalg.norm(traj.velocities[:, pos], axis=1)
    fig, ax = plt.subplots(3 if traj.eta is not None else 2, 1, figsize=(9, 7), sharex=True)
    ax[0].plot(traj.t, speed, lw=1.0)
    ax[0].set_ylabel("speed (m/s)")
    ax[1].plot(traj.t, check.forces, lw=0.8)
    for lim in (np.min(robot.f_min), np.max(robot.f_max)):
        ax[1].axhline(lim, color="k", ls="--", lw=0.8)
    ax[1].set_ylabel("cable forces (N)")
    if traj.eta is not None:
        ax[2].plot(traj.t, traj.eta, lw=1.0)
        ax[2].set_ylabel("eta")
    ax[-1].set_xlabel("t (s)")
    fig.suptitle(f"{robot.name}: {source}, {traj.duration:.3f} s", fontsize=10)
    fig.tight_layout()
    try:
        return save_figure(fig, path, dpi=110)
    finally:
        plt.close(fig)
