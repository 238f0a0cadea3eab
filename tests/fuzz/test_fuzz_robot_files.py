"""Fuzzing the robot file readers: TOML, JSON, WireX XML and the file-level entry points.

Property: ``read_robot_file``/``load_robot``/``robot_from_dict`` either return a
robot that satisfies every model invariant (finite arrays, positive radii, f_min
< f_max, orthonormal pulley frames, ...) or raise :class:`ModelError` whose
message names the file. Nothing else escapes (no KeyError, TypeError, overflow
warning, ...).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import cablerobot as cr
from cablerobot.errors import ModelError, PoseError
from cablerobot.model.io import read_robot_file
from cablerobot.model.schema import robot_from_dict

from . import strategies as fz

# expected here, one UserWarning line each: the WireX reader's documented defaults and WireX semantics
# (fallback winch, default pulley radius, inferred motion pattern), and the plausibility warnings of
# robot_from_dict on mutated values (1e13 m anchors, ...)
pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


def _load_or_error(path, source_fragment: str) -> cr.Robot | None:
    try:
        r = read_robot_file(path)
    except ModelError as exc:
        fz.assert_typed_error(exc, fragment=source_fragment)
        return None
    except Exception as exc:  # the property: nothing else escapes
        pytest.fail(f"read_robot_file raised {type(exc).__name__}: {exc}")
    fz.assert_valid_robot(r)
    return r


def _kinematics_finite_or_pose_error(r: cr.Robot) -> None:
    """A loaded robot's kinematics at the frame-anchor centroid: finite, or a PoseError."""
    pose = np.zeros(r.pose_size)
    pose[: min(3, r.pose_size)] = r.frame_anchors.mean(axis=0)[: min(3, r.pose_size)]
    if r.motion_pattern == "1R2T":
        pose[2] = 0.0
    try:
        AT = cr.structure_matrix(r, pose)
        lengths = cr.cable_lengths(r, pose)
    except PoseError as exc:
        fz.assert_typed_error(exc, fragment="cable")
        return
    assert np.all(np.isfinite(AT)) and np.all(np.isfinite(lengths)) and np.all(lengths > 0)


@fz.examples(60)
@given(name=st.sampled_from(fz.BUNDLED), data=st.data())
def test_mutated_dict_gives_robot_or_model_error(name, data):
    doc = data.draw(fz.mutated_document(fz.base_dict(name)))
    try:
        r = robot_from_dict(doc, "fuzz.toml")
    except ModelError as exc:
        fz.assert_typed_error(exc, fragment="fuzz.toml")
        return
    fz.assert_valid_robot(r)
    _kinematics_finite_or_pose_error(r)


@fz.examples(40)
@given(name=st.sampled_from(fz.BUNDLED), data=st.data())
def test_mutated_toml_file(tmp_path, name, data):
    doc = data.draw(fz.mutated_document(fz.base_dict(name), allow_none=False))
    text = fz.to_toml(doc)
    if text is None:  # TOML cannot express the mutation: write the unmutated robot, mutate its text
        text = fz.to_toml(fz.base_dict(name))
    raw = text.encode() if not data.draw(st.booleans()) else data.draw(fz.mutated_text(text))
    path = tmp_path / "robot.toml"
    path.write_bytes(raw)
    r = _load_or_error(path, "robot.toml")
    if r is not None:
        _kinematics_finite_or_pose_error(r)


@fz.examples(40)
@given(name=st.sampled_from(fz.BUNDLED), data=st.data())
def test_mutated_json_file(tmp_path, name, data):
    doc = data.draw(fz.mutated_document(fz.base_dict(name)))
    text = fz.to_json(doc)
    raw = text.encode() if not data.draw(st.booleans()) else data.draw(fz.mutated_text(text))
    path = tmp_path / "robot.json"
    path.write_bytes(raw)
    r = _load_or_error(path, "robot.json")
    if r is not None:
        _kinematics_finite_or_pose_error(r)


@fz.examples(20)
@given(raw=st.one_of(st.binary(max_size=200), st.text(max_size=200).map(str.encode)),
       suffix=st.sampled_from([".toml", ".json", ".wcrfx", ".xml", ".txt", ""]))
def test_random_bytes_any_suffix(tmp_path, raw, suffix):
    path = tmp_path / f"garbage{suffix}"
    path.write_bytes(raw)
    if suffix == ".wcrfx" or suffix == ".xml":
        pytest.importorskip("cablerobot.model.wirex")
    try:
        r = cr.load_robot(path)
    except ModelError as exc:
        fz.assert_typed_error(exc, fragment="garbage")
        return
    except Exception as exc:
        pytest.fail(f"load_robot raised {type(exc).__name__}: {exc}")
    fz.assert_valid_robot(r)


@fz.examples(60)
@given(data=st.data())
def test_mutated_wirex_file(tmp_path, data):
    pytest.importorskip("cablerobot.model.wirex")
    src = data.draw(st.sampled_from(fz.WIREX_FILES))
    text = src.read_text("utf-8")
    if data.draw(st.integers(0, 3)) == 0:
        raw = data.draw(fz.mutated_text(text))
    else:
        raw = data.draw(fz.mutated_wirex(text))
    path = tmp_path / "robot.wcrfx"
    path.write_bytes(raw)
    r = _load_or_error(path, "robot.wcrfx")
    if r is not None:
        _kinematics_finite_or_pose_error(r)


def test_unmutated_sources_load():
    """The fuzzers start from valid documents (otherwise they would fuzz nothing)."""
    for name in fz.BUNDLED:
        fz.assert_valid_robot(robot_from_dict(fz.base_dict(name), "x"))
    if fz.WIREX_FILES:
        wirex = pytest.importorskip("cablerobot.model.wirex")
        for p in fz.WIREX_FILES:
            fz.assert_valid_robot(wirex.robot_from_wirex_bytes(p.read_bytes(), str(p)))
