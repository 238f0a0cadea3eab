"""Handling runs animated: the robot moving through a ``handling_*.npz`` log, with a time slider.

:func:`run_figure` turns one or two runs (:class:`~cablerobot.studies.handling.HandlingTrace`,
e.g. STD and APC of ``cablerobot handling``) into a plotly figure dict: per run a 3-D scene with
the robot at the simulated (true) pose and its cables coloured by the true cable forces, the
platform's path with the load, unload and jam marks, and below a chart of the smallest and
largest cable force and of eta over time with a cursor. Frames (at most ``max_frames``, evenly
spaced in time) move the platform, cables, pulleys and cursor; a slider and a play button drive
them.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cablerobot.errors import ScenarioError
from cablerobot.model.robot import Robot
from cablerobot.viz.plotly_scene import _caption, figure_layout, scene_layout, scene_traces
from cablerobot.viz.scene import Scene, build_scene, format_pose, scene_bounds

__all__ = [
    "DEFAULT_MAX_FRAMES",
    "MOVING_KINDS",
    "RUN_FORCES",
    "check_run",
    "frame_indices",
    "load_run",
    "run_figure",
]

#: frames of an animation by default (evenly spaced in time)
DEFAULT_MAX_FRAMES = 200
#: how scenes of a run name their forces
RUN_FORCES = "of the run (true, simulated)"
#: trace kinds the frames update
MOVING_KINDS = frozenset(
    {
        "cable",
        "cable_wrap",
        "pulley",
        "pulley_rims",
        "platform",
        "platform_edges",
        "platform_anchors",
        "platform_axis",
        "path_marker",
    }
)
#: rim points of pulleys in animation frames (smaller files)
_FRAME_RIM_POINTS = 13
#: decimals of coordinates in frames (0.1 mm)
_DIGITS = 4
_RUN_COLORS = ("#ff7f0e", "#9467bd")


def load_run(path: str | Path) -> Any:
    """Read a handling run written by ``cablerobot handling`` (``handling_std.npz``, ...).

    Returns
    -------
    HandlingTrace

    Raises
    ------
    ScenarioError
        If the file cannot be read or is no handling log (names the file and why).
    """
    from cablerobot.output_folder import IncompleteFolderError, require_complete
    from cablerobot.studies.handling_io import load_trace_npz

    p = Path(path)
    if not p.is_file():
        raise ScenarioError(f"--log {p}: no such file (expected a handling_*.npz of cablerobot handling)")
    try:
        require_complete(p, f"--log {p}")
    except IncompleteFolderError as exc:
        raise ScenarioError(str(exc)) from None
    try:
        return load_trace_npz(p)
    except KeyError as exc:
        raise ScenarioError(
            f"--log {p}: not a handling log of cablerobot handling: array {exc} missing"
        ) from None
    except (ValueError, OSError, EOFError) as exc:
        raise ScenarioError(f"--log {p}: cannot read it as a handling log: {exc}") from None


def check_run(robot: Robot, trace: Any, source: str = "--log") -> None:
    """Check that a run fits ``robot`` (number of cables and pose size).

    Raises
    ------
    ScenarioError
        If the run has another number of cables or pose components than the robot.
    """
    p = len(trace.pose_names)
    if trace.m != robot.m or p != robot.pose_size:
        raise ScenarioError(
            f"{source}: the run has {trace.m} cables and pose [{', '.join(trace.pose_names)}], but robot "
            f"{robot.name!r} has {robot.m} cables and {robot.pose_size} pose components; give the robot the "
            "run was made with"
        )


def frame_indices(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Index of the sample of ``t`` nearest to each of ``times`` (both increasing), ``(len(times),)``.

    Examples
    --------
    >>> frame_indices(np.array([0.0, 1.0, 2.0]), np.array([0.0, 0.4, 0.6, 5.0])).tolist()
    [0, 0, 1, 2]
    """
    t = np.asarray(t, dtype=float)
    k = np.clip(np.searchsorted(t, times), 1, t.size - 1)
    left = times - t[k - 1] <= t[k] - times
    return np.where(left, k - 1, k)


def _phase(trace: Any, t: float) -> str:
    for a, b in trace.exclude:
        if a <= t <= b:
            return "jam"
    names = sorted(trace.events.items(), key=lambda kv: kv[1])
    now = [n for n, v in names if v <= t]
    return f"after {now[-1]}" if now else "before load"


def _frame_caption(robot: Robot, runs: Sequence[tuple[str, Any]], idx: Sequence[int]) -> str:
    lines = []
    for (label, tr), k in zip(runs, idx, strict=True):
        f = tr.forces_true[k]
        low = [robot.cable_label(i) for i in range(robot.m) if f[i] < robot.f_min[i] - 1e-6 * robot.f_max[i]]
        high = [robot.cable_label(i) for i in range(robot.m) if f[i] > robot.f_max[i] * (1 + 1e-6)]
        flag = (f"; below f_min: {', '.join(low)}" if low else "") + (
            f"; above f_max: {', '.join(high)}" if high else ""
        )
        lines.append(
            f"{label}: t = {tr.t[k]:.2f} s ({_phase(tr, float(tr.t[k]))}), eta = {tr.eta[k]:.2f}, "
            f"forces {f.min():.0f}..{f.max():.0f} N{flag}; {format_pose(robot, tr.pose_true[k])}"
        )
    return "\n".join(lines)


def _path_traces(robot: Robot, label: str, tr: Any, scene_id: str, color: str) -> list[dict[str, Any]]:
    from cablerobot.kinematics.poses import full_poses

    P = full_poses(robot, tr.pose_true)[:, :3]
    step = max(1, P.shape[0] // 2000)
    Ps = np.round(P[::step], _DIGITS)
    out = [
        {
            "type": "scatter3d",
            "scene": scene_id,
            "x": Ps[:, 0].tolist(),
            "y": Ps[:, 1].tolist(),
            "z": Ps[:, 2].tolist(),
            "mode": "lines",
            "line": {"color": color, "width": 3},
            "name": f"{label} path",
            "hoverinfo": "skip",
            "meta": {"kind": "path", "run": label},
        }
    ]
    for a, b in tr.exclude:
        m = (tr.t >= a) & (tr.t <= b)
        if np.any(m):
            J = P[m][:: max(1, int(np.sum(m)) // 200)]
            out.append(
                {
                    "type": "scatter3d",
                    "scene": scene_id,
                    "x": J[:, 0].tolist(),
                    "y": J[:, 1].tolist(),
                    "z": J[:, 2].tolist(),
                    "mode": "lines",
                    "line": {"color": "#e0121b", "width": 8},
                    "name": f"{label} jam {a:.1f}..{b:.1f} s",
                    "hoverinfo": "name",
                    "meta": {"kind": "event", "event": "jam", "run": label},
                }
            )
    for name, te in tr.events.items():
        k = int(frame_indices(tr.t, np.array([te]))[0])
        out.append(
            {
                "type": "scatter3d",
                "scene": scene_id,
                "x": [float(P[k, 0])],
                "y": [float(P[k, 1])],
                "z": [float(P[k, 2])],
                "mode": "markers+text",
                "text": [name],
                "textposition": "middle right",
                "marker": {"size": 5, "color": "#000000", "symbol": "diamond"},
                "name": f"{label} {name} at {te:.1f} s",
                "hoverinfo": "name",
                "showlegend": False,
                "meta": {"kind": "event", "event": name, "run": label},
            }
        )
    return out


def _slim(trace: dict[str, Any]) -> dict[str, Any]:
    """What a frame changes in a moving trace (plotly merges frame data into the trace)."""
    out = {key: trace[key] for key in ("x", "y", "z") if key in trace}
    kind = trace["meta"]["kind"]
    if kind in ("cable", "cable_wrap"):
        line = trace["line"]
        out["line"] = {key: line[key] for key in ("color", "width", "dash") if key in line}
    if kind in ("cable", "pulley"):
        out["hovertemplate"] = trace["hovertemplate"]
    if kind == "platform":
        out.update(i=trace["i"], j=trace["j"], k=trace["k"])
    return out


def _marker(P: np.ndarray, scene_id: str, color: str, label: str) -> dict[str, Any]:
    return {
        "type": "scatter3d",
        "scene": scene_id,
        "x": [float(P[0])],
        "y": [float(P[1])],
        "z": [float(P[2])],
        "mode": "markers",
        "marker": {"size": 4, "color": color},
        "showlegend": False,
        "hoverinfo": "skip",
        "meta": {"kind": "path_marker", "run": label},
    }


def run_figure(
    robot: Robot,
    runs: Sequence[tuple[str, Any]],
    *,
    max_frames: int = DEFAULT_MAX_FRAMES,
    extra_traces: Sequence[dict[str, Any]] = (),
    title: str | None = None,
) -> dict[str, Any]:
    """The animated figure of one or two handling runs, side by side.

    Parameters
    ----------
    robot : Robot
        The robot the runs were made with (checked: cables and pose size).
    runs : sequence of (label, HandlingTrace)
        One or two runs, e.g. ``[("STD", std), ("APC", apc)]``.
    max_frames : int
        Most animation frames (at least 2), evenly spaced over the first run's time.
    extra_traces : sequence of dict
        Static traces added to every scene (e.g. a workspace; their ``scene`` is replaced).
    title : str, optional

    Returns
    -------
    dict
        A plotly figure dict (``data``, ``layout``, ``frames``); write it with
        :func:`cablerobot.viz.plotly_scene.write_html`. Trace ``meta`` as in
        :mod:`cablerobot.viz.plotly_scene`, plus ``meta["run"]`` (the label).

    Raises
    ------
    ScenarioError
        No run, more than two, or a run that does not fit ``robot``.
    """
    if not 1 <= len(runs) <= 2:
        raise ScenarioError(f"--log takes one or two handling runs (STD and APC), got {len(runs)}")
    if max_frames < 2:
        raise ScenarioError(f"max_frames must be at least 2, got {max_frames}")
    for label, tr in runs:
        check_run(robot, tr, f"--log ({label})")
    t0 = min(float(tr.t[0]) for _, tr in runs)
    t1 = max(float(tr.t[-1]) for _, tr in runs)
    nframes = int(min(max_frames, max(tr.t.size for _, tr in runs)))
    times = np.linspace(t0, t1, nframes)
    idx = [frame_indices(tr.t, times) for _, tr in runs]
    ncol = len(runs)
    data: list[dict[str, Any]] = []
    moving: list[int] = []
    layout: dict[str, Any] = {}
    scene_ids = ["scene" if c == 0 else f"scene{c + 1}" for c in range(ncol)]
    first_scenes: list[Scene] = []
    # bounds over every frame's platform points, so that the axes stay put while it moves
    from cablerobot.kinematics.inverse import cable_geometry

    pts = [
        cable_geometry(robot, tr.pose_true[ix]).platform_points.reshape(-1, 3)
        for (_, tr), ix in zip(runs, idx, strict=True)
    ]
    for c, ((label, tr), ix) in enumerate(zip(runs, idx, strict=True)):
        sid = scene_ids[c]
        k = int(ix[0])
        sc = build_scene(
            robot,
            tr.pose_true[k],
            forces=tr.forces_true[k],
            rim_points=_FRAME_RIM_POINTS,
            force_label=RUN_FORCES,
        )
        first_scenes.append(sc)
        traces = scene_traces(sc, scene_id=sid, showlegend=c == 0, colorbar=c == 0, digits=_DIGITS, group="")
        for tr_dict in traces:
            tr_dict["meta"] = {**tr_dict["meta"], "run": label}
        traces += _path_traces(robot, label, tr, sid, _RUN_COLORS[c % 2])
        traces.append(_marker(np.asarray(sc.pose6[:3]), sid, _RUN_COLORS[c % 2], label))
        for e in extra_traces:
            traces.append({**e, "scene": sid, "showlegend": bool(e.get("showlegend", True)) and c == 0})
        base = len(data)
        moving += [base + j for j, t in enumerate(traces) if t["meta"]["kind"] in MOVING_KINDS]
        data += traces
    lo, hi = scene_bounds(robot, *pts, first_scenes[0].lo[None, :], first_scenes[0].hi[None, :])
    for e in extra_traces:
        if e.get("x"):
            P = np.column_stack(
                [np.asarray(e["x"], float), np.asarray(e["y"], float), np.asarray(e["z"], float)]
            )
            lo, hi = np.minimum(lo, P.min(axis=0)), np.maximum(hi, P.max(axis=0))
    gap = 0.02
    for c, sid in enumerate(scene_ids):
        layout[sid] = {
            **scene_layout(first_scenes[c], lo, hi),
            "domain": {
                "x": [c / ncol + (gap if c else 0), (c + 1) / ncol - (gap if c < ncol - 1 else 0)],
                "y": [0.34, 1.0],
            },
        }
    # chart: smallest and largest cable force per run, eta, the limits and a time cursor
    fmin, fmax = float(np.min(robot.f_min)), float(np.max(robot.f_max))
    for c, (label, tr) in enumerate(runs):
        step = max(1, tr.t.size // 3000)
        tt = np.round(tr.t[::step], 4).tolist()
        for what, fn in (("max", np.max), ("min", np.min)):
            data.append(
                {
                    "type": "scatter",
                    "xaxis": "x",
                    "yaxis": "y",
                    "x": tt,
                    "y": np.round(fn(tr.forces_true[::step], axis=1), 3).tolist(),
                    "mode": "lines",
                    "line": {
                        "color": _RUN_COLORS[c % 2],
                        "width": 1.5,
                        "dash": "solid" if what == "max" else "dot",
                    },
                    "name": f"{label}: {what} cable force",
                    "meta": {"kind": "force_chart", "run": label},
                }
            )
    tr0 = runs[0][1]
    step = max(1, tr0.t.size // 3000)
    data.append(
        {
            "type": "scatter",
            "xaxis": "x",
            "yaxis": "y2",
            "x": np.round(tr0.t[::step], 4).tolist(),
            "y": np.round(tr0.eta[::step], 4).tolist(),
            "mode": "lines",
            "line": {"color": "#2ca02c", "width": 2, "shape": "hv"},
            "name": "eta (schedule)",
            "meta": {"kind": "eta_chart"},
        }
    )
    top = max(fmax, max(float(np.max(tr.forces_true)) for _, tr in runs)) * 1.05
    bottom = min(0.0, min(float(np.min(tr.forces_true)) for _, tr in runs))
    data.append(
        {
            "type": "scatter",
            "xaxis": "x",
            "yaxis": "y",
            "x": [times[0], times[0]],
            "y": [bottom, top],
            "mode": "lines",
            "line": {"color": "#000000", "width": 1.5},
            "showlegend": False,
            "hoverinfo": "skip",
            "meta": {"kind": "time_cursor"},
        }
    )
    moving.append(len(data) - 1)
    shapes = [
        {
            "type": "line",
            "xref": "x",
            "yref": "y",
            "x0": t0,
            "x1": t1,
            "y0": v,
            "y1": v,
            "line": {"color": col, "width": 1, "dash": "dash"},
        }
        for v, col in ((fmin, "#9a9a9a"), (fmax, "#e0121b"))
    ]
    for te in tr0.events.values():
        shapes.append(
            {
                "type": "line",
                "xref": "x",
                "yref": "paper",
                "x0": te,
                "x1": te,
                "y0": 0.0,
                "y1": 0.22,
                "line": {"color": "#000000", "width": 1, "dash": "dot"},
            }
        )
    for a, b in tr0.exclude:
        shapes.append(
            {
                "type": "rect",
                "xref": "x",
                "yref": "paper",
                "x0": a,
                "x1": b,
                "y0": 0.0,
                "y1": 0.22,
                "fillcolor": "rgba(224,18,27,0.12)",
                "line": {"width": 0},
            }
        )
    event_notes = [
        {
            "text": name,
            "xref": "x",
            "yref": "paper",
            "x": te,
            "y": 0.22,
            "showarrow": False,
            "yanchor": "bottom",
            "font": {"size": 10},
        }
        for name, te in tr0.events.items()
    ]
    event_notes += [
        {
            "text": "jam",
            "xref": "x",
            "yref": "paper",
            "x": 0.5 * (a + b),
            "y": 0.22,
            "showarrow": False,
            "yanchor": "bottom",
            "font": {"size": 10, "color": "#e0121b"},
        }
        for a, b in tr0.exclude
    ]
    run_titles = [
        {
            "text": f"<b>{label}</b>",
            "xref": "paper",
            "yref": "paper",
            "x": (c + 0.5) / ncol,
            "y": 1.0,
            "xanchor": "center",
            "yanchor": "top",
            "showarrow": False,
            "font": {"size": 14},
        }
        for c, (label, _) in enumerate(runs)
    ]
    static_notes = [*run_titles, *event_notes]
    layout.update(
        figure_layout(
            title
            or f"{robot.name}: handling run{'s' if ncol > 1 else ''} "
            f"{' and '.join(lbl for lbl, _ in runs)} (cables coloured by true force)",
            _frame_caption(robot, runs, [int(ix[0]) for ix in idx]),
            height=900,
        )
    )
    layout["margin"] = {"l": 0, "r": 0, "t": 110, "b": 80}
    layout["annotations"] = [*layout["annotations"], *static_notes]
    layout["shapes"] = shapes
    layout["xaxis"] = {"domain": [0.05, 0.9], "title": {"text": "t [s]"}, "range": [t0, t1], "anchor": "y"}
    layout["yaxis"] = {"domain": [0.0, 0.22], "title": {"text": "cable force [N]"}, "range": [bottom, top]}
    layout["yaxis2"] = {
        "overlaying": "y",
        "side": "right",
        "range": [0, 1.05],
        "tickvals": [0.0, 0.25, 0.5, 0.75, 1.0],
        "title": {"text": "eta"},
        "anchor": "x",
    }
    layout["legend"] = {
        "orientation": "h",
        "x": 0.0,
        "y": 0.335,
        "yanchor": "top",
        "bgcolor": "rgba(255,255,255,0.6)",
        "font": {"size": 10},
    }
    # frames
    frames = []
    for f in range(nframes):
        fdata: list[dict[str, Any]] = []
        for c, ((label, tr), ix) in enumerate(zip(runs, idx, strict=True)):
            k = int(ix[f])
            sc = build_scene(
                robot,
                tr.pose_true[k],
                forces=tr.forces_true[k],
                rim_points=_FRAME_RIM_POINTS,
                force_label=RUN_FORCES,
            )
            traces = scene_traces(
                sc, scene_id=scene_ids[c], showlegend=c == 0, colorbar=c == 0, digits=_DIGITS
            )
            for tr_dict in traces:
                tr_dict["meta"] = {**tr_dict["meta"], "run": label}
            traces.append(_marker(np.asarray(sc.pose6[:3]), scene_ids[c], _RUN_COLORS[c % 2], label))
            fdata += [_slim(t) for t in traces if t["meta"]["kind"] in MOVING_KINDS]
        tf = float(times[f])
        fdata.append({"type": "scatter", "x": [tf, tf], "y": [bottom, top]})
        caption = _frame_caption(robot, runs, [int(ix[f]) for ix in idx])
        frames.append(
            {
                "name": f"{f}",
                "data": fdata,
                "traces": moving,
                "layout": {"annotations": [_caption(caption), *static_notes]},
            }
        )
    if len(frames[0]["data"]) != len(moving):  # the same robot gives the same traces in every frame
        raise AssertionError("animation frames and moving traces differ")  # pragma: no cover
    anim = {"frame": {"duration": 0, "redraw": True}, "mode": "immediate", "transition": {"duration": 0}}
    layout["sliders"] = [
        {
            "active": 0,
            "x": 0.05,
            "len": 0.85,
            "y": -0.02,
            "yanchor": "top",
            "pad": {"t": 30},
            "currentvalue": {"prefix": "t = ", "suffix": " s"},
            "steps": [
                {"label": f"{times[f]:.1f}", "method": "animate", "args": [[f"{f}"], anim]}
                for f in range(nframes)
            ],
        }
    ]
    play = {
        "frame": {"duration": 80, "redraw": True},
        "fromcurrent": True,
        "transition": {"duration": 0},
        "mode": "immediate",
    }
    layout["updatemenus"] = [
        {
            "type": "buttons",
            "direction": "left",
            "x": 0.0,
            "y": -0.02,
            "xanchor": "left",
            "yanchor": "top",
            "pad": {"t": 30, "r": 10},
            "showactive": False,
            "buttons": [
                {"label": "Play", "method": "animate", "args": [None, play]},
                {"label": "Pause", "method": "animate", "args": [[None], anim]},
            ],
        }
    ]
    return {"data": data, "layout": layout, "frames": frames}
