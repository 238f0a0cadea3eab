"""``cablerobot study``: the paper's path study (Fig. 3) on a straight path.

Default: the bundled copacabana and its paper path, vertical x = y = 0 without
rotation from z = 0 to z = 3 m in 1 mm steps (3001 poses), limits [50, 700] N
(the robot's), eta 0.2 / 0.5 / 0.8, all methods; COBYLA on every 100th pose.
Other robots get a default path from their frame box
(:func:`cablerobot.studies.path_study.default_path`). Writes ``path_study.csv``,
``path_study.png`` and ``summary.json`` into ``--out`` and prints a markdown
summary. Poses that cannot be solved (singular ``A^T``, pulley kinematics
undefined) are marked, not fatal; poses are numbered from 0 along the path.

``--methods a,b,c`` compares any methods of :func:`cablerobot.force_distribution`
(:data:`cablerobot.studies.path_study.STUDY_METHODS`; exact, slsqp and cobyla once
per ``--eta``, the others once): ``path_study.png`` gets one panel per method,
``methods.png`` shows the feasible share and time per pose per method, and
``summary.json`` (key ``methods``) and the printed table give per method the
feasible share, time per pose, largest ``|A^T f - w_c|`` and smallest margin.
``--every METHOD=N`` subsamples any method (as ``--cobyla-every``), ``--p`` sets
p_norm's ``p``.
"""

from __future__ import annotations

import argparse
import math

from cablerobot.cli._common import add_out_arguments, add_robot_argument

__all__ = ["register", "run"]


def _methods(text: str) -> list[str]:
    return [m.strip() for m in text.split(",") if m.strip()]


def _every(items: list[str] | None) -> dict[str, int]:
    """``--every METHOD=N`` (repeatable) as ``{method: N}``; ValueError (one line) on a bad item."""
    out: dict[str, int] = {}
    for text in items or []:
        name, sep, value = text.partition("=")
        try:
            n = int(value)
        except ValueError:
            n = 0
        if not sep or not name.strip() or n < 1:
            raise ValueError(f"--every expects METHOD=N with an integer N >= 1, got {text!r}")
        out[name.strip()] = n
    return out


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``study`` subcommand."""
    p = subparsers.add_parser(
        "study",
        help="path study: force distributions along a straight path (paper Fig. 3)",
        description="Force distributions of adaptive preload control (exact, SLSQP, COBYLA) and the "
                    "closed-form baselines along a straight path. Default path: on copacabana the paper's "
                    "vertical path x = y = 0, z = 0..3 m; on another spatial robot (3R3T, 3T) a vertical "
                    "line through the centre of the frame box (the frame anchors' bounding box) from 10 % "
                    "above its bottom to 10 % below its top (a suspended robot, whose box is flat, from "
                    "below its anchors); on a planar robot (1R2T, 2T) a line across the box through its "
                    "centre, perpendicular to gravity; no rotation. Poses that cannot be solved (singular "
                    "A^T, pulley kinematics undefined) are marked in the CSV (status), the figure and the "
                    "summary; poses are numbered from 0 along the path (pose k = CSV row k), cables from 1.",
    )
    add_robot_argument(p)
    p.add_argument("--from", dest="start", type=float, nargs="+", metavar="X",
                   help="start pose in the robot's convention: x y z alpha beta gamma (3R3T), x y phi "
                        "(1R2T), x y z (3T), x y (2T); give --from and --to together (default: the "
                        "robot's default path, see above; copacabana 0 0 0 0 0 0)")
    p.add_argument("--to", dest="end", type=float, nargs="+", metavar="X",
                   help="end pose (default: the robot's default path; copacabana 0 0 3 0 0 0)")
    p.add_argument("--step", type=float, default=None,
                   help="largest change of a pose component between poses, m or rad (default 0.001, "
                        "coarser on paths over 3 m: at most 3001 poses)")
    p.add_argument("--eta", type=float, nargs="+", default=[0.2, 0.5, 0.8],
                   help="preload parameters in [0, 1] (default 0.2 0.5 0.8)")
    p.add_argument("--limits", type=float, nargs=2, metavar=("F_MIN", "F_MAX"), default=None,
                   help="cable force limits in N (default: the robot's, 50 700 for copacabana)")
    p.add_argument("--payload", type=float, default=0.0, metavar="KG",
                   help="payload mass at the platform's centre of gravity, kg (default 0)")
    p.add_argument("--methods", type=_methods, default=None,
                   help="comma-separated methods to compare side by side: exact, slsqp, cobyla (once "
                        "per eta), cf, icf (the paper's, the default), cfee, acfee, puncture, dykstra, "
                        "barycentre (redundancy 2), weighted_sum, min_2norm, p_norm, minimax; also writes "
                        "methods.png and a per-method table (summary.json key 'methods')")
    p.add_argument("--cobyla-every", type=int, default=100,
                   help="solve COBYLA only at every N-th pose (16-40 ms or more per solve; default 100)")
    p.add_argument("--slsqp-every", type=int, default=1,
                   help="solve SLSQP only at every N-th pose (default 1)")
    p.add_argument("--every", action="append", default=None, metavar="METHOD=N",
                   help="solve METHOD only at every N-th pose (repeatable; e.g. dykstra=10: ~1 ms per pose, "
                        "p_norm with p != 2 ~1 ms, barycentre/weighted_sum ~0.2 ms, the others 10-20 us)")
    p.add_argument("--p", type=float, default=None, metavar="P",
                   help="p of method p_norm, >= 1 (default 2: the minimum 2-norm)")
    p.add_argument("--degrees", action="store_true", help="angles of --from/--to in degrees")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_out_arguments(p, "path_study")
    p.set_defaults(func=run)


def _path(args: argparse.Namespace, robot) -> tuple[list[float] | None, list[float] | None, float]:
    """Start and end pose and step: the user's (``--from``/``--to``) or ``None, None`` for the
    robot's default path (:func:`~cablerobot.studies.path_study.default_path`, which
    :func:`~cablerobot.studies.path_study.run_path_study` then describes in its summary).

    End poses outside the frame box or angles over 2 pi without ``--degrees`` warn (one line each,
    :func:`cablerobot.cli._common.parse_pose`); the path is checked here, before anything is computed.
    """
    from cablerobot.cli._common import parse_pose
    from cablerobot.studies.path_study import default_path, default_step, path_poses

    if (args.start is None) != (args.end is None):
        given, missing = ("--from", "--to") if args.end is None else ("--to", "--from")
        raise ValueError(f"{given} needs {missing} too (give both, or neither for the robot's default path)")
    if args.start is None:
        dp = default_path(robot)
        start, end = dp.start.tolist(), dp.end.tolist()
    else:
        start = parse_pose(args.start, args.degrees, robot, "--from")
        end = parse_pose(args.end, args.degrees, robot, "--to")
    step = default_step(start, end) if args.step is None else args.step
    if not (math.isfinite(step) and step > 0.0):
        raise ValueError(f"--step must be a positive number (m or rad), got {step:g}")
    path_poses(robot, start, end, step)  # its errors (empty path, too many poses) before any output
    if args.start is None:
        return None, None, step
    return start, end, step


def run(args: argparse.Namespace) -> int:
    """Run the study; returns 0."""
    from cablerobot.cli._common import load_cli_robot, prepare_out_dir, progress

    robot = load_cli_robot(args.robot, motion_pattern=args.motion_pattern, cable_set=args.cable_set)
    start, end, step = _path(args, robot)
    f_min, f_max = (None, None) if args.limits is None else args.limits
    if args.limits is not None and not (math.isfinite(f_min) and math.isfinite(f_max) and 0 <= f_min < f_max):
        raise ValueError(f"--limits must satisfy 0 <= F_MIN < F_MAX, got {f_min:g} {f_max:g}")
    for e in args.eta:
        if not (math.isfinite(e) and 0.0 <= e <= 1.0):
            raise ValueError(f"--eta values must lie in [0, 1], got {e:g}")
    from cablerobot.studies.path_study import PATH_METHODS, check_path_study_options, run_path_study

    methods = PATH_METHODS if args.methods is None else tuple(args.methods)
    every = _every(args.every)
    method_options = {}
    if args.p is not None:
        if not (math.isfinite(args.p) and args.p >= 1.0):
            raise ValueError(f"--p must be a number >= 1, got {args.p:g}")
        if "p_norm" not in methods:
            import warnings

            warnings.warn("--p has no effect: method p_norm is not in --methods", UserWarning, stacklevel=2)
        method_options["p_norm"] = {"p": float(args.p)}
    compare = args.methods is not None
    # the study's own checks (methods, every, barycentre, limits, ...) before --out is created
    check_path_study_options(robot, args.eta, f_min, f_max, args.payload, methods, args.cobyla_every,
                             args.slsqp_every, every or None, method_options or None)
    out = prepare_out_dir(args.out, args.force)

    def bar(items, total, desc):
        return progress(items, total=total, desc=desc, enabled=not args.no_progress)

    # the end poses were checked against the frame box by parse_pose (a straight path leaves the box
    # only if an end does); the default path of a suspended robot runs below its flat box on purpose
    res = run_path_study(robot, start, end, step=step, etas=args.eta, f_min=f_min, f_max=f_max,
                         payload_mass=args.payload, methods=methods, cobyla_every=args.cobyla_every,
                         slsqp_every=args.slsqp_every, progress=bar, check_frame_box=False,
                         every=every or None, method_options=method_options or None)
    from cablerobot.studies.path_plots import plot_path_study
    from cablerobot.studies.path_summary import format_path_summary, path_study_table, summarize_path_study
    from cablerobot.studies.report_utils import write_csv, write_json

    header, rows = path_study_table(res)
    write_csv(out / "path_study.csv", header, rows)
    summary = summarize_path_study(res, compare=compare)
    write_json(out / "summary.json", summary)
    fig = plot_path_study(res, out / "path_study.png")
    import matplotlib.pyplot as plt

    plt.close(fig)
    files = [out / "path_study.csv", out / "path_study.png", out / "summary.json"]
    if compare:
        from cablerobot.studies.path_plots import plot_method_comparison

        plt.close(plot_method_comparison(summary, out / "methods.png"))
        files.append(out / "methods.png")
    print(format_path_summary(summary))
    print(f"\nwrote {', '.join(str(f) for f in files)}")
    return 0
