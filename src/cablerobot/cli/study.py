"""``cablerobot study``: the paper's path study (Fig. 3) on a straight path.

Default: the bundled copacabana, vertical path x = y = 0 without rotation from
z = 0 to z = 3 m in 1 mm steps (3001 poses), limits [50, 700] N (the robot's),
eta 0.2 / 0.5 / 0.8, all methods; COBYLA on every 100th pose. Writes
``path_study.csv``, ``path_study.png`` and ``summary.json`` into ``--out`` and
prints a markdown summary.
"""

from __future__ import annotations

import argparse
import math

from cablerobot.cli._common import add_out_arguments, add_robot_argument

__all__ = ["register", "run"]


def _methods(text: str) -> list[str]:
    return [m.strip() for m in text.split(",") if m.strip()]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``study`` subcommand."""
    p = subparsers.add_parser(
        "study",
        help="path study: force distributions along a straight path (paper Fig. 3)",
        description="Force distributions of adaptive preload control (exact, SLSQP, COBYLA) and the "
                    "closed-form baselines along a straight path. Default: the paper's vertical path "
                    "z = 0..3 m on copacabana.",
    )
    add_robot_argument(p)
    p.add_argument("--from", dest="start", type=float, nargs="+", metavar="X",
                   help="start pose (robot's convention; default 0 0 0 0 0 0 for spatial robots)")
    p.add_argument("--to", dest="end", type=float, nargs="+", metavar="X",
                   help="end pose (default 0 0 3 0 0 0 for spatial robots)")
    p.add_argument("--step", type=float, default=0.001,
                   help="largest change of a pose component between poses, m or rad (default 0.001)")
    p.add_argument("--eta", type=float, nargs="+", default=[0.2, 0.5, 0.8],
                   help="preload parameters in [0, 1] (default 0.2 0.5 0.8)")
    p.add_argument("--limits", type=float, nargs=2, metavar=("F_MIN", "F_MAX"), default=None,
                   help="cable force limits in N (default: the robot's, 50 700 for copacabana)")
    p.add_argument("--payload", type=float, default=0.0, metavar="KG",
                   help="payload mass at the platform's centre of gravity, kg (default 0)")
    p.add_argument("--methods", type=_methods, default=None,
                   help="comma-separated subset of exact,slsqp,cobyla,cf,icf (default: all)")
    p.add_argument("--cobyla-every", type=int, default=100,
                   help="solve COBYLA only at every N-th pose (16-40 ms or more per solve; default 100)")
    p.add_argument("--slsqp-every", type=int, default=1,
                   help="solve SLSQP only at every N-th pose (default 1)")
    p.add_argument("--degrees", action="store_true", help="angles of --from/--to in degrees")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_out_arguments(p, "path_study")
    p.set_defaults(func=run)


def _pose(values: list[float] | None, default: list[float] | None, robot, degrees: bool, opt: str):
    if values is None:
        if default is None:
            raise ValueError(f"{opt} is required for robot {robot.name!r} (pose size {robot.pose_size})")
        return list(default)
    if len(values) != robot.pose_size:
        raise ValueError(f"{opt} expects {robot.pose_size} numbers for robot {robot.name!r}, "
                         f"got {len(values)}")
    out = list(values)
    if degrees:
        for k, full in enumerate(robot.pose_indices):
            if full >= 3:  # rotational component
                out[k] = math.radians(out[k])
    return out


def run(args: argparse.Namespace) -> int:
    """Run the study; returns 0."""
    from cablerobot import load_robot
    from cablerobot.cli._common import prepare_out_dir, progress

    robot = load_robot(args.robot)
    spatial = robot.pose_size == 6
    start = _pose(args.start, [0.0] * 6 if spatial else None, robot, args.degrees, "--from")
    end = _pose(args.end, [0.0, 0.0, 3.0, 0.0, 0.0, 0.0] if spatial else None, robot, args.degrees, "--to")
    f_min, f_max = (None, None) if args.limits is None else args.limits
    if args.limits is not None and not (math.isfinite(f_min) and math.isfinite(f_max) and 0 <= f_min < f_max):
        raise ValueError(f"--limits must satisfy 0 <= F_MIN < F_MAX, got {f_min:g} {f_max:g}")
    for e in args.eta:
        if not (math.isfinite(e) and 0.0 <= e <= 1.0):
            raise ValueError(f"--eta values must lie in [0, 1], got {e:g}")
    from cablerobot.studies.path_study import PATH_METHODS, run_path_study

    methods = PATH_METHODS if args.methods is None else tuple(args.methods)
    for m in methods:
        if m not in PATH_METHODS:
            raise ValueError(f"--methods: unknown method {m!r}; choose from {','.join(PATH_METHODS)}")
    out = prepare_out_dir(args.out, args.force)

    def bar(items, total, desc):
        return progress(items, total=total, desc=desc, enabled=not args.no_progress)

    res = run_path_study(robot, start, end, step=args.step, etas=args.eta, f_min=f_min, f_max=f_max,
                         payload_mass=args.payload, methods=methods, cobyla_every=args.cobyla_every,
                         slsqp_every=args.slsqp_every, progress=bar)
    from cablerobot.studies.path_plots import plot_path_study
    from cablerobot.studies.path_summary import format_path_summary, path_study_table, summarize_path_study
    from cablerobot.studies.report_utils import write_csv, write_json

    header, rows = path_study_table(res)
    write_csv(out / "path_study.csv", header, rows)
    summary = summarize_path_study(res)
    write_json(out / "summary.json", summary)
    fig = plot_path_study(res, out / "path_study.png")
    import matplotlib.pyplot as plt

    plt.close(fig)
    print(format_path_summary(summary))
    print(f"\nwrote {out / 'path_study.csv'}, {out / 'path_study.png'}, {out / 'summary.json'}")
    return 0
