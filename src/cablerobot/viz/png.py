"""A :class:`~cablerobot.viz.scene.Scene` as a static PNG through matplotlib's mplot3d (no browser).

The same geometry and force colour scale as the interactive view: cables coloured by force between
``f_min`` and ``f_max`` (slack cables dashed grey, cables above ``f_max`` red and wider), pulleys,
frame anchors with their cable numbers, the platform (its mesh if the robot has one, else its
anchors' hull) and axes, the robot's obstacles (translucent, a met one in the interference colour),
world axes, floor, and the caption under the picture. With the interference checked
(``build_scene(..., clearance=...)``) the offending cables get a wide band in the interference
colour and the closest points of the offending pairs a marker.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cablerobot.atomic import save_figure
from cablerobot.viz._deps import require_matplotlib
from cablerobot.viz.scene import (
    FORCE_COLORS,
    INTERFERENCE_COLOR,
    OBSTACLE_COLOR,
    OVER_COLOR,
    SLACK_COLOR,
    Scene,
)

__all__ = ["cable_colors", "force_colormap", "robot_picture", "save_png", "scene_axes"]

_AXIS_COLORS = ("#d62728", "#2ca02c", "#1f77b4")


def force_colormap(scene: Scene) -> tuple[Any, Any]:
    """The matplotlib colormap and norm of the scene's :class:`ForceScale` (same stops as plotly)."""
    require_matplotlib()
    from matplotlib.colors import LinearSegmentedColormap, Normalize

    s = scene.scale
    stops = [(float(p), str(c)) for p, c in s.colorscale]
    return LinearSegmentedColormap.from_list("cable_force", stops, N=1024), Normalize(s.cmin, s.cmax)


def cable_colors(scene: Scene) -> list[tuple[float, float, float, float]]:
    """RGBA colour of each cable in the picture: grey if slack, red if over ``f_max``, else viridis.

    Cables within their limits take the viridis part of the scale alone, so that a force on a limit
    keeps that limit's colour (the full map's lookup table would round it into the grey or red band).

    Returns
    -------
    list of (4,) tuple, length m

    Raises
    ------
    ValueError
        If the scene has no forces.
    """
    require_matplotlib()
    from matplotlib.colors import LinearSegmentedColormap, to_rgba

    if scene.forces is None:
        raise ValueError("the scene has no forces")
    inner = LinearSegmentedColormap.from_list("cable_force_inner", list(FORCE_COLORS), N=1024)
    s = scene.scale
    out = []
    for f, state in zip(scene.forces, scene.states, strict=True):
        if state in ("slack", "over"):
            out.append(to_rgba(SLACK_COLOR if state == "slack" else OVER_COLOR))
        else:
            out.append(
                tuple(float(c) for c in inner(float(np.clip((f - s.f_min) / (s.f_max - s.f_min), 0, 1))))
            )
    return out


def scene_axes(ax: Any, scene: Scene, path: np.ndarray | None = None) -> Any:
    """Draw ``scene`` into a 3-D matplotlib axes; returns the scalar mappable of the force colours.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.Axes3D
    scene : Scene
    path : (k, 3) array_like, optional
        A platform path to draw (m).
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    robot, geo = scene.robot, scene.geometry
    cmap, norm = force_colormap(scene)
    colors = cable_colors(scene) if scene.forces is not None else []
    if scene.floor is not None:
        ax.add_collection3d(
            Poly3DCollection([scene.floor], facecolor="#d0d0d0", alpha=0.25, edgecolor="none")
        )
    L = scene.world_axis_length
    for j in range(3):
        e = np.zeros(3)
        e[j] = L
        ax.plot([0, e[0]], [0, e[1]], [0, e[2]], color=_AXIS_COLORS[j], lw=1.5)
    for p in scene.pulleys:
        ax.plot(*scene.winch_stubs[p.cable].T, color="#7f7f7f", lw=1.0)
    a = robot.frame_anchors
    ax.scatter(*a.T, color="#222222", s=8, depthshade=False)
    for i in range(robot.m):
        ax.text(*a[i], f" {i + 1}", fontsize=8, color="#222222")
    for p in scene.pulleys:
        ax.add_collection3d(
            Poly3DCollection([p.rim[:-1]], facecolor="#8c8c9c", alpha=0.5, edgecolor="#4d4d5c", lw=0.5)
        )
    itf = scene.interference
    hit = {j for _, j in itf.obstacle_hits} if itf is not None else set()
    for ob in scene.obstacles:
        color = INTERFERENCE_COLOR if ob.index in hit else OBSTACLE_COLOR
        ax.add_collection3d(
            Poly3DCollection(
                list(ob.vertices[ob.faces]), facecolor=color, alpha=0.25, edgecolor=color, lw=0.3
            )
        )
        if len(ob.edges):
            ax.plot(*ob.edges.T, color="#8a4a12", lw=0.8)
    mesh_v, mesh_f = scene.platform_mesh_vertices, scene.platform_mesh_faces
    if mesh_v is not None and mesh_f is not None:
        ax.add_collection3d(
            Poly3DCollection(list(mesh_v[mesh_f]), facecolor="#4682b4", alpha=0.3, edgecolor="none")
        )
    elif len(scene.platform_faces):
        V = scene.platform_vertices
        ax.add_collection3d(
            Poly3DCollection(
                [V[f] for f in scene.platform_faces], facecolor="#4682b4", alpha=0.3, edgecolor="none"
            )
        )
    if len(scene.platform_outline):
        ax.plot(*scene.platform_outline.T, color="#1f3f66", lw=1.2)
    ax.scatter(
        *geo.platform_points.T, color="#1f3f66", s=30 if scene.platform_axes is None else 6, depthshade=False
    )
    if scene.platform_axes is not None:
        r = scene.pose6[:3]
        for j in range(3):
            q = r + scene.platform_axes[:, j]
            ax.plot([r[0], q[0]], [r[1], q[1]], [r[2], q[2]], color=_AXIS_COLORS[j], lw=2.0)
    if path is not None:
        P = np.asarray(path, dtype=float)
        ax.plot(*P.T, color="#ff7f0e", lw=1.2)
    if itf is not None:
        for i in itf.cables:
            ax.plot(
                *np.array([geo.leaving_points[i], geo.platform_points[i]]).T,
                color=INTERFERENCE_COLOR,
                lw=7.0,
                alpha=0.45,
                solid_capstyle="round",
            )
        if len(itf.pairs):
            ax.scatter(
                *itf.pair_points.reshape(-1, 3).T,
                color=INTERFERENCE_COLOR,
                marker="D",
                s=28,
                depthshade=False,
            )
    arcs = {p.cable: p.arc for p in scene.pulleys}
    for i in range(robot.m):
        seg = np.array([geo.leaving_points[i], geo.platform_points[i]])
        if scene.forces is None:
            color, ls, lw = "#555555", "-", 2.0
        else:
            state = scene.states[i]
            color = colors[i]
            ls = "--" if state == "slack" else "-"
            lw = 1.5 if state == "slack" else 4.0 if state == "over" else 2.5
        ax.plot(*seg.T, color=color, ls=ls, lw=lw)
        if i in arcs:
            ax.plot(*arcs[i].T, color=color, lw=lw)
    lo, hi = scene.lo, scene.hi
    span = np.maximum(hi - lo, 1e-3 * float(np.max(hi - lo)))
    pad = 0.04 * float(np.max(span))
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_zlim(lo[2] - pad, hi[2] + pad)
    ax.set_box_aspect(tuple(float(v) for v in span + 2 * pad))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    if robot.motion_pattern in ("1R2T", "2T") and span[2] <= 1e-3 * float(np.max(span)) * 1.01:
        ax.view_init(elev=90, azim=-90)  # the x-y plane from above
        ax.set_zticks([])
        ax.set_zlabel("")
    else:
        ax.view_init(elev=22, azim=-50)
    from matplotlib.cm import ScalarMappable

    return ScalarMappable(norm=norm, cmap=cmap)


def save_png(
    scene: Scene,
    path: str | Path,
    *,
    title: str | None = None,
    dpi: int = 130,
    run_path: np.ndarray | None = None,
) -> Path:
    """Write the scene as a PNG.

    Parameters
    ----------
    scene : Scene
    path : str or Path
    title : str, optional
        Default: the robot's name and the force source.
    dpi : int
    run_path : (k, 3) array_like, optional
        A platform path drawn with the scene (m).

    Returns
    -------
    Path
    """
    plt = require_matplotlib()
    fig = plt.figure(figsize=(9.0, 7.6))
    try:
        ax = fig.add_axes((0.0, 0.1, 0.86, 0.82), projection="3d")
        sm = scene_axes(ax, scene, run_path)
        if scene.forces is not None:
            s = scene.scale
            cax = fig.add_axes((0.87, 0.2, 0.025, 0.6))
            cb = fig.colorbar(sm, cax=cax)
            ticks = np.linspace(s.f_min, s.f_max, 5)
            cb.set_ticks([s.cmin + 0.5 * s.band, *ticks, s.cmax - 0.5 * s.band])
            cb.set_ticklabels(
                [
                    "slack",
                    f"{ticks[0]:.4g} (f_min)",
                    *(f"{t:.4g}" for t in ticks[1:-1]),
                    f"{ticks[-1]:.4g} (f_max)",
                    "over",
                ]
            )
            cb.set_label("cable force [N]")
        name = scene.robot.name
        fig.suptitle(
            title
            or (
                f"{name}: cables coloured by force ({scene.force_source})"
                if scene.forces is not None
                else name
            ),
            x=0.02,
            ha="left",
            fontsize=12,
        )
        fig.text(0.02, 0.015, _wrap(scene.caption, 120), fontsize=7.5, va="bottom", ha="left")
        p = Path(path)
        save_figure(fig, p, dpi=dpi)
    finally:
        plt.close(fig)
    return p


def robot_picture(
    robot: Any, path: str | Path, *, pose: np.ndarray | None = None, eta: float = 0.5, dpi: int = 110
) -> Path:
    """A picture of ``robot`` for a report (``info --out``, ``reproduce``): the scene as a PNG.

    Parameters
    ----------
    robot : Robot
    path : str or Path
    pose : (robot.pose_size,) array_like, optional
        Default: :func:`cablerobot.viz.scene.default_pose`.
    eta : float
        Preload of the cable forces shown (exact preload for gravity).
    dpi : int

    Returns
    -------
    Path
    """
    from cablerobot.viz.scene import build_scene

    return save_png(build_scene(robot, pose, eta=eta), path, dpi=dpi)


def _wrap(text: str, width: int) -> str:
    import textwrap

    return "\n".join(textwrap.fill(line, width) for line in text.split("\n"))
