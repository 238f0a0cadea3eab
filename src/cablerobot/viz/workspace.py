"""A workspace result (``workspace.npz`` of ``cablerobot workspace``, its output folder or its run
folder) as points coloured by margin.

One trace per eta (only the first visible; the figure's eta buttons switch between them): the
positions of the total orientation workspace (feasible at every orientation of the grid), coloured
by the smallest capacity margin over the orientations (N, distance of the forces to the nearer
limit).
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from cablerobot.errors import ScenarioError
from cablerobot.model.robot import Robot

__all__ = ["WorkspacePoints", "eta_buttons", "load_workspace", "workspace_traces"]

#: most points drawn per eta (a coarser subsample beyond)
MAX_POINTS = 20_000


class WorkspacePoints:
    """Feasible positions and their margin per eta, read from a workspace result.

    Attributes
    ----------
    etas : (E,) ndarray
    points : list of (k_e, 3) ndarray, m
        Positions feasible at every orientation, per eta (z = 0 for a robot in the x-y plane);
        every ``step``-th of them in grid order where there are more than :data:`MAX_POINTS`
        (``step = counts[e] // MAX_POINTS``, as :func:`workspace_traces` draws them).
    margin : list of (k_e,) ndarray, N
        Smallest capacity margin over the orientations at those positions.
    total : int
        Positions of the grid.
    source : str
    counts : list of int
        Feasible positions per eta (before any subsampling).
    margin_max : float or None
        Largest margin over all feasible positions of all etas (None: over ``margin``).
    """

    def __init__(
        self,
        etas: np.ndarray,
        points: list[np.ndarray],
        margin: list[np.ndarray],
        total: int,
        source: str,
        counts: list[int] | None = None,
        margin_max: float | None = None,
    ) -> None:
        self.etas, self.points, self.margin, self.total, self.source = etas, points, margin, total, source
        self.counts = [len(p) for p in points] if counts is None else [int(c) for c in counts]
        self.margin_max = margin_max


#: positions per block when scanning a grid (bounded memory for run folders over memory maps)
BLOCK_POSITIONS = 1 << 18


def _source(p: Path) -> tuple[str, Path]:
    """``("npz", file)`` or ``("run", folder)`` for a ``--workspace`` argument.

    An export in a folder that ``cablerobot workspace`` did not finish writing (the incomplete marker,
    :mod:`cablerobot.output_folder`) is not read: the run folder beside it is (it verifies itself), with
    one warning; without one the export is refused.
    """
    import warnings

    from cablerobot.analysis.chunk_store import MANIFEST
    from cablerobot.analysis.workspace_run import RUN_SUBDIR
    from cablerobot.output_folder import incomplete_reason

    folder = p if p.is_dir() else p.parent
    why = incomplete_reason(folder) if p.exists() else None
    if why is not None:
        if (folder / RUN_SUBDIR / MANIFEST).is_file():
            warnings.warn(f"--workspace {p}: the output folder is incomplete ({why}); reading its run "
                          f"folder {folder / RUN_SUBDIR} instead", UserWarning, stacklevel=3)
            return "run", folder / RUN_SUBDIR
        raise ScenarioError(f"--workspace {p}: the folder {folder} is incomplete ({why}) and holds no run "
                            f"folder; rerun that command with the same --out to complete it")
    if p.is_file():
        return "npz", p
    if p.is_dir():
        if (p / "workspace.npz").is_file():
            return "npz", p / "workspace.npz"
        for root in (p / RUN_SUBDIR, p):
            if (root / MANIFEST).is_file():
                return "run", root
        raise ScenarioError(
            f"--workspace {p}: a folder without workspace.npz, {RUN_SUBDIR}/{MANIFEST} or {MANIFEST} "
            f"(expected an output folder of cablerobot workspace or its run folder)"
        )
    raise ScenarioError(
        f"--workspace {p}: no such file or folder (expected workspace.npz of cablerobot workspace, "
        f"its output folder or its run folder)"
    )


def load_workspace(path: str | Path, robot: Robot) -> WorkspacePoints:
    """Read a workspace result and keep the positions feasible at every orientation, per eta.

    Parameters
    ----------
    path : str or Path
        ``workspace.npz`` of ``cablerobot workspace``; its output folder ``DIR`` (then
        ``DIR/workspace.npz`` if there, else the run folder ``DIR/run``); or a run folder
        (:func:`~cablerobot.analysis.workspace_run.open_workspace_run`, read through memory
        maps block by block, for grids too large for ``workspace.npz``).
    robot : Robot
        The robot the workspace was computed for (checked: position axes, cables).

    Returns
    -------
    WorkspacePoints
        At most about ``2 * MAX_POINTS`` points per eta (every ``counts[e] // MAX_POINTS``-th).

    Raises
    ------
    ScenarioError
        If the path is missing, unreadable, not a workspace result, an incomplete run, or made
        for another kind of robot (names the path and what was expected).
    """
    kind, p = _source(Path(path))
    if kind == "run":
        from cablerobot.analysis.workspace_run import open_workspace_run

        try:
            res = open_workspace_run(p)
        except ScenarioError as exc:
            raise ScenarioError(f"--workspace {path}: {exc}") from None
        etas = np.asarray(res.etas, dtype=float)
        feasible, margin = res.feasible, res.margin  # read-only memory maps, (E, O, *P)
        axes = [np.asarray(a, dtype=float) for a in res.grid.axes]
        forces_m: int | None = int(np.size(res.f_min))
    else:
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
                margin = np.asarray(z["margin"])
                axes = [np.asarray(z[n], dtype=float) for n in ("x", "y", "z") if n in files]
                forces_m = int(z["forces"].shape[-1]) if "forces" in files else None
        except ScenarioError:
            raise
        except (ValueError, OSError, EOFError, KeyError, zipfile.BadZipFile) as exc:  # a truncated file too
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
    shape = (etas.size, -1, int(np.prod([a.size for a in axes])))
    try:
        feasible = feasible.reshape(shape)  # views, also of memory maps
        margin = margin.reshape(shape)
    except ValueError:
        raise ScenarioError(
            f"--workspace {p}: arrays feasible/margin do not match the axes and etas"
        ) from None
    pts, mg, counts, hi = _feasible_points(feasible, margin, axes)
    return WorkspacePoints(etas, pts, mg, shape[2], str(p), counts=counts, margin_max=hi)


def _feasible_points(
    feasible: np.ndarray, margin: np.ndarray, axes: list[np.ndarray]
) -> tuple[list[np.ndarray], list[np.ndarray], list[int], float | None]:
    """Scan ``feasible``/``margin`` ``(E, O, N)`` in blocks of positions: per eta the subsampled
    positions feasible at every orientation ``(k, 3)`` and their smallest margin, the counts, the
    largest margin. Memory: a block plus the kept points (no grid-sized float array)."""
    E, O, N = feasible.shape
    sizes = tuple(a.size for a in axes)
    block = max(1, BLOCK_POSITIONS // max(1, O))
    counts = [
        sum(int(np.count_nonzero(np.all(feasible[e, :, a : a + block], axis=0))) for a in range(0, N, block))
        for e in range(E)
    ]
    pts, mg = [], []
    hi: float | None = None
    for e in range(E):
        step = max(1, counts[e] // MAX_POINTS)
        seen = 0
        idx_e, m_e = [], []
        for a in range(0, N, block):
            f = np.asarray(feasible[e, :, a : a + block])
            ok = np.flatnonzero(np.all(f, axis=0))
            if ok.size == 0:
                continue
            m = np.min(np.where(f[:, ok], np.asarray(margin[e, :, a : a + block])[:, ok], np.inf), axis=0)
            top = float(np.max(m))
            hi = top if hi is None else max(hi, top)
            keep = (seen + np.arange(ok.size)) % step == 0
            seen += ok.size
            idx_e.append(a + ok[keep])
            m_e.append(m[keep].astype(float))
        idx = np.concatenate(idx_e) if idx_e else np.zeros(0, dtype=np.int64)
        cols = [ax[i] for ax, i in zip(axes, np.unravel_index(idx, sizes), strict=True)]
        if len(cols) == 2:
            cols.append(np.zeros(idx.size))
        pts.append(np.column_stack(cols) if idx.size else np.zeros((0, 3)))
        mg.append(np.concatenate(m_e) if m_e else np.zeros(0))
    return pts, mg, counts, hi


def workspace_traces(ws: WorkspacePoints, scene_id: str = "scene") -> list[dict[str, Any]]:
    """One plotly trace (dict) per eta: feasible positions coloured by margin; the first visible.

    Returns
    -------
    list of dict
        ``meta = {"kind": "workspace", "eta": eta, "points": k, "of": total}``.
    """
    hi = (
        ws.margin_max
        if ws.margin_max is not None
        else max([float(np.max(m)) for m in ws.margin if m.size] or [1.0])
    )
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
                "name": f"workspace eta = {eta:g} ({ws.counts[e]} of {ws.total} positions feasible)",
                "visible": e == 0,
                "legendgroup": "workspace",
                "hovertemplate": f"eta = {eta:g}<br>(%{{x:.3f}}, %{{y:.3f}}, %{{z:.3f}}) m<br>margin "
                "%{marker.color:.1f} N<extra></extra>",
                "meta": {"kind": "workspace", "eta": float(eta), "points": ws.counts[e], "of": ws.total},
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
