"""Robot files (TOML/JSON): exact round trips, bundled robots, one test per validation error."""

from __future__ import annotations

import copy
import json
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cablerobot import ModelError, Robot, bundled_robots, load_robot, save_robot
from cablerobot.model.io import read_robot_file
from cablerobot.model.schema import robot_from_dict, robot_to_dict


@pytest.fixture(scope="module")
def base_dict() -> dict:
    return robot_to_dict(load_robot("copacabana"))


def _write(tmp_path, data: dict, suffix: str):
    import tomli_w

    path = tmp_path / f"robot{suffix}"
    text = tomli_w.dumps(data) if suffix == ".toml" else json.dumps(data)
    path.write_text(text, "utf-8")
    return path


def test_bundled_robots_by_name():
    assert bundled_robots() == ["copacabana", "planar4", "pointmass4"]
    sizes = {
        name: (load_robot(name).m, load_robot(name).n, load_robot(name).motion_pattern)
        for name in bundled_robots()
    }
    assert sizes == {"copacabana": (8, 6, "3R3T"), "planar4": (4, 3, "1R2T"), "pointmass4": (4, 3, "3T")}


def test_bundled_copacabana_matches_shared_data(copacabana, community_dir):
    """Geometry from tests/data/community/copacabana_handling_2016.json, the paper's mass and limits."""
    from cablerobot import rotation_matrix

    src = json.loads((community_dir / "copacabana_handling_2016.json").read_text())
    cables = src["cables"]
    np.testing.assert_array_equal(copacabana.frame_anchors, [c["frame_anchor_m"] for c in cables])
    np.testing.assert_array_equal(copacabana.platform_anchors, [c["platform_anchor_m"] for c in cables])
    np.testing.assert_array_equal(copacabana.pulley_radii, [c["pulley_radius_m"] for c in cables])
    rots = rotation_matrix(np.radians([c["pulley_orientation_deg_abc"] for c in cables]))
    np.testing.assert_allclose(copacabana.pulley_rotations, rots, rtol=0, atol=1e-15)
    assert copacabana.platform_mass == src["paper_platform_mass_kg"]
    assert (copacabana.f_min[0], copacabana.f_max[0]) == tuple(src["paper_force_limits_N"])
    assert copacabana.EA[0] == src["cable_model_stiffness_EA_N_assumed"]


def test_robot_is_immutable(copacabana):
    with pytest.raises(ValueError, match="read-only"):
        copacabana.frame_anchors[0, 0] = 1.0
    with pytest.raises(AttributeError):
        copacabana.platform_mass = 1.0  # type: ignore[misc]
    heavier = copacabana.replace(platform_mass=20.0)
    assert heavier.platform_mass == 20.0 and copacabana.platform_mass == 13.9
    assert heavier != copacabana


@pytest.mark.parametrize("suffix", [".toml", ".json"])
@pytest.mark.parametrize("name", ["copacabana", "planar4", "pointmass4"])
def test_round_trip_bundled(tmp_path, name, suffix):
    robot = load_robot(name)
    path = save_robot(robot, tmp_path / f"{name}{suffix}")
    again = load_robot(path)
    assert again == robot
    assert again.source == str(path)
    assert robot_to_dict(again) == robot_to_dict(robot)


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_round_trip_with_pulleys_all_patterns(tmp_path, pulley_robot, suffix):
    path = save_robot(pulley_robot, tmp_path / f"r{suffix}")
    assert load_robot(path) == pulley_robot


@pytest.mark.filterwarnings("ignore::UserWarning")  # random masses up to 1 t: weight over sum(f_max)
@settings(max_examples=20, deadline=None)
@given(
    anchors=st.lists(st.floats(-5, 5, allow_nan=False), min_size=24, max_size=24),
    ea=st.floats(1.0, 1e9),
    mass=st.floats(1e-3, 1e3),
    suffix=st.sampled_from([".toml", ".json"]),
)
def test_round_trip_is_bit_exact(tmp_path_factory, copacabana, anchors, ea, mass, suffix):
    frame = copacabana.frame_anchors + np.reshape(anchors, (8, 3)) * 1e-3  # arbitrary non-round floats
    robot = copacabana.replace(frame_anchors=frame, EA=np.full(8, ea), platform_mass=mass)
    path = save_robot(robot, tmp_path_factory.mktemp("rt") / f"r{suffix}")
    again = load_robot(path)
    assert again == robot
    np.testing.assert_array_equal(again.frame_anchors, frame)


def test_robot_equality_sees_every_field(copacabana):
    assert copacabana == load_robot("copacabana")
    assert copacabana != copacabana.replace(damping=copacabana.damping * 2)
    assert copacabana != copacabana.replace(motor_resistance=3.0)
    assert copacabana != copacabana.replace(cable_names=tuple("abcdefgh"))


def test_save_refuses_overwrite_and_unknown_suffix(tmp_path, copacabana):
    path = save_robot(copacabana, tmp_path / "c.toml")
    with pytest.raises(FileExistsError, match="overwrite=True"):
        save_robot(copacabana, path)
    save_robot(copacabana, path, overwrite=True)
    with pytest.raises(ValueError, match=r"can write \.toml or \.json"):
        save_robot(copacabana, tmp_path / "c.yaml")


def test_cable_defaults_and_builtin_defaults():
    data = {
        "name": "tiny",
        "motion_pattern": "3T",
        "platform": {"mass": 2.0},
        "cable_defaults": {"f_max": 300.0},
        "cables": [
            {"frame_anchor": [0, 2, 2]},
            {"frame_anchor": [-2, -1, 2]},
            {"frame_anchor": [2, -1, 2]},
            {"frame_anchor": [0, 0, 0], "f_max": 100.0, "name": "floor"},
        ],
    }
    r = robot_from_dict(data, "tiny.toml")
    np.testing.assert_array_equal(r.f_max, [300, 300, 300, 100])
    np.testing.assert_array_equal(r.f_min, 50.0)  # built-in default
    np.testing.assert_array_equal(r.platform_anchors, 0.0)
    assert r.cable_names == ("1", "2", "3", "floor")
    np.testing.assert_array_equal(r.gravity, [0, 0, -9.81])
    assert not r.has_pulleys


def test_pulley_orientation_in_degrees(base_dict):
    from cablerobot import rotation_matrix

    d = copy.deepcopy(base_dict)
    del d["cables"][0]["pulley_rotation"]
    d["cables"][0]["pulley_orientation_deg"] = [90.0, 0.0, -20.0]
    r = robot_from_dict(d)
    np.testing.assert_allclose(r.pulley_rotations[0], rotation_matrix(np.radians([90, 0, -20])), atol=1e-15)


# ---- one test per validation error: message names file, field path and expectation -----------------------


def _expect_error(tmp_path, data, suffix, pattern):
    path = _write(tmp_path, data, suffix)
    with pytest.raises(ModelError, match=re.escape(str(path)) + ": " + pattern):
        load_robot(path)


@pytest.mark.parametrize("suffix", [".toml", ".json"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_number(tmp_path, base_dict, suffix, value):
    d = copy.deepcopy(base_dict)
    d["cables"][3]["frame_anchor"][1] = value
    _expect_error(tmp_path, d, suffix, r"cables\[3\]\.frame_anchor\[1\]: Input should be a finite number")


def test_non_finite_scalar(tmp_path, base_dict):
    d = copy.deepcopy(base_dict)
    d["cables"][2]["f_max"] = math.inf
    _expect_error(tmp_path, d, ".toml", r"cables\[2\]\.f_max: Input should be a finite number")


@pytest.mark.parametrize(
    ("field", "value", "expect"),
    [
        ("frame_anchor", [1.0, 2.0], r"cables\[3\]\.frame_anchor: expected a vector of 3 numbers, got 2"),
        (
            "platform_anchor",
            [1.0, 2.0, 3.0, 4.0],
            r"cables\[3\]\.platform_anchor: expected a vector of 3 numbers, got 4",
        ),
        ("pulley_rotation", [[1.0, 0.0], [0.0, 1.0]], r"cables\[3\]\.pulley_rotation: expected a 3x3 matrix"),
    ],
)
def test_wrong_vector_length(tmp_path, base_dict, field, value, expect):
    d = copy.deepcopy(base_dict)
    d["cables"][3][field] = value
    _expect_error(tmp_path, d, ".toml", expect)


def test_wrong_vector_length_planar(tmp_path):
    d = robot_to_dict(load_robot("planar4"))
    d["cables"][1]["frame_anchor"] = [1.0, 1.0, 0.0]  # planar robots take x-y vectors
    _expect_error(tmp_path, d, ".json", r"cables\[1\]\.frame_anchor: expected a vector of 2 numbers, got 3")


@pytest.mark.parametrize("key", ["frame_anchor", "platform_anchor"])
def test_shared_anchor_is_legal(tmp_path, base_dict, key):
    """Two cables may share a platform point (IPAnema, CableMasterRobot) or a frame point, as in WireX."""
    d = copy.deepcopy(base_dict)
    d["cables"][5][key] = list(d["cables"][2][key])
    robot = read_robot_file(_write(tmp_path, d, ".toml"))
    attr = key + "s"
    np.testing.assert_array_equal(getattr(robot, attr)[5], getattr(robot, attr)[2])
    assert robot.m == 8


def test_duplicate_cable(tmp_path, base_dict):
    d = copy.deepcopy(base_dict)
    for key in ("frame_anchor", "platform_anchor"):
        d["cables"][5][key] = list(d["cables"][2][key])
    _expect_error(
        tmp_path, d, ".toml", r"cables\[5\]\.frame_anchor: duplicate cable: frame anchor .* of cables\[2\]"
    )


def test_duplicate_cable_name(tmp_path, base_dict):
    d = copy.deepcopy(base_dict)
    d["cables"][4]["name"] = "1"
    _expect_error(tmp_path, d, ".toml", r"cables: cable names must be unique, '1' appears twice")


@pytest.mark.parametrize(
    ("robot", "keep", "expect"),
    [
        ("copacabana", 5, r"cables: a 3R3T robot \(n = 6\) needs at least n = 6 cables, got 5"),
        ("planar4", 2, r"cables: a 1R2T robot \(n = 3\) needs at least n = 3 cables, got 2"),
        ("pointmass4", 2, r"cables: a 3T robot \(n = 3\) needs at least n = 3 cables, got 2"),
    ],
)
def test_fewer_than_n_cables(tmp_path, robot, keep, expect):
    d = robot_to_dict(load_robot(robot))
    d["cables"] = d["cables"][:keep]
    _expect_error(tmp_path, d, ".toml", expect)


@pytest.mark.parametrize(("robot", "keep"), [("copacabana", [0, 1, 2, 4, 5, 6]), ("planar4", [0, 1, 2])])
def test_robot_without_redundancy_loads(tmp_path, robot, keep):
    """m = n (suspended 6-cable robots such as FAST or NIST RoboCrane) is a valid robot file."""
    d = robot_to_dict(load_robot(robot))
    d["cables"] = [d["cables"][i] for i in keep]
    r = read_robot_file(_write(tmp_path, d, ".toml"))
    assert (r.m, r.redundancy) == (len(keep), 0)
    np.testing.assert_array_equal(r.frame_anchors, load_robot(robot).frame_anchors[keep])


@pytest.mark.parametrize("pattern", ["1R2T", "2T"])
def test_planar_center_of_gravity_defaults_to_zero(tmp_path, pattern):
    """Regression: a planar file without center_of_gravity was refused ("expected ... 2 numbers, got 3")."""
    d = robot_to_dict(load_robot("planar4"))
    del d["platform"]["center_of_gravity"]
    d["motion_pattern"] = pattern
    if pattern == "2T":  # a point mass in the x-y plane: no platform anchors, no inertia needed
        del d["platform"]["inertia"]
        for c in d["cables"]:
            del c["platform_anchor"]
    r = read_robot_file(_write(tmp_path, d, ".json"))
    assert r.motion_pattern == pattern
    np.testing.assert_array_equal(r.platform_cog, np.zeros(3))
    np.testing.assert_array_equal(r.gravity, [0.0, -9.81, 0.0])
    if pattern == "2T":
        np.testing.assert_array_equal(r.platform_anchors, np.zeros((r.m, 3)))
        assert r.pose_size == 2


@pytest.mark.parametrize(
    ("path", "value", "expect"),
    [
        (
            ("cables", 3, "pulley_radius"),
            -0.01,
            r"cables\[3\]\.pulley_radius: Input should be greater than or equal to 0",
        ),
        (("platform", "mass"), 0.0, r"platform\.mass: Input should be greater than 0"),
        (("platform", "mass"), -13.9, r"platform\.mass: Input should be greater than 0"),
        (("cables", 1, "EA"), 0.0, r"cables\[1\]\.EA: Input should be greater than 0"),
        (("cables", 6, "drum_radius"), -0.05, r"cables\[6\]\.drum_radius: Input should be greater than 0"),
        (("cables", 6, "drum_radius"), 0.0, r"cables\[6\]\.drum_radius: Input should be greater than 0"),
        (("cables", 0, "gear_ratio"), 0.0, r"cables\[0\]\.gear_ratio: Input should be greater than 0"),
    ],
)
def test_non_positive_values(tmp_path, base_dict, path, value, expect):
    d = copy.deepcopy(base_dict)
    target = d
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    _expect_error(tmp_path, d, ".toml", expect)


@pytest.mark.parametrize("f_min", [700.0, 800.0])
def test_f_min_not_below_f_max(tmp_path, base_dict, f_min):
    d = copy.deepcopy(base_dict)
    d["cables"][3]["f_min"] = f_min
    _expect_error(
        tmp_path,
        d,
        ".toml",
        rf"cables\[3\]\.f_min: expected f_min < f_max, got f_min = {f_min:g} N >= "
        r"f_max = 700 N",
    )


@pytest.mark.parametrize(
    "matrix",
    [
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.1, 1.0]],  # not orthogonal
        [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],  # not normal
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]],  # a reflection
    ],
)
def test_non_orthonormal_rotation(tmp_path, base_dict, matrix):
    d = copy.deepcopy(base_dict)
    d["cables"][3]["pulley_rotation"] = matrix
    _expect_error(
        tmp_path, d, ".toml", r"cables\[3\]\.pulley_rotation: expected an orthonormal rotation matrix"
    )


def test_inertia_not_positive_definite(tmp_path, base_dict):
    d = copy.deepcopy(base_dict)
    d["platform"]["inertia"] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]
    _expect_error(
        tmp_path, d, ".toml", r"platform\.inertia: expected a symmetric positive definite 3x3 matrix"
    )


def test_spatial_robot_needs_inertia(tmp_path, base_dict):
    d = copy.deepcopy(base_dict)
    del d["platform"]["inertia"]
    _expect_error(tmp_path, d, ".toml", r"platform\.inertia: field required for a spatial \(3R3T\) robot")


def test_unknown_field_and_bad_pattern(tmp_path, base_dict):
    d = copy.deepcopy(base_dict)
    d["cables"][3]["colour"] = "red"
    _expect_error(tmp_path, d, ".toml", r"cables\[3\]\.colour: Extra inputs are not permitted")
    d = copy.deepcopy(base_dict)
    d["motion_pattern"] = "2R3T"
    _expect_error(tmp_path, d, ".json", r"motion_pattern: Input should be '3R3T', '1R2T', '3T' or '2T'")


def test_malformed_files(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = ", "utf-8")
    with pytest.raises(ModelError, match=re.escape(str(bad)) + ": not valid TOML"):
        load_robot(bad)
    bad = tmp_path / "bad.json"
    bad.write_text("[1, 2]", "utf-8")
    with pytest.raises(ModelError, match=re.escape(str(bad)) + r": \(top level\): expected a table/object"):
        load_robot(bad)
    with pytest.raises(ModelError, match=r"unknown robot file type '\.yaml'"):
        read_robot_file(tmp_path / "robot.yaml")
    with pytest.raises(ModelError, match="cannot read file"):
        load_robot(tmp_path / "missing.toml")
    with pytest.raises(ModelError, match="unknown robot 'copacabanna'"):
        load_robot("copacabanna")


def test_robot_type_is_public():
    assert isinstance(load_robot("planar4"), Robot)
