"""Workspace geometry: volumes, hull meshes (STL/PLY) and cross-sections of a workspace result.

- :func:`workspace_geometry`: per eta, for the *total orientation workspace*
  (positions feasible at every orientation of the grid) and, with several
  orientations, per orientation: the grid volume (feasible points times the cell
  measure, as in :func:`~cablerobot.studies.workspace.summarize_workspace`), the
  volume inside the marching-cubes surface, its area and its connected
  components (:mod:`cablerobot.analysis.workspace_hull` explains how the two
  volumes differ). JSON-ready, no NaN.
- :func:`save_workspace_geometry`: writes the hull of the total orientation
  workspace as ``workspace.stl`` and ``.ply`` (3-D grids; per eta,
  ``workspace_eta<eta>.stl``, only where the etas' workspaces differ) and
  the cross-sections ``section_xy_eta<eta>.png``, ``section_xz_eta<eta>.png``,
  ``section_yz_eta<eta>.png`` (:func:`plot_workspace_section`).

Dimensions: the geometry follows the grid axes with more than one value. Three:
mesh volume (m^3) and surface area (m^2). Two (a planar robot, a point mass in
the plane, or a spatial grid with one value on an axis): the keys keep their
names, with ``volume_unit`` ``m^2`` (the outline's area) and ``surface_unit``
``m`` (its perimeter), as ``summarize_workspace`` reports a planar "volume" in
``m^2``. One: the feasible length (m). Sections are drawn only for planes whose
two axes both have more than one value.

Needs the ``mesh`` extra (scikit-image, trimesh) and matplotlib for the figures.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cablerobot.analysis import WorkspaceResult
from cablerobot.analysis.workspace_hull import (
    grid_volume,
    workspace_intervals,
    workspace_mesh,
    workspace_outline,
)
from cablerobot.atomic import save_figure

__all__ = [
    "SECTION_PLANES",
    "format_geometry_table",
    "plot_workspace_section",
    "same_for_every_eta",
    "save_workspace_geometry",
    "section_indices",
    "workspace_geometry",
]

#: the cross-section planes: name -> (horizontal axis, vertical axis, normal axis), grid axis indices
SECTION_PLANES: dict[str, tuple[int, int, int]] = {"xy": (0, 1, 2), "xz": (0, 2, 1), "yz": (1, 2, 0)}
#: margins (N) smaller than this are drawn as 0 (rounding noise of forces on a limit)
MARGIN_DISPLAY_TOL = 1e-6

_METHOD = ("grid_volume: feasible points x cell measure; mesh_volume/surface_area: marching cubes "
           "(scikit-image, Lewiner) at level 0.5 on the feasible mask padded with infeasible points, no "
           "smoothing, measured with trimesh (in the plane: closed contours, area and perimeter; on a "
           "line: feasible intervals)")


def _active(result: WorkspaceResult) -> list[int]:
    """Grid axes with more than one value."""
    return [j for j, a in enumerate(result.grid.axes) if a.size > 1]


def _units(dim: int) -> tuple[str, str | None]:
    return {3: ("m^3", "m^2"), 2: ("m^2", "m"), 1: ("m", None), 0: ("points", None)}[dim]


def _entry(mask: np.ndarray, result: WorkspaceResult, dim: int) -> dict[str, Any]:
    """Geometry of one feasible mask ``(*P,)``."""
    grid = result.grid
    gv = grid_volume(mask, grid.axes)
    out: dict[str, Any] = {"feasible_positions": int(mask.sum()), "grid_volume": gv, "mesh_volume": None,
                           "surface_area": None, "components": None, "watertight": None, "holes": None,
                           "note": None}
    if dim == 3:
        mesh = workspace_mesh(mask, grid.axes)
        out.update(mesh_volume=mesh.volume, surface_area=mesh.area, components=mesh.components,
                   watertight=mesh.watertight, note=mesh.note)
    elif dim == 2:
        ol = workspace_outline(mask, grid.axes, grid.axis_names)
        out.update(mesh_volume=ol.area, surface_area=ol.perimeter, components=ol.components, holes=ol.holes,
                   note=ol.note)
    elif dim == 1:
        iv = workspace_intervals(mask, grid.axes, grid.axis_names)
        out.update(mesh_volume=iv.length, components=iv.components, note=iv.note)
    mv = out["mesh_volume"]
    out["relative_difference"] = (mv - gv) / gv if (mv is not None and gv > 0) else None
    return out


def workspace_geometry(result: WorkspaceResult) -> dict[str, Any]:
    """Volumes, surface areas and components of a workspace result (JSON-ready, no NaN).

    Parameters
    ----------
    result : WorkspaceResult

    Returns
    -------
    dict
        ``kind`` (the result's workspace kind), ``dimension`` (grid axes with
        more than one value), ``axes`` (their names), ``volume_unit``,
        ``surface_unit``, ``method``, ``eta_has_effect``, ``same_for_every_eta``
        (:func:`same_for_every_eta`; then every ``per_eta`` entry holds the same
        figures) and ``per_eta``: a
        list with, per eta, ``eta``, ``total_orientation`` and (with several
        orientations) ``per_orientation`` (a list, 1-based
        ``orientation_index`` and ``label``). Each entry holds
        ``feasible_positions``, ``grid_volume``, ``mesh_volume`` (3-D: inside
        the marching-cubes surface; 2-D: the outline's area; 1-D: the feasible
        length; None for a single point), ``surface_area`` (3-D: m^2; 2-D: the
        perimeter, m; else None), ``relative_difference`` (mesh against grid
        volume, None if the grid volume is 0), ``components``, ``watertight``
        (3-D), ``holes`` (2-D) and ``note`` (why there is no mesh, else None).

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot
    >>> from cablerobot.analysis import WorkspaceGrid, compute_workspace
    >>> robot = load_robot("planar4")
    >>> grid = WorkspaceGrid.from_bounds(robot, [(-0.6, 0.6, 13), (-0.6, 0.6, 13)])
    >>> geo = workspace_geometry(compute_workspace(robot, grid, [0.5], scheduler="sync"))
    >>> geo["dimension"], geo["volume_unit"], geo["per_eta"][0]["total_orientation"]["components"]
    (2, 'm^2', 1)
    """
    grid = result.grid
    from cablerobot.studies.workspace import orientation_label, total_orientation_label

    act = _active(result)
    dim = len(act)
    vu, su = _units(dim)
    O = grid.orientations.shape[0]
    same = same_for_every_eta(result)
    per_eta: list[dict[str, Any]] = []
    for e, eta in enumerate(result.etas):
        if same and per_eta:  # the same point set: the same figures (computed once)
            per_eta.append({**per_eta[0], "eta": float(eta)})
            continue
        feas = result.feasible[e]
        item: dict[str, Any] = {"eta": float(eta),
                                "total_orientation": {"label": total_orientation_label(grid),
                                                      **_entry(np.all(feas, axis=0), result, dim)}}
        if O > 1:
            item["per_orientation"] = [{"orientation_index": o + 1, "label": orientation_label(grid, o),
                                        **_entry(feas[o], result, dim)} for o in range(O)]
        per_eta.append(item)
    return {"kind": str(getattr(result, "kind", "feasible")), "dimension": dim,
            "axes": [grid.axis_names[j] for j in act], "volume_unit": vu,
            "surface_unit": su, "method": _METHOD, "eta_has_effect": result.eta_has_effect,
            "same_for_every_eta": same, "per_eta": per_eta}


def same_for_every_eta(result: WorkspaceResult) -> bool:
    """True if every eta gives the same workspace (per orientation).

    Feasibility does not depend on the preload (a distribution inside the limits
    exists or not), so this holds for every kind up to solver round-off at the
    workspace's boundary; the volumes and the hull mesh are then the same for every eta.
    """
    feas = result.feasible
    return all(np.array_equal(feas[e], feas[0]) for e in range(1, feas.shape[0]))


def _robot_name(robot: Any) -> str | None:
    if robot is None:
        return None
    return str(getattr(robot, "name", robot))


def section_indices(result: WorkspaceResult, eta_index: int = 0,
                    at: Sequence[float | None] | None = None) -> tuple[int, ...]:
    """Grid indices of the point the cross-sections pass through.

    Per axis: the grid value nearest ``at[j]`` if given, else nearest the centre
    (mean position) of the total orientation workspace's feasible points (the
    grid's centre if there is none).

    Parameters
    ----------
    result : WorkspaceResult
    eta_index : int
    at : sequence of float or None, m, optional
        One value (or None) per grid axis, e.g. ``(x, y, z)``.

    Returns
    -------
    tuple of int
        One index per grid axis.

    Raises
    ------
    ValueError
        If ``at`` has the wrong length, a value is not finite or lies more than
        half a step outside its axis (the message names the axis and its range).
    """
    grid = result.grid
    k = len(grid.axes)
    if at is not None and len(at) != k:
        raise ValueError(f"section point needs {k} values ({', '.join(grid.axis_names)}), got {len(at)}")
    mask = result.total_orientation_feasible[eta_index]
    idx = np.argwhere(mask)
    out = []
    for j, (name, a) in enumerate(zip(grid.axis_names, grid.axes, strict=True)):
        v = None if at is None else at[j]
        if v is None:
            v = float(a[idx[:, j]].mean()) if idx.size else float((a[0] + a[-1]) / 2)
        else:
            v = float(v)
            half = 0.5 * (a[-1] - a[0]) / (a.size - 1) if a.size > 1 else 0.0
            if not np.isfinite(v) or v < a[0] - half - 1e-12 or v > a[-1] + half + 1e-12:
                raise ValueError(f"section {name} = {v:g} m lies outside the grid's {name} range "
                                 f"[{a[0]:.6g}, {a[-1]:.6g}] m")
        out.append(int(np.argmin(np.abs(a - v))))
    return tuple(out)


def _figure(**kw: Any) -> Any:
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("figures need matplotlib: pip install 'cablerobot[plot]'") from exc
    return Figure(**kw)


def _colour_source(result: WorkspaceResult, e: int) -> tuple[np.ndarray, str]:
    """``(O, *P)`` values that colour the sections and their label, by workspace kind: the
    wrench set's capacity margin, the closure measure, else the solver's margin at eta ``e``."""
    kind = getattr(result, "kind", "feasible")
    if kind == "wrench-set" and getattr(result, "capacity_margin", None) is not None:
        return result.capacity_margin, "capacity margin of the wrench set (N)"
    if kind == "closure" and getattr(result, "closure_measure", None) is not None:
        return result.closure_measure, "closure measure (-)"
    return result.margin[e], "margin (N)"


def _worst_values(result: WorkspaceResult, e: int, sel: tuple[Any, ...]) -> tuple[np.ndarray, str]:
    """Smallest colour value (:func:`_colour_source`) over the orientations on the positions ``sel``
    (a section) where every orientation is feasible, NaN elsewhere; and its label."""
    values, label = _colour_source(result, e)
    feas = result.feasible[e][(slice(None), *sel)]
    total = np.all(feas, axis=0)
    mg = np.asarray(values[(slice(None), *sel)], dtype=float)
    mg = np.where(np.abs(mg) < MARGIN_DISPLAY_TOL, 0.0, mg)
    ok = feas & np.isfinite(mg)
    worst = np.min(np.where(ok, mg, np.inf), axis=0)
    return np.where(total & np.isfinite(worst), worst, np.nan), label


def plot_workspace_section(result: WorkspaceResult, eta_index: int = 0, plane: str = "xy",
                           at: Sequence[float | None] | None = None, robot: Any = None) -> Any:
    """One cross-section of the total orientation workspace, coloured by margin.

    The section is the grid plane through the point of :func:`section_indices`;
    feasible points are coloured by their margin (with several orientations the
    smallest over them: the solver's margin at that eta, N; for a wrench-set
    workspace the set's capacity margin, for a wrench-closure workspace the
    closure measure), infeasible ones are blank, and the black line is the
    section's outline at level 0.5 (where the hull mesh runs).

    Parameters
    ----------
    result : WorkspaceResult
    eta_index : int
        Which eta of ``result.etas``.
    plane : {"xy", "xz", "yz"}
        Both its axes must have more than one grid value (planar robots: ``"xy"`` only).
    at : sequence of float or None, m, optional
        Point the section passes through (default: the centre of the feasible region).
    robot : Robot or str, optional
        Named in the title.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ValueError
        For an unknown plane, a plane whose axes the grid lacks or has with one
        value, an eta index out of range or a bad ``at``.
    """
    from cablerobot.studies.workspace import orientation_label

    grid = result.grid
    if plane not in SECTION_PLANES:
        raise ValueError(f"section plane must be one of {', '.join(SECTION_PLANES)}, got {plane!r}")
    if not 0 <= eta_index < result.etas.size:
        raise ValueError(f"eta_index {eta_index} out of range for {result.etas.size} etas")
    ih, iv, inorm = SECTION_PLANES[plane]
    k = len(grid.axes)
    if max(ih, iv) >= k or grid.axes[ih].size < 2 or grid.axes[iv].size < 2:
        sizes = ", ".join(f"{n}: {a.size}" for n, a in zip(grid.axis_names, grid.axes, strict=True))
        raise ValueError(f"no {plane} section: the grid's {plane[0]} and {plane[1]} axes need more than one "
                         f"value each (grid values per axis {sizes})")
    point = section_indices(result, eta_index, at)
    sel: list[Any] = [slice(None)] * k
    where = ""
    if inorm < k:
        sel[inorm] = point[inorm]
        where = f"{grid.axis_names[inorm]} = {grid.axes[inorm][point[inorm]]:.4g} m"
    sel_t = tuple(sel)
    mask = result.total_orientation_feasible[eta_index][sel_t]
    margin, colour_label = _worst_values(result, eta_index, sel_t)
    x, y = grid.axes[ih], grid.axes[iv]
    fig = _figure(figsize=(6.4, 5.6), layout="constrained")
    ax = fig.add_subplot()
    have_margin = bool(np.isfinite(margin[mask]).all()) and bool(mask.any())
    if have_margin:
        finite = margin[np.isfinite(margin)]
        vmin, vmax = float(finite.min()), float(finite.max())
        if vmin == vmax:
            vmin, vmax = vmin - 0.5, vmax + 0.5
        mesh = ax.pcolormesh(x, y, np.ma.masked_invalid(margin).T, shading="nearest", vmin=vmin, vmax=vmax,
                             cmap="viridis")
        worst = ", smallest over the orientations" if grid.orientations.shape[0] > 1 else ""
        fig.colorbar(mesh, ax=ax, label=f"{colour_label}{worst}", shrink=0.9)
    elif mask.any():  # no margin values: plain feasible colour
        ax.pcolormesh(x, y, np.ma.masked_where(~mask, mask.astype(float)).T, shading="nearest", cmap="Greens",
                      vmin=0.0, vmax=1.5)
    if mask.any():
        ol = workspace_outline(mask, [x, y], (plane[0], plane[1]))
        for j, c in enumerate(ol.contours):
            ax.plot(c[:, 0], c[:, 1], color="black", lw=1.0,
                    label="outline (hull, level 0.5)" if j == 0 else None)
        ax.legend(loc="upper right", fontsize=7)
        detail = f"{int(mask.sum())} feasible points, area {ol.area:.3g} m^2"
    else:
        ax.text(0.5, 0.5, "no feasible position in this section", transform=ax.transAxes, ha="center",
                va="center", fontsize=9)
        detail = "no feasible point"
    h = 0.5 * (x[1] - x[0]), 0.5 * (y[1] - y[0])
    ax.set_xlim(x[0] - h[0], x[-1] + h[0])
    ax.set_ylim(y[0] - h[1], y[-1] + h[1])
    ax.set_aspect("equal")
    ax.set_xlabel(f"{plane[0]} (m)")
    ax.set_ylabel(f"{plane[1]} (m)")
    name = _robot_name(robot)
    eta = (f"eta = {result.etas[eta_index]:g}" if result.eta_has_effect
           else "eta: any (no redundancy, m = n)")
    head = ", ".join(t for t in (name, f"{plane} section" + (f" at {where}" if where else ""), eta) if t)
    O = grid.orientations.shape[0]
    if O > 1:
        which = f"total orientation workspace ({O} orientations)"
    elif grid.orientations.shape[1] == 0:
        which = "workspace"
    else:
        which = f"workspace at {orientation_label(grid, 0)}"
    kind = {"wrench-set": "wrench-set ", "closure": "wrench-closure "}.get(getattr(result, "kind", ""), "")
    colour = colour_label.split(" (")[0] if have_margin else "green: feasible"
    fig.suptitle(f"{head}\n{kind}{which}: {detail}\n(colour: {colour}; blank: infeasible)", fontsize=9)
    return fig


def save_workspace_geometry(result: WorkspaceResult, out_dir: str | Path, *,
                            at: Sequence[float | None] | None = None, robot: Any = None,
                            meshes: bool = True, figures: bool = True, dpi: int = 110) -> list[Path]:
    """Write the hull meshes and cross-section figures of a workspace result.

    Per eta (``<eta>`` with two decimals, as ``slices_eta<eta>.png``):

    - ``workspace.stl`` and ``workspace.ply`` when every eta gives the same
      workspace (:func:`same_for_every_eta`, the rule: feasibility does not depend on
      the preload), else per eta ``workspace_eta<eta>.stl`` and ``workspace_eta<eta>.ply``: the surface of
      the total orientation workspace (3-D grids only; an empty workspace is
      skipped with one warning);
    - ``section_<plane>_eta<eta>.png`` for each plane of xy, xz, yz whose axes
      both have more than one grid value (:func:`plot_workspace_section`).

    Parameters
    ----------
    result : WorkspaceResult
    out_dir : str or Path
        Folder (created if missing).
    at : sequence of float or None, m, optional
        Point the sections pass through (default: the centre of the feasible region).
    robot : Robot or str, optional
        Named in the figure titles.
    meshes, figures : bool
        Write the meshes / the figures.
    dpi : int
        Resolution of the figures.

    Returns
    -------
    list of Path
        The files written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    grid = result.grid
    dim = len(_active(result))
    planes = [p for p, (i, j, _) in SECTION_PLANES.items()
              if max(i, j) < len(grid.axes) and grid.axes[i].size > 1 and grid.axes[j].size > 1]
    if figures and at is not None:
        section_indices(result, 0, at)  # a bad point fails before anything is written
    files: list[Path] = []
    same = same_for_every_eta(result)
    for e, eta in enumerate(result.etas):
        if meshes and dim == 3 and not (same and e > 0):
            mesh = workspace_mesh(result.total_orientation_feasible[e], grid.axes)
            stem = "workspace" if same else f"workspace_eta{eta:.2f}"
            if mesh.empty:
                warnings.warn(f"{'' if same else f'eta {eta:g}: '}no position is feasible at every "
                              "orientation: no mesh written", UserWarning, stacklevel=2)
            else:
                for suffix in (".stl", ".ply"):
                    files.append(mesh.write(out / f"{stem}{suffix}"))
        if figures:
            for plane in planes:
                fig = plot_workspace_section(result, e, plane, at=at, robot=robot)
                path = out / f"section_{plane}_eta{eta:.2f}.png"
                save_figure(fig, path, dpi=dpi)
                files.append(path)
    return files


def format_geometry_table(geometry: dict[str, Any]) -> str:
    """Markdown table of :func:`workspace_geometry`: one row per eta (total orientation workspace)
    and, with several orientations, per orientation.

    Examples
    --------
    >>> geo = {"volume_unit": "m^3", "surface_unit": "m^2", "per_eta": [{"eta": 0.5, "total_orientation": {
    ...     "label": "total", "feasible_positions": 8, "grid_volume": 1.0, "mesh_volume": 0.9,
    ...     "surface_area": 5.0, "components": 1, "note": None}}]}
    >>> print(format_geometry_table(geo).splitlines()[2])
    | 0.5 | total | 8 | 1 | 0.9 | 5 | 1 |
    """
    from cablerobot.studies.report_utils import format_number, markdown_table

    vu, su = geometry["volume_unit"], geometry["surface_unit"]
    header = ["eta", "workspace", "feasible points", f"grid volume {vu}", f"hull volume {vu}",
              f"surface {su}" if su else "surface", "components"]

    def num(v: Any) -> str:
        return "-" if v is None else format_number(v)

    rows = []
    same = bool(geometry.get("same_for_every_eta"))
    for item in geometry["per_eta"][:1] if same else geometry["per_eta"]:
        entries = [item["total_orientation"], *item.get("per_orientation", [])]
        for ent in entries:
            rows.append(["all" if same and len(geometry["per_eta"]) > 1 else format_number(item["eta"]),
                         ent["label"], str(ent["feasible_positions"]),
                         num(ent["grid_volume"]), num(ent["mesh_volume"]), num(ent["surface_area"]),
                         num(ent["components"])])
    return markdown_table(header, rows)

