"""A :class:`~cablerobot.viz.scene.Scene` as plotly traces and as a self-contained HTML file.

Every trace carries ``meta = {"kind": ..., ...}`` so that a reader (a test, a script, the page's
JavaScript) can find the cables, pulleys and platform in the figure's data without knowing the
drawing order. Kinds: ``"cable"`` (one per cable, the free length from the leaving point to the
platform anchor; ``meta["cable"]`` is the 1-based cable number, ``meta["force"]`` its force in N
and ``line.color`` holds that force on the fixed colour axis of :class:`ForceScale`),
``"cable_wrap"`` (the arc wrapped on a pulley, one per pulley), ``"pulley"`` (one disc per
pulley), ``"pulley_rims"``, ``"swivel_axes"``, ``"winch_side"``, ``"frame_anchors"``,
``"platform"``, ``"platform_edges"``, ``"platform_anchors"``, ``"platform_axis"``,
``"world_axis"``, ``"floor"``, ``"obstacle"`` (one translucent mesh per obstacle of the robot;
``meta["obstacle"]`` its 1-based number, ``meta["label"]``, ``meta["shape"]`` ``"box"`` or
``"mesh"``, ``meta["hit"]`` whether a cable meets it), ``"obstacle_edges"`` (the boxes' edges), and
for the workspace and runs ``"workspace"``, ``"path"``, ``"path_marker"``, ``"event"``. The
``"platform"`` trace is the robot's platform mesh when it has one (``meta["shape"] == "mesh"``;
the anchors' hull stays as ``"platform_edges"``), else the anchors' hull (``"hull"``).

With the interference checked (``build_scene(..., clearance=...)``): ``"interference"`` (the
offending cables drawn wide in ``INTERFERENCE_COLOR`` (:mod:`cablerobot.viz.scene`) around their force colour;
``meta["cables"]`` 1-based, ``meta["pairs"]`` the 1-based pairs within the clearance, closest
first), ``"interference_points"`` (markers at the closest points of those pairs, two per pair,
in that order) and, when no cable interferes, ``"closest_points"`` (the closest pair's points,
small and grey).

plotly is imported when a function here is called (the ``view`` extra).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cablerobot.atomic import atomic_path
from cablerobot.viz._deps import require_plotly
from cablerobot.viz.scene import INTERFERENCE_COLOR, OBSTACLE_COLOR, Scene

__all__ = [
    "AXIS_COLORS",
    "figure_layout",
    "scene_figure",
    "scene_layout",
    "scene_traces",
    "write_html",
]

#: colours of the x, y, z axes (world and platform)
AXIS_COLORS = ("#d62728", "#2ca02c", "#1f77b4")
_NO_FORCE_COLOR = "#555555"
_PULLEY_COLOR = "#8c8c9c"
_PLATFORM_COLOR = "#4682b4"


def _xyz(points: np.ndarray, digits: int | None = None) -> dict[str, list[float | None]]:
    """``x``, ``y``, ``z`` lists from ``(k, 3)`` points; NaN rows become ``None`` (gaps)."""
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    if digits is not None:
        P = np.round(P, digits)
    out: dict[str, list[float | None]] = {}
    for j, name in enumerate("xyz"):
        out[name] = [None if not math.isfinite(v) else float(v) for v in P[:, j]]
    return out


def _trace(kind: str, **kw: Any) -> dict[str, Any]:
    return {"type": kind, **kw}


def _disc(centre: np.ndarray, rim: np.ndarray) -> tuple[np.ndarray, list[int], list[int], list[int]]:
    """Fan triangulation of a closed rim around its centre."""
    ring = rim[:-1]
    V = np.vstack([centre[None, :], ring])
    q = len(ring)
    i = [0] * q
    j = [1 + k for k in range(q)]
    k = [1 + (t + 1) % q for t in range(q)]
    return V, i, j, k


def scene_traces(
    scene: Scene,
    *,
    scene_id: str = "scene",
    showlegend: bool = True,
    colorbar: bool = True,
    digits: int | None = None,
    group: str = "",
) -> list[Any]:
    """The plotly traces of a scene, in a fixed order for a given robot.

    Parameters
    ----------
    scene : Scene
    scene_id : str
        The plotly 3-D scene the traces belong to (``"scene"``, ``"scene2"``, ...).
    showlegend : bool
        Legend entries (one per group of traces).
    colorbar : bool
        Show the force colour bar (on the first cable).
    digits : int, optional
        Round coordinates to this many decimals (animation frames: smaller files).
    group : str
        Prefix of the legend groups (side-by-side scenes: ``"STD "``, ``"APC "``).

    Returns
    -------
    list of dict
        plotly traces as plain dicts (``{"type": "scatter3d", ...}``: no validation cost, so
        animation frames stay cheap), each with ``meta["kind"]`` (see the module docstring).
    """
    robot, geo = scene.robot, scene.geometry
    traces: list[Any] = []
    common = {"scene": scene_id}

    def legend(name: str, first: bool) -> dict[str, Any]:
        return {"legendgroup": group + name, "name": name, "showlegend": bool(showlegend and first)}

    # floor and world axes
    if scene.floor is not None:
        F = scene.floor
        traces.append(
            _trace(
                "mesh3d",
                **_xyz(F),
                i=[0, 0],
                j=[1, 2],
                k=[2, 3],
                color="#c8c8c8",
                opacity=0.25,
                hoverinfo="skip",
                meta={"kind": "floor"},
                **legend("floor", True),
                **common,
            )
        )
    L = scene.world_axis_length
    for j, name in enumerate("xyz"):
        end = np.zeros(3)
        end[j] = L
        traces.append(
            _trace(
                "scatter3d",
                **_xyz(np.array([np.zeros(3), end])),
                mode="lines",
                line={"color": AXIS_COLORS[j], "width": 4},
                hovertemplate=f"world {name} axis<extra></extra>",
                meta={"kind": "world_axis", "axis": name},
                **legend("world axes", j == 0),
                **common,
            )
        )
    nan = np.full(3, np.nan)
    traces += _obstacle_traces(scene, legend, common)
    # frame side: winch stubs, swivel axes, anchors
    if scene.pulleys:  # without pulleys the model knows no winch direction
        stubs = np.concatenate([np.vstack([scene.winch_stubs[p.cable], nan]) for p in scene.pulleys])
        traces.append(
            _trace(
                "scatter3d",
                **_xyz(stubs),
                mode="lines",
                line={"color": "#7f7f7f", "width": 3},
                hoverinfo="skip",
                meta={"kind": "winch_side"},
                **legend("winch side", True),
                **common,
            )
        )
    if scene.pulleys:
        rows = []
        for p in scene.pulleys:
            h = 2.5 * p.radius
            rows += [p.anchor - h * p.swivel_axis, p.anchor + h * p.swivel_axis, nan]
        traces.append(
            _trace(
                "scatter3d",
                **_xyz(np.array(rows)),
                mode="lines",
                line={"color": "#222222", "width": 2, "dash": "dot"},
                hoverinfo="skip",
                meta={"kind": "swivel_axes"},
                **legend("swivel axes", True),
                **common,
            )
        )
    a = robot.frame_anchors
    labels = [str(i + 1) for i in range(robot.m)]
    traces.append(
        _trace(
            "scatter3d",
            **_xyz(a),
            mode="markers+text",
            text=labels,
            textposition="top center",
            marker={"size": 3, "color": "#222222"},
            textfont={"size": 11, "color": "#222222"},
            customdata=[[robot.cable_label(i)] for i in range(robot.m)],
            hovertemplate="%{customdata[0]}: frame anchor<br>(%{x:.4f}, %{y:.4f}, %{z:.4f}) m<extra></extra>",
            meta={"kind": "frame_anchors"},
            **legend("frame anchors", True),
            **common,
        )
    )
    # pulleys: discs, rims (one trace), wrapped arcs
    for n, p in enumerate(scene.pulleys):
        V, i, j, k = _disc(p.centre, p.rim)
        traces.append(
            _trace(
                "mesh3d",
                **_xyz(V, digits),
                i=i,
                j=j,
                k=k,
                color=_PULLEY_COLOR,
                opacity=0.55,
                flatshading=True,
                hovertemplate=(
                    f"{robot.cable_label(p.cable)}: pulley r = {p.radius:.4g} m, swivel "
                    f"{math.degrees(p.swivel_angle):.1f} deg, wrap "
                    f"{math.degrees(p.wrap_angle):.1f} deg<extra></extra>"
                ),
                meta={"kind": "pulley", "cable": p.cable + 1},
                **legend("pulleys", n == 0),
                **common,
            )
        )
    if scene.pulleys:
        rims = np.concatenate([np.vstack([p.rim, nan]) for p in scene.pulleys])
        traces.append(
            _trace(
                "scatter3d",
                **_xyz(rims, digits),
                mode="lines",
                line={"color": "#4d4d5c", "width": 2},
                hoverinfo="skip",
                meta={"kind": "pulley_rims"},
                **legend("pulleys", False),
                **common,
            )
        )
    forces = scene.forces
    for p in scene.pulleys:
        line = _cable_line(scene, p.cable, 2, colorbar=False)
        traces.append(
            _trace(
                "scatter3d",
                **_xyz(p.arc, digits),
                mode="lines",
                line=line,
                hoverinfo="skip",
                meta={"kind": "cable_wrap", "cable": p.cable + 1},
                **legend("cables", False),
                **common,
            )
        )
    # platform: its mesh if it has one, else the anchors' hull
    mesh = scene.platform_mesh_vertices is not None
    V = scene.platform_mesh_vertices if mesh else scene.platform_vertices
    f = scene.platform_mesh_faces if mesh else scene.platform_faces
    if V is not None and f is not None and len(f):
        traces.append(
            _trace(
                "mesh3d",
                **_xyz(V, digits),
                i=f[:, 0].tolist(),
                j=f[:, 1].tolist(),
                k=f[:, 2].tolist(),
                color=_PLATFORM_COLOR,
                opacity=0.35,
                flatshading=True,
                hovertemplate=f"platform{' mesh' if mesh else ''}<extra></extra>",
                meta={"kind": "platform", "shape": "mesh" if mesh else "hull"},
                **legend("platform", True),
                **common,
            )
        )
    if len(scene.platform_outline):
        traces.append(
            _trace(
                "scatter3d",
                **_xyz(scene.platform_outline, digits),
                mode="lines",
                line={"color": "#1f3f66", "width": 4},
                hoverinfo="skip",
                meta={"kind": "platform_edges"},
                **legend("platform", not len(scene.platform_faces) and not mesh),
                **common,
            )
        )
    pp = geo.platform_points
    traces.append(
        _trace(
            "scatter3d",
            **_xyz(pp, digits),
            mode="markers",
            marker={"size": 6 if robot.motion_pattern in ("3T", "2T") else 3, "color": "#1f3f66"},
            customdata=[[robot.cable_label(i)] for i in range(robot.m)],
            hovertemplate=(
                "%{customdata[0]}: platform anchor<br>(%{x:.4f}, %{y:.4f}, %{z:.4f}) m<extra></extra>"
            ),
            meta={"kind": "platform_anchors"},
            **legend("platform", False),
            **common,
        )
    )
    if scene.platform_axes is not None:
        r = scene.pose6[:3]
        for j, name in enumerate("xyz"):
            traces.append(
                _trace(
                    "scatter3d",
                    **_xyz(np.array([r, r + scene.platform_axes[:, j]]), digits),
                    mode="lines",
                    line={"color": AXIS_COLORS[j], "width": 6},
                    hovertemplate=f"platform {name} axis<extra></extra>",
                    meta={"kind": "platform_axis", "axis": name},
                    **legend("platform axes", j == 0),
                    **common,
                )
            )
    traces += _interference_traces(scene, legend, common, digits)
    # cables last (drawn on top), one trace each
    for i in range(robot.m):
        seg = np.array([geo.leaving_points[i], geo.platform_points[i]])
        fi = None if forces is None else float(forces[i])
        state = scene.states[i]
        text = "no force" if fi is None else f"{fi:.1f} N"
        flag = {"slack": " (below f_min)", "over": " (above f_max)"}.get(state, "")
        itf = _cable_interference(scene, i)
        limits = f"limits {robot.f_min[i]:g} .. {robot.f_max[i]:g} N"
        traces.append(
            _trace(
                "scatter3d",
                **_xyz(seg, digits),
                mode="lines",
                line=_cable_line(scene, i, 7, colorbar=colorbar and i == 0),
                name=f"{robot.cable_label(i)}: {text}{flag}",
                legendgroup=group + "cables",
                showlegend=bool(showlegend and i == 0),
                hovertemplate=(
                    f"{robot.cable_label(i)}<br>force {text}{flag}<br>{limits}<br>free length "
                    f"{geo.free_lengths[i]:.4f} m{itf}<extra></extra>"
                ),
                meta={"kind": "cable", "cable": i + 1, "force": fi, "state": state},
                **common,
            )
        )
    if showlegend and robot.m:
        traces[-robot.m]["name"] = "cables"
    return traces


def _obstacle_traces(scene: Scene, legend: Any, common: dict[str, Any]) -> list[dict[str, Any]]:
    """One translucent mesh per obstacle, plus the boxes' edges in one trace."""
    itf = scene.interference
    hit = {j for _, j in itf.obstacle_hits} if itf is not None else set()
    out: list[dict[str, Any]] = []
    for n, ob in enumerate(scene.obstacles):
        met = ob.index in hit
        who = ""
        if met and itf is not None:
            who = "<br>met by " + ", ".join(
                scene.robot.cable_label(i) for i, j in itf.obstacle_hits if j == ob.index
            )
        out.append(
            _trace(
                "mesh3d",
                **_xyz(ob.vertices),
                i=ob.faces[:, 0].tolist(),
                j=ob.faces[:, 1].tolist(),
                k=ob.faces[:, 2].tolist(),
                color=INTERFERENCE_COLOR if met else OBSTACLE_COLOR,
                opacity=0.3,
                flatshading=True,
                hovertemplate=f"{ob.label}: {ob.kind}{who}<extra></extra>",
                meta={
                    "kind": "obstacle",
                    "obstacle": ob.index + 1,
                    "name": ob.name,
                    "label": ob.label,
                    "shape": ob.kind,
                    "hit": met,
                },
                **legend("obstacles", n == 0),
                **common,
            )
        )
    edges = [ob.edges for ob in scene.obstacles if len(ob.edges)]
    if edges:
        out.append(
            _trace(
                "scatter3d",
                **_xyz(np.concatenate(edges)),
                mode="lines",
                line={"color": "#8a4a12", "width": 2},
                hoverinfo="skip",
                meta={"kind": "obstacle_edges"},
                **legend("obstacles", False),
                **common,
            )
        )
    return out


def _cable_interference(scene: Scene, i: int) -> str:
    """Hover text of cable ``i``'s interference (``"<br>INTERFERENCE: ..."``), or empty."""
    itf = scene.interference
    if itf is None or i not in itf.cables:
        return ""
    lab = scene.robot.cable_label
    res = itf.result
    parts = [
        f"{lab(b if a == i else a)} at {itf.distance_text(float(res.distances[a, b]))}"
        for a, b in itf.pairs
        if i in (a, b)
    ]
    if i in itf.platform_cables:
        parts.append("through the platform")
    parts += [f"meets {res.obstacle_labels[j]}" for c, j in itf.obstacle_hits if c == i]
    return "<br>INTERFERENCE: " + "; ".join(parts)


def _interference_traces(
    scene: Scene, legend: Any, common: dict[str, Any], digits: int | None
) -> list[dict[str, Any]]:
    """The interfering cables as wide bands and the closest points of the pairs (none if unchecked)."""
    itf = scene.interference
    if itf is None:
        return []
    robot, geo = scene.robot, scene.geometry
    lab = robot.cable_label
    nan = np.full(3, np.nan)
    out: list[dict[str, Any]] = []
    if itf.cables:
        rows = np.concatenate(
            [np.vstack([geo.leaving_points[i], geo.platform_points[i], nan]) for i in itf.cables]
        )
        out.append(
            _trace(
                "scatter3d",
                **_xyz(rows, digits),
                mode="lines",
                line={"color": INTERFERENCE_COLOR, "width": 16},
                opacity=0.55,
                hoverinfo="skip",
                meta={
                    "kind": "interference",
                    "cables": [i + 1 for i in itf.cables],
                    "pairs": [[i + 1, j + 1] for i, j in itf.pairs],
                },
                **legend("interference", True),
                **common,
            )
        )
    if len(itf.pairs):
        text = [
            f"{lab(i)} and {lab(j)}: {itf.distance_text(float(itf.result.distances[i, j]))}"
            for i, j in itf.pairs
            for _ in (0, 1)
        ]
        out.append(
            _trace(
                "scatter3d",
                **_xyz(itf.pair_points.reshape(-1, 3), digits),
                mode="markers",
                marker={"size": 6, "color": INTERFERENCE_COLOR, "symbol": "diamond"},
                text=text,
                hovertemplate="closest points of %{text}<extra></extra>",
                meta={"kind": "interference_points", "pairs": [[i + 1, j + 1] for i, j in itf.pairs]},
                **legend("interference", not itf.cables),
                **common,
            )
        )
    elif itf.closest_points is not None and itf.closest_pair is not None:
        i, j = itf.closest_pair
        out.append(
            _trace(
                "scatter3d",
                **_xyz(itf.closest_points, digits),
                mode="lines+markers",
                line={"color": "#777777", "width": 2, "dash": "dot"},
                marker={"size": 3, "color": "#777777"},
                hovertemplate=(
                    f"closest cables: {lab(i)} and {lab(j)} at {itf.distance_text(itf.min_distance)}"
                    "<extra></extra>"
                ),
                meta={"kind": "closest_points", "pair": [i + 1, j + 1]},
                **legend("closest cables", True),
                **common,
            )
        )
    return out


def _cable_line(scene: Scene, i: int, width: float, colorbar: bool) -> dict[str, Any]:
    """Line style of cable ``i``: force on the fixed colour axis; slack dashed, over limit wider."""
    s = scene.scale
    if scene.forces is None:
        return {"color": _NO_FORCE_COLOR, "width": width}
    f = float(scene.forces[i])
    state = scene.states[i]
    line: dict[str, Any] = {
        "color": [f, f],
        "cmin": s.cmin,
        "cmax": s.cmax,
        "colorscale": s.colorscale,
        "width": width + (3 if state == "over" else 0),
        "dash": "solid",
    }
    if state == "slack":
        line["dash"] = "dash"
        line["width"] = max(2.0, width - 3)
    if colorbar:
        ticks = np.linspace(s.f_min, s.f_max, 5)
        line["showscale"] = True
        line["colorbar"] = {
            "title": {"text": "cable force [N]"},
            "tickvals": [s.cmin + 0.5 * s.band, *ticks.tolist(), s.cmax - 0.5 * s.band],
            "ticktext": [
                "slack",
                f"{ticks[0]:.4g} (f_min)",
                *(f"{t:.4g}" for t in ticks[1:-1]),
                f"{ticks[-1]:.4g} (f_max)",
                "over",
            ],
            "len": 0.75,
            "x": 1.02,
            "thickness": 16,
        }
    else:
        line["showscale"] = False
    return line


def scene_layout(scene: Scene, lo: np.ndarray | None = None, hi: np.ndarray | None = None) -> dict[str, Any]:
    """The plotly layout of one 3-D scene: axes in m, equal scale, a camera that suits the robot."""
    lo = scene.lo if lo is None else lo
    hi = scene.hi if hi is None else hi
    pad = 0.05 * float(np.linalg.norm(hi - lo) or 1.0)
    axes = {}
    for j, name in enumerate("xyz"):
        axes[f"{name}axis"] = {
            "title": {"text": f"{name} [m]"},
            "range": [float(lo[j] - pad), float(hi[j] + pad)],
            "backgroundcolor": "#f7f7f7",
            "gridcolor": "#dddddd",
        }
    span = (hi - lo) + 2 * pad
    ratio = span / float(np.max(span))
    planar = scene.robot.motion_pattern in ("1R2T", "2T")
    camera = (
        {
            "eye": {"x": 0.0, "y": 0.0, "z": 2.0},
            "up": {"x": 0.0, "y": 1.0, "z": 0.0},
            "projection": {"type": "orthographic"},
        }
        if planar
        else {"eye": {"x": 1.25, "y": -1.25, "z": 0.75}, "up": {"x": 0.0, "y": 0.0, "z": 1.0}}
    )
    return {
        **axes,
        "aspectmode": "manual",
        "aspectratio": {"x": float(ratio[0]), "y": float(ratio[1]), "z": float(max(ratio[2], 0.05))},
        "camera": camera,
    }


def figure_layout(title: str, caption: str, height: int = 680) -> dict[str, Any]:
    """Common layout: title, a caption under it (lines split at ``\\n``), legend, margins."""
    return {
        "title": {"text": title, "x": 0.01, "xanchor": "left", "y": 0.985, "yanchor": "top"},
        "height": height,
        "margin": {"l": 0, "r": 0, "t": 100, "b": 10},
        "legend": {"x": 0.0, "y": 0.98, "bgcolor": "rgba(255,255,255,0.6)"},
        "annotations": [_caption(caption)],
        "paper_bgcolor": "white",
    }


def _caption(text: str) -> dict[str, Any]:
    return {
        "text": "<br>".join(text.split("\n")),
        "xref": "paper",
        "yref": "paper",
        "x": 0.0,
        "y": 1.0,
        "xanchor": "left",
        "yanchor": "bottom",
        "yshift": 6,
        "showarrow": False,
        "align": "left",
        "font": {"size": 12},
        "name": "caption",
    }


def scene_figure(scene: Scene, extra_traces: Sequence[Any] = (), title: str | None = None) -> Any:
    """The interactive figure of one scene.

    Parameters
    ----------
    scene : Scene
    extra_traces : sequence of dict
        Drawn with the scene (e.g. a workspace from :func:`cablerobot.viz.workspace.workspace_traces`).
    title : str, optional
        Default: the robot's name and the source of the forces.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    go = require_plotly()
    traces = scene_traces(scene)
    fig = go.Figure(data=[*traces, *extra_traces])
    name = scene.robot.name
    title = title or (
        f"{name}: cables coloured by force ({scene.force_source})" if scene.forces is not None else name
    )
    lo, hi = scene.lo, scene.hi
    for t in extra_traces:
        meta = t.get("meta") or {}
        if meta.get("kind") == "workspace" and t.get("x"):
            P = np.column_stack(
                [np.asarray(t["x"], float), np.asarray(t["y"], float), np.asarray(t["z"], float)]
            )
            lo, hi = np.minimum(lo, P.min(axis=0)), np.maximum(hi, P.max(axis=0))
    fig.update_layout(scene=scene_layout(scene, lo, hi), **figure_layout(title, scene.caption))
    return fig


def write_html(fig: Any, path: str | Path) -> Path:
    """Write ``fig`` as one self-contained HTML file (plotly.js inlined: opens without network).

    Parameters
    ----------
    fig : plotly.graph_objects.Figure or dict
        A figure, or a figure dict (written without validation: large animations).
    path : str or Path

    Returns
    -------
    Path
    """
    require_plotly()
    import plotly.io as pio

    p = Path(path)
    with atomic_path(p) as tmp:
        _write_html(pio, fig, tmp)
    return p


def _write_html(pio: Any, fig: Any, p: Path) -> None:
    pio.write_html(
        fig,
        p,
        include_plotlyjs=True,
        full_html=True,
        auto_play=False,
        validate=False,
        config={
            "displaylogo": False,
            "responsive": True,
            "toImageButtonOptions": {"format": "png", "scale": 2},
        },
    )
