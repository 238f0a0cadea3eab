"""Validated file description of a robot (TOML/JSON) and its conversion to :class:`Robot`.

The format (``format = "cablerobot-robot/1"``) is documented in
``docs/robot-format.md``. Every error names the file, the field path (e.g.
``cables[3].frame_anchor``) and what was expected.
"""

from __future__ import annotations

import os
import re
import warnings
from collections import Counter
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from cablerobot._validation import format_location
from cablerobot.errors import ModelError
from cablerobot.model.limits import shorten, text_problem
from cablerobot.model.obstacles import BoxObstacle, MeshObstacle, Obstacle, TriangleMesh, read_mesh_file
from cablerobot.model.plausibility import robot_warnings
from cablerobot.model.robot import MOTION_PATTERNS, Robot

__all__ = [
    "DEFAULT_UNITS",
    "FORMAT",
    "ORTHONORMAL_TOL",
    "CableEntry",
    "ObstacleEntry",
    "RobotFile",
    "default_gravity",
    "defaults_text",
    "duplicate_anchor_pair",
    "relocate_error",
    "robot_from_dict",
    "robot_to_dict",
    "vector_dim",
]

FORMAT = "cablerobot-robot/1"
#: largest entry of ``|R^T R - I|`` accepted for a pulley rotation matrix
ORTHONORMAL_TOL = 1e-6
#: two cables whose frame anchors and platform anchors are both closer than this (m) are the same cable
DUPLICATE_TOL = 1e-9
_EYE3 = np.eye(3)

#: motion patterns whose file vectors (anchors, centre of gravity) have 2 entries: the world x-y plane
_PLANAR = ("1R2T", "2T")
#: motion patterns of a point-mass platform: platform anchors optional (default zero)
_POINT_MASS = ("3T", "2T")


def vector_dim(pattern: str) -> int:
    """Length of the anchor and centre-of-gravity vectors in a file of motion pattern ``pattern``.

    Examples
    --------
    >>> vector_dim("1R2T"), vector_dim("2T"), vector_dim("3T")
    (2, 2, 3)
    """
    return 2 if pattern in _PLANAR else 3


def default_gravity(pattern: str) -> list[float]:
    """Gravity (m/s^2, world) when a file gives none: ``-y`` in a planar robot's plane, else ``-z``.

    Examples
    --------
    >>> default_gravity("2T"), default_gravity("3R3T")
    ([0.0, -9.81, 0.0], [0.0, 0.0, -9.81])
    """
    return [0.0, -9.81, 0.0] if pattern in _PLANAR else [0.0, 0.0, -9.81]

#: largest magnitude accepted for any number in a robot file (SI units); larger values are unit
#: mistakes or garbage, and their squares and products would overflow float64 in the kinematics
MAX_MAGNITUDE = 1e12

Finite = Annotated[float, Field(ge=-MAX_MAGNITUDE, le=MAX_MAGNITUDE, allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0.0, le=MAX_MAGNITUDE, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0.0, le=MAX_MAGNITUDE, allow_inf_nan=False)]
Vector = list[Finite]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class CableDefaults(_Strict):
    """Per-cable fields that every cable inherits unless it sets them itself."""

    pulley_radius: NonNegative | None = None
    EA: Positive | None = None
    damping: NonNegative | None = None
    f_min: NonNegative | None = None
    f_max: Positive | None = None
    drum_radius: Positive | None = None
    gear_ratio: Positive | None = None
    motor_inertia: Positive | None = None
    motor_torque_max: Positive | None = None
    motor_speed_max: Positive | None = None
    length_offset: Finite | None = None


class CableEntry(CableDefaults):
    """One cable: anchors, pulley, winch and cable properties."""

    name: str | None = None
    frame_anchor: Vector
    platform_anchor: Vector | None = None
    pulley_rotation: list[Vector] | None = None
    pulley_orientation_deg: Vector | None = None


class PlatformEntry(_Strict):
    mass: Positive
    #: default: zero, with the dimension of the motion pattern (2 for planar, 3 otherwise)
    center_of_gravity: Vector | None = None
    inertia: list[Vector] | None = None
    #: the platform's shape in platform coordinates: a mesh file (relative to the robot file's folder) ...
    mesh: str | None = None
    mesh_scale: Positive = 1.0
    mesh_offset: Vector | None = None
    #: ... or the mesh inline
    mesh_vertices: list[Vector] | None = None
    mesh_faces: list[list[int]] | None = None


class BoxEntry(_Strict):
    lo: Vector
    hi: Vector


class ObstacleEntry(_Strict):
    """One obstacle: ``box = {lo, hi}``, a ``mesh`` file, or inline ``vertices`` and ``faces``."""

    name: str | None = None
    box: BoxEntry | None = None
    mesh: str | None = None
    scale: Positive = 1.0
    offset: Vector | None = None
    vertices: list[Vector] | None = None
    faces: list[list[int]] | None = None


class DriveEntry(_Strict):
    torque_constant: Positive = 1.0
    resistance: Positive = 2.0


class RobotFile(_Strict):
    """Top level of a robot file."""

    format: Literal["cablerobot-robot/1"] = FORMAT
    name: str
    description: str = ""
    motion_pattern: Literal["3R3T", "1R2T", "3T", "2T"]
    gravity: Vector | None = None
    platform: PlatformEntry
    drive: DriveEntry = Field(default_factory=DriveEntry)
    cable_defaults: CableDefaults = Field(default_factory=CableDefaults)
    cables: list[CableEntry]
    obstacles: list[ObstacleEntry] = Field(default_factory=list)


#: values used when neither the cable nor ``cable_defaults`` sets a field
BUILTIN_DEFAULTS: dict[str, float] = {
    "pulley_radius": 0.0,
    "EA": 6e5,
    "damping": 100.0,
    "f_min": 50.0,
    "f_max": 700.0,
    "drum_radius": 0.05,
    "gear_ratio": 5.0,
    "motor_inertia": 3e-4,
    "motor_torque_max": 15.0,
    "motor_speed_max": 628.0,
    "length_offset": 0.0,
}
#: unit of each field of :data:`BUILTIN_DEFAULTS` (with its leading space), for messages
DEFAULT_UNITS: dict[str, str] = {
    "pulley_radius": " m",
    "EA": " N",
    "damping": " N s/m",
    "f_min": " N",
    "f_max": " N",
    "drum_radius": " m",
    "gear_ratio": "",
    "motor_inertia": " kg m^2",
    "motor_torque_max": " N m",
    "motor_speed_max": " rad/s",
    "length_offset": " m",
}


#: the CASPR importer (CASPR models have no drive data) sizes the default drive to pull at least this
#: times the cable's f_max (a controller keeps 0.9 of a drive's pull)
DRIVE_RESERVE = 1.25


def default_motor_torque(f_max: float, drum_radius: float, gear_ratio: float) -> float:
    """The motor torque limit (N m) an importer uses without drive data: the documented default, or
    the torque that pulls :data:`DRIVE_RESERVE` x ``f_max`` where the default would pull less.

    Examples
    --------
    >>> default_motor_torque(700.0, 0.05, 5.0), default_motor_torque(5000.0, 0.05, 5.0)
    (15.0, 62.5)
    """
    need = DRIVE_RESERVE * float(f_max) * float(drum_radius) / float(gear_ratio)
    return float(max(BUILTIN_DEFAULTS["motor_torque_max"], need))


def defaults_text(keys: Iterable[str]) -> str:
    """The documented defaults of the fields ``keys`` with their units, for the importers' warnings.

    Examples
    --------
    >>> defaults_text(["damping", "gear_ratio"])
    'damping = 100 N s/m, gear_ratio = 5'
    """
    return ", ".join(f"{k} = {BUILTIN_DEFAULTS[k]:g}{DEFAULT_UNITS[k]}" for k in keys)


def _fail(source: str, path: str, msg: str) -> ModelError:
    """A :class:`ModelError` ``"source: path: msg"``; the parts are kept as attributes
    ``source``, ``field_path`` and ``detail`` so that other readers (WireX) can
    re-phrase the path in their own file's terms."""
    exc = ModelError(f"{source}: {path}: {msg}")
    exc.source, exc.field_path, exc.detail = source, path, msg
    return exc


def relocate_error(exc: ModelError, origin: Mapping[str, str], unmatched: str) -> ModelError:
    """Re-phrase a schema error (``cables[2].EA: ...``) at the place in an imported file that supplied it.

    For the WireX and CASPR readers, which build the file dictionary and map every field path
    they fill to where its value came from.

    Parameters
    ----------
    exc : ModelError
        Raised by :func:`robot_from_dict`; an error without ``field_path`` / ``detail`` is returned
        as it is.
    origin : mapping of str to str
        Field path (``cables[2].EA``, ``platform``) -> place (``"file: xpath"``). The longest path
        that is the error's path or a prefix of it (followed by ``.`` or ``[``) is used.
    unmatched : str
        Prefix for an error whose path no entry covers (``"file"``).

    Returns
    -------
    ModelError
        ``"<place>: <detail>"``; the rest of the field path is added in parentheses, a vector
        component of a place ending in ``@x,y,z`` becomes that attribute, and a defaulted ``f_min``
        that conflicts is reported at the file's ``f_max``.

    Examples
    --------
    >>> exc = _fail("<dict>", "cables[1].frame_anchor[2]", "too large")
    >>> str(relocate_error(exc, {"cables[1].frame_anchor": "r.wcrfx: chain[2]/base@x,y,z"}, "r.wcrfx"))
    'r.wcrfx: chain[2]/base@z: too large'
    """
    field_path = getattr(exc, "field_path", None)
    detail = getattr(exc, "detail", None)
    if field_path is None or detail is None:
        return exc
    best = ""
    for key in origin:
        if (field_path == key or field_path.startswith((key + ".", key + "["))) and len(key) > len(best):
            best = key
    if not best:
        return ModelError(f"{unmatched}: {field_path}: {detail}")
    if field_path.endswith(".f_min") and field_path not in origin:
        fmax_origin = origin.get(field_path[: -len("f_min")] + "f_max")
        if fmax_origin is not None:  # f_min is the default: the file's f_max is what conflicts
            return ModelError(f"{fmax_origin}: {detail}")
    where, rest = origin[best], field_path[len(best) :]
    m = re.fullmatch(r"\[(\d)\]", rest)
    if m and where.endswith("@x,y,z"):
        where, rest = where[: -len("x,y,z")] + "xyz"[int(m.group(1))], ""
    elif rest:
        where = f"{where} ({best}{rest})"
    return ModelError(f"{where}: {detail}")


def _vec(source: str, path: str, v: list[float], size: int) -> np.ndarray:
    if len(v) != size:
        raise _fail(source, path, f"expected a vector of {size} numbers, got {len(v)}")
    return np.array(v, dtype=float)


def _mat3(source: str, path: str, rows: list[list[float]]) -> np.ndarray:
    if len(rows) != 3 or any(len(r) != 3 for r in rows):
        got = [len(r) for r in rows]
        raise _fail(source, path, f"expected a 3x3 matrix (3 rows of 3 numbers), got rows of lengths {got}")
    return np.array(rows, dtype=float)


def _rot_deg(abc_deg: np.ndarray) -> np.ndarray:
    """``Rz(c) Ry(b) Rx(a)`` from ``[a, b, c]`` in degrees (the project's convention)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("xyz", abc_deg, degrees=True).as_matrix()


def _mesh_entry(
    source: str, fields: tuple[str, str, str, str], base_dir: Path, file: str | None, scale: float,
    offset: list[float] | None, vertices: list[list[float]] | None, faces: list[list[int]] | None,
) -> TriangleMesh:
    """The mesh of an obstacle or of the platform: a file or inline vertices and faces.

    ``fields`` are the field paths of the file, offset, vertices and faces (for messages).
    """
    fmesh, foff, fvert, ffaces = fields
    off = np.zeros(3) if offset is None else _vec(source, foff, offset, 3)
    if file is not None:
        if vertices is not None or faces is not None:
            raise _fail(source, fmesh, "give either a mesh file or inline vertices and faces, not both")
        p = Path(file).expanduser()
        if not p.is_absolute():
            p = base_dir / p
        return read_mesh_file(p, scale=scale, offset=off, where=f"{source}: {fmesh}")
    if vertices is None:
        raise _fail(source, fvert, "field required with faces (vertex coordinates, m)")
    if faces is None:
        raise _fail(source, ffaces, "field required with vertices (triangles as 3 vertex indices, 0-based)")
    v = np.array([_vec(source, f"{fvert}[{k}]", row, 3) for k, row in enumerate(vertices)]).reshape(-1, 3)
    if not faces:
        raise _fail(source, ffaces, "expected at least one triangle, got none (empty mesh)")
    for k, face in enumerate(faces):
        if len(face) != 3:
            raise _fail(source, f"{ffaces}[{k}]", f"expected 3 vertex indices, got {len(face)}")
        bad = [i for i in face if not 0 <= i < len(v)]
        if bad:
            raise _fail(source, f"{ffaces}[{k}]", f"expected vertex indices in [0, {len(v)}), got {bad[0]}")
    return TriangleMesh(scale * v + off, np.array(faces), path=None, scale=scale, offset=off)


def _obstacles(source: str, spec: RobotFile, base_dir: Path, dim: int) -> tuple[Obstacle, ...]:
    out: list[Obstacle] = []
    for j, ob in enumerate(spec.obstacles):
        p = f"obstacles[{j}]"
        name = ob.name if ob.name is not None else str(j + 1)
        kinds = [k for k in ("box", "mesh", "vertices") if getattr(ob, k) is not None]
        if len(kinds) != 1:
            got = " and ".join(kinds) if kinds else "none of them"
            raise _fail(source, p, f"expected exactly one of box, mesh, or vertices and faces, got {got}")
        if ob.box is not None:
            extra = sorted({"scale", "offset", "faces"} & ob.model_fields_set)
            if extra:
                raise _fail(source, f"{p}.{extra[0]}", "applies to mesh obstacles only, not to a box")
            lo = _vec(source, f"{p}.box.lo", ob.box.lo, dim)
            hi = _vec(source, f"{p}.box.hi", ob.box.hi, dim)
            if np.any(lo > hi):
                raise _fail(source, f"{p}.box", f"expected lo <= hi in every axis, got lo = {lo.tolist()}, "
                            f"hi = {hi.tolist()}")
            out.append(BoxObstacle(name, lo, hi))
        else:
            fields = (f"{p}.mesh", f"{p}.offset", f"{p}.vertices", f"{p}.faces")
            mesh = _mesh_entry(source, fields, base_dir, ob.mesh, ob.scale, ob.offset, ob.vertices, ob.faces)
            out.append(MeshObstacle(name, mesh))
    dup = _first_repeated([o.name for o in out])
    if dup is not None:
        raise _fail(source, "obstacles", f"obstacle names must be unique, {dup!r} appears twice")
    return tuple(out)


def _first_repeated(names: list[str]) -> str | None:
    """The first name of ``names`` (in order) that appears more than once, or None; O(m)."""
    counts = Counter(names)
    return next((nm for nm in names if counts[nm] > 1), None)


def _check_names(source: str, spec: RobotFile) -> None:
    """Refuse over-long names and names with control or bidi characters (:mod:`cablerobot.model.limits`)."""
    fields: list[tuple[str, str | None, bool]] = [
        ("name", spec.name, False), ("description", spec.description, True)
    ]
    fields += [(f"cables[{i}].name", c.name, False) for i, c in enumerate(spec.cables)]
    fields += [(f"obstacles[{j}].name", ob.name, False) for j, ob in enumerate(spec.obstacles)]
    for path, value, is_description in fields:
        if value is not None:
            problem = text_problem(value, description=is_description)
            if problem is not None:
                raise _fail(source, path, problem)


def duplicate_anchor_pair(
    frame_anchors: np.ndarray, platform_anchors: np.ndarray, tol: float = DUPLICATE_TOL
) -> tuple[int, int] | None:
    """The first pair of cables whose frame anchors and platform anchors are both within ``tol``.

    "First": ``i`` is the smallest row that has such a partner, ``j > i`` its smallest partner (the
    order in which a scan of the full ``m x m`` distance matrices finds them). Distances are the
    Euclidean norms of the anchor differences, compared with ``<= tol``.

    O(m log m) time and O(m) memory: exact duplicates are grouped by a lexicographic sort, and the
    distinct points are searched with a k-d tree in the 6-D space of both anchors (a pair within
    ``tol`` in both lies within ``sqrt(2) tol`` there); every candidate pair is then tested with
    the two separate norms.

    Parameters
    ----------
    frame_anchors, platform_anchors : (m, 3) arrays
    tol : float

    Returns
    -------
    (i, j) or None

    Examples
    --------
    >>> a = np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, 0], [1, 0, 0]])
    >>> b = np.array([[0.0, 0, 0], [0, 0, 0], [0, 0, 1], [0, 0, 1e-10]])
    >>> duplicate_anchor_pair(a, b)
    (1, 3)
    >>> duplicate_anchor_pair(a[:3], b[:3]) is None
    True
    """
    fa = np.asarray(frame_anchors, dtype=float)
    pa = np.asarray(platform_anchors, dtype=float)
    m = len(fa)
    if m < 2:
        return None
    pts = np.hstack([fa.reshape(m, -1), pa.reshape(m, -1)])
    d = fa.reshape(m, -1).shape[1]
    # exact duplicates: a stable lexicographic sort keeps each group's members in ascending row order
    order = np.lexsort(pts.T[::-1])
    srt = pts[order]
    new = np.ones(m, dtype=bool)
    new[1:] = np.any(srt[1:] != srt[:-1], axis=1)
    starts = np.flatnonzero(new)
    counts = np.diff(np.append(starts, m))
    first = order[starts]  # smallest row of each group
    second = np.where(counts > 1, order[np.minimum(starts + 1, m - 1)], m)  # its next row (m: none)
    reps = srt[starts]
    nu = len(reps)

    def near(g: np.ndarray, h: np.ndarray) -> np.ndarray:
        # the same arithmetic as np.linalg.norm(a[:, None, :] - a[None, :, :], axis=-1) <= tol
        df = np.linalg.norm(reps[g, :d] - reps[h, :d], axis=-1)
        dp = np.linalg.norm(reps[g, d:] - reps[h, d:], axis=-1)
        return (df <= tol) & (dp <= tol)

    has_near = np.zeros(nu, dtype=bool)
    tree = None
    if nu > 1:
        from scipy.spatial import cKDTree

        tree = cKDTree(reps)
        radius = 1.5 * tol  # > sqrt(2) tol, with margin for rounding
        k = min(8, nu)
        dist, idx = tree.query(reps, k=k, distance_upper_bound=radius)
        dist, idx = dist.reshape(nu, k), idx.reshape(nu, k)
        rows = np.arange(nu)[:, None]
        cand = np.isfinite(dist) & (idx != rows)
        g, slot = np.nonzero(cand)
        ok = near(g, idx[g, slot])
        has_near[g[ok]] = True
        # a row with all k slots filled may have more candidates than it shows: search its whole ball
        for row in np.flatnonzero(np.isfinite(dist).all(axis=1) & ~has_near):
            hs = np.array([h for h in tree.query_ball_point(reps[row], radius) if h != row], dtype=np.intp)
            has_near[row] = bool(np.any(near(np.full(len(hs), row), hs)))
    has_partner = has_near | (counts > 1)
    if not np.any(has_partner):
        return None
    g0 = int(np.flatnonzero(has_partner)[np.argmin(first[has_partner])])
    partners = [int(second[g0])] if counts[g0] > 1 else []
    if has_near[g0] and tree is not None:
        hs = np.array([h for h in tree.query_ball_point(reps[g0], 1.5 * tol) if h != g0], dtype=np.intp)
        partners += [int(x) for x in first[hs[near(np.full(len(hs), g0), hs)]]]
    return int(first[g0]), min(partners)


def robot_from_dict(
    data: dict[str, Any], source: str = "<dict>", *, base_dir: str | Path | None = None
) -> Robot:
    """Validate a robot description (parsed TOML/JSON) and build the :class:`Robot`.

    Parameters
    ----------
    data : dict
        Parsed file content.
    source : str
        File name used in error messages.
    base_dir : str or Path, optional
        Folder that relative mesh paths (``obstacles[j].mesh``, ``platform.mesh``) are
        relative to: the robot file's folder (default: the working directory).

    Raises
    ------
    ModelError
        Names ``source``, the field path and the expectation; for a mesh file that is
        missing, unreadable or empty, also the mesh file.

    Warns
    -----
    UserWarning
        One line per finding of :func:`cablerobot.model.plausibility.robot_warnings`
        (valid but suspect values: millimetres for metres, kN for N, ...).
    """
    try:
        spec = RobotFile.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        more = f" (and {exc.error_count() - 1} more errors)" if exc.error_count() > 1 else ""
        got = err.get("input")
        shown = shorten(got) if isinstance(got, str) else repr(got)[:80]
        got_s = "" if isinstance(got, dict | list) else f", got {shown}"
        raise _fail(source, format_location(tuple(err["loc"])), f"{err['msg']}{got_s}{more}") from None
    _check_names(source, spec)

    pattern = spec.motion_pattern
    n = MOTION_PATTERNS[pattern][0]
    dim = vector_dim(pattern)
    m = len(spec.cables)
    if m < n:
        raise _fail(
            source, "cables", f"a {pattern} robot (n = {n}) needs at least n = {n} cables, got {m} "
            f"(m = {m} < n = {n}: the platform cannot be held in all {n} degrees of freedom)",
        )

    fields = list(BUILTIN_DEFAULTS)
    per: dict[str, list[float]] = {k: [] for k in fields}
    frame, plat, rots, names = [], [], [], []
    for i, c in enumerate(spec.cables):
        p = f"cables[{i}]"
        a = _vec(source, f"{p}.frame_anchor", c.frame_anchor, dim)
        if c.platform_anchor is None:
            if pattern not in _POINT_MASS:
                raise _fail(source, f"{p}.platform_anchor", "field required for a robot with a platform")
            b = np.zeros(dim)
        else:
            b = _vec(source, f"{p}.platform_anchor", c.platform_anchor, dim)
        if dim == 2:
            a, b = np.append(a, 0.0), np.append(b, 0.0)
        frame.append(a)
        plat.append(b)
        for k in fields:
            val = getattr(c, k)
            if val is None:
                val = getattr(spec.cable_defaults, k)
            if val is None:
                val = BUILTIN_DEFAULTS[k]
            per[k].append(float(val))
        if c.pulley_rotation is not None and c.pulley_orientation_deg is not None:
            raise _fail(source, f"{p}", "give either pulley_rotation or pulley_orientation_deg, not both")
        if c.pulley_rotation is not None:
            Rm = _mat3(source, f"{p}.pulley_rotation", c.pulley_rotation)
            dev = float(np.max(np.abs(Rm.T @ Rm - np.eye(3))))
            if dev > ORTHONORMAL_TOL or np.linalg.det(Rm) < 0:
                raise _fail(
                    source,
                    f"{p}.pulley_rotation",
                    f"expected an orthonormal rotation matrix (det +1, |R^T R - I| <= {ORTHONORMAL_TOL:g}), "
                    f"got deviation {dev:.3g} and det {np.linalg.det(Rm):.6g}",
                )
        elif c.pulley_orientation_deg is not None:
            Rm = _rot_deg(_vec(source, f"{p}.pulley_orientation_deg", c.pulley_orientation_deg, 3))
        else:
            Rm = _EYE3  # shared: np.array(rots) below copies
        rots.append(Rm)
        names.append(c.name if c.name is not None else str(i + 1))
        if per["f_min"][-1] >= per["f_max"][-1]:
            raise _fail(
                source, f"{p}.f_min", f"expected f_min < f_max, got f_min = {per['f_min'][-1]:g} N >= "
                f"f_max = {per['f_max'][-1]:g} N",
            )
    dup = _first_repeated(names)
    if dup is not None:
        raise _fail(source, "cables", f"cable names must be unique, {dup!r} appears twice")
    frame_a, plat_a = np.array(frame), np.array(plat)
    # Shared anchors are legal, as in WireX (which checks none): two cables may end in one platform point
    # (IPAnema, CableMasterRobot, EndlessZ) or start from one frame point. Two cables sharing both
    # anchors are the same cable twice, which is refused (O(m log m), not an m x m matrix).
    pair = duplicate_anchor_pair(frame_a, plat_a, DUPLICATE_TOL)
    if pair is not None:
        i, j = pair
        raise _fail(
            source, f"cables[{j}].frame_anchor", f"duplicate cable: frame anchor {frame_a[j].tolist()} and "
            f"platform anchor {plat_a[j].tolist()} equal those of cables[{i}] (two cables need "
            "different frame or platform anchors)",
        )

    raw_cog = spec.platform.center_of_gravity
    cog = _vec(source, "platform.center_of_gravity", raw_cog if raw_cog is not None else [0.0] * dim, dim)
    if dim == 2:
        cog = np.append(cog, 0.0)
    if spec.platform.inertia is None:
        inertia = np.eye(3) * 1e-3 * spec.platform.mass if pattern != "3R3T" else None
        if inertia is None:
            raise _fail(source, "platform.inertia", "field required for a spatial (3R3T) robot")
    else:
        inertia = _mat3(source, "platform.inertia", spec.platform.inertia)
        if not np.allclose(inertia, inertia.T, atol=1e-12) or np.min(np.linalg.eigvalsh(inertia)) <= 0:
            raise _fail(source, "platform.inertia", "expected a symmetric positive definite 3x3 matrix")
    default_g = default_gravity(pattern)
    gravity = _vec(source, "gravity", spec.gravity if spec.gravity is not None else default_g, 3)
    base = Path.cwd() if base_dir is None else Path(base_dir)
    obstacles = _obstacles(source, spec, base, dim)
    pl = spec.platform
    platform_mesh = None
    if pl.mesh is not None or pl.mesh_vertices is not None or pl.mesh_faces is not None:
        fields = ("platform.mesh", "platform.mesh_offset", "platform.mesh_vertices", "platform.mesh_faces")
        platform_mesh = _mesh_entry(
            source, fields, base, pl.mesh, pl.mesh_scale, pl.mesh_offset, pl.mesh_vertices, pl.mesh_faces
        )
    elif {"mesh_scale", "mesh_offset"} & pl.model_fields_set:
        raise _fail(source, "platform.mesh", "field required with mesh_scale / mesh_offset")

    robot = Robot(
        name=spec.name,
        description=spec.description,
        motion_pattern=pattern,
        cable_names=tuple(names),
        frame_anchors=frame_a,
        platform_anchors=plat_a,
        pulley_radii=np.array(per["pulley_radius"]),
        pulley_rotations=np.array(rots),
        drum_radii=np.array(per["drum_radius"]),
        gear_ratios=np.array(per["gear_ratio"]),
        motor_inertias=np.array(per["motor_inertia"]),
        motor_torque_max=np.array(per["motor_torque_max"]),
        motor_speed_max=np.array(per["motor_speed_max"]),
        length_offsets=np.array(per["length_offset"]),
        EA=np.array(per["EA"]),
        damping=np.array(per["damping"]),
        f_min=np.array(per["f_min"]),
        f_max=np.array(per["f_max"]),
        platform_mass=spec.platform.mass,
        platform_cog=cog,
        platform_inertia=inertia,
        gravity=gravity,
        motor_torque_constant=spec.drive.torque_constant,
        motor_resistance=spec.drive.resistance,
        obstacles=obstacles,
        platform_mesh=platform_mesh,
        source=source,
    )
    for msg in [*robot_warnings(robot), *_mesh_warnings(source, robot)]:
        warnings.warn(msg, UserWarning, stacklevel=2)
    return robot


#: a mesh larger than this many times the frame (bounding-box diagonal of the frame anchors) is suspect
MESH_SIZE_RATIO = 100.0


def _mesh_warnings(source: str, robot: Robot) -> list[str]:
    """One line per mesh far larger than the frame: a mesh file in mm (STL files often are)."""
    frame = float(np.linalg.norm(np.ptp(robot.frame_anchors, axis=0)))
    meshes = [
        (f"obstacles[{j}].mesh", o.mesh) for j, o in enumerate(robot.obstacles) if isinstance(o, MeshObstacle)
    ]
    if robot.platform_mesh is not None:
        meshes.append(("platform.mesh", robot.platform_mesh))
    out = []
    for where, mesh in meshes:
        size = float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))
        if frame > 0 and size > MESH_SIZE_RATIO * frame:
            out.append(
                f"{source}: {where}: the mesh spans {size:.4g} m, over {MESH_SIZE_RATIO:g} times the frame "
                f"({frame:.4g} m): mesh in mm instead of m? (scale = 0.001)"
            )
    return out


def _f(x: float) -> float:
    return float(x)


def _mesh_path(path: str, base_dir: str | Path | None) -> str:
    """``path`` relative to ``base_dir`` where possible (else absolute), with ``/`` separators."""
    if base_dir is None:
        return Path(path).as_posix()
    try:
        return Path(os.path.relpath(path, Path(base_dir).resolve())).as_posix()
    except ValueError:  # another drive (Windows)
        return Path(path).as_posix()


def _mesh_dict(mesh: TriangleMesh, base_dir: str | Path | None) -> dict[str, Any]:
    """A mesh as obstacle fields: by path (with scale and offset) if it came from a file, else inline."""
    if mesh.path is not None:
        return {
            "mesh": _mesh_path(mesh.path, base_dir),
            "scale": _f(mesh.scale),
            "offset": [_f(x) for x in mesh.offset],
        }
    return {
        "vertices": [[_f(x) for x in row] for row in mesh.vertices],
        "faces": [[int(i) for i in row] for row in mesh.faces],
    }


def robot_to_dict(robot: Robot, base_dir: str | Path | None = None) -> dict[str, Any]:
    """The file description of ``robot``, every per-cable field written out (round trip exact).

    Parameters
    ----------
    robot : Robot
    base_dir : str or Path, optional
        Folder of the file being written: mesh file paths are written relative to
        it (default: absolute paths).

    Returns
    -------
    dict
        Obstacles and the platform mesh are included when the robot has them: boxes
        inline, meshes read from a file by their path (with ``scale`` and ``offset``;
        the file must still hold the same mesh when the robot is read back), meshes
        without a file inline as ``vertices`` and ``faces``.
    """
    dim = vector_dim(robot.motion_pattern)
    cables = []
    for i in range(robot.m):
        c: dict[str, Any] = {
            "name": robot.cable_names[i],
            "frame_anchor": [_f(x) for x in robot.frame_anchors[i, :dim]],
            "platform_anchor": [_f(x) for x in robot.platform_anchors[i, :dim]],
            "pulley_radius": _f(robot.pulley_radii[i]),
            "pulley_rotation": [[_f(x) for x in row] for row in robot.pulley_rotations[i]],
            "EA": _f(robot.EA[i]),
            "damping": _f(robot.damping[i]),
            "f_min": _f(robot.f_min[i]),
            "f_max": _f(robot.f_max[i]),
            "drum_radius": _f(robot.drum_radii[i]),
            "gear_ratio": _f(robot.gear_ratios[i]),
            "motor_inertia": _f(robot.motor_inertias[i]),
            "motor_torque_max": _f(robot.motor_torque_max[i]),
            "motor_speed_max": _f(robot.motor_speed_max[i]),
            "length_offset": _f(robot.length_offsets[i]),
        }
        cables.append(c)
    platform: dict[str, Any] = {
        "mass": _f(robot.platform_mass),
        "center_of_gravity": [_f(x) for x in robot.platform_cog[:dim]],
        "inertia": [[_f(x) for x in row] for row in robot.platform_inertia],
    }
    if robot.platform_mesh is not None:
        # the platform's fields carry a mesh_ prefix (mesh, mesh_scale, mesh_offset, mesh_vertices, ...)
        for key, val in _mesh_dict(robot.platform_mesh, base_dir).items():
            platform[key if key == "mesh" else f"mesh_{key}"] = val
    out: dict[str, Any] = {
        "format": FORMAT,
        "name": robot.name,
        "description": robot.description,
        "motion_pattern": robot.motion_pattern,
        "gravity": [_f(x) for x in robot.gravity],
        "platform": platform,
        "drive": {
            "torque_constant": _f(robot.motor_torque_constant),
            "resistance": _f(robot.motor_resistance),
        },
        "cables": cables,
    }
    obstacles = []
    for ob in robot.obstacles:
        if isinstance(ob, BoxObstacle):
            box = {"lo": [_f(x) for x in ob.lo], "hi": [_f(x) for x in ob.hi]}
            obstacles.append({"name": ob.name, "box": box})
        else:
            obstacles.append({"name": ob.name, **_mesh_dict(ob.mesh, base_dir)})
    if obstacles:
        out["obstacles"] = obstacles
    return out
