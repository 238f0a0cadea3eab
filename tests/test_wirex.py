"""WireX ``.wcrfx`` import: the two real files, defaults and their warning, XML-path errors, safety."""

from __future__ import annotations

import copy
import json
import math
import re
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from tests.community_data import WIREX_DIR

from cablerobot import ModelError, cable_lengths, load_robot, save_robot, structure_matrix
from cablerobot.model.schema import BUILTIN_DEFAULTS
from cablerobot.model.wirex import WIREX_PULLEY_RADIUS, box_inertia, robot_from_wirex_bytes


@pytest.fixture(scope="module")
def wirex_dir():
    return WIREX_DIR


@pytest.fixture(scope="module")
def ipanema_text(wirex_dir) -> str:
    return (wirex_dir / "COPacabana_Handling_WireX.wcrfx").read_text("utf-8")


pytestmark = pytest.mark.filterwarnings("ignore:.*WireX file lacks data:UserWarning")


def _load_quiet(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return load_robot(path)


def _write(tmp_path, text: str, name: str = "robot.wcrfx"):
    path = tmp_path / name
    path.write_text(text, "utf-8")
    return path


def _expect(tmp_path, text, pattern):
    path = _write(tmp_path, text)
    with pytest.raises(ModelError, match=re.escape(str(path)) + ": " + pattern):
        _load_quiet(path)


def test_2016_file_holds_the_bundled_copacabana_geometry(wirex_dir, copacabana):
    path = wirex_dir / "COPacabana_Handling_2016.wcrfx"
    with pytest.warns(UserWarning, match=r"no <winch> or <cable> types.*inertiatensor missing: box inertia"):
        robot = load_robot(path)
    assert (robot.m, robot.n, robot.motion_pattern) == (8, 6, "3R3T")
    assert robot.name == "COPacabana_Handling_ISW"
    assert robot.cable_names == tuple(str(i) for i in range(1, 9))
    np.testing.assert_allclose(robot.frame_anchors, copacabana.frame_anchors, rtol=0, atol=1e-12)
    np.testing.assert_allclose(robot.platform_anchors, copacabana.platform_anchors, rtol=0, atol=1e-12)
    np.testing.assert_allclose(robot.pulley_rotations, copacabana.pulley_rotations, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(robot.pulley_radii, copacabana.pulley_radii)
    assert robot.platform_mass == 13.9
    # the file has no winch or cable data: the documented defaults, which are the copacabana assumptions
    for name in ("EA", "f_min", "f_max", "drum_radii", "gear_ratios", "motor_inertias", "damping"):
        np.testing.assert_array_equal(getattr(robot, name), getattr(copacabana, name), err_msg=name)
    np.testing.assert_array_equal(robot.platform_inertia, box_inertia(13.9, robot.platform_anchors))


def test_2016_file_reproduces_wirex_reference_values(wirex_dir, community_dir):
    """The a_ij of <base> are row i, column j: kinematics from the XML match WireX's own numbers."""
    robot = _load_quiet(wirex_dir / "COPacabana_Handling_2016.wcrfx")
    ref = json.loads((community_dir / "wirex_reference_copacabana.json").read_text())
    for case in ref["poses"]:
        pose = np.r_[case["pose_xyz_m"], np.radians(case["pose_abc_deg"])]
        np.testing.assert_allclose(cable_lengths(robot, pose), case["cable_lengths_pulley_m"], atol=1e-9)
        np.testing.assert_allclose(
            structure_matrix(robot, pose), case["structure_matrix_pulley_AT"], atol=1e-9
        )


def test_wirex_file_with_winch_and_cable_types(wirex_dir):
    path = wirex_dir / "COPacabana_Handling_WireX.wcrfx"
    with pytest.warns(UserWarning, match=r"inertiatensor@Iyy,Izz missing: box inertia") as rec:
        robot = load_robot(path)
    assert "no <winch>" not in str(rec[0].message)
    assert (robot.m, robot.n, robot.name) == (8, 6, "IPAnema")
    np.testing.assert_array_equal(robot.frame_anchors[0], [-1.4285, 1.906781, 2.867111])
    np.testing.assert_array_equal(robot.platform_anchors[7], [-0.228031, -0.17921, 0.499766])
    np.testing.assert_array_equal(robot.pulley_rotations, np.broadcast_to(np.eye(3), (8, 3, 3)))
    np.testing.assert_array_equal(robot.pulley_radii, 0.1)
    np.testing.assert_allclose(robot.EA, 110e9 * math.pi * 0.006**2, rtol=1e-15)  # elasticity * pi r^2
    np.testing.assert_array_equal(robot.f_max, 720.0)
    np.testing.assert_array_equal(robot.drum_radii, 0.1)
    np.testing.assert_array_equal(robot.gear_ratios, 3.0)
    np.testing.assert_array_equal(robot.motor_inertias, 0.001527)
    assert robot.platform_mass == 25.0
    np.testing.assert_array_equal(robot.platform_cog, [0.0, 1.0, 0.2])
    box = box_inertia(25.0, robot.platform_anchors)
    np.testing.assert_array_equal(robot.platform_inertia, np.diag([14.0, box[1, 1], box[2, 2]]))


def test_wirex_robot_round_trips_through_toml(wirex_dir, tmp_path):
    robot = _load_quiet(wirex_dir / "COPacabana_Handling_WireX.wcrfx")
    assert load_robot(save_robot(robot, tmp_path / "ipanema.toml")) == robot


def test_inertia_entries_and_off_diagonals(ipanema_text, tmp_path):
    text = ipanema_text.replace(
        '<inertiatensor Ixx="14" />', '<inertiatensor Ixx="14" Iyy="12" Izz="3" Ixy="0.5" Iyz="-0.25" />'
    )
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        robot = load_robot(_write(tmp_path, text))
    assert rec and all("inertiatensor" not in str(w.message) for w in rec)  # complete: missing Ixz is 0
    np.testing.assert_array_equal(robot.platform_inertia, [[14, 0.5, 0], [0.5, 12, -0.25], [0, -0.25, 3]])


_SECOND_WINCH = """    <winch name="Small">
        <cable f_max="300" /><motor inertia="0.0002" gear_ratio="7" /><drum r_drum="0.03" />
    </winch>
</models>"""


def test_undefined_winch_type_falls_back_to_the_first_winch(ipanema_text, tmp_path):
    """WireX's reader never reads winchtype; its winch data is the file's first <winch> (loadXML(root, 1))."""
    text = ipanema_text.replace("</models>", _SECOND_WINCH)
    text = text.replace('<chain id="3" winchtype="IPAnema-Winde">', '<chain id="3" winchtype="Other">')
    text = text.replace('<chain id="5" winchtype="IPAnema-Winde">', '<chain id="5" winchtype="Small">')
    path = _write(tmp_path, text)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        robot = load_robot(path)
    msgs = [str(w.message) for w in rec]
    fallback = [m for m in msgs if "winchtype" in m]
    assert fallback == [
        f"{path}: robot/geometry/chain[3]@winchtype = 'Other', a winch type the file does not define: the "
        "file's first <winch> 'IPAnema-Winde' used, as WireX does (its reader ignores winchtype)"
    ]
    # chain 3 gets the first winch's values, chain 5 the winch it names
    first, small = (720.0, 0.1, 3.0, 0.001527), (300.0, 0.03, 7.0, 0.0002)
    for i, (f_max, r_drum, gear, inertia) in enumerate([first] * 4 + [small] + [first] * 3):
        got = (robot.f_max[i], robot.drum_radii[i], robot.gear_ratios[i], robot.motor_inertias[i])
        assert got == (f_max, r_drum, gear, inertia), robot.cable_label(i)


def test_ipanema2_winch_fallback_values(wirex_dir):
    """IPAnema2 names 'IPAnema-Winde' but defines only 'defaultWinch' (f_max = 0: WireX's placeholder)."""
    path = wirex_dir / "IPAnema2.wcrfx"
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        robot = load_robot(path)
    msgs = [str(w.message) for w in rec]
    assert any("chain[1..8]@winchtype = 'IPAnema-Winde'" in m and "'defaultWinch' used" in m for m in msgs)
    assert any('winch[@name="defaultWinch"]/cable@f_max = 0' in m and "f_max = 700 N used" in m for m in msgs)
    assert all(m.startswith(f"{path}: ") and "\n" not in m for m in msgs)
    np.testing.assert_array_equal(robot.drum_radii, 0.05)  # defaultWinch's r_drum
    np.testing.assert_array_equal(robot.f_max, BUILTIN_DEFAULTS["f_max"])
    # <motor ratio="1"> is not WireX's gear_ratio attribute: the default
    np.testing.assert_array_equal(robot.gear_ratios, BUILTIN_DEFAULTS["gear_ratio"])
    np.testing.assert_array_equal(robot.pulley_radii, 0.25)


def test_xml_paths_in_schema_errors(ipanema_text, tmp_path):
    # a duplicate cable (both anchors; checked by the shared schema, reported with the XML path)
    root = ET.fromstring(ipanema_text)
    chains = root.findall("robot/geometry/chain")
    chains[5].remove(chains[5].find("base"))
    chains[5].remove(chains[5].find("platform"))
    for tag in ("base", "platform"):
        chains[5].append(copy.deepcopy(chains[1].find(tag)))
    _expect(tmp_path, ET.tostring(root).decode(), r"robot/geometry/chain\[6\]/base@x,y,z: duplicate cable")
    _expect(
        tmp_path,
        ipanema_text.replace('mass="25.000000"', 'mass="0"'),
        r"robot/platform@mass: Input should be "
        "greater than 0",
    )
    _expect(
        tmp_path,
        ipanema_text.replace('elasticity="110000000000.000000"', 'elasticity="0"'),
        r"cable\[1\]@elasticity,radius \(EA = elasticity \* pi \* radius\^2\): "
        "Input should be greater than 0",
    )
    _expect(
        tmp_path,
        ipanema_text.replace('r_drum="0.100000"', 'r_drum="-0.1"'),
        r'winch\[@name="IPAnema-Winde"\]/drum@r_drum: Input should be greater than 0',
    )
    _expect(
        tmp_path,
        ipanema_text.replace('f_max="720.000000"', 'f_max="20"'),
        r'winch\[@name="IPAnema-Winde"\]/cable@f_max: expected f_min < f_max',
    )
    radius = ipanema_text.replace('z="2.678472" a11="1.000000"', 'z="2.678472" a11="1.000000"', 1)
    radius = radius.replace('radius="0.100000"', 'radius="-0.1"', 2)
    _expect(
        tmp_path, radius, r"robot/geometry/chain\[1\]/base@radius: Input should be greater than or equal to 0"
    )
    rot = ipanema_text.replace(
        '<base x="1.334217" y="-1.778340" z="2.645858" a11="1.000000"',
        '<base x="1.334217" y="-1.778340" z="2.645858" a11="1.100000"',
    )
    _expect(
        tmp_path, rot, r"robot/geometry/chain\[3\]/base@a11..a33: expected an orthonormal rotation matrix"
    )
    nan = ipanema_text.replace('x="1.334217"', 'x="nan"')
    _expect(tmp_path, nan, r"robot/geometry/chain\[3\]/base@x: expected a finite number")
    word = ipanema_text.replace('y="-1.778340"', 'y="one"')
    _expect(tmp_path, word, r"robot/geometry/chain\[3\]/base@y: expected a number, got 'one'")


def test_six_chains_load_without_redundancy(ipanema_text, tmp_path):
    start = ipanema_text.index('<chain id="7"')
    end = ipanema_text.index("</geometry>")
    robot = _load_quiet(_write(tmp_path, ipanema_text[:start] + ipanema_text[end:]))
    assert (robot.m, robot.n, robot.redundancy) == (6, 6, 0)


def test_fewer_chains_than_n_and_no_other_pattern_fits(ipanema_text, tmp_path):
    start = ipanema_text.index('<chain id="6"')
    end = ipanema_text.index("</geometry>")
    _expect(
        tmp_path,
        ipanema_text[:start] + ipanema_text[end:],
        r"robot@motionpattern: motion pattern '3R3T' needs at least n = 6 cables, the file has 5, and the "
        r"geometry fits no other motion pattern; pass motion_pattern= \(CLI: --motion-pattern\)",
    )


def test_missing_elements_and_attributes(ipanema_text, tmp_path):
    _expect(
        tmp_path, ipanema_text.replace(' mass="25.000000"', ""), r"robot/platform@mass: attribute required"
    )
    no_base = re.sub(r'<base x="1.097413"[^>]*/>', "", ipanema_text)
    _expect(tmp_path, no_base, r"robot/geometry/chain\[2\]/base: element required")
    partial = ipanema_text.replace('a33="1.000000" radius="0.100000" />', 'radius="0.100000" />', 1)
    _expect(tmp_path, partial, r"robot/geometry/chain\[1\]/base@a33: attribute required")
    _expect(
        tmp_path,
        ipanema_text.replace('motionpattern="3R3T"', 'motionpattern="2R3T"'),
        r"robot@motionpattern: WireX motion pattern '2R3T' is not supported by cablerobot .*"
        r"pass motion_pattern= \(CLI: --motion-pattern\)",
    )
    _expect(tmp_path, "<robot/>", r"robot: expected the root element <models>, got <robot>")


@pytest.mark.parametrize(
    "head",
    [
        '<!DOCTYPE models [<!ENTITY big "x">]>',
        '<!DOCTYPE models [<!ENTITY x SYSTEM "file:///etc/passwd">]>',
        '<!DOCTYPE models SYSTEM "models.dtd" [<!ENTITY big "x">]>',
    ],
)
def test_entity_declarations_are_refused(ipanema_text, tmp_path, head):
    _expect(tmp_path, head + ipanema_text, r"refusing an XML file with an entity declaration or external")


@pytest.mark.parametrize(
    "head", ['<!DOCTYPE models SYSTEM "http://example.invalid/models.dtd">', "<!DOCTYPE models>"]
)
def test_doctype_naming_an_external_dtd_is_accepted(ipanema_text, tmp_path, head):
    """Like CASPR's files: the DTD is named, never fetched; the robot is the same as without it."""
    robot = _load_quiet(_write(tmp_path, head + ipanema_text))
    assert robot == _load_quiet(_write(tmp_path, ipanema_text, "plain.wcrfx"))


def test_malformed_xml(tmp_path):
    _expect(tmp_path, "<models><robot>", r"not valid XML")


PLANAR = """<models><robot name="p" motionpattern="1R2T"><geometry>
  <chain id="a"><base x="-1" y="1" z="0"/><platform x="-0.1" y="0.1" z="{z}"/></chain>
  <chain id="b"><base x="1" y="1" z="0"/><platform x="0.1" y="0.1" z="0"/></chain>
  <chain id="c"><base x="1" y="-1" z="0"/><platform x="0.1" y="-0.1" z="0"/></chain>
  <chain id="d"><base x="-1" y="-1" z="0"/><platform x="-0.1" y="-0.1" z="0"/></chain>
</geometry><platform mass="2"><centerofgravity x="0.01" y="0" z="0"/></platform></robot></models>"""


def test_planar_wirex_robot(tmp_path):
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        robot = robot_from_wirex_bytes(PLANAR.format(z=0).encode(), "p.wcrfx")
    msgs = " | ".join(str(w.message) for w in rec)
    assert ("p.wcrfx: robot/geometry/chain[1..4]/base@radius missing: WireX's default pulley radius 0.1 m "
            "used") in msgs
    # WireX's default radius with the file's identity pulley frames wraps the cable out of the plane: named
    assert "swivel axis (its z axis) is not in the x-y plane" in msgs
    assert (robot.m, robot.n, robot.motion_pattern, robot.cable_names) == (4, 3, "1R2T", ("a", "b", "c", "d"))
    np.testing.assert_array_equal(robot.pulley_radii, WIREX_PULLEY_RADIUS)
    np.testing.assert_array_equal(robot.platform_cog, [0.01, 0, 0])
    with pytest.raises(
        ModelError,
        match=r"p.wcrfx: robot/geometry/chain\[2\]/platform@z: a planar \(1R2T\) robot "
        r"moves in the x-y plane: expected z = 0.5 as in chain\[1\], got 0",
    ):
        robot_from_wirex_bytes(PLANAR.format(z=0.5).encode(), "p.wcrfx")


def test_missing_pulley_radius_is_wireX_default(ipanema_text, tmp_path):
    """WireX (CRobotData::getXmlNode) assumes 0.1 m when <base> has no radius; the importer did 0."""
    text = ipanema_text.replace(' radius="0.100000"', ' radius="0.05"').replace(' radius="0.05"', "", 2)
    path = _write(tmp_path, text)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        robot = load_robot(path)
    msgs = [str(w.message) for w in rec if "base@radius" in str(w.message)]
    assert msgs == [f"{path}: robot/geometry/chain[1,2]/base@radius missing: WireX's default pulley radius "
                    "0.1 m used"]
    np.testing.assert_array_equal(robot.pulley_radii, [0.1, 0.1] + [0.05] * 6)


@pytest.fixture(scope="module")
def planar_file(wirex_dir):
    return wirex_dir / "2DIPAnema2.wcrfx"


def test_2dipanema2_is_read_as_planar(planar_file):
    """4 cables labelled 3R3T, every anchor in z = 0: read as 1R2T, one warning naming the override."""
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        robot = load_robot(planar_file)
    msgs = [str(w.message) for w in rec if "motionpattern" in str(w.message)]
    assert msgs == [
        f"{planar_file}: robot@motionpattern = '3R3T' needs at least n = 6 cables, the file has 4; "
        "every anchor lies in the plane z = 0: read as '1R2T' (pose [x, y, phi]); override with "
        "motion_pattern= / --motion-pattern"
    ]
    assert (robot.motion_pattern, robot.m, robot.n, robot.redundancy) == ("1R2T", 4, 3, 1)
    root = ET.parse(planar_file).getroot()
    xy = [[float(c.find(t).get(k)) for k in "xy"] for c in root.iter("chain") for t in ("base",)]
    np.testing.assert_array_equal(robot.frame_anchors, np.c_[xy, np.zeros(4)])
    np.testing.assert_array_equal(robot.platform_cog, [0.0, 1.0, 0.0])  # the file's z = 0.2 dropped, warned
    assert any("centerofgravity@z = 0.2 dropped" in str(w.message) for w in rec)
    # the planar kinematics work: lengths at the frame centre are the in-plane distances (+ pulley wrap)
    pose = np.r_[robot.frame_anchors[:, :2].mean(axis=0), 0.0]
    assert np.all(np.isfinite(cable_lengths(robot, pose)))
    assert structure_matrix(robot, pose).shape == (3, 4)


def test_motion_pattern_override_wins(planar_file):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        robot = load_robot(planar_file, motion_pattern="3T")
    assert (robot.motion_pattern, robot.n) == ("3T", 3)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        load_robot(planar_file, motion_pattern="1R2T")
    assert not any("motionpattern" in str(w.message) for w in rec)  # asked for: no inference, no warning
    with pytest.raises(ModelError, match=r"a 3R3T robot \(n = 6\) needs at least n = 6 cables, got 4"):
        _load_quiet_pattern(planar_file, "3R3T")
    with pytest.raises(ModelError, match=r"motion_pattern \(override\): expected one of"):
        _load_quiet_pattern(planar_file, "6R")


def _load_quiet_pattern(path, pattern):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return load_robot(path, motion_pattern=pattern)


POINT = """<models><robot name="pm" motionpattern="3R3T"><geometry>
  <chain id="1"><base x="0" y="2" z="{z}" radius="0"/><platform x="0" y="0" z="0"/></chain>
  <chain id="2"><base x="-2" y="-1" z="2" radius="0"/><platform x="0" y="0" z="0"/></chain>
  <chain id="3"><base x="2" y="-1" z="2" radius="0"/><platform x="0" y="0" z="0"/></chain>
  <chain id="4"><base x="0" y="0" z="-1" radius="0"/><platform x="0" y="0" z="0"/></chain>
</geometry><platform mass="1.5"/></robot></models>"""


def test_point_mass_geometry_is_read_as_3t():
    with pytest.warns(UserWarning, match=r"robot@motionpattern = '3R3T' needs at least n = 6 cables, the "
                      r"file has 4; every platform anchor is the same point: read as '3T'"):
        robot = robot_from_wirex_bytes(POINT.format(z=2).encode(), "pm.wcrfx")
    assert (robot.motion_pattern, robot.m, robot.redundancy) == ("3T", 4, 1)


def test_planar_point_mass_is_read_as_2t():
    text = """<models><robot name="pm2"><geometry>
      <chain id="1"><base x="0" y="2" z="0" radius="0"/><platform x="0" y="0" z="0"/></chain>
      <chain id="2"><base x="-2" y="-1" z="0" radius="0"/><platform x="0" y="0" z="0"/></chain>
      <chain id="3"><base x="2" y="-1" z="0" radius="0"/><platform x="0" y="0" z="0"/></chain>
    </geometry><platform mass="1.5"/></robot></models>"""
    with pytest.warns(UserWarning, match=r"read as '2T' \(pose \[x, y\]\)"):
        robot = robot_from_wirex_bytes(text.encode(), "pm.wcrfx")
    assert (robot.motion_pattern, robot.m, robot.n) == ("2T", 3, 2)
    np.testing.assert_array_equal(robot.platform_anchors, np.zeros((3, 3)))


CRANE = """<models><robot name="crane" motionpattern="3R3T"><geometry>
  <chain id="1"><base x="-2" y="-2" z="3" radius="0"/><platform x="0" y="0" z="0"/></chain>
  <chain id="2"><base x="2" y="-2" z="3" radius="0"/><platform x="0" y="0" z="0"/></chain>
  <chain id="3"><base x="2" y="2" z="3" radius="0"/><platform x="{x}" y="0" z="0"/></chain>
  <chain id="4"><base x="-2" y="2" z="3" radius="0"/><platform x="0" y="0" z="0"/></chain>
</geometry><platform mass="1.5"/></robot></models>"""


def test_frame_anchors_above_a_flat_platform_are_not_planar():
    """Frame anchors all at z = 3, platform anchors all at z = 0: the cables leave every plane z = const.

    Such a robot was read as planar ('2T' / '1R2T') with the 3 m height dropped (silently wrong lengths).
    """
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        robot = robot_from_wirex_bytes(CRANE.format(x=0).encode(), "crane.wcrfx")
    assert (robot.motion_pattern, robot.n) == ("3T", 3)
    assert any("read as '3T'" in str(w.message) for w in rec)
    np.testing.assert_allclose(cable_lengths(robot, [0.0, 0.0, 0.0]), np.sqrt(4 + 4 + 9))
    with pytest.raises(ModelError, match=r"crane.wcrfx: robot@motionpattern: .* fits no other motion"):
        robot_from_wirex_bytes(CRANE.format(x=0.1).encode(), "crane.wcrfx")
    with pytest.raises(
        ModelError,
        match=r"crane.wcrfx: robot/geometry/chain\[1\]/platform@z: a planar \(1R2T\) robot's cables lie in "
        r"its x-y plane, but the frame anchors lie in z = 3 and the platform anchors in z = 0",
    ):
        robot_from_wirex_bytes(CRANE.format(x=0.1).encode(), "crane.wcrfx", motion_pattern="1R2T")


def test_shared_platform_points_are_legal(wirex_dir):
    """IPAnema: cables 1 and 5 (2 and 6, ...) end in one platform point, as WireX allows."""
    robot = _load_quiet(wirex_dir / "IPAnema.wcrfx")
    np.testing.assert_array_equal(robot.platform_anchors[:4], robot.platform_anchors[4:])
    assert robot.m == 8 and not np.array_equal(robot.frame_anchors[:4], robot.frame_anchors[4:])


WIREX_FILES = sorted(WIREX_DIR.glob("*.wcrfx"))


@pytest.mark.parametrize("path", WIREX_FILES, ids=[p.stem for p in WIREX_FILES])
def test_every_wirex_file_loads(path):
    """Plain load_robot(path), no override; every warning is one line naming the file."""
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        robot = load_robot(path)
    assert robot.m >= robot.n
    assert all(issubclass(w.category, UserWarning) for w in rec)
    for w in rec:
        msg = str(w.message)
        assert msg.startswith(f"{path}: ") and "\n" not in msg, msg
    pose = np.zeros(robot.pose_size)
    k = min(3, robot.pose_size)
    pose[:k] = robot.frame_anchors.mean(axis=0)[:k]
    if robot.motion_pattern == "1R2T":
        pose[2] = 0.0
    assert np.all(np.isfinite(structure_matrix(robot, pose)))


def test_box_inertia_floor():
    np.testing.assert_array_equal(box_inertia(2.0, np.zeros((4, 3))), np.eye(3) * 2e-3)


def test_a_file_without_a_robot_name_is_named_after_the_file(tmp_path):
    corners = [(0, 2, 2), (-2, -1, 2), (2, -1, 2), (0, 0, 0)]
    chains = "".join(f'<chain id="{k}"><base x="{x}" y="{y}" z="{z}" radius="0"/>'
                     '<platform x="0" y="0" z="0"/></chain>' for k, (x, y, z) in enumerate(corners, start=1))
    xml = f'<models><robot name=" " motionpattern="3T"><geometry>{chains}</geometry>' \
          '<platform mass="1.5"/></robot></models>'
    path = tmp_path / "my_lab_robot.wcrfx"
    path.write_text(xml)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        assert load_robot(path).name == "my_lab_robot"


def test_wirex_placeholder_centre_of_gravity_is_named(wirex_dir):
    path = wirex_dir / "CoGiRo.wcrfx"
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        robot = load_robot(path)
    msgs = [str(w.message) for w in rec if "centerofgravity" in str(w.message)]
    assert len(msgs) == 1 and "(0, 1, 0.2) used as given" in msgs[0]
    np.testing.assert_array_equal(robot.platform_cog, [0.0, 1.0, 0.2])  # used as WireX uses it
