"""Hypothesis strategies and invariant checks shared by the fuzz tests.

Budget: every property uses :func:`examples`, which scales a per-property base
count by the active hypothesis profile (``ci``: 100 examples mean the base
count; ``campaign``: ``max_examples / 100`` times more). The profiles are
registered in ``tests/conftest.py``.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Callable
from datetime import timedelta
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from tests.community_data import COMMUNITY, WIREX_DIR

import cablerobot as cr
from cablerobot.errors import CableRobotError, PoseError
from cablerobot.model.schema import robot_to_dict

ROOT = Path(__file__).resolve().parents[2]
WIREX_FILES = sorted((WIREX_DIR).glob("*.wcrfx"))
BUNDLED = ("copacabana", "planar4", "pointmass4")


#: per-example time limit (s) of every fuzz property; exceeding it (twice) fails the property. Generous:
#: a numba compile of a new signature under a loaded machine took 30-50 s in the campaign
HANG_DEADLINE_S = 120.0


def examples(base: int, **kw: Any) -> settings:
    """Settings with ``base`` examples under the ``ci`` profile, scaled under other profiles.

    ``ci`` has ``max_examples = 100``; a profile with ``max_examples = 100 k`` runs
    ``k * base`` examples per property.
    """
    scale = settings.default.max_examples / 100.0
    # hang detector, not a speed test: generous enough for a loaded machine and a first JIT compile
    kw.setdefault("deadline", timedelta(seconds=HANG_DEADLINE_S))
    kw.setdefault("suppress_health_check", [HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                            HealthCheck.filter_too_much, HealthCheck.data_too_large])
    return settings(max_examples=max(1, round(base * scale)), **kw)


@cache
def robot(name: str) -> cr.Robot:
    """Bundled robot, loaded once."""
    return cr.load_robot(name)


@cache
def named_robot(name: str) -> cr.Robot:
    """A bundled robot or ``"wirex:FILE.wcrfx"`` / ``"caspr:MODEL"`` from ``tests/data/community``, loaded
    once (the loaders' notes about missing data silenced)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for prefix in ("wirex", "caspr"):
            if name.startswith(prefix + ":"):
                return cr.load_robot(COMMUNITY / prefix / name[len(prefix) + 1:])
        return cr.load_robot(name)


def inner_poses(r: cr.Robot, k: int, rng: np.random.Generator) -> np.ndarray:
    """``k`` random poses in the inner part of the frame box (a suspended robot: 1-2 m below its anchors),
    small rotations; ``(k, r.pose_size)``."""
    a = r.frame_anchors
    c, span = a.mean(axis=0), np.ptp(a, axis=0)
    lo, hi = c - 0.2 * span, c + 0.2 * span
    if span[2] < 0.5 and r.motion_pattern in ("3R3T", "3T"):  # suspended: all anchors at one height
        lo[2], hi[2] = a[:, 2].max() - 2.0, a[:, 2].max() - 1.0
    if r.pose_size == 3 and r.motion_pattern != "3T":  # planar [x, y, phi]
        pos = rng.uniform(lo[:2], hi[:2], (k, 2))
        return np.column_stack([pos, rng.uniform(-0.1, 0.1, k)])
    pos = rng.uniform(lo, hi, (k, 3))
    if r.pose_size == 3:
        return pos
    return np.column_stack([pos, rng.uniform(-0.05, 0.05, (k, 3))])


@cache
def _base_dict(name: str) -> dict[str, Any]:
    return robot_to_dict(robot(name))


def base_dict(name: str) -> dict[str, Any]:
    """A fresh deep copy of a bundled robot's file description."""
    return copy.deepcopy(_base_dict(name))


# ---------------------------------------------------------------------------------------------
# bad values and structural mutations of a nested dict/list document
# ---------------------------------------------------------------------------------------------

_NUMBERS = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1e30, -1e30, 1e13, 0.0, -0.0, -1.0, 1e-320,
            5e-324, 10**30, 10**400, -(10**400), 0, 1, -1, 2**63]
_OTHERS: list[Any] = [True, False, "1.0", "", "nan", [], {}, [1.0], [[1.0]], {"x": 1.0}, [None], None]


def bad_values(allow_none: bool = True) -> st.SearchStrategy[Any]:
    """Numbers and objects a robot file field should never accept silently."""
    others = [v for v in _OTHERS if allow_none or (v is not None and v != [None])]
    return st.one_of(
        st.sampled_from(_NUMBERS),
        st.sampled_from(others).map(copy.deepcopy),  # fresh objects: later mutations must not leak
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(min_value=-(10**20), max_value=10**20),
        st.text(max_size=8),
        st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=5),
    )


def _paths(doc: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix] if prefix else []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _paths(v, (*prefix, i))
    return out


def _parent(doc: Any, path: tuple) -> Any:
    for k in path[:-1]:
        doc = doc[k]
    return doc


@st.composite
def mutated_document(draw: Callable, doc: dict[str, Any], allow_none: bool = True,
                     max_mutations: int = 4) -> dict[str, Any]:
    """``doc`` (deep-copied) with 1..``max_mutations`` random structural or value mutations."""
    doc = copy.deepcopy(doc)
    for _ in range(draw(st.integers(1, max_mutations))):
        paths = _paths(doc)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = _parent(doc, path)
        key = path[-1]
        op = draw(st.sampled_from(["delete", "replace", "replace", "resize", "duplicate", "unknown",
                                   "scale"]))
        target = parent[key]
        if op == "delete":
            del parent[key]
        elif op == "replace":
            parent[key] = draw(bad_values(allow_none))
        elif op == "resize" and isinstance(target, list):
            if target and draw(st.booleans()):
                target.pop(draw(st.integers(0, len(target) - 1)))
            else:
                target.append(copy.deepcopy(target[0]) if target else 0.0)
        elif op == "duplicate" and isinstance(parent, list):
            parent.append(copy.deepcopy(target))
        elif op == "unknown" and isinstance(target, dict):
            target[draw(st.sampled_from(["extra", "mass ", "Mass", "f_min_"]))] = 1.0
        elif (op == "scale" and isinstance(target, float | int) and not isinstance(target, bool)
              and abs(target) < 1e300):  # int(10**400) * float overflows in the strategy itself
            parent[key] = target * draw(st.sampled_from([-1.0, 0.0, 1e-300, 1e300, 1e12, 1 + 1e-12]))
        else:
            parent[key] = draw(bad_values(allow_none))
    return doc


@st.composite
def mutated_text(draw: Callable, text: str) -> bytes:
    """Byte-level mutations of a file's text: cut, insert, replace, swap lines, invalid UTF-8."""
    data = bytearray(text.encode("utf-8"))
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["truncate", "delete", "insert", "replace", "dupline", "binary"]))
        i = draw(st.integers(0, max(0, len(data) - 1)))
        if op == "truncate":
            del data[i:]
        elif op == "delete":
            del data[i : i + draw(st.integers(1, 40))]
        elif op == "insert":
            data[i:i] = draw(st.sampled_from([b"nan", b"inf", b"1e999", b"-", b"\"", b"<", b"/>", b"]", b"[",
                                              b"{", b"}", b",", b"=", b"\n", b"\x00", b"e", b"0"]))
        elif op == "replace" and data:
            data[i] = draw(st.integers(0, 255))
        elif op == "dupline":
            lines = bytes(data).split(b"\n")
            j = draw(st.integers(0, len(lines) - 1))
            lines.insert(j, lines[j])
            data = bytearray(b"\n".join(lines))
        else:
            data[i:i] = b"\xff\xfe\x80"
    return bytes(data)


def to_toml(doc: dict[str, Any]) -> str | None:
    """TOML text of ``doc`` or None if TOML cannot express it (None values, exotic keys)."""
    try:
        return tomli_w.dumps(doc)
    except (TypeError, ValueError):
        return None


def to_json(doc: dict[str, Any]) -> str:
    """JSON text of ``doc`` (NaN/Infinity written as JSON extensions, which Python reads back)."""
    return json.dumps(doc)


# ---------------------------------------------------------------------------------------------
# WireX XML mutations
# ---------------------------------------------------------------------------------------------

_XML_BAD = ["nan", "NaN", "inf", "-inf", "1e999", "-1e999", "", "abc", "1,5", "0", "-1", "1e308", "0x10",
            "  2.0 ", "1e-320", "1e13"]


@st.composite
def mutated_wirex(draw: Callable, text: str) -> bytes:
    """A real WireX file with 1..4 element/attribute mutations."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(text)
    for _ in range(draw(st.integers(1, 4))):
        elems = list(root.iter())
        el = draw(st.sampled_from(elems))
        op = draw(st.sampled_from(["attr_bad", "attr_bad", "attr_del", "elem_del", "elem_dup", "attr_new",
                                   "winchtype"]))
        if op in ("attr_bad", "attr_del") and el.attrib:
            name = draw(st.sampled_from(sorted(el.attrib)))
            if op == "attr_bad":
                el.set(name, draw(st.one_of(st.sampled_from(_XML_BAD), st.text(max_size=6).filter(
                    lambda s: all(ord(c) >= 32 and c not in "\ud800\udfff" for c in s)))))
            else:
                del el.attrib[name]
        elif op == "elem_del":
            parents = [p for p in root.iter() if len(p)]
            if parents:
                p = draw(st.sampled_from(parents))
                p.remove(draw(st.sampled_from(list(p))))
        elif op == "elem_dup":
            parents = [p for p in root.iter() if len(p)]
            if parents:
                p = draw(st.sampled_from(parents))
                p.append(copy.deepcopy(draw(st.sampled_from(list(p)))))
        elif op == "winchtype":
            chains = list(root.iter("chain"))
            if chains:
                draw(st.sampled_from(chains)).set("winchtype", draw(st.sampled_from(["nope", "", "W", "1"])))
        else:
            el.set(draw(st.sampled_from(["x", "mass", "radius", "f_max", "r_drum", "motionpattern"])),
                   draw(st.sampled_from([*_XML_BAD, "1R2T", "3T", "2R3T"])))
    return ET.tostring(root)


# ---------------------------------------------------------------------------------------------
# poses
# ---------------------------------------------------------------------------------------------

#: rough interior boxes (position) of the bundled robots, used for "valid" poses
INTERIOR = {
    "copacabana": (np.array([-0.4, -0.4, 0.4]), np.array([0.4, 0.4, 1.9]), 0.15),
    "planar4": (np.array([-0.5, -0.5]), np.array([0.5, 0.5]), 0.2),
    "pointmass4": (None, None, 0.0),
}


def _pointmass_box() -> tuple[np.ndarray, np.ndarray]:
    a = robot("pointmass4").frame_anchors
    c, span = a.mean(axis=0), np.ptp(a, axis=0)
    return c - 0.2 * span, c + 0.2 * span


@st.composite
def interior_poses(draw: Callable, name: str) -> np.ndarray:
    """A pose well inside the workspace of a bundled robot (small rotation)."""
    lo, hi, rot = INTERIOR[name]
    if name == "pointmass4":
        lo, hi = _pointmass_box()
    u = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=len(lo), max_size=len(lo))))
    pos = lo + u * (hi - lo)
    r = robot(name)
    n_rot = r.pose_size - len(lo)
    ang = np.array(draw(st.lists(st.floats(-rot, rot), min_size=n_rot, max_size=n_rot)))
    return np.concatenate([pos, ang])


@st.composite
def near_singular_poses(draw: Callable, name: str) -> np.ndarray:
    """Poses with a platform anchor at, or within a tiny distance of, a frame anchor, a pulley's
    swivel axis or a pulley rim, and poses far outside or with huge coordinates."""
    r = robot(name)
    i = draw(st.integers(0, r.m - 1))
    kind = draw(st.sampled_from(["anchor", "axis", "rim", "far", "huge"]))
    eps = draw(st.sampled_from([0.0, 5e-324, 1e-300, 1e-15, 1e-12, 1e-9, 1e-6, 1e-3]))
    direction = np.array(draw(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3)))
    k = r.pose_size
    full = np.zeros(6)
    idx = list(r.pose_indices)
    if r.motion_pattern != "3T":
        rot_idx = [j for j in idx if j >= 3]
        full[rot_idx] = draw(st.lists(st.floats(-0.3, 0.3), min_size=len(rot_idx), max_size=len(rot_idx)))
    R = cr.rotation_matrix(full[3:])
    a, b = r.frame_anchors[i], r.platform_anchors[i]
    rp, RA = r.pulley_radii[i], r.pulley_rotations[i]
    if kind == "anchor":
        p = a + eps * direction
    elif kind == "axis":
        p = a + RA[:, 2] * draw(st.floats(-3.0, 3.0)) + eps * direction
    elif kind == "rim":  # a point on the pulley circle in a random swivel plane
        g = draw(st.floats(-math.pi, math.pi))
        t = draw(st.floats(-math.pi, math.pi))
        local = np.array([math.cos(g) * rp * (1 + math.cos(t)), math.sin(g) * rp * (1 + math.cos(t)),
                          rp * math.sin(t)])
        p = a + RA @ local + eps * direction
    elif kind == "far":
        p = a + direction * draw(st.sampled_from([10.0, 1e3, 1e6]))
    else:
        p = direction * draw(st.sampled_from([1e9, 1e12, 1e13, 1e100, 1e300]))
    full[:3] = p - R @ b
    if r.motion_pattern == "1R2T":
        full[2] = 0.0
    pose = full[idx]
    assert pose.shape == (k,)
    return pose


def any_poses(name: str) -> st.SearchStrategy[np.ndarray]:
    """Interior, near-singular and arbitrary finite poses."""
    k = robot(name).pose_size
    arbitrary = st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=k, max_size=k).map(np.array)
    return st.one_of(interior_poses(name), near_singular_poses(name), arbitrary)


# ---------------------------------------------------------------------------------------------
# invariant checks
# ---------------------------------------------------------------------------------------------


def assert_typed_error(exc: BaseException, *, fragment: str | None = None) -> None:
    """``exc`` is one of the package's errors (or a builtin ValueError) with a one-piece message."""
    assert isinstance(exc, CableRobotError | ValueError), f"untyped error {type(exc).__name__}: {exc}"
    assert not isinstance(exc, RuntimeWarning | FloatingPointError), f"numerical warning escaped: {exc}"
    msg = str(exc)
    assert msg.strip(), f"{type(exc).__name__} without a message"
    if fragment is not None:
        assert fragment in msg, f"{fragment!r} not in message {msg!r}"


def assert_valid_robot(r: cr.Robot) -> None:
    """Every documented model invariant holds for a loaded robot."""
    m = r.m
    assert m >= r.n  # m = n (no redundancy) is a valid robot
    for name in ("frame_anchors", "platform_anchors", "pulley_rotations", "platform_cog", "platform_inertia",
                 "gravity", "pulley_radii", "drum_radii", "gear_ratios", "motor_inertias", "motor_torque_max",
                 "motor_speed_max", "length_offsets", "EA", "damping", "f_min", "f_max"):
        arr = getattr(r, name)
        assert np.all(np.isfinite(arr)), f"{name} not finite: {arr}"
        if name not in ("platform_cog", "platform_inertia", "gravity"):
            assert arr.shape[0] == m, f"{name} has {arr.shape[0]} rows, m = {m}"
    assert r.frame_anchors.shape == (m, 3) and r.platform_anchors.shape == (m, 3)
    assert r.pulley_rotations.shape == (m, 3, 3)
    assert np.isfinite(r.platform_mass) and r.platform_mass > 0
    for name in ("drum_radii", "gear_ratios", "motor_inertias", "motor_torque_max", "motor_speed_max", "EA",
                 "f_max"):
        assert np.all(getattr(r, name) > 0), name
    for name in ("pulley_radii", "damping", "f_min"):
        assert np.all(getattr(r, name) >= 0), name
    assert np.all(r.f_min < r.f_max)
    RtR = np.einsum("mji,mjk->mik", r.pulley_rotations, r.pulley_rotations)
    assert np.allclose(RtR, np.eye(3), atol=1e-5), "pulley rotation not orthonormal"
    assert np.all(np.linalg.det(r.pulley_rotations) > 0)
    J = r.platform_inertia
    assert np.allclose(J, J.T, rtol=1e-9, atol=1e-12 * max(1.0, np.max(np.abs(J))))
    assert np.min(np.linalg.eigvalsh(J)) > 0
    assert len(set(r.cable_names)) == m


# ---------------------------------------------------------------------------------------------
# statics cases and an independent LP reference
# ---------------------------------------------------------------------------------------------

#: boxes well beyond the interior (poses where no distribution exists, near the workspace border)
WIDE = {
    "copacabana": (np.array([-1.6, -1.1, -0.4, -0.6, -0.6, -0.8]), np.array([1.6, 1.1, 2.7, 0.6, 0.6, 0.8])),
    "planar4": (np.array([-0.95, -0.95, -1.0]), np.array([0.95, 0.95, 1.0])),
    "pointmass4": (np.array([-1.0, -0.7, 0.05]), np.array([1.0, 1.4, 2.45])),
}


@st.composite
def wide_poses(draw: Callable, name: str) -> np.ndarray:
    lo, hi = WIDE[name]
    u = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=len(lo), max_size=len(lo))))
    return lo + u * (hi - lo)


@st.composite
def statics_cases(draw: Callable, name: str) -> tuple[np.ndarray, np.ndarray, float, Any, Any]:
    """``(pose, w_c, eta, f_min, f_max)`` with random payloads, disturbance wrenches, eta and limits."""
    r = robot(name)
    pose = draw(st.one_of(interior_poses(name), wide_poses(name), near_singular_poses(name)))
    payload = draw(st.sampled_from([0.0, 0.0, 1.0, 5.0, 50.0]))
    try:
        w = cr.gravity_wrench(r, pose, payload_mass=payload)
    except PoseError:
        w = np.zeros(r.n)
    direction = np.array(draw(st.lists(st.floats(-1.0, 1.0), min_size=r.n, max_size=r.n)))
    w = w + direction * draw(st.sampled_from([0.0, 1e-6, 1.0, 30.0, 300.0, 1e5]))
    eta = draw(st.one_of(st.sampled_from([0.0, 1.0, 0.5]), st.floats(0.0, 1.0)))
    kind = draw(st.sampled_from(["robot", "scalar", "per-cable"]))
    if kind == "robot":
        return pose, w, eta, None, None
    f_min = draw(st.one_of(st.just(0.0), st.floats(0.0, 500.0)))
    width = draw(st.one_of(st.sampled_from([1e-6, 1e-3, 1.0, 1e3]), st.floats(1e-3, 2e3)))
    if kind == "scalar":
        return pose, w, eta, f_min, f_min + width
    lo = np.array(draw(st.lists(st.floats(0.0, 300.0), min_size=r.m, max_size=r.m)))
    hi = lo + np.array(draw(st.lists(st.floats(1e-3, 1e3), min_size=r.m, max_size=r.m)))
    return pose, w, eta, lo, hi


#: condition number of A^T above which the LP is no reference (HiGHS's 1e-7 tolerances times cond)
LP_COND_MAX = 1e6


def minimax_violation(AT: np.ndarray, w: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float | None:
    """LP (HiGHS): min over ``A^T f = w`` of the largest limit violation (negative: the best margin).

    None if ``cond(A^T) > LP_COND_MAX``, HiGHS does not solve it, or its solution does not balance
    ``w`` to 1e-9 relative (an undecided case is skipped, never guessed).
    """
    from scipy.optimize import linprog

    sv = np.linalg.svd(AT, compute_uv=False)
    if not sv[-1] * LP_COND_MAX > sv[0]:
        return None
    n, m = AT.shape
    c = np.zeros(m + 1)
    c[-1] = 1.0
    eye = np.eye(m)
    A_ub = np.block([[-eye, -np.ones((m, 1))], [eye, -np.ones((m, 1))]])
    b_ub = np.concatenate([-lo, hi])
    A_eq = np.hstack([AT, np.zeros((n, 1))])
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=w, bounds=[(None, None)] * (m + 1), method="highs")
    if res.status != 0:
        return None
    # HiGHS meets equalities to ~1e-7 absolute: on an ill-conditioned A^T (rows of size 1e-9 far outside
    # the workspace) that drops constraints, so its answer is only a reference if it balances w_c
    scale = max(1.0, float(np.max(np.abs(res.x[:-1]))), float(np.max(np.abs(w))))
    if np.max(np.abs(AT @ res.x[:-1] - w), initial=0.0) > 1e-9 * scale:
        return None
    return float(res.x[-1])
