"""CASPR model import: every shipped model and cable set, lengths against CASPR's formula, safety.

The reference lengths are computed here from the raw XML numbers with CASPR's
own conventions, written out with numpy (not through :mod:`cablerobot.model.caspr`):
``R_pe = Rx(a) Ry(b) Rz(c)`` for SPATIAL_EULER_XYZ, a platform point at
``r_rel(q) + R_pe (r_G + location)`` (``attachment_reference="com"``) or
``r_rel(q) + R_pe location`` (``"joint"``), and for a ``base_rotating_pulley``
CASPR's ``BaseRotatingPulleyAttachment.ComputePulleyLeavingLocation``.
"""

from __future__ import annotations

import re
import threading
import warnings
import xml.etree.ElementTree as ET
from http.server import BaseHTTPRequestHandler, HTTPServer
from pathlib import Path

import numpy as np
import pytest
from tests.community_data import CASPR_DIR

from cablerobot import ModelError, cable_lengths, load_robot
from cablerobot.model.caspr import (
    CASPR_JOINTS,
    IDEAL_CABLE_STRAIN,
    caspr_model_info,
    caspr_pose_to_pose,
    pose_to_caspr_q,
    robot_from_caspr,
)

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = sorted(p for p in CASPR_DIR.iterdir() if p.is_dir())


def _quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return fn(*args, **kwargs)


# ---------------------------------------------------------------------------------------------
# independent reference: CASPR's formulas on the raw XML
# ---------------------------------------------------------------------------------------------
def _vec(text: str) -> np.ndarray:
    return np.array([float(x) for x in text.split()])


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _caspr_joint(jtype: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CASPR's (r_rel, R_pe) of the joint types in the data (from the MATLAB joint classes)."""
    if jtype == "SPATIAL_EULER_XYZ":
        return q[:3], _rx(q[3]) @ _ry(q[4]) @ _rz(q[5])
    if jtype == "T_XYZ":
        return q[:3], np.eye(3)
    if jtype == "PLANAR_XY":
        return np.array([q[0], q[1], 0.0]), _rz(q[2])
    if jtype == "PLANAR_YZ":
        return np.array([0.0, q[0], q[1]]), _rx(q[2])
    if jtype == "PLANAR_XZ":
        return np.array([q[0], 0.0, q[1]]), _ry(q[2])
    if jtype == "P_XY":
        return np.array([q[0], q[1], 0.0]), np.eye(3)
    if jtype == "P_XZ":
        return np.array([q[0], 0.0, q[1]]), np.eye(3)
    raise AssertionError(jtype)


def _caspr_pulley_length(r_F, v_F, r_B, R):
    """CASPR BaseRotatingPulleyAttachment: |r_B - r_A| + R acos(n1 . n2)."""
    n_plane = np.cross(v_F, r_B - r_F)
    n_unit = n_plane / np.linalg.norm(n_plane)
    v_FC = np.cross(n_plane, v_F)
    r_C = r_F + R * v_FC / np.linalg.norm(v_FC)
    rho = R / np.linalg.norm(r_B - r_C)
    r_A = r_C + rho**2 * (r_B - r_C) - rho * np.sqrt(1 - rho**2) * np.cross(n_unit, r_B - r_C)
    n1 = (r_F - r_C) / np.linalg.norm(r_F - r_C)
    n2 = (r_A - r_C) / np.linalg.norm(r_A - r_C)
    return np.linalg.norm(r_B - r_A) + R * np.arccos(np.clip(n1 @ n2, -1, 1))


def _raw_model(folder: Path):
    bodies = ET.parse(next(folder.glob("*_bodies.xml"))).getroot()
    link = bodies.find("links/link_rigid")
    joint = link.find("joint")
    phys = link.find("physical")
    com = _vec(phys.find("com_location").text)
    cables = ET.parse(next(folder.glob("*_cables.xml"))).getroot()
    return joint.get("type"), _vec(joint.get("q_initial")), com, cables


def _reference_lengths(folder: Path, set_id: str, q: np.ndarray) -> np.ndarray:
    jtype, _, com, cables = _raw_model(folder)
    r, R = _caspr_joint(jtype, q)
    out = []
    for cable in cables.find(f"cable_set[@id='{set_id}']"):
        if cable.tag == "cable_passive_linear_spring":
            continue
        atts = list(cable.find("attachments"))
        plat = next(a for a in atts if a.tag == "attachment" and a.find("link").text.strip() == "1")
        loc = _vec(plat.find("location").text)
        b_local = com + loc if cable.get("attachment_reference") == "com" else loc
        p = r + R @ b_local
        if atts[0].tag == "base_rotating_pulley":
            pul = atts[0]
            out.append(
                _caspr_pulley_length(
                    _vec(pul.find("fixed_location").text),
                    _vec(pul.find("cable_entry_vector").text),
                    p,
                    float(pul.find("pulley_radius").text),
                )
            )
        else:
            base = next(a for a in atts if a.tag == "attachment" and a.find("link").text.strip() == "0")
            out.append(np.linalg.norm(_vec(base.find("location").text) - p))
    return np.array(out)


def _all_sets():
    for folder in FOLDERS:
        root = ET.parse(next(folder.glob("*_cables.xml"))).getroot()
        for s in root.findall("cable_set"):
            yield pytest.param(folder, s.get("id"), id=f"{folder.name}/{s.get('id')}")


# ---------------------------------------------------------------------------------------------
# the shipped models
# ---------------------------------------------------------------------------------------------
_PATTERN = {"SPATIAL_EULER_XYZ": "3R3T", "PLANAR_XY": "1R2T", "PLANAR_YZ": "1R2T", "P_XY": "2T", "P_XZ": "2T"}


@pytest.mark.parametrize("folder", FOLDERS, ids=[f.name for f in FOLDERS])
def test_every_model_loads_by_folder_and_by_file(folder):
    cables_file = next(folder.glob("*_cables.xml"))
    by_folder = _quiet(load_robot, folder)
    by_file = _quiet(load_robot, cables_file)
    jtype, q0, _, root = _raw_model(folder)
    default = root.get("default_cable_set")
    raw_set = root.find(f"cable_set[@id='{default}']")
    active = [c for c in raw_set if c.tag != "cable_passive_linear_spring"]
    for robot in (by_folder, by_file):
        assert robot.motion_pattern == _PATTERN[jtype]
        assert robot.m == len(active)
        assert default in robot.description and jtype in robot.description
        np.testing.assert_allclose(robot.f_min, [float(c.find("properties/force_min").text) for c in active])
        np.testing.assert_allclose(robot.f_max, [float(c.find("properties/force_max").text) for c in active])
    np.testing.assert_array_equal(by_folder.frame_anchors, by_file.frame_anchors)
    pose = caspr_pose_to_pose(by_folder, q0)
    np.testing.assert_allclose(cable_lengths(by_folder, pose), cable_lengths(by_file, pose), rtol=0, atol=0)


@pytest.mark.parametrize(("folder", "set_id"), list(_all_sets()))
def test_every_cable_set_matches_caspr_lengths(folder, set_id):
    """Lengths at q_initial and at rotated/shifted poses equal CASPR's formula on the raw XML."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = robot_from_caspr(folder, cable_set=set_id)
    messages = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
    assert all("\n" not in m for m in messages)
    assert any(f"cable set {set_id!r}" in m for m in messages)  # the defaults line at least
    jtype, q0, _, _ = _raw_model(folder)
    rng = np.random.default_rng(7)
    span = np.max(np.ptp(robot.frame_anchors, axis=0))
    qs = [q0]
    for _ in range(3):
        dq = np.zeros_like(q0)
        trans = 3 if jtype == "SPATIAL_EULER_XYZ" else 2
        dq[:trans] = rng.uniform(-0.03, 0.03, trans) * span
        dq[trans:] = rng.uniform(-0.25, 0.25, q0.size - trans)
        qs.append(q0 + dq)
    for q in qs:
        expected = _reference_lengths(folder, set_id, q)
        got = cable_lengths(robot, caspr_pose_to_pose(robot, q))
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12 * span, err_msg=str(q))


def test_cable_set_selection_and_unknown_id():
    folder = CASPR_DIR / "Example_spatial"
    assert _quiet(load_robot, folder).m == 7  # default_cable_set="basic_7_cables"
    assert _quiet(load_robot, folder, cable_set="basic_8_cables").m == 8
    cross = _quiet(load_robot, folder, cable_set="cross_8_cables")
    np.testing.assert_allclose(cross.platform_anchors[0], [-0.05, -0.025, -0.1])
    with pytest.raises(ModelError) as err:
        _quiet(load_robot, folder, cable_set="nine_cables")
    msg = str(err.value)
    assert "Example_spatial_cables.xml" in msg and "'nine_cables'" in msg
    for sid in ("basic_7_cables", "alternative_7_cables", "basic_8_cables", "cross_8_cables"):
        assert repr(sid) in msg
    info = caspr_model_info(folder)
    assert info.cable_sets == ("basic_7_cables", "alternative_7_cables", "basic_8_cables", "cross_8_cables")
    assert info.default_cable_set == "basic_7_cables" and info.joint_type == "SPATIAL_EULER_XYZ"


def test_units_are_kept_fast_is_600_m_wide():
    fast = _quiet(load_robot, CASPR_DIR / "FAST")
    assert fast.platform_mass == pytest.approx(30091.8)
    assert np.max(np.ptp(fast.frame_anchors, axis=0)) > 500.0
    assert np.all(fast.f_max > 1e6)
    np.testing.assert_allclose(fast.EA, fast.f_max / IDEAL_CABLE_STRAIN)  # ideal cables: 1 % strain at f_max


def test_stiffness_and_approximation_warnings():
    folder = CASPR_DIR / "2_DoF_VSD"
    linear = _quiet(load_robot, folder, cable_set="basic_linear")
    np.testing.assert_array_equal(linear.EA, 13000.0)  # CASPR K / l: K is EA
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        vsd = load_robot(folder)
        planar = load_robot(CASPR_DIR / "Passive_springs_planar")
    np.testing.assert_array_equal(vsd.EA, 13000.0)
    msgs = [str(w.message) for w in rec]
    vsd_msg = next(
        m for m in msgs if "2_DoF_VSD_cables.xml: cable set 'basic': cable_vsd_torsion_spring" in m
    )
    assert "left out" in vsd_msg and "cable 1" in vsd_msg and "cable 4" in vsd_msg
    assert any(
        re.search(
            r"Passive_springs_planar_cables.xml: cable set 'four_springs': passive linear "
            r"springs .*left out.*'spring 1'.*'spring 4'",
            m,
        )
        for m in msgs
    )
    assert planar.m == 4


def test_rotating_pulleys_map_to_the_pulley_model():
    robot = _quiet(load_robot, CASPR_DIR / "CAROCA", cable_set="with_rotating_pulleys")
    np.testing.assert_array_equal(robot.pulley_radii, 0.045)
    np.testing.assert_allclose(robot.pulley_rotations[:, :, 2], np.tile([0.0, 0.0, 1.0], (8, 1)), atol=1e-15)
    np.testing.assert_allclose(robot.frame_anchors[0], [1.659, -2.850, 3.221])
    plain = _quiet(load_robot, CASPR_DIR / "CAROCA", cable_set="original")
    assert not plain.has_pulleys


def test_com_location_is_the_cog_and_joint_attachments_are_not_offset():
    # both files give a non-zero com_location and attachment_reference="joint"
    for name, set_id in (("IPAnema_2", "original"), ("ACROBOT", "original")):
        robot = _quiet(load_robot, CASPR_DIR / name)
        _, _, com, root = _raw_model(CASPR_DIR / name)
        assert np.any(com != 0)
        np.testing.assert_array_equal(robot.platform_cog, com)
        raw = [
            _vec(c.find("attachments/attachment[2]/location").text)
            for c in root.find(f"cable_set[@id='{set_id}']")
        ]
        np.testing.assert_array_equal(robot.platform_anchors, raw)


# ---------------------------------------------------------------------------------------------
# tiny models written in the test
# ---------------------------------------------------------------------------------------------
_BODY = """<?xml version="1.0" encoding="utf-8"?>
<!DOCTYPE bodies_system SYSTEM "../../../templates/bodies.dtd">
<bodies_system><links>{links}</links></bodies_system>"""

_LINK = """<link_rigid num="{num}" name="{name}">
  <joint type="{jtype}" q_initial="{q}" q_min="{q}" q_max="{q}"/>
  <physical><mass>{mass}</mass><com_location>{com}</com_location><end_location>0 0 0</end_location>
    <inertia ref="{ref}"><Ixx>{I[0]}</Ixx><Iyy>{I[1]}</Iyy><Izz>{I[2]}</Izz>
      <Ixy>{I[3]}</Ixy><Ixz>{I[4]}</Ixz><Iyz>{I[5]}</Iyz></inertia></physical>
  <parent><num>{parent}</num><location>0 0 0</location></parent>
</link_rigid>"""

_CABLE = """<cable_ideal name="c{k}" attachment_reference="{ref}">
  <properties><force_min>1</force_min><force_max>100</force_max></properties>
  <attachments>
    <attachment><link>0</link><location>{a}</location></attachment>
    <attachment><link>1</link><location>{b}</location></attachment>
  </attachments></cable_ideal>"""

_CABLES = """<?xml version="1.0" encoding="utf-8"?>
{doctype}
<cables default_cable_set="s"><cable_set id="s">{cables}</cable_set></cables>"""

_CUBE_A = [(0, 0, 2), (2, 0, 2), (2, 2, 2), (0, 2, 2), (0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0)]
_CUBE_B = [(-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1), (-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1)]


def _fmt(v) -> str:
    return " ".join(repr(float(x)) for x in v)


def _write_model(
    tmp_path: Path,
    *,
    jtype: str = "SPATIAL_EULER_XYZ",
    q=(1, 1, 1, 0, 0, 0),
    com=(0.0, 0.0, 0.0),
    ref: str = "com",
    inertia=(1.0, 2.0, 3.0, 0.1, 0.0, 0.0),
    mass: float = 5.0,
    attach_ref: str = "joint",
    anchors=None,
    extra_links: int = 0,
    doctype: str = '<!DOCTYPE cables SYSTEM "../../../templates/cables.dtd">',
) -> Path:
    folder = tmp_path / "Tiny"
    folder.mkdir(exist_ok=True)
    links = [
        _LINK.format(
            num=k + 1,
            name=f"L{k + 1}",
            jtype=jtype,
            q=_fmt(q),
            mass=mass,
            com=_fmt(com),
            ref=ref,
            I=inertia,
            parent=k,
        )
        for k in range(1 + extra_links)
    ]
    (folder / "Tiny_bodies.xml").write_text(_BODY.format(links="\n".join(links)), "utf-8")
    pairs = (
        anchors
        if anchors is not None
        else [(a, 0.1 * np.array(b)) for a, b in zip(_CUBE_A, _CUBE_B, strict=True)]
    )
    cables = [_CABLE.format(k=k + 1, ref=attach_ref, a=_fmt(a), b=_fmt(b)) for k, (a, b) in enumerate(pairs)]
    (folder / "Tiny_cables.xml").write_text(
        _CABLES.format(doctype=doctype, cables="\n".join(cables)), "utf-8"
    )
    return folder


def test_mass_cog_and_inertia_read_back(tmp_path):
    com = np.array([0.1, -0.2, 0.3])
    I_com = np.array([[1.0, 0.1, 0.0], [0.1, 2.0, 0.0], [0.0, 0.0, 3.0]])
    robot = _quiet(load_robot, _write_model(tmp_path, com=com))
    assert robot.platform_mass == 5.0
    np.testing.assert_array_equal(robot.platform_cog, com)
    np.testing.assert_array_equal(robot.platform_inertia, I_com)
    # the same body with the inertia given about the joint: parallel-axis (Steiner) term by hand
    m = 5.0
    x, y, z = com
    steiner = m * np.array(
        [[y * y + z * z, -x * y, -x * z], [-x * y, x * x + z * z, -y * z], [-x * z, -y * z, x * x + y * y]]
    )
    I_joint = I_com + steiner
    entries = (I_joint[0, 0], I_joint[1, 1], I_joint[2, 2], I_joint[0, 1], I_joint[0, 2], I_joint[1, 2])
    robot_j = _quiet(load_robot, _write_model(tmp_path, com=com, ref="joint", inertia=entries))
    np.testing.assert_allclose(robot_j.platform_inertia, I_com, rtol=0, atol=1e-13)


def test_com_referenced_attachments_are_offset_by_the_com(tmp_path):
    com = np.array([0.05, -0.02, 0.1])
    pairs = [(a, 0.1 * np.array(b)) for a, b in zip(_CUBE_A, _CUBE_B, strict=True)]
    by_joint = _quiet(load_robot, _write_model(tmp_path, com=com, attach_ref="joint", anchors=pairs))
    shifted = [(a, b - com) for a, b in pairs]
    by_com = _quiet(load_robot, _write_model(tmp_path, com=com, attach_ref="com", anchors=shifted))
    np.testing.assert_allclose(by_com.platform_anchors, by_joint.platform_anchors, rtol=0, atol=1e-15)
    np.testing.assert_allclose(by_joint.platform_anchors, [b for _, b in pairs])
    same_numbers = _quiet(load_robot, _write_model(tmp_path, com=com, attach_ref="com", anchors=pairs))
    np.testing.assert_allclose(
        same_numbers.platform_anchors - by_joint.platform_anchors, np.tile(com, (8, 1))
    )


def test_multi_link_model_is_a_clear_error(tmp_path):
    folder = _write_model(tmp_path, extra_links=1)
    with pytest.raises(ModelError, match=r"Tiny_bodies.xml: bodies_system/links: .*2 links.*multi-link"):
        _quiet(load_robot, folder)


def test_entity_declaration_is_refused(tmp_path):
    doctype = '<!DOCTYPE cables [<!ENTITY boom "1">]>'
    folder = _write_model(tmp_path, doctype=doctype)
    with pytest.raises(ModelError, match=r"Tiny_cables.xml: refusing .*entity"):
        _quiet(load_robot, folder)
    external = '<!DOCTYPE cables [<!ENTITY ext SYSTEM "file:///etc/passwd">]>'
    with pytest.raises(ModelError, match=r"refusing"):
        _quiet(load_robot, _write_model(tmp_path, doctype=external))


def test_the_dtd_is_never_fetched(tmp_path):
    hits: list[str] = []

    class Handler(BaseHTTPRequestHandler):
        def do_GET(self):
            hits.append(self.path)
            self.send_response(200)
            self.end_headers()
            self.wfile.write(b'<!ENTITY x "y">')

        def log_message(self, *args):
            pass

    server = HTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        url = f"http://127.0.0.1:{server.server_address[1]}/cables.dtd"
        robot = _quiet(load_robot, _write_model(tmp_path, doctype=f'<!DOCTYPE cables SYSTEM "{url}">'))
    finally:
        server.shutdown()
        server.server_close()
    assert robot.m == 8
    assert hits == []


def test_unsupported_joint_and_bad_numbers_name_the_element(tmp_path):
    with pytest.raises(ModelError, match=r"Tiny_bodies.xml: .*joint@type: joint type 'R_X'"):
        _quiet(load_robot, _write_model(tmp_path, jtype="R_X", q=(0.1,)))
    folder = _write_model(tmp_path)
    text = (
        (folder / "Tiny_cables.xml")
        .read_text("utf-8")
        .replace("<location>2.0 0.0 2.0</location>", "<location>2 0</location>", 1)
    )
    (folder / "Tiny_cables.xml").write_text(text, "utf-8")
    with pytest.raises(
        ModelError,
        match=re.escape(
            'cable_set[@id="s"]/cable_ideal[2]/attachments/attachment[1]/location: expected 3 numbers'
        ),
    ):
        _quiet(load_robot, folder)


def test_schema_errors_name_the_xml_element(tmp_path):
    folder = _write_model(tmp_path)
    text = (
        (folder / "Tiny_cables.xml")
        .read_text("utf-8")
        .replace("<force_max>100</force_max>", "<force_max>0.5</force_max>", 1)
    )
    (folder / "Tiny_cables.xml").write_text(text, "utf-8")
    with pytest.raises(
        ModelError,
        match=r"Tiny_cables.xml: .*cable_ideal\[1\]/properties/force_m(in|ax): expected f_min < f_max",
    ):
        _quiet(load_robot, folder)


def test_too_few_cables_names_file_set_and_reason(tmp_path):
    pairs = [(a, 0.1 * np.array(b)) for a, b in zip(_CUBE_A[:5], _CUBE_B[:5], strict=True)]
    with pytest.raises(ModelError, match=r'Tiny_cables.xml: cables/cable_set\[@id="s"\]: .*n = 6.*got 5'):
        _quiet(load_robot, _write_model(tmp_path, anchors=pairs))


# ---------------------------------------------------------------------------------------------
# planes and poses
# ---------------------------------------------------------------------------------------------
_SQUARE = [
    ((-1, 2.0, 0.0), (-0.1, 0.05, 0)),
    ((1, 2.0, 0.0), (0.1, 0.05, 0)),
    ((1, -2, 0), (0.1, -0.05, 0)),
    ((-1, -2, 0), (-0.1, -0.05, 0)),
]


def _in_plane(jtype: str, pairs):
    """The x-y square model written in the CASPR plane of ``jtype``."""
    perm = {
        "PLANAR_XY": (0, 1, 2),
        "PLANAR_YZ": (1, 2, 0),
        "PLANAR_XZ": (0, 2, 1),
        "P_XZ": (0, 2, 1),
        "P_XY": (0, 1, 2),
    }[jtype]
    out = []
    for a, b in pairs:
        a3, b3 = np.zeros(3), np.zeros(3)
        a3[list(perm)] = a
        b3[list(perm)] = b
        out.append((a3, b3))
    return out


@pytest.mark.parametrize("jtype", ["PLANAR_XY", "PLANAR_YZ", "PLANAR_XZ"])
def test_planar_joints_map_onto_the_xy_plane(tmp_path, jtype):
    robot = _quiet(
        load_robot, _write_model(tmp_path, jtype=jtype, q=(0.1, 0.2, 0.3), anchors=_in_plane(jtype, _SQUARE))
    )
    assert robot.motion_pattern == "1R2T"
    M = CASPR_JOINTS[jtype].to_world
    np.testing.assert_allclose(M.T @ M, np.eye(3), atol=1e-15)
    assert np.linalg.det(M) == pytest.approx(1.0)
    np.testing.assert_allclose(robot.gravity, M @ [0, 0, -9.81])
    for q in ([0.1, 0.2, 0.3], [-0.2, 0.1, -1.1]):
        q = np.array(q)
        r, R = _caspr_joint(jtype, q)
        expected = [np.linalg.norm(a - r - R @ b) for a, b in _in_plane(jtype, _SQUARE)]
        pose = caspr_pose_to_pose(robot, q)
        np.testing.assert_allclose(cable_lengths(robot, pose), expected, rtol=1e-13)
        sign = -1.0 if jtype == "PLANAR_XZ" else 1.0
        np.testing.assert_allclose(pose, [q[0], q[1], sign * q[2]], atol=1e-15)
        np.testing.assert_allclose(pose_to_caspr_q(robot, pose), q, atol=1e-14)


def test_gravity_in_the_plane_for_vertical_planes(tmp_path):
    yz = _quiet(
        load_robot,
        _write_model(tmp_path, jtype="PLANAR_YZ", q=(0, 0, 0), anchors=_in_plane("PLANAR_YZ", _SQUARE)),
    )
    np.testing.assert_allclose(yz.gravity, [0.0, -9.81, 0.0])
    xy = _quiet(load_robot, _write_model(tmp_path, jtype="PLANAR_XY", q=(0, 0, 0), anchors=_SQUARE))
    np.testing.assert_allclose(xy.gravity, [0.0, 0.0, -9.81])  # horizontal plane: out of it


def test_point_mass_in_the_xz_plane(tmp_path):
    pairs = [(a, (0, 0, 0)) for a, _ in _SQUARE]
    robot = _quiet(
        load_robot, _write_model(tmp_path, jtype="P_XZ", q=(0.3, -0.4), anchors=_in_plane("P_XZ", pairs))
    )
    assert (robot.motion_pattern, robot.n) == ("2T", 2)
    np.testing.assert_allclose(robot.gravity, [0.0, -9.81, 0.0])
    q = np.array([0.3, -0.4])
    expected = [np.linalg.norm(a - np.array([q[0], 0, q[1]])) for a, _ in _in_plane("P_XZ", pairs)]
    np.testing.assert_allclose(cable_lengths(robot, caspr_pose_to_pose(robot, q)), expected, rtol=1e-13)


def test_out_of_plane_cable_is_refused(tmp_path):
    pairs = _in_plane("PLANAR_XY", _SQUARE)
    pairs[2] = (pairs[2][0] + [0, 0, 0.3], pairs[2][1])
    with pytest.raises(ModelError, match=r"cable_ideal\[3\]: cable 3 .*0.3 m apart across it"):
        _quiet(load_robot, _write_model(tmp_path, jtype="PLANAR_XY", q=(0, 0, 0), anchors=pairs))


def test_motion_pattern_override_is_checked(tmp_path):
    planar = _write_model(tmp_path, jtype="PLANAR_XY", q=(0, 0, 0), anchors=_SQUARE)
    with pytest.raises(ModelError, match=r"moves in a plane: motion_pattern '3R3T' cannot fit"):
        _quiet(load_robot, planar, motion_pattern="3R3T")
    spatial = _write_model(tmp_path)
    as_point = _quiet(load_robot, spatial, motion_pattern="3T")
    assert as_point.motion_pattern == "3T"
    np.testing.assert_allclose(caspr_pose_to_pose(as_point, [1, 1, 1, 0, 0, 0]), [1, 1, 1])
    with pytest.raises(ModelError, match=r"a 1R2T robot moves in one plane"):
        _quiet(load_robot, spatial, motion_pattern="1R2T")


def test_spatial_pose_conversion_goes_through_the_rotation_matrix():
    rng = np.random.default_rng(3)
    q = np.column_stack([rng.uniform(-1, 1, (50, 3)), rng.uniform(-1.4, 1.4, (50, 3))])
    poses = caspr_pose_to_pose("SPATIAL_EULER_XYZ", q)
    assert poses.shape == (50, 6)
    for qi, p in zip(q, poses, strict=True):
        R_caspr = _rx(qi[3]) @ _ry(qi[4]) @ _rz(qi[5])
        R_ours = _rz(p[5]) @ _ry(p[4]) @ _rx(p[3])  # this package: R = Rz(gamma) Ry(beta) Rx(alpha)
        np.testing.assert_allclose(R_ours, R_caspr, atol=1e-14)
        np.testing.assert_array_equal(p[:3], qi[:3])
    assert not np.allclose(poses[:, 3:], q[:, 3:])  # the angles themselves differ
    np.testing.assert_allclose(pose_to_caspr_q("SPATIAL_EULER_XYZ", poses), q, atol=1e-12)
    with pytest.raises(ValueError, match="expected q of shape"):
        caspr_pose_to_pose("SPATIAL_EULER_XYZ", [0, 0, 1])
    with pytest.raises(ValueError, match="not imported from CASPR"):
        caspr_pose_to_pose(load_robot("planar4"), [0, 0, 0])
