"""Geometry of a workspace on a grid: volume, hull mesh (STL/PLY), outline and length.

A workspace result marks grid points feasible (a boolean mask on the
cell-centred, per-axis uniform grid of
:class:`~cablerobot.analysis.workspace_grid.WorkspaceGrid`). Two measures of
its size are offered, set side by side by
:func:`cablerobot.studies.workspace_geometry.workspace_geometry`:

- :func:`grid_volume`: feasible points times the cell measure (the product of
  the grid steps of the axes with more than one value), what
  :func:`~cablerobot.studies.workspace.summarize_workspace` reports. Each point
  stands for the box of one grid cell around it.
- the boundary measures: in space, :func:`workspace_mesh` runs marching cubes
  (:func:`skimage.measure.marching_cubes`, Lewiner's method, which resolves the
  ambiguous cases so the surface is closed and consistent) at level 0.5 on the
  feasible mask as floats (1 feasible, 0 not), padded with one layer of
  infeasible points so that the surface closes at the grid's faces. No
  smoothing: every vertex lies half-way between a feasible and an infeasible
  neighbour point. The mesh volume, area and watertightness come from
  :mod:`trimesh`. In the plane, :func:`workspace_outline` traces the closed
  contours at level 0.5 (:func:`skimage.measure.find_contours`, same padding)
  for area and perimeter; on a line, :func:`workspace_intervals` gives the
  feasible intervals and their length.

How they differ: the mesh runs half a step from the outermost feasible points
(as the cell boxes of :func:`grid_volume` do), but cuts the corners of the cell
boxes: along a straight face the two agree, at convex edges and corners the
mesh is smaller (a full box of ``k_x x k_y x k_z`` points with steps ``h``:
grid volume ``k_x k_y k_z h_x h_y h_z``, mesh volume
``h_x h_y h_z [n_x n_y n_z + (n_x n_y + n_y n_z + n_z n_x) + (n_x + n_y + n_z) / 2 + 1/6]``
with ``n = k - 1``), at concave ones larger. Both converge to the true volume as
the grid is refined (for an ellipsoid: both within 3 % with 16 points per axis,
0.1 % with 64; neither is always the closer one). The surface area does not
converge to the true area: a binary indicator gives a staircase that marching
cubes cuts at 45 degrees, so a smooth surface comes out too large at any step
(about 5-9 % for a ball); the perimeter in the plane likewise (about 5-8 % for a
disc). Treat them as estimates.

The mesh packages are the ``mesh`` extra (``pip install 'cablerobot[mesh]'``),
imported only when a mesh is built or written; without them a
:class:`MissingExtraError` (an :class:`ImportError`) names the extra.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cablerobot.atomic import atomic_write_bytes
from cablerobot.errors import CableRobotError

__all__ = [
    "MESH_EXTRA",
    "MESH_SUFFIXES",
    "MissingExtraError",
    "WorkspaceIntervals",
    "WorkspaceMesh",
    "WorkspaceOutline",
    "grid_volume",
    "workspace_intervals",
    "workspace_mesh",
    "workspace_outline",
]

#: the optional dependency group holding scikit-image and trimesh
MESH_EXTRA = "cablerobot[mesh]"
#: file suffixes :meth:`WorkspaceMesh.write` accepts (lower case) and trimesh's file type for each
MESH_SUFFIXES = {".stl": "stl", ".ply": "ply"}
#: relative tolerance of the check that an axis is uniformly spaced
UNIFORM_RTOL = 1e-6
#: text of an empty workspace (no feasible point)
EMPTY_NOTE = "no feasible position: the workspace is empty, no mesh or outline"


class MissingExtraError(CableRobotError, ImportError):
    """scikit-image or trimesh is missing; the message names the extra ``cablerobot[mesh]``."""


def _import(name: str) -> Any:
    """Import ``skimage.measure`` or ``trimesh``, or raise :class:`MissingExtraError`."""
    import importlib

    package = {"skimage.measure": "scikit-image", "trimesh": "trimesh"}[name]
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        raise MissingExtraError(
            f"workspace meshes and outlines need {package}: pip install '{MESH_EXTRA}'") from exc


def _check(mask: Any, axes: Sequence[Any]) -> tuple[np.ndarray, list[np.ndarray]]:
    """Validate ``mask`` against ``axes``: a bool array with one dimension per axis of matching size,
    each axis finite, increasing and uniformly spaced (cell-centred grid)."""
    m = np.asarray(mask)
    if m.dtype != bool:
        raise ValueError(f"workspace mask must be a boolean array, got dtype {m.dtype}")
    ax = [np.asarray(a, dtype=float).ravel() for a in axes]
    if m.ndim != len(ax):
        raise ValueError(f"workspace mask has {m.ndim} dimensions but {len(ax)} axes were given")
    names = "xyz" if len(ax) <= 3 else [f"axis {j + 1}" for j in range(len(ax))]
    for j, a in enumerate(ax):
        if a.size != m.shape[j]:
            raise ValueError(f"grid axis {names[j]}: {a.size} values but the mask has {m.shape[j]} along it")
        if a.size == 0 or not np.all(np.isfinite(a)):
            raise ValueError(f"grid axis {names[j]}: needs at least one finite value")
        if a.size > 1:
            d = np.diff(a)
            if not (d[0] > 0 and np.allclose(d, d[0], rtol=UNIFORM_RTOL, atol=0.0)):
                raise ValueError(f"grid axis {names[j]}: values must increase in equal steps (a uniform, "
                                 f"cell-centred grid), got steps {d.min():.6g} .. {d.max():.6g} m")
    return m, ax


def _step(a: np.ndarray) -> float:
    return float((a[-1] - a[0]) / (a.size - 1))


def grid_volume(mask: Any, axes: Sequence[Any]) -> float:
    """Feasible points times the cell measure: the volume the workspace summary reports.

    Parameters
    ----------
    mask : (k_1, ..., k_d) array_like of bool
        Feasible grid points.
    axes : sequence of d (k_j,) array_like, m
        Grid values per axis (uniform steps).

    Returns
    -------
    float
        ``count * prod(h_j)`` over the axes with more than one value, in ``m^d'``
        (``d'`` those axes; a single point: the count).

    Examples
    --------
    >>> import numpy as np
    >>> round(grid_volume(np.ones((3, 2, 1), bool), [[0, 0.1, 0.2], [0, 0.5], [1.0]]), 12)
    0.3
    """
    m, ax = _check(mask, axes)
    cell = float(np.prod([_step(a) for a in ax if a.size > 1]))
    return int(m.sum()) * cell


@dataclass(frozen=True, eq=False)
class WorkspaceMesh:
    """Closed triangle surface of a workspace (:func:`workspace_mesh`).

    Attributes
    ----------
    vertices : (V, 3) ndarray, m
        Vertex positions in world coordinates (x, y, z).
    faces : (F, 3) ndarray of int
        Vertex indices per triangle, wound so that the normals point out of the workspace.
    volume : float, m^3
        Enclosed volume (0 for an empty workspace).
    area : float, m^2
        Surface area (a few per cent above a smooth region's, see the module docstring).
    watertight : bool
        Every edge is shared by exactly two triangles (trimesh's test); False if empty.
    components : int
        Connected pieces of the surface (a void inside the workspace adds one); 0 if empty.
    note : str or None
        Why there is no mesh (empty workspace), else None.
    """

    vertices: np.ndarray
    faces: np.ndarray
    volume: float
    area: float
    watertight: bool
    components: int
    note: str | None = None

    @property
    def empty(self) -> bool:
        """True if the mesh has no triangle (no feasible position)."""
        return self.faces.shape[0] == 0

    @property
    def bounds(self) -> np.ndarray | None:
        """``(2, 3)`` lowest and highest vertex coordinates, m (None if empty)."""
        if self.empty:
            return None
        return np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)])

    def to_trimesh(self) -> Any:
        """The mesh as a :class:`trimesh.Trimesh` (needs the ``mesh`` extra)."""
        trimesh = _import("trimesh")
        return trimesh.Trimesh(self.vertices, self.faces, process=False)

    def write(self, path: str | Path) -> Path:
        """Write the mesh as STL (binary) or PLY (binary), chosen by the file's suffix.

        Parameters
        ----------
        path : str or Path
            Ends in ``.stl`` or ``.ply`` (any case).

        Returns
        -------
        Path

        Raises
        ------
        ValueError
            For another suffix, or an empty mesh (nothing to write).
        """
        p = Path(path)
        kind = MESH_SUFFIXES.get(p.suffix.lower())
        if kind is None:
            raise ValueError(f"mesh file {str(p)!r}: the suffix must be one of "
                             f"{', '.join(MESH_SUFFIXES)} (STL or PLY), got {p.suffix or 'none'!r}")
        if self.empty:
            raise ValueError(f"mesh file {str(p)!r}: {self.note or EMPTY_NOTE}; nothing to write")
        data = self.to_trimesh().export(file_type=kind)
        atomic_write_bytes(p, data if isinstance(data, bytes) else str(data).encode())
        return p


def _empty_mesh() -> WorkspaceMesh:
    return WorkspaceMesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), 0.0, 0.0, False, 0, EMPTY_NOTE)


def workspace_mesh(mask: Any, axes: Sequence[Any]) -> WorkspaceMesh:
    """The closed surface of a 3-D workspace mask by marching cubes.

    The mask is padded with one layer of infeasible points on every side (so the
    surface closes at the faces of the grid), converted to float and contoured
    at level 0.5 (:func:`skimage.measure.marching_cubes`, Lewiner's method), no
    smoothing; vertices are mapped from grid indices to metres. A mask that is
    all feasible gives the box half a step beyond the outermost points with its
    edges and corners cut (volume formula in the module docstring).

    Parameters
    ----------
    mask : (k_x, k_y, k_z) array_like of bool
        Feasible grid points, e.g. ``result.total_orientation_feasible[e]``.
    axes : sequence of 3 (k_j,) array_like, m
        Grid values per axis (``grid.axes``), each with at least 2 uniformly spaced values.

    Returns
    -------
    WorkspaceMesh
        An empty mesh (volume 0, ``note`` says why) if no point is feasible.

    Raises
    ------
    ValueError
        For a mask that is not 3-D boolean, axes that do not match it, are not
        uniform or have a single value (use :func:`workspace_outline` or
        :func:`workspace_intervals` for a slice).
    MissingExtraError
        Without scikit-image or trimesh.

    Examples
    --------
    >>> import numpy as np
    >>> a = np.linspace(0.0, 1.0, 3)
    >>> mesh = workspace_mesh(np.ones((3, 3, 3), bool), [a, a, a])
    >>> round(mesh.volume, 6), mesh.watertight, mesh.components
    (2.895833, True, 1)
    """
    m, ax = _check(mask, axes)
    if m.ndim != 3:
        raise ValueError(f"workspace_mesh needs a 3-D mask (x, y, z), got {m.ndim}-D; "
                         f"use workspace_outline (2-D) or workspace_intervals (1-D)")
    single = [n for n, a in zip("xyz", ax, strict=True) if a.size < 2]
    if single:
        raise ValueError(f"workspace_mesh needs at least 2 grid values per axis; axis {', '.join(single)} "
                         f"has one (a slice: use workspace_outline)")
    measure = _import("skimage.measure")
    trimesh = _import("trimesh")
    if not m.any():
        return _empty_mesh()
    h = np.array([_step(a) for a in ax])
    padded = np.pad(m, 1, constant_values=False).astype(np.float32)
    verts, faces, _, _ = measure.marching_cubes(padded, level=0.5, spacing=tuple(h), method="lewiner")
    verts = verts.astype(float) + (np.array([a[0] for a in ax]) - h)  # index 1 of the padded grid = a[0]
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    tm = trimesh.Trimesh(verts, faces, process=False)
    volume = float(tm.volume)
    if volume < 0.0:  # marching cubes winds the other way round: make the normals point outwards
        faces = np.ascontiguousarray(faces[:, ::-1])
        tm = trimesh.Trimesh(verts, faces, process=False)
        volume = -volume
    return WorkspaceMesh(verts, faces, volume, float(tm.area), bool(tm.is_watertight), int(tm.body_count))


def _squeeze(m: np.ndarray, ax: list[np.ndarray], names: Sequence[str] | None,
             want: int, func: str) -> tuple[np.ndarray, list[np.ndarray], tuple[str, ...]]:
    """Drop the axes with one value; ``want`` axes must remain."""
    nm = tuple(names) if names is not None else tuple("xyz"[: m.ndim]) if m.ndim <= 3 else tuple(
        f"axis {j + 1}" for j in range(m.ndim))
    if len(nm) != m.ndim:
        raise ValueError(f"{func}: {len(nm)} axis names for a {m.ndim}-D mask")
    keep = [j for j, a in enumerate(ax) if a.size > 1]
    if len(keep) != want:
        raise ValueError(f"{func} needs {want} grid axes with more than one value, got {len(keep)} "
                         f"({', '.join(nm[j] for j in keep) or 'none'})")
    return m.reshape([m.shape[j] for j in keep]), [ax[j] for j in keep], tuple(nm[j] for j in keep)


@dataclass(frozen=True, eq=False)
class WorkspaceOutline:
    """Closed outline of a workspace in a plane (:func:`workspace_outline`).

    Attributes
    ----------
    axis_names : tuple of 2 str
        The plane's axes (e.g. ``("x", "y")``).
    contours : tuple of (K, 2) ndarray, m
        Closed polylines (first point repeated last) in the plane's coordinates;
        outer boundaries and the boundaries of holes.
    area : float, m^2
        Enclosed area (holes subtracted; 0 if empty).
    perimeter : float, m
        Total length of the contours (a few per cent above a smooth curve's).
    components : int
        Separate feasible regions (outer contours); 0 if empty.
    holes : int
        Infeasible islands inside them.
    note : str or None
        Why there is no outline (empty workspace), else None.
    """

    axis_names: tuple[str, ...]
    contours: tuple[np.ndarray, ...]
    area: float
    perimeter: float
    components: int
    holes: int
    note: str | None = None


def _signed_area(c: np.ndarray) -> float:
    x, y = c[:, 0], c[:, 1]
    return 0.5 * float(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1]))


def workspace_outline(mask: Any, axes: Sequence[Any], names: Sequence[str] | None = None) -> WorkspaceOutline:
    """Area and perimeter of a workspace in a plane from its closed contours.

    The mask (with its axes of one value dropped, e.g. a planar robot's
    ``(k_x, k_y)`` or a spatial grid with one z value) is padded with
    infeasible points and contoured at level 0.5
    (:func:`skimage.measure.find_contours`), so every contour is closed.
    Islands and holes are told apart by the contours' orientation.

    Parameters
    ----------
    mask : array_like of bool
        Feasible points, two axes with more than one value.
    axes : sequence of (k_j,) array_like, m
        Grid values per axis of ``mask`` (uniform steps).
    names : sequence of str, optional
        Names of the axes of ``mask`` (default ``x, y[, z]``).

    Returns
    -------
    WorkspaceOutline

    Raises
    ------
    ValueError
        If the mask does not match the axes or has not exactly two axes with more than one value.
    MissingExtraError
        Without scikit-image.

    Examples
    --------
    >>> import numpy as np
    >>> a = np.linspace(0.0, 1.0, 3)
    >>> o = workspace_outline(np.ones((3, 3), bool), [a, a])
    >>> round(o.area, 6), round(o.perimeter, 6), o.components
    (2.125, 5.414214, 1)
    """
    m, ax = _check(mask, axes)
    m, ax, nm = _squeeze(m, ax, names, 2, "workspace_outline")
    measure = _import("skimage.measure")
    if not m.any():
        return WorkspaceOutline(nm, (), 0.0, 0.0, 0, 0, EMPTY_NOTE)
    h = np.array([_step(a) for a in ax])
    origin = np.array([a[0] for a in ax]) - h
    raw = measure.find_contours(np.pad(m, 1, constant_values=False).astype(float), 0.5,
                                positive_orientation="high")
    contours = tuple(c * h + origin for c in raw)
    signed = np.array([_signed_area(c) for c in contours])
    total = float(signed.sum())
    islands = int(np.sum(np.sign(signed) == np.sign(total)))
    perimeter = float(sum(np.linalg.norm(np.diff(c, axis=0), axis=1).sum() for c in contours))
    return WorkspaceOutline(nm, contours, abs(total), perimeter, islands, len(contours) - islands)


@dataclass(frozen=True, eq=False)
class WorkspaceIntervals:
    """Feasible intervals of a workspace on a line (:func:`workspace_intervals`).

    Attributes
    ----------
    axis_name : str
    intervals : (S, 2) ndarray, m
        ``[start, end]`` of each run of feasible points, half a step beyond its outer points.
    length : float, m
        Sum of the interval lengths (equal to :func:`grid_volume` on a line).
    components : int
        Number of intervals.
    note : str or None
        Why there is none (empty workspace), else None.
    """

    axis_name: str
    intervals: np.ndarray
    length: float
    components: int
    note: str | None = None


def workspace_intervals(mask: Any, axes: Sequence[Any],
                        names: Sequence[str] | None = None) -> WorkspaceIntervals:
    """The feasible intervals of a workspace along one axis (the others of one value).

    Parameters
    ----------
    mask : array_like of bool
        Feasible points, one axis with more than one value.
    axes : sequence of (k_j,) array_like, m
    names : sequence of str, optional
        Names of the axes of ``mask`` (default ``x, y[, z]``).

    Returns
    -------
    WorkspaceIntervals

    Examples
    --------
    >>> import numpy as np
    >>> w = workspace_intervals(np.array([True, True, False, True]), [[0.0, 0.1, 0.2, 0.3]])
    >>> w.intervals.round(3).tolist(), round(w.length, 6)
    ([[-0.05, 0.15], [0.25, 0.35]], 0.3)
    """
    m, ax = _check(mask, axes)
    m, ax, nm = _squeeze(m, ax, names, 1, "workspace_intervals")
    a, h = ax[0], _step(ax[0])
    if not m.any():
        return WorkspaceIntervals(nm[0], np.zeros((0, 2)), 0.0, 0, EMPTY_NOTE)
    d = np.diff(np.concatenate([[0], m.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    iv = np.stack([a[starts] - h / 2, a[ends] + h / 2], axis=1)
    return WorkspaceIntervals(nm[0], iv, float(np.sum(iv[:, 1] - iv[:, 0])), int(iv.shape[0]))
