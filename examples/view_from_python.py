"""The 3-D view from Python: a robot, its cable forces, a handling run and a workspace as HTML and PNG.

What it shows
-------------
- ``cablerobot.viz.build_scene``: the scene of a robot at a pose (frame anchors, pulleys, cables from the
  model's leaving points, platform, floor) with forces from the exact preload (``eta=``) or given forces
  (``forces=``); ``scene.forces`` and ``scene.states`` ("ok", "slack", "over") per cable;
- ``viz.plotly_scene.scene_figure`` / ``write_html``: one self-contained HTML file (opens offline; needs
  plotly, the ``view`` extra), and ``viz.png.save_png``: the same scene as a PNG (matplotlib);
- a workspace (``cr.compute_workspace`` on a small grid) drawn into the scene
  (``viz.workspace.load_workspace`` and ``workspace_traces``);
- a short STD and APC handling run animated side by side with a time slider (``viz.animate.run_figure``).

``docs/view.md`` describes the scene; ``cablerobot view`` does the same from the command line.

Run it
------
``python examples/view_from_python.py [--out DIR] [--small]`` (``--small``: 2 s of the handling run,
else the whole 14.5 s ``handling_short`` scenario). Writes ``robot.html``, ``robot.png``, ``slack.png``,
``workspace.html`` and ``run.html``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_args

import cablerobot as cr
from cablerobot.studies.handling import run_handling_study
from cablerobot.studies.workspace import save_workspace_results
from cablerobot.viz import build_scene
from cablerobot.viz.animate import run_figure
from cablerobot.viz.plotly_scene import scene_figure, write_html
from cablerobot.viz.png import save_png
from cablerobot.viz.workspace import load_workspace, workspace_traces


def main() -> None:
    args = parse_args(__doc__, "view_from_python")
    robot = cr.load_robot("copacabana")
    pose = np.array([0.1, -0.2, 1.2, 0.0, 0.0, np.radians(5.0)])

    # 1. exact preload at eta = 0.8: HTML and PNG
    scene = build_scene(robot, pose, eta=0.8)
    print(f"eta = 0.8: forces {np.round(scene.forces, 1).tolist()} N, states {set(scene.states)}")
    write_html(scene_figure(scene), args.out / "robot.html")
    save_png(scene, args.out / "robot.png")

    # 2. given forces: two cables slack (grey, dashed) and one over f_max (red)
    forces = np.array(scene.forces)
    forces[[4, 6]] = 10.0
    forces[2] = 1.2 * robot.f_max[2]
    bad = build_scene(robot, pose, forces=forces)
    print("given forces: " + ", ".join(f"{robot.cable_label(i)} {s}" for i, s in enumerate(bad.states)
                                       if s != "ok"))
    slack = " and ".join(robot.cable_label(i) for i, s in enumerate(bad.states) if s == "slack")
    over = " and ".join(robot.cable_label(i) for i, s in enumerate(bad.states) if s == "over")
    save_png(bad, args.out / "slack.png", title=f"given forces: {slack} slack, {over} over f_max")

    # 3. a workspace on a small grid, drawn with the robot
    grid = cr.WorkspaceGrid.from_bounds(robot, [(-1.0, 1.0, 6), (-1.0, 1.0, 6), (0.5, 2.0, 5)])
    ws = cr.compute_workspace(robot, grid, (0.2, 0.8), scheduler="sync")
    save_workspace_results(ws, args.out)
    points = load_workspace(args.out / "workspace.npz", robot)
    write_html(scene_figure(build_scene(robot, eta=0.5), extra_traces=workspace_traces(points)),
               args.out / "workspace.html")

    # 4. a short handling run, STD and APC side by side with a time slider
    res = run_handling_study(robot, "handling_short", "both", duration=2.0 if args.small else None)
    fig = run_figure(robot, [("STD", res.traces["std"]), ("APC", res.traces["apc"])], max_frames=40)
    write_html(fig, args.out / "run.html")
    print(f"wrote robot.html, robot.png, slack.png, workspace.html and run.html into {args.out}")


if __name__ == "__main__":
    main()
