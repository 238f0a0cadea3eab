"""A workspace result (``workspace.npz`` of ``cablerobot workspace``) as points coloured by margin.

One trace per eta (only the first visible; the figure's eta buttons switch between them): the
positions of the total orientation workspace (feasible at every orientation of the grid), coloured
by the smallest capacity margin over the orientations (N, distance of the forces to the nearer
limit).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cablerobot.errors import ScenarioError
from cablerobot.model.robot import Robot

__all__ = ["WorkspacePoints", "eta_buttons", "load_workspace", "workspace_traces"]

#: most points drawn per eta (a coarser subsample beyond)
MAX_POINTS = 20_000


class WorkspacePoints:
    """Feasible positions and their margin per eta, read from ``workspace.npz``.

    Attributes
    ----------
    etas : (E,) ndarray
    points : list of (k_e, 3) ndarray, m
        Positions feasible at every orientation, per eta (z = 0 for a robot in the x-y plane).
    margin : list of (k_e,) ndarray, N
        Smallest capacity margin over the orientations at those positions.
    total : int
        Positions of the grid.
    source : str
    """

    def __init__(
        self, etas: np.ndarray, points: list[np.ndarray], margin: list[np.ndarray], total: int, source: str
    ) -> None:
        self.etas, self.points, self.margin, self.total, self.source = etas, points, margin, total, source


def load_workspace(path: str | Path, robot: Robot) -> WorkspacePoints:
    """Read ``workspace.npz`` and keep the positions feasible at every orientation, per eta.

    Parameters
    ----------
    path : str or Path
    robot : Robot
        The robot the workspace was computed for (checked: position axes, cables).

    Returns
    -------
    WorkspacePoints

    Raises
    ------
    ScenarioError
        If the file is missing, unreadable, not a workspace result, or made for another kind of
        robot (names the file and what was expected).
    """
    p = Path(path)
    if not p.is_file():
        raise ScenarioError(f"--workspace {p}: no such file (expected workspace.npz of cablerobot workspace)")
    try:
        with np.load(p, allow_pickle=False) as z:
            files = set(z.files)
            need = {"etas", "feasible", "margin", "x", "y"}
            if not need <= files:
                raise ScenarioError(
                    f"--workspace {p}: not a workspace result of cablerobot workspace: "
                    f"arrays {sorted(need - files)} missing"
                )
            etas = np.asarray(z["etas"], dtype=float).reshape(-1)
            feasible = np.asarray(z["feasible"], dtype=bool)
            margin = np.asarray(z["margin"], dtype=float)
            axes = [np.asarray(z[n], dtype=float) for n in ("x", "y", "z") if n in files]
            forces_m = int(z["forces"].shape[-1]) if "forces" in files else None
    except ScenarioError:
        raise
    except (ValueError, OSError, EOFError) as exc:
        raise ScenarioError(f"--workspace {p}: cannot read it as a workspace result: {exc}") from None
    k = 3 if 2 in robot.pose_indices else 2
    if len(axes) != k:
        raise ScenarioError(
            f"--workspace {p}: a grid over {len(axes)} position axes, but robot {robot.name!r} "
            f"({robot.motion_pattern}) moves along {k}"
        )
    if forces_m is not None and forces_m != robot.m:
        raise ScenarioError(
            f"--workspace {p}: forces of {forces_m} cables, but robot {robot.name!r} has "
            f"{robot.m}; give the robot the workspace was computed for"
        )
    grid = (etas.size, -1, *(a.size for a in axes))
    try:
        feasible = feasible.reshape(grid)
        margin = margin.reshape(grid)
    except ValueError:
        raise ScenarioError(
            f"--workspace {p}: arrays feasible/margin do not match the axes and etas"
        ) from None
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, k)
    if k == 2:
        mesh = np.column_stack([mesh, np.zeros(len(mesh))])
    pts, mg = [], []
    for e in range(etas.size):
        ok = np.all(feasible[e], axis=0).reshape(-1)
        m_e = np.min(np.where(feasible[e], margin[e], np.inf), axis=0).reshape(-1)
        pts.append(mesh[ok])
        mg.append(m_e[ok])
    return WorkspacePoints(etas, pts, mg, len(mesh), str(p))


def workspace_traces(ws: WorkspacePoints, scene_id: str = "scene") -> list[dict[str, Any]]:
    """One plotly trace (dict) per eta: feasible positions coloured by margin; the first visible.

    Returns
    -------
    list of dict
        ``meta = {"kind": "workspace", "eta": eta, "points": k, "of": total}``.
    """
    hi = max([float(np.max(m)) for m in ws.margin if m.size] or [1.0])
    out = []
    for e, eta in enumerate(ws.etas):
        P, m = ws.points[e], ws.margin[e]
        step = max(1, len(P) // MAX_POINTS)
        P, m = P[::step], m[::step]
        out.append(
            {
                "type": "scatter3d",
                "scene": scene_id,
                "x": np.round(P[:, 0], 5).tolist(),
                "y": np.round(P[:, 1], 5).tolist(),
                "z": np.round(P[:, 2], 5).tolist(),
                "mode": "markers",
                "marker": {
                    "size": 2.5,
                    "color": np.round(m, 3).tolist(),
                    "colorscale": "Cividis",
                    "cmin": 0.0,
                    "cmax": hi,
                    "opacity": 0.5,
                    "showscale": e == 0,
                    "colorbar": {
                        "title": {"text": "workspace: capacity margin [N]", "side": "top"},
                        "orientation": "h",
                        "x": 0.5,
                        "xanchor": "center",
                        "y": 0.0,
                        "yanchor": "bottom",
                        "len": 0.4,
                        "thickness": 10,
                    },
                },
                "name": f"workspace eta = {eta:g} ({len(ws.points[e])} of {ws.total} positions feasible)",
                "visible": e == 0,
                "legendgroup": "workspace",
                "hovertemplate": f"eta = {eta:g}<br>(%{{x:.3f}}, %{{y:.3f}}, %{{z:.3f}}) m<br>margin "
                "%{marker.color:.1f} N<extra></extra>",
                "meta": {"kind": "workspace", "eta": float(eta), "points": len(ws.points[e]), "of": ws.total},
            }
        )
    return out


def eta_buttons(data: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """``updatemenus`` buttons that show the workspace of one eta at a time (none with a single eta)."""
    idx = [j for j, t in enumerate(data) if (t.get("meta") or {}).get("kind") == "workspace"]
    etas = sorted({data[j]["meta"]["eta"] for j in idx})
    if len(etas) < 2:
        return []
    buttons = []
    for eta in etas:
        vis = [data[j]["meta"]["eta"] == eta for j in idx]
        buttons.append(
            {"label": f"workspace eta = {eta:g}", "method": "restyle", "args": [{"visible": vis}, idx]}
        )
    return [
        {
            "type": "buttons",
            "direction": "down",
            "x": 0.99,
            "xanchor": "right",
            "y": 0.99,
            "yanchor": "top",
            "buttons": buttons,
            "showactive": True,
        }
    ]
