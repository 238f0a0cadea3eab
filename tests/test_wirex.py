"""WireX ``.wcrfx`` import: the two real files, defaults and their warning, XML-path errors, safety."""

from __future__ import annotations

import json
import math
import re
import warnings

import numpy as np
import pytest

from cablerobot import ModelError, cable_lengths, load_robot, save_robot, structure_matrix
from cablerobot.model.wirex import box_inertia, robot_from_wirex_bytes


@pytest.fixture(scope="module")
def wirex_dir(shared_dir):
    return shared_dir / "data" / "wirex"


@pytest.fixture(scope="module")
def ipanema_text(wirex_dir) -> str:
    return (wirex_dir / "COPacabana_Handling_WireX.wcrfx").read_text("utf-8")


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


def test_2016_file_reproduces_wirex_reference_values(wirex_dir, shared_dir):
    """The a_ij of <base> are row i, column j: kinematics from the XML match WireX's own numbers."""
    robot = _load_quiet(wirex_dir / "COPacabana_Handling_2016.wcrfx")
    ref = json.loads((shared_dir / "data" / "wirex_reference_copacabana.json").read_text())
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


def test_missing_winch_type_names_the_chain(ipanema_text, tmp_path):
    text = ipanema_text.replace(
        '<chain id="3" winchtype="IPAnema-Winde">', '<chain id="3" winchtype="Other">'
    )
    _expect(
        tmp_path,
        text,
        r"robot/geometry/chain\[3\]@winchtype: names winch type 'Other', which the file "
        r"does not define \(defined: \['IPAnema-Winde'\]\)",
    )


def test_xml_paths_in_schema_errors(ipanema_text, tmp_path):
    # duplicate frame anchor (checked by the shared schema, reported with the XML path)
    dup = ipanema_text.replace(
        'x="0.741559" y="2.575853" z="-0.498823"', 'x="-1.144991" y="2.148683" z="-0.503384"'
    )
    _expect(tmp_path, dup, r"robot/geometry/chain\[6\]/base@x,y,z: duplicate anchor")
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


def test_fewer_chains_than_n_plus_one(ipanema_text, tmp_path):
    start = ipanema_text.index('<chain id="7"')
    end = ipanema_text.index("</geometry>")
    _expect(
        tmp_path,
        ipanema_text[:start] + ipanema_text[end:],
        r"robot/geometry: a 3R3T robot \(n = 6\) needs at least n \+ 1 = 7 cables, got 6",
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
        r"robot@motionpattern: expected one of \['1R2T', '3R3T', '3T'\], got '2R3T'",
    )
    _expect(tmp_path, "<robot/>", r"robot: expected the root element <models>, got <robot>")


@pytest.mark.parametrize(
    "head",
    [
        '<!DOCTYPE models [<!ENTITY big "x">]>',
        '<!ENTITY x SYSTEM "file:///etc/passwd">',
        "<!doctype models>",
    ],
)
def test_doctype_and_entities_are_refused(ipanema_text, tmp_path, head):
    _expect(tmp_path, head + ipanema_text, r"refusing an XML file with a DOCTYPE or ENTITY declaration")


def test_malformed_xml(tmp_path):
    _expect(tmp_path, "<models><robot>", r"not valid XML")


PLANAR = """<models><robot name="p" motionpattern="1R2T"><geometry>
  <chain id="a"><base x="-1" y="1" z="0"/><platform x="-0.1" y="0.1" z="{z}"/></chain>
  <chain id="b"><base x="1" y="1" z="0"/><platform x="0.1" y="0.1" z="0"/></chain>
  <chain id="c"><base x="1" y="-1" z="0"/><platform x="0.1" y="-0.1" z="0"/></chain>
  <chain id="d"><base x="-1" y="-1" z="0"/><platform x="-0.1" y="-0.1" z="0"/></chain>
</geometry><platform mass="2"><centerofgravity x="0.01" y="0" z="0"/></platform></robot></models>"""


def test_planar_wirex_robot(tmp_path):
    with pytest.warns(UserWarning, match="chains without base@radius: no pulley"):
        robot = robot_from_wirex_bytes(PLANAR.format(z=0).encode(), "p.wcrfx")
    assert (robot.m, robot.n, robot.motion_pattern, robot.cable_names) == (4, 3, "1R2T", ("a", "b", "c", "d"))
    assert not robot.has_pulleys
    np.testing.assert_array_equal(robot.platform_cog, [0.01, 0, 0])
    with pytest.raises(
        ModelError,
        match=r"p.wcrfx: robot/geometry/chain\[1\]/platform@z: a planar \(1R2T\) robot "
        r"moves in the x-y plane: expected z = 0, got 0.5",
    ):
        robot_from_wirex_bytes(PLANAR.format(z=0.5).encode(), "p.wcrfx")


def test_box_inertia_floor():
    np.testing.assert_array_equal(box_inertia(2.0, np.zeros((4, 3))), np.eye(3) * 2e-3)
