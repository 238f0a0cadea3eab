"""Obstacles and platform shapes that a robot carries: boxes and triangle meshes.

A robot file may list ``[[obstacles]]`` (axis-aligned boxes or triangle meshes in
world coordinates) and give its platform a mesh (``[platform] mesh = ...``, in
platform coordinates); see ``docs/robot-format.md``. These classes hold them,
immutable, in SI units (m). :func:`cablerobot.analysis.interference.check_interference`
tests the cables against them.

Mesh files are read with trimesh (extra ``cablerobot[mesh]``), imported only when
a mesh file is read. A mesh file over the size limit of :mod:`cablerobot.model.limits`
(50 MB; environment variable ``CABLEROBOT_MAX_MESH_MB``) is refused before it is read,
and so is a triangle with a non-finite (NaN, inf) vertex.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cablerobot.errors import ModelError
from cablerobot.model.limits import check_file_size

__all__ = ["BoxObstacle", "MeshObstacle", "Obstacle", "TriangleMesh", "obstacle_label", "read_mesh_file"]


def _frozen(a: np.ndarray, dtype: type = float) -> np.ndarray:
    a = np.array(a, dtype=dtype)  # own copy
    a.setflags(write=False)
    return a


def obstacle_label(j: int, name: str) -> str:
    """``"obstacle k"`` (``k = j + 1``) for obstacle ``j`` (0-based), plus its name when it is not ``str(k)``.

    Examples
    --------
    >>> obstacle_label(0, "1"), obstacle_label(1, "shelf")
    ('obstacle 1', "obstacle 2 ('shelf')")
    """
    return f"obstacle {j + 1}" if name in ("", str(j + 1)) else f"obstacle {j + 1} ({name!r})"


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """A triangle mesh (surface), immutable.

    Parameters
    ----------
    vertices : (k, 3) array, m
        Vertex positions (world coordinates for an obstacle, platform coordinates
        for a platform), after ``scale`` and ``offset`` are applied.
    faces : (t, 3) array of int
        Vertex indices of each triangle (``t >= 1``).
    path : str or None
        Absolute path of the mesh file the vertices were read from (None: given
        inline or built in code). Not compared.
    scale : float
        Factor applied to the file's coordinates (``vertices = scale * file + offset``).
        Not compared.
    offset : (3,) array, m
        Translation applied after ``scale``. Not compared.

    Notes
    -----
    Two meshes are equal if their vertices and faces are (``path``, ``scale`` and
    ``offset`` only record where they came from).
    """

    vertices: np.ndarray
    faces: np.ndarray
    path: str | None = field(default=None, compare=False)
    scale: float = field(default=1.0, compare=False)
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3), compare=False)

    def __post_init__(self) -> None:
        v = _frozen(self.vertices)
        f = _frozen(self.faces, np.intp)
        if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"expected vertices (k, 3) and faces (t, 3), got {v.shape} and {f.shape}")
        if f.size and (f.min() < 0 or f.max() >= len(v)):
            raise ValueError(f"face indices must lie in [0, {len(v)}), got [{f.min()}, {f.max()}]")
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)
        object.__setattr__(self, "scale", float(self.scale))
        object.__setattr__(self, "offset", _frozen(self.offset))
        if self.path is not None:
            object.__setattr__(self, "path", str(self.path))

    @property
    def triangles(self) -> np.ndarray:
        """(t, 3, 3) array, m: the corners of every triangle."""
        return self.vertices[self.faces]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TriangleMesh):
            return NotImplemented
        return (
            self.vertices.shape == other.vertices.shape
            and self.faces.shape == other.faces.shape
            and bool(np.array_equal(self.vertices, other.vertices))
            and bool(np.array_equal(self.faces, other.faces))
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        where = f", path={self.path!r}" if self.path else ""
        return f"TriangleMesh(vertices={len(self.vertices)}, faces={len(self.faces)}{where})"


@dataclass(frozen=True, eq=False)
class BoxObstacle:
    """An axis-aligned box ``lo <= x <= hi`` in world coordinates.

    Parameters
    ----------
    name : str
    lo, hi : (3,) arrays, m
        Corners (``lo <= hi``). Planar robots (``"1R2T"``, ``"2T"``): (2,) arrays,
        the box spans every z.
    """

    name: str
    lo: np.ndarray
    hi: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", str(self.name))
        object.__setattr__(self, "lo", _frozen(self.lo))
        object.__setattr__(self, "hi", _frozen(self.hi))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, BoxObstacle):
            return NotImplemented
        return (
            self.name == other.name
            and self.lo.shape == other.lo.shape
            and bool(np.array_equal(self.lo, other.lo))
            and bool(np.array_equal(self.hi, other.hi))
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class MeshObstacle:
    """An obstacle given by a triangle mesh in world coordinates.

    Parameters
    ----------
    name : str
    mesh : TriangleMesh
        Its surface (world coordinates, m). A closed mesh is a solid: a cable
        inside it counts as meeting it.
    """

    name: str
    mesh: TriangleMesh

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", str(self.name))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MeshObstacle):
            return NotImplemented
        return self.name == other.name and self.mesh == other.mesh

    __hash__ = None  # type: ignore[assignment]


Obstacle = BoxObstacle | MeshObstacle


def read_mesh_file(
    path: str | Path, *, scale: float = 1.0, offset: np.ndarray | None = None, where: str = ""
) -> TriangleMesh:
    """Read a triangle mesh file (STL, PLY, OBJ, ... : whatever trimesh reads).

    Parameters
    ----------
    path : str or Path
        The mesh file (absolute, or relative to the working directory).
    scale : float
        Factor applied to the file's coordinates.
    offset : (3,) array_like, m, optional
        Added after scaling (default zero).
    where : str
        Prefix for error messages (``"robot.toml: obstacles[2].mesh"``).

    Returns
    -------
    TriangleMesh
        ``vertices = scale * file_vertices + offset``; ``path`` absolute.

    Raises
    ------
    ModelError
        The file is missing or unreadable, larger than the mesh size limit (50 MB,
        environment variable ``CABLEROBOT_MAX_MESH_MB``; checked before reading),
        trimesh is not installed (extra ``cablerobot[mesh]``), the mesh has no
        triangle, or a vertex is not finite (NaN or inf; the message names the
        first triangle that uses it, trimesh would drop it silently); the message
        names ``where`` and the file.

    Notes
    -----
    The file is read with ``process=False`` so that non-finite vertices can be found, then
    processed as trimesh's default does (``Trimesh.process``: duplicate vertices merged).
    """
    p = Path(path).expanduser().resolve()
    pre = f"{where}: " if where else ""
    if not p.exists():
        raise ModelError(f"{pre}mesh file {str(p)!r} not found")
    check_file_size(p, "mesh", where)  # also refuses a folder, device or FIFO
    try:
        import trimesh
    except ImportError:
        raise ModelError(
            f"{pre}reading mesh file {str(p)!r} needs trimesh: pip install 'cablerobot[mesh]'"
        ) from None
    try:
        with np.errstate(all="ignore"):  # a non-finite vertex (refused below) makes its normal NaN
            tm = trimesh.load(str(p), force="mesh", process=False)
        raw_v = np.asarray(tm.vertices, dtype=float)
        raw_f = np.asarray(tm.faces, dtype=np.intp)
    except Exception as exc:  # trimesh raises many types for bad files
        raise ModelError(f"{pre}cannot read mesh file {str(p)!r}: {exc}") from None
    if raw_f.ndim != 2 or raw_f.shape[0] == 0 or raw_f.shape[1] != 3:
        raise ModelError(f"{pre}mesh file {str(p)!r} holds no triangle (empty mesh)")
    _refuse_non_finite(raw_v, raw_f, f"{pre}mesh file {str(p)!r}")
    try:
        tm.process()  # what trimesh.load does by default (process=True)
        vertices = np.asarray(tm.vertices, dtype=float)
        faces = np.asarray(tm.faces, dtype=np.intp)
    except Exception as exc:  # pragma: no cover - trimesh failing on a finite mesh
        raise ModelError(f"{pre}cannot read mesh file {str(p)!r}: {exc}") from None
    if faces.ndim != 2 or faces.shape[0] == 0 or faces.shape[1] != 3:
        raise ModelError(f"{pre}mesh file {str(p)!r} holds no triangle (empty mesh)")
    off = np.zeros(3) if offset is None else np.asarray(offset, dtype=float)
    return TriangleMesh(scale * vertices + off, faces, path=str(p), scale=scale, offset=off)


def _refuse_non_finite(vertices: np.ndarray, faces: np.ndarray, what: str) -> None:
    """Refuse a mesh with a NaN or inf vertex coordinate: one line naming the first triangle using it."""
    finite = np.isfinite(vertices).all(axis=1)
    if bool(np.all(finite)):
        return
    ok_f = (faces >= 0) & (faces < len(vertices))
    bad_corner = np.zeros(faces.shape, dtype=bool)
    bad_corner[ok_f] = ~finite[faces[ok_f]]
    tris = np.flatnonzero(bad_corner.any(axis=1))
    n_bad = int(np.count_nonzero(~finite))
    if len(tris):
        t = int(tris[0])
        corner = int(np.flatnonzero(bad_corner[t])[0])
        v = int(faces[t, corner])
        more = f" ({len(tris)} triangles in all)" if len(tris) > 1 else ""
        raise ModelError(
            f"{what}: triangle {t} (0-based, of {len(faces)}) has a non-finite vertex {v} = "
            f"{vertices[v].tolist()}{more}: fix the file or remove the triangle"
        )
    v = int(np.flatnonzero(~finite)[0])
    raise ModelError(
        f"{what}: vertex {v} (0-based) = {vertices[v].tolist()} is not finite ({n_bad} such vertices, "
        "no triangle uses them): fix or remove them"
    )
