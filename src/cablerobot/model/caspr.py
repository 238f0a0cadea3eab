"""Import of CASPR model XML (``*_cables.xml`` + ``*_bodies.xml``).

CASPR (MATLAB, Darwin Lau et al.) keeps a robot in a folder of XML files: the
bodies file holds the links (mass, centre of mass, inertia, joint type, initial
joint coordinates ``q_initial``), the cables file one or more ``<cable_set id>``
of cables (type, force limits, stiffness, attachments)::

    <bodies_system><links>
      <link_rigid num="1" name="..">
        <joint type="SPATIAL_EULER_XYZ" q_initial=".." q_min=".." q_max=".."/>
        <physical><mass/> <com_location/> <end_location/>
          <inertia ref="com|joint"><Ixx/> <Iyy/> <Izz/> <Ixy/> <Ixz/> <Iyz/></inertia></physical>
        <parent><num>0</num><location>0 0 0</location></parent>
      </link_rigid></links></bodies_system>

    <cables default_cable_set="..">
      <cable_set id="..">
        <cable_ideal name=".." attachment_reference="com|joint">
          <properties><force_min/> <force_max/></properties>
          <attachments>
            <attachment><link>0</link><location>ax ay az</location></attachment>
            <attachment><link>1</link><location>bx by bz</location></attachment>
          </attachments></cable_ideal> ...

The reader builds the cablerobot file dictionary and goes through
:func:`cablerobot.model.schema.robot_from_dict`, so every check of the
TOML/JSON reader applies; a schema error is re-phrased with the XML file and
element path. The mapping (CASPR's own semantics, from its MATLAB sources):

- **platform frame = the link's joint frame** (CASPR ``r_OP``, ``R_0k``): a
  pose means what CASPR's ``q`` means. ``com_location`` ``r_G`` is the centre of
  gravity in that frame; an attachment with ``attachment_reference="com"`` is
  at ``r_G + location`` on the link, with ``"joint"`` at ``location``; base
  attachments (link 0) are world points either way. The parent ``location``
  ``r_Parent`` offsets the joint in CASPR's world: the frame anchors are stored
  relative to it (one warning when it is not zero).
- **inertia** about the centre of mass; ``ref="joint"`` is converted by the
  parallel-axis rule ``I_G = I_O - m (|r_G|^2 I - r_G r_G^T)`` (as CASPR does).
- **joint types** -> motion pattern and world frame (``M`` maps CASPR's world
  onto this package's, a proper rotation, det +1; gravity is CASPR's
  ``[0, 0, -9.81]`` mapped by ``M``):

  ============================  ========  =====================================
  CASPR joint                   pattern   this package's world
  ============================  ========  =====================================
  ``SPATIAL_EULER_XYZ``         3R3T      same; CASPR's angles are ``R = Rx Ry Rz``
  ``T_XYZ``                     3T        same
  ``PLANAR_XY``                 1R2T      same (gravity out of the plane)
  ``PLANAR_YZ``                 1R2T      ``(y, z, x) -> (x, y, z)``: pose = ``q``
  ``PLANAR_XZ``                 1R2T      ``(x, z, -y) -> (x, y, z)``: pose = ``[q1, q2, -q3]``
  ``P_XY``                      2T        same (gravity out of the plane)
  ``P_XZ``                      2T        ``(x, z, -y) -> (x, y, z)``: pose = ``q``
  ============================  ========  =====================================

  Convert poses with :func:`caspr_pose_to_pose` / :func:`pose_to_caspr_q`
  (through rotation matrices: for ``SPATIAL_EULER_XYZ`` the angles differ).
- **cables**: ``force_min``/``force_max`` -> ``f_min``/``f_max``;
  ``cable_linear_spring`` ``K`` -> ``EA`` (CASPR's stiffness is ``K / l``, so
  ``K`` is EA in N); ``cable_ideal`` (rigid in CASPR) -> ``EA = max(6e5 N,
  f_max / IDEAL_CABLE_STRAIN)``; variable-stiffness cables -> a linear cable of
  ``EA = K_cable`` (the VSD spring in series is left out, one warning);
  ``cable_passive_linear_spring`` (not actuated) is left out (one warning);
  ``base_rotating_pulley`` -> this package's pulley: frame anchor =
  ``fixed_location`` (the cable's entry point on the swivel axis), pulley
  ``z`` = ``cable_entry_vector`` (the direction the cable runs in as it
  enters), radius = ``pulley_radius``. The lengths then equal CASPR's
  ``|r_B - r_A| + R acos(n_1 . n_2)`` whenever the wrap angle is at most
  ``pi`` (CASPR's ``acos`` cannot give more).
- What CASPR does not describe (drums, gears, motors, damping) takes the
  documented defaults (:data:`cablerobot.model.schema.BUILTIN_DEFAULTS`), one
  warning listing them.
"""

from __future__ import annotations

import re
import warnings
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from cablerobot.errors import ModelError, PoseError
from cablerobot.model._xml import parse_xml
from cablerobot.model.limits import check_file_size, text_problem
from cablerobot.model.robot import MOTION_PATTERNS, Robot
from cablerobot.model.schema import (
    BUILTIN_DEFAULTS,
    DRIVE_RESERVE,
    FORMAT,
    MAX_MAGNITUDE,
    default_motor_torque,
    defaults_text,
    relocate_error,
    robot_from_dict,
)

__all__ = [
    "CASPR_GRAVITY",
    "CASPR_JOINTS",
    "IDEAL_CABLE_STRAIN",
    "PLANE_TOL",
    "CasprJoint",
    "CasprModelInfo",
    "caspr_model_info",
    "caspr_pose_to_pose",
    "pose_to_caspr_q",
    "robot_from_caspr",
]

#: CASPR's gravity (``SystemModel.GRAVITY_CONSTANT``) along ``-z`` of CASPR's world, m/s^2
CASPR_GRAVITY = 9.81
#: strain of an ideal (rigid in CASPR) cable at ``f_max``: ``EA = max(6e5 N, f_max / IDEAL_CABLE_STRAIN)``
IDEAL_CABLE_STRAIN = 0.01
#: largest out-of-plane offset (m) between a frame anchor and its platform anchor of a planar robot
PLANE_TOL = 1e-9

_I3 = np.eye(3)
#: CASPR world (y, z, x) -> package (x, y, z)
_M_YZ = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
#: CASPR world (x, z, -y) -> package (x, y, z)
_M_XZ = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


@dataclass(frozen=True, eq=False)
class CasprJoint:
    """A CASPR joint type this package can model as a CDPR platform.

    Attributes
    ----------
    type : str
        CASPR's name (``"SPATIAL_EULER_XYZ"``, ...).
    motion_pattern : str
        This package's motion pattern for it.
    q_size : int
        Length of CASPR's ``q``.
    to_world : (3, 3) ndarray
        ``M``: a vector in CASPR's world -> this package's world (det +1).
    """

    type: str
    motion_pattern: str
    q_size: int
    to_world: np.ndarray

    def caspr_rotation(self, q: np.ndarray) -> np.ndarray:
        """CASPR's ``R_pe`` (platform -> world, CASPR's world), ``(..., 3, 3)`` from ``(..., q_size)``."""
        t = self.type
        if t == "SPATIAL_EULER_XYZ":  # SphericalEulerXYZ: R = Rx(a) Ry(b) Rz(c)
            flat = q[..., 3:6].reshape(-1, 3)
            return Rotation.from_euler("XYZ", flat).as_matrix().reshape(*q.shape[:-1], 3, 3)
        out = np.broadcast_to(_I3, (*q.shape[:-1], 3, 3)).copy()
        if t.startswith("PLANAR_"):
            th = q[..., 2]
            c, s = np.cos(th), np.sin(th)
            i, j = {"PLANAR_XY": (0, 1), "PLANAR_YZ": (1, 2), "PLANAR_XZ": (2, 0)}[t]
            # rotation about the plane's normal taking axis i towards axis j (CASPR's R_pe)
            out[..., i, i], out[..., i, j], out[..., j, i], out[..., j, j] = c, -s, s, c
        return out

    def caspr_translation(self, q: np.ndarray) -> np.ndarray:
        """CASPR's ``r_rel`` (joint origin in CASPR's world), ``(..., 3)`` from ``(..., q_size)``."""
        out = np.zeros((*q.shape[:-1], 3))
        axes = {
            "SPATIAL_EULER_XYZ": (0, 1, 2),
            "T_XYZ": (0, 1, 2),
            "PLANAR_XY": (0, 1),
            "P_XY": (0, 1),
            "PLANAR_YZ": (1, 2),
            "PLANAR_XZ": (0, 2),
            "P_XZ": (0, 2),
        }[self.type]
        for k, ax in enumerate(axes):
            out[..., ax] = q[..., k]
        return out


#: the CASPR joint types that can carry a CDPR platform, by CASPR name
CASPR_JOINTS: dict[str, CasprJoint] = {
    j.type: j
    for j in (
        CasprJoint("SPATIAL_EULER_XYZ", "3R3T", 6, _I3),
        CasprJoint("T_XYZ", "3T", 3, _I3),
        CasprJoint("PLANAR_XY", "1R2T", 3, _I3),
        CasprJoint("PLANAR_YZ", "1R2T", 3, _M_YZ),
        CasprJoint("PLANAR_XZ", "1R2T", 3, _M_XZ),
        CasprJoint("P_XY", "2T", 2, _I3),
        CasprJoint("P_XZ", "2T", 2, _M_XZ),
    )
}
for _j in CASPR_JOINTS.values():
    _j.to_world.setflags(write=False)

_PLANAR = ("1R2T", "2T")
_DESCRIPTION = re.compile(r"CASPR joint ([A-Z_]+)\b")
_CABLE_KINDS = (
    "cable_ideal",
    "cable_linear_spring",
    "cable_passive_linear_spring",
    "cable_vsd_torsion_spring",
    "cable_vsd_flexure_linear",
    "cable_vsd_polynomial",
)
#: what CASPR does not describe: the documented defaults are used (one warning)
_DRIVE_FIELDS = (
    "damping",
    "drum_radius",
    "gear_ratio",
    "motor_inertia",
    "motor_torque_max",
    "motor_speed_max",
    "length_offset",
)
_INERTIA_TAGS = {"Ixx": (0, 0), "Iyy": (1, 1), "Izz": (2, 2), "Ixy": (0, 1), "Ixz": (0, 2), "Iyz": (1, 2)}


# ---------------------------------------------------------------------------------------------
# small XML helpers
# ---------------------------------------------------------------------------------------------
class _Doc:
    """One parsed XML file and its name for messages."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.name = str(path)
        check_file_size(path, "robot")
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise ModelError(f"{path}: cannot read file: {exc.strerror or exc}") from None
        self.root = parse_xml(raw, self.name)

    def fail(self, xpath: str, msg: str) -> ModelError:
        return ModelError(f"{self.name}: {xpath}: {msg}")

    def child(self, el: ET.Element, xpath: str, tag: str) -> tuple[ET.Element, str]:
        found = el.find(tag)
        if found is None:
            raise self.fail(f"{xpath}/{tag}", "element required")
        return found, f"{xpath}/{tag}"

    def numbers(self, text: str | None, xpath: str, size: int | None) -> np.ndarray:
        parts = (text or "").replace(",", " ").split()
        try:
            vals = np.array([float(p) for p in parts], dtype=float)
        except ValueError:
            raise self.fail(xpath, f"expected numbers separated by spaces, got {text!r}") from None
        if size is not None and vals.size != size:
            what = "a number" if size == 1 else f"{size} numbers"
            raise self.fail(xpath, f"expected {what}, got {text!r}")
        if not np.all(np.isfinite(vals)) or np.any(np.abs(vals) > MAX_MAGNITUDE):
            raise self.fail(xpath, f"expected finite numbers of magnitude <= {MAX_MAGNITUDE:g}, got {text!r}")
        return vals

    def vector(self, el: ET.Element, xpath: str, tag: str, size: int = 3) -> tuple[np.ndarray, str]:
        sub, p = self.child(el, xpath, tag)
        return self.numbers(sub.text, p, size), p

    def scalar(self, el: ET.Element, xpath: str, tag: str) -> tuple[float, str]:
        vals, p = self.vector(el, xpath, tag, 1)
        return float(vals[0]), p


def _indexed(children: list[ET.Element], parent: str) -> list[tuple[ET.Element, str]]:
    """Elements with their XPath (``parent/tag[k]``, k counted per tag from 1)."""
    count: dict[str, int] = {}
    out = []
    for el in children:
        count[el.tag] = count.get(el.tag, 0) + 1
        out.append((el, f"{parent}/{el.tag}[{count[el.tag]}]"))
    return out


# ---------------------------------------------------------------------------------------------
# files and bodies
# ---------------------------------------------------------------------------------------------
def _model_files(path: Path) -> tuple[Path, Path]:
    """``(cables file, bodies file)`` for a ``*_cables.xml`` file or a model folder."""
    if path.is_dir():
        found = sorted(path.glob("*_cables.xml"))
        if not found:
            raise ModelError(f"{path}: not a CASPR model folder: no *_cables.xml file in it")
        if len(found) > 1:
            raise ModelError(
                f"{path}: {len(found)} *_cables.xml files ({', '.join(p.name for p in found)}); "
                "pass the one to load"
            )
        cables = found[0]
    else:
        cables = path
        if not cables.is_file():
            raise ModelError(f"{cables}: no such file")
    stem = cables.name[: -len("_cables.xml")]
    bodies = cables.with_name(stem + "_bodies.xml")
    if not bodies.is_file():
        near = [p for p in cables.parent.glob("*_bodies.xml") if p.name.lower() == bodies.name.lower()]
        if not near:
            raise ModelError(
                f"{cables}: the CASPR bodies file {bodies.name} (same prefix as the cables file) is missing"
            )
        bodies = near[0]
    return cables, bodies


@dataclass(frozen=True)
class _Body:
    name: str
    joint: CasprJoint
    q_initial: np.ndarray | None
    q_min: np.ndarray | None
    q_max: np.ndarray | None
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    parent_location: np.ndarray
    xpath: str
    origin: dict[str, str]


def _read_bodies(doc: _Doc) -> _Body:
    root = doc.root
    if root.tag != "bodies_system":
        raise doc.fail(root.tag, f"expected the root element <bodies_system>, got <{root.tag}>")
    links, lpath = doc.child(root, "bodies_system", "links")
    bodies = list(links)
    rigid = [el for el in bodies if el.tag == "link_rigid"]
    if len(bodies) != 1 or len(rigid) != 1:
        kinds = ", ".join(f"<{el.tag} name={el.get('name', '?')!r}>" for el in bodies) or "none"
        raise doc.fail(
            lpath,
            f"expected exactly one <link_rigid> (a single-body cable robot), got {len(bodies)} links "
            f"({kinds}); multi-link (multi-body) CASPR models are not supported by this package",
        )
    link = rigid[0]
    xpath = f"{lpath}/link_rigid[1]"
    problem = text_problem(link.get("name", ""))
    if problem is not None:
        raise doc.fail(f"{xpath}@name", problem)
    joint_el, jpath = doc.child(link, xpath, "joint")
    jtype = joint_el.get("type")
    if jtype is None:
        raise doc.fail(f"{jpath}@type", "attribute required")
    if jtype not in CASPR_JOINTS:
        raise doc.fail(
            f"{jpath}@type",
            f"joint type {jtype!r} cannot carry a cable robot platform in this package; supported: "
            f"{', '.join(CASPR_JOINTS)}",
        )
    joint = CASPR_JOINTS[jtype]
    qs = {}
    for attr in ("q_initial", "q_min", "q_max"):
        raw = joint_el.get(attr)
        qs[attr] = None if raw is None else doc.numbers(raw, f"{jpath}@{attr}", joint.q_size)

    phys, ppath = doc.child(link, xpath, "physical")
    mass, mpath = doc.scalar(phys, ppath, "mass")
    com, cpath = doc.vector(phys, ppath, "com_location")
    inertia_el, ipath = doc.child(phys, ppath, "inertia")
    ref = inertia_el.get("ref")
    if ref not in ("com", "joint"):
        raise doc.fail(f"{ipath}@ref", f"expected 'com' or 'joint', got {ref!r}")
    inertia = np.zeros((3, 3))
    for tag, (i, j) in _INERTIA_TAGS.items():
        val, _ = doc.scalar(inertia_el, ipath, tag)
        inertia[i, j] = inertia[j, i] = val
    if ref == "joint":  # CASPR BodyModelRigid: parallel-axis rule to the centre of mass
        inertia = inertia - mass * (float(com @ com) * _I3 - np.outer(com, com))

    parent_el, papath = doc.child(link, xpath, "parent")
    num, npath = doc.scalar(parent_el, papath, "num")
    if num != 0:
        raise doc.fail(npath, f"expected parent link 0 (the base) for a single-body robot, got {num:g}")
    loc_el = parent_el.find("location")
    ploc = np.zeros(3) if loc_el is None else doc.numbers(loc_el.text, f"{papath}/location", 3)
    origin = {
        "platform.mass": f"{doc.name}: {mpath}",
        "platform.center_of_gravity": f"{doc.name}: {cpath}",
        "platform.inertia": f"{doc.name}: {ipath}"
        + (" (converted to the centre of mass)" if ref == "joint" else ""),
        "platform": f"{doc.name}: {ppath}",
        "motion_pattern": f"{doc.name}: {jpath}@type",
    }
    return _Body(
        name=link.get("name", ""),
        joint=joint,
        q_initial=qs["q_initial"],
        q_min=qs["q_min"],
        q_max=qs["q_max"],
        mass=mass,
        com=com,
        inertia=inertia,
        parent_location=ploc,
        xpath=xpath,
        origin=origin,
    )


# ---------------------------------------------------------------------------------------------
# cables
# ---------------------------------------------------------------------------------------------
def _cable_sets(doc: _Doc) -> tuple[dict[str, tuple[ET.Element, str]], str | None]:
    root = doc.root
    if root.tag != "cables":
        raise doc.fail(root.tag, f"expected the root element <cables>, got <{root.tag}>")
    sets: dict[str, tuple[ET.Element, str]] = {}
    for k, el in enumerate(root.findall("cable_set"), start=1):
        sid = el.get("id")
        if sid is None:
            raise doc.fail(f"cables/cable_set[{k}]@id", "attribute required")
        problem = text_problem(sid)
        if problem is not None:
            raise doc.fail(f"cables/cable_set[{k}]@id", problem)
        if sid in sets:
            raise doc.fail(f"cables/cable_set[{k}]@id", f"cable set {sid!r} defined twice")
        sets[sid] = (el, f'cables/cable_set[@id="{sid}"]')
    if not sets:
        raise doc.fail("cables/cable_set", "element required")
    return sets, root.get("default_cable_set")


class _Import:
    """State of one CASPR import: notes for the warnings and the origin of every field."""

    def __init__(self, cables: _Doc, body: _Body, set_id: str, pattern: str) -> None:
        self.doc = cables
        self.body = body
        self.set_id = set_id
        self.pattern = pattern
        self.planar = pattern in _PLANAR
        self.M = body.joint.to_world
        #: kind of approximation -> cable labels
        self.approx: dict[str, list[str]] = {}
        self.origin: dict[str, str] = dict(body.origin)

    def where(self, xpath: str) -> str:
        return f"{self.doc.name}: {xpath}"

    def fail(self, xpath: str, msg: str) -> ModelError:
        return self.doc.fail(xpath, msg)

    def note(self, kind: str, label: str) -> None:
        self.approx.setdefault(kind, []).append(label)

    def point(self, p: np.ndarray) -> np.ndarray:
        """A CASPR world point in this package's world (relative to the joint's parent location)."""
        return self.M @ (p - self.body.parent_location)

    def cable(self, el: ET.Element, xpath: str, index: int) -> dict[str, Any] | None:
        doc, fp = self.doc, f"cables[{index}]"
        name = el.get("name") or str(index + 1)
        problem = text_problem(name)
        if problem is not None:
            raise doc.fail(f"{xpath}@name", problem)
        if re.fullmatch(rf"cable\s*0*{index + 1}", name.strip(), re.IGNORECASE):
            name = str(index + 1)  # "cable 3" in row 2: the label says "cable 3" already
        label = f"cable {index + 1} ({name!r})" if name != str(index + 1) else f"cable {index + 1}"
        ref = el.get("attachment_reference")
        if ref not in ("com", "joint"):
            raise doc.fail(f"{xpath}@attachment_reference", f"expected 'com' or 'joint', got {ref!r}")
        props, prpath = doc.child(el, xpath, "properties")
        kind = el.tag
        entry: dict[str, Any] = {}
        if kind == "cable_passive_linear_spring":
            k_val = props.find("K")
            self.note(
                "passive linear springs (not actuated) left out: their force K (l - l0)"
                + (f", K = {k_val.text.strip()}" if k_val is not None and k_val.text else "")
                + ", is not modelled (add it as an external wrench if it matters)",
                f"{name!r} ({xpath})",
            )
            return None
        f_min, p_min = doc.scalar(props, prpath, "force_min")
        f_max, p_max = doc.scalar(props, prpath, "force_max")
        entry["f_min"], entry["f_max"] = f_min, f_max
        tau = default_motor_torque(f_max, BUILTIN_DEFAULTS["drum_radius"], BUILTIN_DEFAULTS["gear_ratio"])
        if tau > BUILTIN_DEFAULTS["motor_torque_max"]:  # the default drive would not pull force_max
            entry["motor_torque_max"] = min(tau, MAX_MAGNITUDE)
            self.origin[f"{fp}.motor_torque_max"] = self.where(f"{p_max} (a drive for force_max)")
            self.note(
                f"no drive data and force_max beyond what the default drive pulls: motor_torque_max = "
                f"{DRIVE_RESERVE:g} x force_max drum_radius / gear_ratio",
                label,
            )
        self.origin[f"{fp}.f_min"], self.origin[f"{fp}.f_max"] = self.where(p_min), self.where(p_max)
        if kind == "cable_ideal":
            ea = min(max(BUILTIN_DEFAULTS["EA"], f_max / IDEAL_CABLE_STRAIN), MAX_MAGNITUDE)
            entry["EA"] = ea
            self.origin[f"{fp}.EA"] = self.where(f"{p_max} (EA derived from force_max)")
            self.note(
                f"ideal (rigid) cables: EA = max({BUILTIN_DEFAULTS['EA']:g} N, force_max / "
                f"{IDEAL_CABLE_STRAIN:g})",
                label,
            )
        elif kind == "cable_linear_spring":
            entry["EA"], p_k = doc.scalar(props, prpath, "K")
            self.origin[f"{fp}.EA"] = self.where(f"{p_k} (CASPR's stiffness K / l: K is EA)")
        elif kind.startswith("cable_vsd_"):
            entry["EA"], p_k = doc.scalar(props, prpath, "K_cable")
            self.origin[f"{fp}.EA"] = self.where(p_k)
            self.note(
                f"{kind} modelled as a linear elastic cable of EA = K_cable: the variable-stiffness "
                "spring in series is left out (stiffness too high, force-dependent stiffness lost)",
                label,
            )
        else:
            raise doc.fail(
                xpath,
                f"cable type <{kind}> is not supported (supported: {', '.join(_CABLE_KINDS)})",
            )

        atts, apath = doc.child(el, xpath, "attachments")
        items = _indexed(list(atts), apath)
        if len(items) != 2:
            raise doc.fail(
                apath,
                f"expected 2 attachments (base and platform), got {len(items)}: cables routed over "
                "several attachments belong to multi-link models, which this package does not support",
            )
        base: tuple[ET.Element, str] | None = None
        plat: tuple[ET.Element, str] | None = None
        pulley: tuple[ET.Element, str] | None = None
        for k, (att, p) in enumerate(items):
            if att.tag == "base_rotating_pulley":
                if k != 0:
                    raise doc.fail(p, "a base_rotating_pulley must be the first attachment (CASPR's rule)")
                pulley = (att, p)
                continue
            if att.tag != "attachment":
                raise doc.fail(
                    p,
                    f"attachment type <{att.tag}> is not supported (supported: <attachment>, "
                    "<base_rotating_pulley>)",
                )
            link, lpath = doc.scalar(att, p, "link")
            if link == 0:
                if base is not None or pulley is not None:
                    raise doc.fail(lpath, "both attachments are on the base (link 0)")
                base = (att, p)
            elif link == 1:
                if plat is not None:
                    raise doc.fail(lpath, "both attachments are on link 1")
                plat = (att, p)
            else:
                raise doc.fail(
                    lpath,
                    f"expected link 0 (base) or 1 (the platform), got {link:g}: multi-link models are "
                    "not supported",
                )
        if plat is None or (base is None and pulley is None):
            raise doc.fail(apath, "expected one attachment on the base (link 0) and one on link 1")

        b_loc, b_path = doc.vector(plat[0], plat[1], "location")
        b = b_loc + self.body.com if ref == "com" else b_loc
        if pulley is not None:
            pel, ppath = pulley
            a_raw, a_path = doc.vector(pel, ppath, "fixed_location")
            radius, r_path = doc.scalar(pel, ppath, "pulley_radius")
            v, v_path = doc.vector(pel, ppath, "cable_entry_vector")
            if not np.linalg.norm(v) > 0:
                raise doc.fail(v_path, f"expected a non-zero direction, got {v.tolist()}")
            entry["pulley_radius"] = radius
            entry["pulley_rotation"] = _pulley_frame(self.M @ (v / np.linalg.norm(v))).tolist()
            self.origin[f"{fp}.pulley_radius"] = self.where(r_path)
            self.origin[f"{fp}.pulley_rotation"] = self.where(v_path)
        else:
            a_raw, a_path = doc.vector(base[0], base[1], "location")  # type: ignore[index]
        a, bw = self.point(a_raw), self.M @ b
        if self.planar:
            off = a[2] - bw[2]
            if abs(off) > PLANE_TOL:
                raise doc.fail(
                    xpath,
                    f"{label}: a {self.pattern} robot moves in one plane, but this cable's base and platform "
                    f"attachments are {off:g} m apart across it (normal {self._normal()}): not representable",
                )
            a, bw = a[:2], bw[:2]
        entry["name"] = name
        entry["frame_anchor"] = a.tolist()
        entry["platform_anchor"] = bw.tolist()
        self.origin[fp] = self.where(xpath)
        self.origin[f"{fp}.name"] = self.where(f"{xpath}@name")
        self.origin[f"{fp}.frame_anchor"] = self.where(a_path)
        self.origin[f"{fp}.platform_anchor"] = self.where(
            b_path + (" (+ com_location: attachment_reference='com')" if ref == "com" else "")
        )
        return entry

    def _normal(self) -> str:
        n = self.M.T @ np.array([0.0, 0.0, 1.0])
        return "xyz"[int(np.argmax(np.abs(n)))] + " of CASPR's world"

    def translate(self, exc: ModelError) -> ModelError:
        """Re-phrase a schema error (``cables[2].EA: ...``) with the XML file and element."""
        return relocate_error(exc, self.origin, f"{self.doc.name}: cable set {self.set_id!r}")


def _unique_names(imp: _Import, cables: list[dict[str, Any]]) -> None:
    """CASPR allows repeated cable names; this package needs unique ones: rename repeats (one note)."""
    seen: set[str] = set()
    later = Counter(c["name"] for c in cables)  # names of cables[i:] (before renaming), O(m) in all
    renamed = []
    for i, c in enumerate(cables):
        later[c["name"]] -= 1
        if c["name"] in seen:
            new = str(i + 1)
            k = 1
            while new in seen or later[new] > 0:
                k += 1
                new = f"{i + 1}.{k}"
            renamed.append(f"cable {i + 1} named {c['name']!r} like an earlier cable: renamed {new!r}")
            c["name"] = new
        seen.add(c["name"])
    if renamed:
        imp.note("repeated cable names (legal in CASPR, not here)", "; ".join(renamed))


def _pulley_frame(z: np.ndarray) -> np.ndarray:
    """A rotation matrix whose third column is the unit vector ``z`` (x: the world axis least along z)."""
    z = z / np.linalg.norm(z)
    t = _I3[int(np.argmin(np.abs(z)))]
    x = t - (t @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


# ---------------------------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CasprModelInfo:
    """What a CASPR model folder holds, without building a robot.

    Attributes
    ----------
    cables_file, bodies_file : Path
    link_name : str
    joint_type : str
        CASPR joint type (a key of :data:`CASPR_JOINTS`).
    motion_pattern : str
        This package's motion pattern for the joint.
    q_initial, q_min, q_max : (q_size,) ndarray or None
        CASPR joint coordinates from the bodies file (CASPR's convention, see
        :func:`caspr_pose_to_pose`).
    cable_sets : tuple of str
        The ``cable_set`` ids, in file order.
    default_cable_set : str or None
    """

    cables_file: Path
    bodies_file: Path
    link_name: str
    joint_type: str
    motion_pattern: str
    q_initial: np.ndarray | None
    q_min: np.ndarray | None
    q_max: np.ndarray | None
    cable_sets: tuple[str, ...]
    default_cable_set: str | None


def caspr_model_info(path: str | Path) -> CasprModelInfo:
    """Read the joint, its ``q_initial`` / limits and the cable set ids of a CASPR model.

    Parameters
    ----------
    path : str or Path
        A ``*_cables.xml`` file (its ``*_bodies.xml`` beside it) or the model folder.

    Raises
    ------
    ModelError
        Missing files, malformed XML, an unsupported joint or a multi-link model.
    """
    cables_path, bodies_path = _model_files(Path(path))
    body = _read_bodies(_Doc(bodies_path))
    sets, default = _cable_sets(_Doc(cables_path))
    return CasprModelInfo(
        cables_file=cables_path,
        bodies_file=bodies_path,
        link_name=body.name,
        joint_type=body.joint.type,
        motion_pattern=body.joint.motion_pattern,
        q_initial=body.q_initial,
        q_min=body.q_min,
        q_max=body.q_max,
        cable_sets=tuple(sets),
        default_cable_set=default,
    )


def _check_override(body: _Body, pattern: str, doc: _Doc) -> None:
    natural = body.joint.motion_pattern
    if pattern not in MOTION_PATTERNS:
        raise ModelError(
            f"{doc.name}: motion_pattern: expected one of {sorted(MOTION_PATTERNS)}, got {pattern!r}"
        )
    if natural in _PLANAR and pattern not in _PLANAR:
        raise ModelError(
            f"{doc.name}: {body.xpath}/joint@type: joint type {body.joint.type} moves in a plane: "
            f"motion_pattern {pattern!r} cannot fit it; use '1R2T' or '2T'"
        )


def robot_from_caspr(
    path: str | Path, *, cable_set: str | None = None, motion_pattern: str | None = None
) -> Robot:
    """Build a :class:`Robot` from a CASPR model (``*_cables.xml`` + ``*_bodies.xml``).

    Parameters
    ----------
    path : str or Path
        A ``*_cables.xml`` file (the bodies file with the same prefix beside it)
        or the model folder.
    cable_set : str, optional
        The ``<cable_set id>`` to use; default the file's ``default_cable_set``.
    motion_pattern : {"3R3T", "1R2T", "3T", "2T"}, optional
        Overrides the pattern of the joint type (SPATIAL_* -> 3R3T, T_XYZ -> 3T,
        PLANAR_* -> 1R2T, P_XY/P_XZ -> 2T). A planar joint cannot become a
        spatial pattern; a spatial joint becomes a planar one only if every
        cable lies in the x-y plane.

    Returns
    -------
    Robot
        Poses mean CASPR's joint coordinates (see :func:`caspr_pose_to_pose`);
        ``description`` records the model, cable set and joint type.

    Raises
    ------
    ModelError
        Missing file, malformed XML (an entity declaration included), an
        unknown cable set (the message lists the ids), a multi-link model, an
        unsupported joint, cable or attachment type, or any check of
        :func:`cablerobot.model.schema.robot_from_dict`; the message names the
        file, the cable set and the XML element.

    Warns
    -----
    UserWarning
        One line per approximation (ideal, VSD and passive cables) naming the
        file, the cable set and the cables; one line listing the defaults used
        for what CASPR does not describe; one if the joint's parent location is
        not zero.
    """
    cables_path, bodies_path = _model_files(Path(path))
    bodies_doc = _Doc(bodies_path)
    body = _read_bodies(bodies_doc)
    cdoc = _Doc(cables_path)
    sets, default = _cable_sets(cdoc)
    set_id = cable_set if cable_set is not None else default
    if set_id is None:
        if len(sets) != 1:
            raise cdoc.fail(
                "cables@default_cable_set", f"attribute required to choose among cable sets {list(sets)}"
            )
        set_id = next(iter(sets))
    if set_id not in sets:
        what = "cable_set" if cable_set is not None else "cables@default_cable_set"
        raise ModelError(
            f"{cdoc.name}: {what}: unknown cable set {set_id!r}; "
            f"the file defines {', '.join(map(repr, sets))}"
        )
    pattern = body.joint.motion_pattern if motion_pattern is None else motion_pattern
    _check_override(body, pattern, bodies_doc)

    imp = _Import(cdoc, body, set_id, pattern)
    set_el, spath = sets[set_id]
    cables: list[dict[str, Any]] = []
    for el, xp in _indexed(list(set_el), spath):
        entry = imp.cable(el, xp, len(cables))
        if entry is not None:
            cables.append(entry)
    imp.origin["cables"] = imp.where(spath)
    _unique_names(imp, cables)

    M = imp.M
    dim = 2 if imp.planar else 3
    cog = M @ body.com
    inertia = M @ body.inertia @ M.T
    plat: dict[str, Any] = {"mass": body.mass, "center_of_gravity": cog[:dim].tolist()}
    notes: list[str] = []
    if imp.planar and abs(cog[2]) > PLANE_TOL:
        notes.append(
            f"com_location {cog[2]:g} m off the plane of motion: dropped (no effect on in-plane statics)"
        )
    spd = bool(np.allclose(inertia, inertia.T) and np.min(np.linalg.eigvalsh(inertia)) > 0)
    if pattern == "3R3T" or spd:
        plat["inertia"] = inertia.tolist()
    gravity = M @ np.array([0.0, 0.0, -CASPR_GRAVITY])
    data = {
        "format": FORMAT,
        "name": body.name or cables_path.name[: -len("_cables.xml")],
        "description": (
            f"CASPR model {cables_path.name[: -len('_cables.xml')]} (cable set {set_id!r}; "
            f"CASPR joint {body.joint.type})"
        ),
        "motion_pattern": pattern,
        "gravity": gravity.tolist(),
        "platform": plat,
        "cables": cables,
    }
    try:
        robot = robot_from_dict(data, cdoc.name)
    except ModelError as exc:
        raise imp.translate(exc) from None

    head = f"{cdoc.name}: cable set {set_id!r}"
    for kind, labels in imp.approx.items():
        warnings.warn(f"{head}: {kind}: {', '.join(labels)}", UserWarning, stacklevel=2)
    if np.any(body.parent_location != 0):
        notes.append(
            f"joint parent location {body.parent_location.tolist()} m: frame anchors are stored relative to "
            "it, so that poses equal CASPR's q"
        )
    notes.append(
        "CASPR has no drive data; documented defaults used (docs/robot-format.md): "
        + defaults_text(_DRIVE_FIELDS)
    )
    warnings.warn(f"{head}: " + "; ".join(notes), UserWarning, stacklevel=2)
    return robot


def _joint_of(robot_or_joint: Robot | str | CasprJoint) -> tuple[CasprJoint, str]:
    """The CASPR joint and the target motion pattern."""
    if isinstance(robot_or_joint, CasprJoint):
        return robot_or_joint, robot_or_joint.motion_pattern
    if isinstance(robot_or_joint, str):
        if robot_or_joint not in CASPR_JOINTS:
            raise ValueError(
                f"unknown CASPR joint type {robot_or_joint!r}; expected one of {list(CASPR_JOINTS)}"
            )
        joint = CASPR_JOINTS[robot_or_joint]
        return joint, joint.motion_pattern
    match = _DESCRIPTION.search(robot_or_joint.description)
    if match is None or match.group(1) not in CASPR_JOINTS:
        raise ValueError(
            f"robot {robot_or_joint.name!r} was not imported from CASPR (its description names no CASPR "
            "joint); pass the CASPR joint type instead"
        )
    return CASPR_JOINTS[match.group(1)], robot_or_joint.motion_pattern


def _full_pose(r: np.ndarray, R: np.ndarray) -> np.ndarray:
    flat = R.reshape(-1, 3, 3)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*[Gg]imbal lock.*")
        ang = Rotation.from_matrix(flat).as_euler("xyz").reshape(*R.shape[:-2], 3)
    return np.concatenate([r, ang], axis=-1)


def caspr_pose_to_pose(robot_or_joint: Robot | str | CasprJoint, q: np.ndarray) -> np.ndarray:
    """This package's pose for CASPR joint coordinates ``q`` (through the rotation matrix).

    ``R = M R_pe(q) M^T`` and ``r = M r_rel(q)`` (``M`` the joint's
    :attr:`CasprJoint.to_world`), then the pose of the robot's motion pattern:
    ``[x, y, z, alpha, beta, gamma]`` with ``R = Rz(gamma) Ry(beta) Rx(alpha)``
    for 3R3T, ``[x, y, phi]`` for 1R2T, ``[x, y, z]`` for 3T, ``[x, y]`` for 2T.
    For ``SPATIAL_EULER_XYZ`` CASPR's angles are ``R = Rx(q4) Ry(q5) Rz(q6)``,
    so the angles differ (equal only when at most one is non-zero).

    Parameters
    ----------
    robot_or_joint : Robot, str or CasprJoint
        A robot from :func:`robot_from_caspr` (its motion pattern is used) or a
        CASPR joint type such as ``"SPATIAL_EULER_XYZ"``.
    q : (..., q_size) array_like
        CASPR joint coordinates (m, rad).

    Returns
    -------
    (..., pose_size) ndarray

    Raises
    ------
    ValueError
        Unknown joint type, a robot not imported from CASPR, a wrong ``q`` size.
    PoseError
        ``q`` has a component the robot's (overridden) motion pattern cannot
        represent, e.g. a rotation of a robot loaded as ``3T``.

    Examples
    --------
    >>> import numpy as np
    >>> caspr_pose_to_pose("PLANAR_YZ", [0.1, 0.2, 0.3]).round(6).tolist()
    [0.1, 0.2, 0.3]
    >>> p = caspr_pose_to_pose("SPATIAL_EULER_XYZ", [0, 0, 1, 0.3, 0.2, 0.0])
    >>> bool(np.allclose(p[3:], [0.3, 0.2, 0.0]))
    False
    """
    joint, pattern = _joint_of(robot_or_joint)
    q = np.asarray(q, dtype=float)
    if q.ndim == 0 or q.shape[-1] != joint.q_size:
        raise ValueError(f"{joint.type}: expected q of shape (..., {joint.q_size}), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"{joint.type}: q must be finite, got {q.tolist()}")
    M = joint.to_world
    r = joint.caspr_translation(q) @ M.T
    R = M @ joint.caspr_rotation(q) @ M.T
    full = _full_pose(r, R)
    keep = MOTION_PATTERNS[pattern][1]
    dropped = [i for i in range(6) if i not in keep]
    if dropped and np.any(np.abs(full[..., dropped]) > 1e-9):
        names = ["x", "y", "z", "alpha", "beta", "gamma"]
        raise PoseError(
            f"q = {q.tolist()} ({joint.type}) has {', '.join(names[i] for i in dropped)} components that a "
            f"{pattern} robot cannot represent"
        )
    return full[..., list(keep)]


def pose_to_caspr_q(robot_or_joint: Robot | str | CasprJoint, pose: np.ndarray) -> np.ndarray:
    """CASPR joint coordinates for this package's pose (inverse of :func:`caspr_pose_to_pose`).

    Parameters
    ----------
    robot_or_joint : Robot, str or CasprJoint
    pose : (..., pose_size) array_like
        Pose of the robot's (or the joint's) motion pattern.

    Returns
    -------
    (..., q_size) ndarray
        CASPR's ``q`` (angles of ``SPATIAL_EULER_XYZ`` with ``R = Rx Ry Rz``,
        in ``(-pi, pi]`` / ``[-pi/2, pi/2]``).

    Raises
    ------
    ValueError
        Unknown joint, wrong pose size, or a pose the joint cannot take.

    Examples
    --------
    >>> q = [0.5, 0.5, 0.5, 0.1, -0.2, 0.3]
    >>> p = caspr_pose_to_pose("SPATIAL_EULER_XYZ", q)
    >>> bool(np.allclose(pose_to_caspr_q("SPATIAL_EULER_XYZ", p), q))
    True
    """
    joint, pattern = _joint_of(robot_or_joint)
    keep = MOTION_PATTERNS[pattern][1]
    pose = np.asarray(pose, dtype=float)
    if pose.ndim == 0 or pose.shape[-1] != len(keep):
        raise ValueError(f"{pattern}: expected a pose of shape (..., {len(keep)}), got {pose.shape}")
    full = np.zeros((*pose.shape[:-1], 6))
    full[..., list(keep)] = pose
    M = joint.to_world
    r_rel = full[..., :3] @ M  # M^T r
    R = (
        M.T
        @ Rotation.from_euler("xyz", full[..., 3:].reshape(-1, 3)).as_matrix().reshape(*pose.shape[:-1], 3, 3)
        @ M
    )
    t = joint.type
    if t == "SPATIAL_EULER_XYZ":
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*[Gg]imbal lock.*")
            ang = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_euler("XYZ").reshape(*pose.shape[:-1], 3)
        q = np.concatenate([r_rel, ang], axis=-1)
    elif t == "T_XYZ":
        q = r_rel
    else:
        i, j = {
            "PLANAR_XY": (0, 1),
            "P_XY": (0, 1),
            "PLANAR_YZ": (1, 2),
            "PLANAR_XZ": (0, 2),
            "P_XZ": (0, 2),
        }[t]
        cols = [r_rel[..., i], r_rel[..., j]]
        if t.startswith("PLANAR_"):
            a, b = {"PLANAR_XY": (0, 1), "PLANAR_YZ": (1, 2), "PLANAR_XZ": (2, 0)}[t]
            cols.append(np.arctan2(R[..., b, a], R[..., a, a]))
        q = np.stack(cols, axis=-1)
    scale = 1.0 + float(np.max(np.abs(r_rel), initial=0.0))
    if not (
        np.allclose(joint.caspr_translation(q), r_rel, atol=1e-9 * scale)
        and np.allclose(joint.caspr_rotation(q), R, atol=1e-9)
    ):
        raise ValueError(f"pose {pose.tolist()} cannot be taken by CASPR joint {t}")
    return q
