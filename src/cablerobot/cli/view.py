"""``cablerobot view ROBOT --out FILE.html``: the interactive 3-D scene of a robot.

One self-contained HTML file (plotly.js inlined; it opens without network): frame anchors,
pulleys with their swivel axes, the winch-side cable, cables coloured by force on a fixed scale
between f_min and f_max (slack dashed grey, over the limit red), the platform hull and axes, world
axes, floor, and the pose and wrench in a caption. ``--log`` animates one or two handling runs
(``handling_std.npz``, ``handling_apc.npz`` of ``cablerobot handling``) with a time slider and a
play button; a log made with another robot (by content fingerprint, :func:`check_log_robot`) is
refused, one without a fingerprint warned about; ``--workspace`` adds a workspace result
(``workspace.npz`` of ``cablerobot workspace``, its output folder or its run folder ``DIR/run``) as
points coloured by margin, one set per eta. ``--png`` writes the scene as a static picture too
(matplotlib, no browser). The robot's obstacles and platform mesh are drawn; at the shown pose the
interference is checked (``--clearance M``, default 0) and offending cables are marked, the pair
named in the caption (not in the frames of ``--log``). A robot whose ``A^T`` is rank deficient at
every sampled pose stops the command with that one line (exit 2).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import warnings
from pathlib import Path
from typing import Any

from cablerobot.cli._common import add_clearance_argument, add_robot_argument, check_clearance

__all__ = ["check_log_robot", "check_out_file", "register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``view`` subcommand."""
    p = subparsers.add_parser(
        "view",
        help="interactive 3-D view of a robot (HTML): cables coloured by force, handling runs, workspace",
        description="Writes one self-contained HTML file (no network needed to open it) with the robot in "
        "3-D: frame anchors, pulleys and their swivel axes, cables coloured by force on a fixed "
        "scale between f_min and f_max (slack: dashed grey; over f_max: red), values on hover, the "
        "platform (its mesh if the robot has one) and its axes, the robot's obstacles, world axes and "
        "floor, and the pose, wrench and interference in a caption (interfering cables marked). "
        "Forces: the exact preload at --eta (default 0.5) for gravity, or --forces. --log "
        "animates one or two handling runs (STD and APC side by side) with a time slider; "
        "--workspace adds a workspace result as points coloured by margin. Needs plotly "
        '(pip install "cablerobot[view]").',
    )
    add_robot_argument(p)
    p.add_argument(
        "--pose",
        nargs="+",
        type=float,
        default=None,
        metavar="V",
        help="pose: x y z alpha beta gamma (spatial), x y phi (planar), x y z (point mass) or x y "
        "(point mass in a plane); m and rad (default: the centre of the robot's frame box, "
        "no rotation)",
    )
    p.add_argument("--degrees", action="store_true", help="the pose's angles are in degrees")
    forces = p.add_mutually_exclusive_group()
    forces.add_argument(
        "--eta",
        type=float,
        default=None,
        help="preload parameter in [0, 1] of the exact preload (default 0.5)",
    )
    forces.add_argument(
        "--forces",
        type=float,
        nargs="+",
        default=None,
        metavar="F",
        help="cable forces F1 .. Fm in N (cable 1 first)",
    )
    p.add_argument(
        "--payload",
        type=float,
        default=0.0,
        metavar="KG",
        help="payload at the platform's centre of gravity, kg (default 0)",
    )
    p.add_argument(
        "--log",
        nargs="+",
        default=None,
        metavar="RUN.npz",
        help="one or two handling runs (handling_std.npz, handling_apc.npz of cablerobot handling) "
        "to animate; ROBOT must be the robot they were made with (checked by content: a log of "
        "another robot is refused)",
    )
    p.add_argument("--frames", type=int, default=None, help="most animation frames of --log (default 200)")
    p.add_argument(
        "--workspace",
        default=None,
        metavar="PATH",
        help="a workspace result of cablerobot workspace: its workspace.npz, its --out folder (uses "
        "DIR/workspace.npz if there, else the run folder DIR/run, as for grids over 10^6 poses) or a "
        "run folder; feasible positions coloured by margin, per eta (at most about 20000 drawn)",
    )
    p.add_argument(
        "--out", dest="out_html", required=True, metavar="FILE.html", help="the HTML file to write"
    )
    p.add_argument(
        "--png",
        default=None,
        metavar="FILE.png",
        help="also write the scene as a static PNG (matplotlib; with --log: at the first run's load)",
    )
    add_clearance_argument(
        p, "; interfering cables are marked at the shown pose (with --log: in the --png only)")
    p.add_argument("--force", action="store_true", help="replace existing output files")
    p.set_defaults(func=run)


def check_out_file(path: str | Path, force: bool, option: str) -> Path:
    """Check that an output file can be written, before any computation; leaves nothing behind.

    Raises
    ------
    FileExistsError
        If the file exists and ``force`` is false.
    OSError
        If the path is a folder, its folder does not exist, or the folder cannot be written.
    """
    p = Path(path)
    if p.is_dir():
        raise IsADirectoryError(f"{option} {p} is a folder, expected a file name")
    if p.exists() and not force:
        raise FileExistsError(f"{option} {p} exists; pass --force to replace it")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise FileNotFoundError(f"{option} {p}: the folder {folder} does not exist")
    try:
        with tempfile.TemporaryFile(dir=folder, prefix=".cablerobot-probe-"):
            pass
    except OSError as exc:
        raise OSError(f"{option} {p}: cannot write into the folder {folder}: {exc.strerror or exc}") from None
    return p


def _write_all(jobs: list[tuple[Path, Any]]) -> list[Path]:
    """Run ``write(tmp_path)`` for every ``(path, write)``, then move all into place.

    Nothing is left behind if one of them fails: every file goes to a temporary name in its
    folder first, and the files are moved onto their names only when all were written.
    """
    temps: list[str] = []
    try:
        for path, write in jobs:
            fd, tmp = tempfile.mkstemp(
                dir=path.parent if str(path.parent) else ".", prefix=".cablerobot-", suffix=path.suffix
            )
            os.close(fd)
            temps.append(tmp)
            write(Path(tmp))
        umask = os.umask(0)
        os.umask(umask)
        for (path, _), tmp in zip(jobs, temps, strict=True):
            os.chmod(tmp, 0o666 & ~umask)  # as a plain open() would (mkstemp makes it private)
            os.replace(tmp, path)
    finally:
        for tmp in temps:
            if os.path.exists(tmp):
                os.unlink(tmp)
    return [path for path, _ in jobs]


def check_log_robot(robot: Any, paths: list[str]) -> None:
    """Refuse handling logs made with another robot than ``robot`` (by content fingerprint).

    A log records the robot's name and fingerprint
    (:func:`cablerobot.studies.handling_io.trace_robot`); a log whose fingerprint is not
    ``robot``'s (:func:`cablerobot.model.identity.robot_fingerprint`: the same robot from another
    file, path or name has the same one) is an error. Logs without a fingerprint (written before
    it was recorded) give one warning for all of them and are drawn as given.

    Parameters
    ----------
    robot : Robot
    paths : list of str
        The ``--log`` files (already read once, see :func:`cablerobot.viz.animate.load_run`).

    Raises
    ------
    ScenarioError
        One line naming the log, the log's robot and ``robot`` (name, file and fingerprint).
    """
    from cablerobot.errors import ScenarioError
    from cablerobot.model.identity import robot_fingerprint, short_fingerprint
    from cablerobot.studies.handling_io import trace_robot

    mine = robot_fingerprint(robot)
    unchecked = []
    for p in paths:
        rec = trace_robot(p)
        if rec is None:
            unchecked.append(p)
        elif rec.fingerprint != mine:
            where = f"{robot.source}, " if robot.source else ""
            raise ScenarioError(
                f"--log {p}: the run was made with robot {rec.name!r} (fingerprint "
                f"{short_fingerprint(rec.fingerprint)}), not with robot {robot.name!r} ({where}fingerprint "
                f"{short_fingerprint(mine)}): another robot; give the robot the run was made with"
            )
    if unchecked:
        warnings.warn(
            f"--log {', '.join(unchecked)}: the log records no robot (written before cablerobot recorded "
            f"the robot's fingerprint), so it cannot be checked against robot {robot.name!r}; drawn on it "
            "as given",
            UserWarning,
            stacklevel=2,
        )


def _run_labels(paths: list[str], traces: list[Any]) -> list[str]:
    labels = [str(t.controller).upper() for t in traces]
    if len(set(labels)) < len(labels):
        labels = [f"{lbl} ({Path(p).name})" for lbl, p in zip(labels, paths, strict=True)]
    return labels


def run(args: argparse.Namespace) -> int:
    """Build the view and write the files; returns 0."""
    import numpy as np

    from cablerobot.cli._common import load_cli_robot, parse_pose
    from cablerobot.viz._deps import require_plotly

    html = check_out_file(args.out_html, args.force, "--out")
    png = check_out_file(args.png, args.force, "--png") if args.png is not None else None
    if png is not None and png.resolve() == html.resolve():
        raise ValueError("--png and --out name the same file")
    require_plotly()  # before any computation: one line naming the extra
    if args.png is not None:
        from cablerobot.viz._deps import require_matplotlib

        require_matplotlib()
    if args.log is not None and len(args.log) > 2:
        raise ValueError(f"--log takes one or two handling runs (STD and APC), got {len(args.log)}")
    if args.frames is not None and args.frames < 2:
        raise ValueError(f"--frames must be at least 2, got {args.frames}")
    if not (np.isfinite(args.payload) and args.payload >= 0):
        raise ValueError(f"--payload must be a mass >= 0 kg, got {args.payload}")
    check_clearance(args.clearance)

    from cablerobot.viz import build_scene
    from cablerobot.viz.plotly_scene import scene_figure, write_html
    from cablerobot.viz.workspace import eta_buttons, load_workspace, workspace_traces

    # a structure matrix rank deficient at every pose: one error line, not an empty result or a traceback
    robot = load_cli_robot(args.robot, motion_pattern=args.motion_pattern, cable_set=args.cable_set,
                           require_full_rank=True)
    pose = None if args.pose is None else np.array(parse_pose(args.pose, args.degrees, robot))
    ws = load_workspace(args.workspace, robot) if args.workspace is not None else None
    extra = workspace_traces(ws) if ws is not None else []
    jobs: list[tuple[Path, Any]] = []
    if args.log is not None:
        from cablerobot.viz.animate import DEFAULT_MAX_FRAMES, check_run, load_run, run_figure

        if args.pose is not None or args.eta is not None or args.forces is not None:
            warnings.warn(
                "--pose, --eta and --forces are ignored with --log (the run gives poses and forces)",
                UserWarning,
                stacklevel=2,
            )
        traces = [load_run(p) for p in args.log]
        check_log_robot(robot, args.log)
        for p, tr in zip(args.log, traces, strict=True):
            check_run(robot, tr, f"--log {p}")
        runs = list(zip(_run_labels(args.log, traces), traces, strict=True))
        fig = run_figure(robot, runs, max_frames=args.frames or DEFAULT_MAX_FRAMES, extra_traces=extra)
        fig["layout"]["updatemenus"] = [*fig["layout"]["updatemenus"], *eta_buttons(fig["data"])]
        jobs.append((html, lambda p: write_html(fig, p)))
        if png is not None:
            from cablerobot.kinematics.poses import full_poses
            from cablerobot.viz.animate import RUN_FORCES, frame_indices
            from cablerobot.viz.png import save_png

            label, tr = runs[0]
            t_show = tr.events.get("load", float(tr.t[0]))
            k = int(frame_indices(tr.t, np.array([t_show]))[0])
            sc = build_scene(
                robot,
                tr.pose_true[k],
                forces=tr.forces_true[k],
                force_label=RUN_FORCES,
                clearance=args.clearance,
            )
            title = f"{robot.name}: {label} run at t = {tr.t[k]:.2f} s, cables coloured by true force"
            path = full_poses(robot, tr.pose_true)[:, :3]
            jobs.append((png, lambda p: save_png(sc, p, title=title, run_path=path)))
    else:
        if args.forces is not None:
            sc = build_scene(
                robot, pose, forces=np.array(args.forces), payload_mass=args.payload, clearance=args.clearance
            )
        else:
            sc = build_scene(
                robot,
                pose,
                eta=0.5 if args.eta is None else args.eta,
                payload_mass=args.payload,
                clearance=args.clearance,
            )
        fig = scene_figure(sc, extra_traces=extra)
        menus = eta_buttons([t.to_plotly_json() for t in fig.data])
        if menus:
            fig.update_layout(updatemenus=menus)
        jobs.append((html, lambda p: write_html(fig, p)))
        if png is not None:
            from cablerobot.viz.png import save_png

            jobs.append((png, lambda p: save_png(sc, p)))
        if not sc.feasible:
            print(f"note: the forces are not feasible at this pose: {sc.message or 'outside the limits'}")
        if sc.interference is not None and not sc.interference.free:
            print("note: " + sc.caption.splitlines()[-1])
    written = _write_all(jobs)
    print(f"wrote {', '.join(str(p) for p in written)}")
    return 0
