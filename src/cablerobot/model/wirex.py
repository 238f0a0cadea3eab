"""Import of WireX robot files (``.wcrfx``, XML).

WireX (ISW's cable robot toolbox) stores a robot as

.. code-block:: text

    <models>
      <robot name=".." motionpattern="3R3T">
        <geometry>
          <chain id="1" winchtype="W">
            <!-- frame anchor, pulley frame (a_ij: row i, column j), pulley radius -->
            <base x y z a11 .. a33 radius/>
            <platform x y z/>                 <!-- platform anchor (platform coordinates) -->
          </chain> ...
        </geometry>
        <platform mass="..">                  <!-- optional children: -->
          <inertiatensor Ixx Iyy Izz Ixy Ixz Iyz/>
          <centerofgravity x y z/>
        </platform>
      </robot>
      <cable name elasticity radius minimum_load .. />          <!-- cable type -->
      <winch name="W">                                           <!-- winch type, named by winchtype -->
        <cable f_max length_offset ../> <motor gear_ratio inertia ../> <drum r_drum ../>
      </winch>
    </models>

The reader turns the file into the dictionary of the cablerobot format
(:mod:`cablerobot.model.schema`) so that every check of the TOML/JSON reader
applies; an error is re-phrased with the XML element path, e.g.
``robot.wcrfx: robot/geometry/chain[3]/base@x,y,z: ...`` (element indices are
1-based as in XPath). What the file lacks is filled with documented defaults
(``docs/robot-format.md``, :data:`cablerobot.model.schema.BUILTIN_DEFAULTS`)
and a :class:`UserWarning` lists every default used.

Mapping per chain ``i`` (cable ``i - 1``):

- frame anchor ``a_i`` = ``base@x,y,z``; pulley rotation ``R_Ai[i, j]`` =
  ``base@a{i+1}{j+1}`` (identity if no ``a_ij`` is given); pulley radius =
  ``base@radius`` (WireX's default :data:`WIREX_PULLEY_RADIUS` = 0.1 m if
  absent, one warning);
- platform anchor ``b_i`` = ``platform@x,y,z`` (the platform element's
  ``a_ij`` are ignored: an anchor is a point);
- ``EA = elasticity * pi * radius^2`` of the cable type; ``f_min`` = the cable
  type's ``minimum_load`` if it is positive, otherwise the default;
  ``f_max``, ``length_offset`` from the winch's ``<cable>``; drum radius from
  ``<drum r_drum>``; gear ratio and motor inertia from ``<motor>``.

The platform inertia takes the entries ``Ixx .. Iyz`` that are present; a
missing off-diagonal entry is 0, a missing diagonal entry (or the whole tensor)
is that of a solid box of the platform mass spanning the platform anchors
(:func:`box_inertia`).
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from typing import Any

import numpy as np

from cablerobot.errors import ModelError
from cablerobot.model._xml import parse_xml
from cablerobot.model.limits import text_problem
from cablerobot.model.robot import MOTION_PATTERNS, Robot
from cablerobot.model.schema import (
    BUILTIN_DEFAULTS,
    FORMAT,
    MAX_MAGNITUDE,
    defaults_text,
    relocate_error,
    robot_from_dict,
    vector_dim,
)

__all__ = ["INERTIA_FLOOR", "WIREX_PULLEY_RADIUS", "box_inertia", "robot_from_wirex_bytes"]

#: pulley radius (m) WireX assumes when ``<base>`` has no ``radius`` (``CRobotData::setMotionPattern``
#: and ``getXmlNode``: "assuming default radius 0.1")
WIREX_PULLEY_RADIUS = 0.1
#: motion patterns WireX knows (``CRobotData::getXmlNode``); any other string WireX reads as 3R3T
_WIREX_PATTERNS = ("1T", "2T", "3T", "1R2T", "2R3T", "3R3T")
_POSE_TEXT = {"3R3T": "[x, y, z, a, b, c]", "1R2T": "[x, y, phi]", "3T": "[x, y, z]", "2T": "[x, y]"}

#: smallest principal moment of the default box inertia, as a fraction of
#: ``mass * 1 m^2`` (used when the platform anchors span no volume)
INERTIA_FLOOR = 1e-3

_XYZ = ("x", "y", "z")
_AIJ = tuple(f"a{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))
_INERTIA_KEYS = {"Ixx": (0, 0), "Iyy": (1, 1), "Izz": (2, 2), "Ixy": (0, 1), "Ixz": (0, 2), "Iyz": (1, 2)}


#: centre of gravity (m) that WireX writes for its default platform (most shipped files carry it)
WIREX_PLACEHOLDER_COG = (0.0, 1.0, 0.2)


def _stem(source: str) -> str:
    """The file name without folder and suffix: the robot's name when the file gives none."""
    name = source.replace("\\", "/").rsplit("/", 1)[-1]
    return name.rsplit(".", 1)[0] if "." in name else (name or "wirex robot")


def box_inertia(mass: float, platform_anchors: np.ndarray) -> np.ndarray:
    """Inertia of a solid box of ``mass`` spanning the platform anchors' bounding box.

    Parameters
    ----------
    mass : float, kg
    platform_anchors : (m, 3) array_like, m

    Returns
    -------
    (3, 3) ndarray, kg m^2
        Diagonal; each moment is at least ``INERTIA_FLOOR * mass`` (kg m^2).

    Examples
    --------
    >>> box_inertia(12.0, [[0, 0, 0], [1, 2, 2]]).diagonal().tolist()
    [8.0, 5.0, 5.0]
    """
    b = np.asarray(platform_anchors, dtype=float)
    w = np.ptp(b, axis=0) if b.size else np.zeros(3)
    moments = mass / 12.0 * np.array([w[1] ** 2 + w[2] ** 2, w[0] ** 2 + w[2] ** 2, w[0] ** 2 + w[1] ** 2])
    return np.diag(np.maximum(moments, INERTIA_FLOOR * mass))


class _Reader:
    """State of one import: the source name, the defaults used and the origin of every field."""

    def __init__(self, source: str) -> None:
        self.source = source
        #: this package's documented defaults for what WireX files do not hold (one warning line)
        self.defaults: list[str] = []
        #: WireX semantics applied where the file is silent or odd (one warning line each)
        self.deviations: list[str] = []
        #: chains (1-based) without ``base@radius``
        self.no_radius: list[int] = []
        #: (named winch type, winch type used) -> chains (1-based) that fell back to the first winch
        self.winch_fallback: dict[tuple[str | None, str], list[int]] = {}
        #: winch attributes holding WireX's placeholder 0 -> file field that takes the default instead
        self.placeholders: dict[str, str] = {}
        #: file-format field path (``cables[2].EA``) -> XML path that supplied it
        self.origin: dict[str, str] = {}

    def fail(self, xpath: str, msg: str) -> ModelError:
        return ModelError(f"{self.source}: {xpath}: {msg}")

    def number(self, el: ET.Element, xpath: str, attr: str, default: float | None = None) -> float | None:
        raw = el.get(attr)
        if raw is None:
            if default is None:
                return None
            return default
        try:
            val = float(raw)
        except ValueError:
            raise self.fail(f"{xpath}@{attr}", f"expected a number, got {raw!r}") from None
        if not math.isfinite(val) or abs(val) > MAX_MAGNITUDE:
            raise self.fail(
                f"{xpath}@{attr}", f"expected a finite number of magnitude <= {MAX_MAGNITUDE:g}, got {raw!r}"
            )
        return val

    def required(self, el: ET.Element, xpath: str, attr: str) -> float:
        val = self.number(el, xpath, attr)
        if val is None:
            raise self.fail(f"{xpath}@{attr}", "attribute required")
        return val

    def child(self, el: ET.Element, xpath: str, tag: str) -> tuple[ET.Element, str]:
        found = el.find(tag)
        if found is None:
            raise self.fail(f"{xpath}/{tag}", "element required")
        return found, f"{xpath}/{tag}"


def _winch_types(rd: _Reader, root: ET.Element) -> dict[str, tuple[ET.Element, str]]:
    winches: dict[str, tuple[ET.Element, str]] = {}
    for k, w in enumerate(root.findall("winch"), start=1):
        path = f"winch[{k}]"
        name = w.get("name")
        if name is None:
            raise rd.fail(f"{path}@name", "attribute required (chains refer to winch types by name)")
        problem = text_problem(name)
        if problem is not None:
            raise rd.fail(f"{path}@name", problem)
        if name in winches:
            raise rd.fail(f"{path}@name", f"winch type {name!r} defined twice")
        winches[name] = (w, f'winch[@name="{name}"]')
    return winches


def _cable_type(rd: _Reader, root: ET.Element) -> tuple[ET.Element, str] | None:
    cables = root.findall("cable")
    if not cables:
        return None
    if len(cables) > 1:
        rd.defaults.append(f"{len(cables)} <cable> types: the first one is used for every chain")
    return cables[0], "cable[1]"


def _winch_fields(
    rd: _Reader, winch: tuple[ET.Element, str] | None, ctype: tuple[ET.Element, str] | None, field_path: str
) -> dict[str, float]:
    """Per-cable fields from the winch type and the cable type (missing ones left to the defaults).

    A ``0`` in a winch field that must be positive (``f_max``, ``r_drum``, ``gear_ratio``,
    ``inertia``) is WireX's writer placeholder for "not set" (``f_max="0.000000"``): it is
    treated as missing and noted in ``rd.placeholders``.
    """
    out: dict[str, float] = {}
    if ctype is not None:
        el, path = ctype
        elasticity = rd.number(el, path, "elasticity")
        radius = rd.number(el, path, "radius")
        if elasticity is not None and radius is not None:
            out["EA"] = elasticity * math.pi * radius**2
            rd.origin[f"{field_path}.EA"] = f"{path}@elasticity,radius (EA = elasticity * pi * radius^2)"
        f_min = rd.number(el, path, "minimum_load")
        if f_min is not None and f_min > 0.0:
            out["f_min"] = f_min
            rd.origin[f"{field_path}.f_min"] = f"{path}@minimum_load"
    if winch is not None:
        w, wpath = winch
        for tag, attr, key in (
            ("cable", "f_max", "f_max"),
            ("cable", "length_offset", "length_offset"),
            ("drum", "r_drum", "drum_radius"),
            ("motor", "gear_ratio", "gear_ratio"),
            ("motor", "inertia", "motor_inertia"),
        ):
            sub = w.find(tag)
            if sub is None:
                continue
            val = rd.number(sub, f"{wpath}/{tag}", attr)
            if val == 0.0 and key != "length_offset":
                rd.placeholders.setdefault(f"{wpath}/{tag}@{attr}", key)
                continue
            if val is not None:
                out[key] = val
                rd.origin[f"{field_path}.{key}"] = f"{wpath}/{tag}@{attr}"
    return out


def _chain(
    rd: _Reader,
    chain: ET.Element,
    path: str,
    winches: dict[str, tuple[ET.Element, str]],
    ctype: tuple[ET.Element, str] | None,
    index: int,
) -> dict[str, Any]:
    """One ``<chain>`` as a cable entry; anchors in 3-D (planar robots are projected later)."""
    fp = f"cables[{index}]"
    for attr in ("id", "winchtype"):
        problem = None if chain.get(attr) is None else text_problem(chain.get(attr, ""))
        if problem is not None:
            raise rd.fail(f"{path}@{attr}", problem)
    base, bpath = rd.child(chain, path, "base")
    plat, ppath = rd.child(chain, path, "platform")
    a = [rd.required(base, bpath, k) for k in _XYZ]
    b = [rd.required(plat, ppath, k) for k in _XYZ]
    entry: dict[str, Any] = {"name": chain.get("id", str(index + 1)), "frame_anchor": a, "platform_anchor": b}
    rd.origin[f"{fp}.frame_anchor"] = f"{bpath}@x,y,z"
    rd.origin[f"{fp}.platform_anchor"] = f"{ppath}@x,y,z"
    rd.origin[f"{fp}.name"] = f"{path}@id"
    rd.origin[fp] = path

    present = [k for k in _AIJ if base.get(k) is not None]
    if present:
        missing = [k for k in _AIJ if base.get(k) is None]
        if missing:
            raise rd.fail(f"{bpath}@{missing[0]}", "attribute required (give all of a11 .. a33 or none)")
        vals = [rd.required(base, bpath, k) for k in _AIJ]
        entry["pulley_rotation"] = [vals[0:3], vals[3:6], vals[6:9]]
        rd.origin[f"{fp}.pulley_rotation"] = f"{bpath}@a11..a33"
    radius = rd.number(base, bpath, "radius")
    if radius is None:  # WireX (CRobotData::getXmlNode): "assuming default radius 0.1"
        radius = WIREX_PULLEY_RADIUS
        rd.no_radius.append(index + 1)
    entry["pulley_radius"] = radius
    rd.origin[f"{fp}.pulley_radius"] = f"{bpath}@radius"

    winch = None
    if winches:
        wname = chain.get("winchtype")
        if wname is not None and wname in winches:
            winch = winches[wname]
        else:
            # WireX's robot reader never reads winchtype; its winch data is the file's first <winch>
            # (CWinchParameter::loadXML(root, id = 1)). Follow it and say so.
            first = next(iter(winches))
            rd.winch_fallback.setdefault((wname, first), []).append(index + 1)
            winch = winches[first]
    entry.update(_winch_fields(rd, winch, ctype, fp))
    return entry


def _chains_text(numbers: list[int], total: int) -> str:
    """XPath-like name of some chains: ``chain[3]``, ``chain[1..8]`` (all) or ``chain[1,4]``."""
    if len(numbers) == 1:
        return f"chain[{numbers[0]}]"
    if numbers == list(range(1, total + 1)):
        return f"chain[1..{total}]"
    return f"chain[{','.join(map(str, numbers))}]"


def _same(values: np.ndarray) -> bool:
    """All entries equal to within a relative 1e-9 of their scale."""
    return bool(np.ptp(values) <= 1e-9 * max(1.0, float(np.max(np.abs(values)))))


def _infer_pattern(a: np.ndarray, b: np.ndarray) -> tuple[str | None, str]:
    """The motion pattern the anchors clearly show, and why (None if they show none).

    Planar: every frame anchor and every platform anchor has one and the same z (the cables lie in
    the plane z = const; frame anchors above a flat platform are no planar robot). Point mass: every
    platform anchor is the same point.
    """
    planar = _same(np.concatenate([a[:, 2], b[:, 2]]))
    point = bool(np.all(np.ptp(b, axis=0) <= 1e-9 * max(1.0, float(np.max(np.abs(b))))))
    if planar and point:
        why = f"every anchor lies in the plane z = {a[0, 2]:g} and the platform anchors are one point"
        return "2T", why
    if planar:
        return "1R2T", f"every anchor lies in the plane z = {a[0, 2]:g}"
    if point:
        return "3T", "every platform anchor is the same point"
    return None, ""


def _resolve_pattern(
    rd: _Reader, robot_el: ET.Element, rpath: str, cables: list[dict[str, Any]], override: str | None
) -> str:
    """The motion pattern: the override, else the file's (WireX's reading), inferred if it cannot fit."""
    field = f"{rpath}@motionpattern"
    if override is not None:
        if override not in MOTION_PATTERNS:
            raise ModelError(
                f"{rd.source}: motion_pattern (override): expected one of {sorted(MOTION_PATTERNS)}, "
                f"got {override!r}"
            )
        return override
    stated = robot_el.get("motionpattern")
    if stated is None:
        pattern = "3R3T"  # WireX's CRobotData::getXmlNode: no attribute means 3R3T
        note = "missing: WireX reads it as 3R3T"
    elif stated in MOTION_PATTERNS:
        pattern, note = stated, ""
    elif stated in _WIREX_PATTERNS:
        raise rd.fail(
            field,
            f"WireX motion pattern {stated!r} is not supported by cablerobot (supported: "
            f"{sorted(MOTION_PATTERNS)}); pass motion_pattern= (CLI: --motion-pattern) to read the file "
            "as one of those",
        )
    else:
        pattern = "3R3T"  # WireX maps any unknown string to 3R3T
        note = f"{stated!r} is not a WireX motion pattern: WireX reads it as 3R3T"
    m = len(cables)
    n = MOTION_PATTERNS[pattern][0]
    if m >= n:
        if note:
            rd.deviations.append(
                f"{field} {note}; used 3R3T (override: motion_pattern= / --motion-pattern)"
            )
        return pattern
    a = np.array([c["frame_anchor"] for c in cables], dtype=float).reshape(-1, 3)
    b = np.array([c["platform_anchor"] for c in cables], dtype=float).reshape(-1, 3)
    inferred, why = _infer_pattern(a, b) if m else (None, "")
    shown = repr(stated) if stated is not None else "(missing, read as '3R3T')"
    if inferred is None or m < MOTION_PATTERNS[inferred][0]:
        fits = ""
        if inferred is not None:
            fits = f" (it shows {inferred}: {why}, which needs {MOTION_PATTERNS[inferred][0]} cables)"
        raise rd.fail(
            field,
            f"motion pattern {shown} needs at least n = {n} cables, the file has {m}, and the geometry "
            f"fits no other motion pattern{fits}; pass motion_pattern= (CLI: --motion-pattern) with the "
            f"robot's pattern (one of {sorted(MOTION_PATTERNS)}) or add chains",
        )
    rd.deviations.append(
        f"{field} = {shown} needs at least n = {n} cables, the file has {m}; {why}: read as {inferred!r} "
        f"(pose {_POSE_TEXT[inferred]}); override with motion_pattern= / --motion-pattern"
    )
    return inferred


def _project_planar(
    rd: _Reader, cables: list[dict[str, Any]], gpath: str, pattern: str
) -> None:
    """Planar robot: keep x, y of every anchor; all anchors must lie in one plane z = const."""
    if not cables:
        return
    plane: dict[str, float] = {}
    for key, tag in (("frame_anchor", "base"), ("platform_anchor", "platform")):
        z = np.array([c[key][2] for c in cables], dtype=float)
        if not _same(z):
            k = int(np.argmax(np.abs(z - z[0]) > 1e-9 * max(1.0, float(np.max(np.abs(z))))))
            raise rd.fail(
                f"{gpath}/chain[{k + 1}]/{tag}@z",
                f"a planar ({pattern}) robot moves in the x-y plane: expected z = {z[0]:g} as in "
                f"chain[1], got {z[k]:g}",
            )
        plane[tag] = float(z[0])
    if not _same(np.array([plane["base"], plane["platform"]])):
        raise rd.fail(
            f"{gpath}/chain[1]/platform@z",
            f"a planar ({pattern}) robot's cables lie in its x-y plane, but the frame anchors lie in "
            f"z = {plane['base']:g} and the platform anchors in z = {plane['platform']:g}: the cables "
            "leave the plane (a spatial robot: motion_pattern '3T' or '3R3T')",
        )
    for tag, z0 in plane.items():
        if z0 != 0.0:
            rd.deviations.append(
                f"{gpath}/chain[1..{len(cables)}]/{tag}@z = {z0:g} for every chain: the plane z = {z0:g} "
                f"is the planar ({pattern}) robot's x-y plane; z dropped"
            )
    for c in cables:
        c["frame_anchor"], c["platform_anchor"] = c["frame_anchor"][:2], c["platform_anchor"][:2]


def _inertia(rd: _Reader, platform: ET.Element, path: str, mass: float | None, anchors: list) -> Any:
    el = platform.find("inertiatensor")
    if mass is None or not mass > 0:
        return None  # the schema reports the bad mass
    b = np.array([list(x) + [0.0] * (3 - len(x)) for x in anchors], dtype=float)
    box = box_inertia(mass, b)
    if el is None:
        rd.defaults.append(
            f"{path}/inertiatensor missing: box inertia diag{np.round(box.diagonal(), 6).tolist()} "
            "kg m^2 from the platform mass and the platform anchors' bounding box"
        )
        return box.tolist()
    ipath = f"{path}/inertiatensor"
    inertia = np.zeros((3, 3))
    missing_diag = []
    for key, (i, j) in _INERTIA_KEYS.items():
        val = rd.number(el, ipath, key)
        if val is None:
            if i == j:
                missing_diag.append(key)
                inertia[i, i] = box[i, i]
            continue
        inertia[i, j] = inertia[j, i] = val
    if missing_diag:
        rd.defaults.append(
            f"{ipath}@{','.join(missing_diag)} missing: box inertia "
            f"{[round(float(inertia[_INERTIA_KEYS[k]]), 6) for k in missing_diag]} kg m^2"
        )
    rd.origin["platform.inertia"] = f"{ipath}@Ixx..Iyz"
    return inertia.tolist()


def _translate(rd: _Reader, exc: ModelError) -> ModelError:
    """Re-phrase a schema error (``cables[2].EA: ...``) in terms of the XML file."""
    return relocate_error(exc, {k: f"{rd.source}: {v}" for k, v in rd.origin.items()}, rd.source)


def robot_from_wirex_bytes(
    raw: bytes, source: str = "<wirex>", *, motion_pattern: str | None = None
) -> Robot:
    """Build a :class:`Robot` from the bytes of a WireX ``.wcrfx`` file.

    Parameters
    ----------
    raw : bytes
        File content (XML).
    source : str
        File name for messages.
    motion_pattern : {"3R3T", "1R2T", "3T", "2T"}, optional
        Overrides the file's ``motionpattern``.

    Returns
    -------
    Robot

    Raises
    ------
    ModelError
        Malformed XML, a DOCTYPE/ENTITY declaration, a missing required element
        or attribute, a chain naming an undefined winch type, or any check of
        :func:`cablerobot.model.schema.robot_from_dict`; the message names the
        file and the XML path.

    Warns
    -----
    UserWarning
        Listing every documented default used for what the file lacks.

    Examples
    --------
    >>> xml = b'''<models><robot name="tri" motionpattern="3T"><geometry>
    ...   <chain id="1"><base x="0" y="2" z="2"/><platform x="0" y="0" z="0"/></chain>
    ...   <chain id="2"><base x="-2" y="-1" z="2"/><platform x="0" y="0" z="0"/></chain>
    ...   <chain id="3"><base x="2" y="-1" z="2"/><platform x="0" y="0" z="0"/></chain>
    ...   <chain id="4"><base x="0" y="0" z="0"/><platform x="0" y="0" z="0"/></chain>
    ... </geometry><platform mass="1.5"/></robot></models>'''
    >>> import warnings
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore")
    ...     robot = robot_from_wirex_bytes(xml, "tri.wcrfx")
    >>> robot.m, robot.n, robot.platform_mass
    (4, 3, 1.5)
    """
    rd = _Reader(source)
    root = parse_xml(raw, source)
    if root.tag != "models":
        raise rd.fail(root.tag, f"expected the root element <models>, got <{root.tag}>")
    robots = root.findall("robot")
    if not robots:
        raise rd.fail("models/robot", "element required")
    if len(robots) > 1:
        rd.defaults.append(f"{len(robots)} <robot> elements: only the first is read")
    robot_el, rpath = robots[0], "robot"

    winches = _winch_types(rd, root)
    ctype = _cable_type(rd, root)
    if not winches and ctype is None:
        rd.defaults.append("no <winch> or <cable> types")
    elif not winches:
        rd.defaults.append("no <winch> types")
    elif ctype is None:
        rd.defaults.append("no <cable> type")

    geometry, gpath = rd.child(robot_el, rpath, "geometry")
    chains = geometry.findall("chain")
    cables = [_chain(rd, ch, f"{gpath}/chain[{k + 1}]", winches, ctype, k) for k, ch in enumerate(chains)]
    rd.origin["cables"] = gpath
    m = len(cables)
    if rd.no_radius:
        rd.deviations.append(
            f"{gpath}/{_chains_text(rd.no_radius, m)}/base@radius missing: WireX's default pulley radius "
            f"{WIREX_PULLEY_RADIUS:g} m used"
        )
    for (named, used), numbers in rd.winch_fallback.items():
        what = "missing" if named is None else f"= {named!r}, a winch type the file does not define"
        rd.deviations.append(
            f"{gpath}/{_chains_text(numbers, m)}@winchtype {what}: the file's first <winch> {used!r} "
            "used, as WireX does (its reader ignores winchtype)"
        )
    for attr_path, key in rd.placeholders.items():
        rd.deviations.append(
            f"{attr_path} = 0 (WireX's placeholder for 'not set'): default {defaults_text([key])} used"
        )

    pattern = _resolve_pattern(rd, robot_el, rpath, cables, motion_pattern)
    dim = vector_dim(pattern)
    if dim == 2:
        _project_planar(rd, cables, gpath, pattern)

    platform, ppath = rd.child(robot_el, rpath, "platform")
    mass = rd.number(platform, ppath, "mass")
    if mass is None:
        raise rd.fail(f"{ppath}@mass", "attribute required")
    rd.origin["platform.mass"] = f"{ppath}@mass"
    plat: dict[str, Any] = {"mass": mass}
    cog_el = platform.find("centerofgravity")
    if cog_el is not None:
        cpath = f"{ppath}/centerofgravity"
        cog = [rd.number(cog_el, cpath, k, 0.0) for k in _XYZ]
        if dim == 2 and cog[2] != 0.0:
            rd.deviations.append(
                f"{cpath}@z = {cog[2]:g} dropped: a planar ({pattern}) robot's centre of gravity lies in "
                f"its x-y plane; used [{cog[0]:g}, {cog[1]:g}]"
            )
        if cog == list(WIREX_PLACEHOLDER_COG):
            rd.deviations.append(
                f"{cpath}@x,y,z = (0, 1, 0.2) used as given: it is the value WireX writes for its default "
                "platform, likely a placeholder; its weight torque limits the feasible poses: check it"
            )
        plat["center_of_gravity"] = cog[:dim]
        rd.origin["platform.center_of_gravity"] = f"{cpath}@x,y,z"
    if pattern == "3R3T" or platform.find("inertiatensor") is not None:
        inertia = _inertia(rd, platform, ppath, mass, [c["platform_anchor"] for c in cables])
        if inertia is not None:
            plat["inertia"] = inertia

    defaulted = [k for k in BUILTIN_DEFAULTS if k != "pulley_radius" and any(k not in c for c in cables)]
    if defaulted:
        rd.defaults.append(
            "per-cable defaults " + defaults_text(defaulted)
        )

    data = {
        "format": FORMAT,
        "name": (robot_el.get("name") or "").strip() or _stem(source),
        "description": robot_el.get("description", ""),
        "motion_pattern": pattern,
        "platform": plat,
        "cables": cables,
    }
    rd.origin["name"] = f"{rpath}@name"
    rd.origin["description"] = f"{rpath}@description"
    rd.origin["motion_pattern"] = f"{rpath}@motionpattern"
    try:
        robot = robot_from_dict(data, source)
    except ModelError as exc:
        raise _translate(rd, exc) from None
    for msg in rd.deviations:
        warnings.warn(f"{source}: {msg}", UserWarning, stacklevel=3)
    if rd.defaults:
        warnings.warn(
            f"{source}: WireX file lacks data; documented defaults used (docs/robot-format.md): "
            + "; ".join(rd.defaults),
            UserWarning,
            stacklevel=3,
        )
    return robot
