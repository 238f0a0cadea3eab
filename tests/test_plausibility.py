"""Plausibility warnings at load time: valid but suspect robots (mm for m, kN for N, a 20 t platform).

Each check fires on a made-up robot with exactly that mistake (a copy of a bundled robot, changed in one
field), through the file reader (``robot_from_dict`` warns for every reader), and never on the bundled robots.
"""

from __future__ import annotations

import copy
import warnings

import numpy as np
import pytest
from tests.community_data import COMMUNITY as DATA

from cablerobot import load_robot
from cablerobot.model.plausibility import robot_warnings
from cablerobot.model.schema import robot_from_dict, robot_to_dict


@pytest.fixture(scope="module")
def copa() -> dict:
    return robot_to_dict(load_robot("copacabana"))


def _messages(data: dict, source: str = "made-up.toml") -> list[str]:
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        robot = robot_from_dict(data, source)
    msgs = [str(w.message) for w in rec if issubclass(w.category, UserWarning)]
    assert msgs == robot_warnings(robot)  # the loader warns exactly what the function finds
    assert all("\n" not in m and m.startswith(f"{source}: ") for m in msgs)
    return msgs


@pytest.mark.parametrize("name", ["copacabana", "planar4", "pointmass4"])
def test_bundled_robots_load_without_any_warning(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robot = load_robot(name)
    assert robot_warnings(robot) == []


def test_anchors_in_millimetres(copa):
    d = copy.deepcopy(copa)
    for c in d["cables"]:
        c["frame_anchor"] = [1000.0 * x for x in c["frame_anchor"]]
        c["platform_anchor"] = [1000.0 * x for x in c["platform_anchor"]]
    msgs = _messages(d)
    frame = [m for m in msgs if "cables[*].frame_anchor" in m]
    assert len(frame) == 1 and "outside 1 cm .. 1 km" in frame[0] and "mm instead of m" in frame[0]
    size = float(np.linalg.norm(np.ptp(1000.0 * load_robot("copacabana").frame_anchors, axis=0)))
    assert f"{size:.4g} m" in frame[0]  # the suspect value, independently computed
    assert any("cables[*].platform_anchor" in m for m in msgs)  # the platform is 1 km wide now too


def test_frame_far_from_the_origin(copa):
    d = copy.deepcopy(copa)
    for c in d["cables"]:
        c["frame_anchor"][0] += 5000.0
    msgs = _messages(d)
    assert len(msgs) == 1 and "every cable has a coordinate of" in msgs[0] and "1 km" in msgs[0]


def test_limits_in_kilonewton(copa):
    d = copy.deepcopy(copa)
    for c in d["cables"]:
        c["f_min"], c["f_max"] = c["f_min"] / 1000.0, c["f_max"] / 1000.0
    msgs = _messages(d)
    assert len(msgs) == 1 and msgs[0].startswith("made-up.toml: f_max: the cables together hold at most")
    weight = copa["platform"]["mass"] * 9.81
    assert f"{8 * 0.7:.4g} N" in msgs[0] and f"{weight:.4g} N" in msgs[0] and "kN instead of N" in msgs[0]


def test_limits_over_a_meganewton(copa):
    d = copy.deepcopy(copa)
    d["cables"][4]["f_max"] = 2e6
    msgs = _messages(d)
    assert msgs == ["made-up.toml: f_max: cable 5: 2e+06 N, over 1 MN: a wrong unit or factor (N expected)?"]


def test_twenty_tonne_platform(copa):
    d = copy.deepcopy(copa)
    d["platform"]["mass"] = 2e4
    for c in d["cables"]:  # strong enough cables, so that only the mass is suspect
        c["f_max"] = 1e5
    msgs = _messages(d)
    assert msgs == ["made-up.toml: platform.mass: 2e+04 kg, over 10 t: mass in g instead of kg?"]


@pytest.mark.parametrize(
    ("field", "value", "expect"),
    [
        ("pulley_radius", 35.0, "pulley_radius: every cable: 35 m, more than half the frame size"),
        ("pulley_radius", 0.004, "pulley_radius: every cable: 0.004 m, outside 1 cm .. 1 km"),
        ("drum_radius", 0.0005, "drum_radius: every cable: 0.0005 m, outside 1 cm .. 1 km"),
        ("drum_radius", 5e3, "drum_radius: every cable: 5000 m, outside 1 cm .. 1 km"),
    ],
)
def test_radii(copa, field, value, expect):
    d = copy.deepcopy(copa)
    for c in d["cables"]:
        c[field] = value
    msgs = _messages(d)
    assert len(msgs) == 1 and expect in msgs[0]


def test_one_cable_is_named_one_based(copa):
    d = copy.deepcopy(copa)
    d["cables"][2]["drum_radius"] = 50.0e3  # the third cable, "cable 3"
    assert _messages(d) == [
        "made-up.toml: drum_radius: cable 3: 5e+04 m, outside 1 cm .. 1 km: radius in mm instead of m "
        "(or the diameter)?"
    ]


def test_gravity_in_mm_per_s2():
    d = robot_to_dict(load_robot("planar4"))
    d["gravity"] = [0.0, -9810.0, 0.0]
    msgs = _messages(d)
    assert any(m.startswith("made-up.toml: gravity: |g| = 9810 m/s^2") for m in msgs)


def test_plausible_variations_stay_silent(copa):
    """Near the thresholds but plausible: a 1 cm pulley, a 9 t platform on strong cables, a 900 m frame."""
    d = copy.deepcopy(copa)
    for c in d["cables"]:
        c["pulley_radius"], c["f_max"] = 0.01, 2e5
        c["frame_anchor"] = [150.0 * x for x in c["frame_anchor"]]
    d["platform"]["mass"] = 9e3
    assert _messages(d) == []


def test_planar_pulley_whose_swivel_axis_leaves_the_plane():
    planar = load_robot("planar4")
    # swivel axes along world x (in the plane): silent, with a radius
    in_plane = np.array([[[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]] * planar.m)
    ok = planar.replace(pulley_radii=np.full(planar.m, 0.05), pulley_rotations=in_plane)
    assert robot_warnings(ok) == []
    # identity frames: swivel axis = world z, out of the x-y plane (as in WireX's 2DIPAnema2)
    tilted = ok.replace(pulley_rotations=np.array([np.eye(3)] * planar.m))
    msgs = robot_warnings(tilted)
    assert len(msgs) == 1 and "pulley_rotation" in msgs[0] and "not in the x-y plane" in msgs[0]
    # without pulleys the axis does not matter
    assert robot_warnings(tilted.replace(pulley_radii=np.zeros(planar.m))) == []


def test_a_suspended_robots_box_reaches_below_its_anchors():
    from cablerobot.model.plausibility import frame_box, pose_box, poses_outside_frame_box

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        crane = load_robot(DATA / "caspr" / "NIST_ROBOCRANE")
    lo, hi = frame_box(crane)
    width = float(np.max((hi - lo)[:2]))
    assert hi[2] - lo[2] < 0.25 * width  # every anchor at about one height: suspended
    centre = 0.5 * (lo + hi)
    below = np.array([centre[0], centre[1], lo[2] - 0.5 * width, 0, 0, 0])
    far_below = below - np.array([0, 0, 1.5 * width, 0, 0, 0])
    assert poses_outside_frame_box(crane, [below, far_below]).tolist() == [False, True]
    blo, bhi = pose_box(crane)
    np.testing.assert_allclose([blo[2], bhi[2]], [lo[2] - width, hi[2]])
    # a fully constrained frame keeps its box
    copa_lo, copa_hi = pose_box(load_robot("copacabana"))
    np.testing.assert_array_equal(np.stack([copa_lo, copa_hi]), np.stack(frame_box(load_robot("copacabana"))))


def test_centre_of_gravity_far_off_the_platform(copa):
    copa = copy.deepcopy(copa)
    assert not [m for m in _messages(copa) if "center_of_gravity" in m]
    copa["platform"]["center_of_gravity"] = [0.0, 1.0, 0.2]  # WireX's placeholder on a 0.9 m platform: fine
    assert not [m for m in _messages(copa) if "center_of_gravity" in m]
    copa["platform"]["center_of_gravity"] = [0.0, 3.0, 0.2]  # far beyond the platform
    msgs = [m for m in _messages(copa) if "center_of_gravity" in m]
    assert len(msgs) == 1 and "[0, 3, 0.2] m lies" in msgs[0]


# --------------------------------------------------------------------------- design warnings (model level)


@pytest.mark.parametrize("name", ["copacabana", "planar4", "pointmass4"])
def test_bundled_robots_have_no_design_warning(name):
    from cablerobot.model.plausibility import design_warnings

    assert design_warnings(load_robot(name)) == []


def test_drives_of_different_strength_are_named_each():
    from cablerobot.model.plausibility import design_warnings, drive_force_limits

    robot = load_robot("copacabana")
    tau = robot.motor_torque_max.copy()
    tau[[0, 6]] = [2.0, 4.0]  # cables 1 and 7: 200 N and 400 N with gear 5 on a 5 cm drum
    weak = robot.replace(motor_torque_max=tau)
    reach = drive_force_limits(weak)
    expect = tau[[0, 6]] * robot.gear_ratios[[0, 6]] / robot.drum_radii[[0, 6]]
    np.testing.assert_allclose(reach[[0, 6]], expect)
    (msg,) = design_warnings(weak)
    assert msg.startswith("<bundled copacabana>: motor_torque_max: 2 cables:")
    assert f"cable 1 {reach[0]:.4g} N < 700 N" in msg and f"cable 7 {reach[6]:.4g} N < 700 N" in msg
    # exactly f_max is enough
    exact = robot.replace(motor_torque_max=robot.f_max * robot.drum_radii / robot.gear_ratios)
    assert design_warnings(exact) == []


def test_inertias_no_rigid_body_has():
    from cablerobot.model.plausibility import design_warnings

    robot = load_robot("copacabana")
    (msg,) = design_warnings(robot.replace(platform_inertia=np.diag([0.2, 0.3, 1.0])))
    assert "platform.inertia: principal moments [0.2, 0.3, 1] kg m^2 violate the triangle inequality" in msg
    assert "0.5 < 1 kg m^2" in msg
    (msg,) = design_warnings(robot.replace(platform_inertia=np.diag([1.0, 1.0, -0.5])))
    assert "not symmetric positive definite" in msg and "-0.5" in msg
    skew = np.eye(3)
    skew[0, 1] = 0.3
    (msg,) = design_warnings(robot.replace(platform_inertia=skew))
    assert "not symmetric positive definite (not symmetric)" in msg
    # a thin plate (I1 + I2 = I3 up to rounding) is a rigid body
    assert design_warnings(robot.replace(platform_inertia=np.diag([0.4, 0.6, 1.0005]))) == []


def test_a_planar_platform_checks_izz_only():
    from cablerobot.model.plausibility import design_warnings

    planar = load_robot("planar4")
    r = float(np.max(np.linalg.norm(planar.platform_anchors, axis=1)))
    bound = 1e-3 * planar.platform_mass * r**2
    tiny = np.diag([0.0001, 0.0001, 0.5 * bound])  # Ixx, Iyy do not act in the plane
    (msg,) = design_warnings(planar.replace(platform_inertia=tiny))
    assert "platform.inertia: Izz" in msg and f"{0.5 * bound:.4g} kg m^2" in msg
    assert design_warnings(planar.replace(platform_inertia=np.diag([1e-9, 1e-9, 2 * bound]))) == []
    # a point mass has no inertia to check
    pm = load_robot("pointmass4")
    assert design_warnings(pm.replace(platform_inertia=np.diag([1e-12, 1e-12, 1e-12]))) == []


def test_centre_of_gravity_outside_the_anchors_hull():
    from cablerobot.model.plausibility import cog_hull_distance, design_warnings

    robot = load_robot("copacabana")  # anchors at z = +-0.5 m, platform size 1.18 m: tolerance 0.118 m
    inside = robot.replace(platform_cog=[0.0, 0.0, 0.55])  # just above the top anchors: tolerated
    assert design_warnings(inside) == []
    above = robot.replace(platform_cog=[0.0, 0.0, 0.8])
    d = cog_hull_distance(above)
    assert 0.29 < d < 0.31
    (msg,) = design_warnings(above)
    assert msg.startswith("<bundled copacabana>: platform.center_of_gravity: [0, 0, 0.8] m lies")
    assert "outside the convex hull of the platform anchors" in msg
    # far off: robot_warnings names it, design_warnings does not repeat it
    far = robot.replace(platform_cog=[0.0, 5.0, 0.0])
    assert [m for m in robot_warnings(far) if "center_of_gravity" in m]
    assert design_warnings(far) == []
    # a flat platform: the hull is a polygon; a centre of gravity on it is inside
    flat = robot.platform_anchors.copy()
    flat[:, 2] = 0.0
    assert cog_hull_distance(robot.replace(platform_anchors=flat)) < 1e-9
