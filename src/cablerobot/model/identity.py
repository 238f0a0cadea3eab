"""Robot identity by content: is this the same robot, and a stable fingerprint of it.

Two robots are *the same robot* when everything that moves, holds or drives the platform is
equal after loading, wherever the robot came from (a bundled name, a file, a copy of that file
at another path, a TOML save and reload, a WireX or CASPR import). Compared, per field
(:data:`IDENTITY_FIELDS`):

- the motion pattern and the number of cables (in order: cable ``k`` of one is cable ``k`` of the
  other);
- geometry: frame and platform anchors; pulleys: radii and frames;
- drives: drum radii, gear ratios, motor inertias, torque and speed limits, length offsets, motor
  constant and resistance;
- cables: ``EA``, damping, force limits ``f_min`` and ``f_max``;
- platform: mass, centre of gravity, inertia; and gravity.

Not compared: the robot's ``name``, ``description`` and ``source``, the cable names (labels), the
obstacles (the robot's surroundings) and the platform mesh (its drawing and interference shape).

Floats are equal within :data:`IDENTITY_RTOL` of the field's scale (its largest magnitude in
either robot), so round-trip noise (a TOML save and reload, a rotation matrix re-built from
angles, ``6e-17`` for ``0``) does not make another robot, while a 1 mm move of an anchor or
another drum radius does. :func:`robot_fingerprint` hashes the same fields, each quantised to
:data:`FINGERPRINT_QUANTUM` of its scale: equal fingerprints mean the same robot, and the same
robot gives the same fingerprint except for values within ``1e-16`` of a rounding boundary.
"""

from __future__ import annotations

import hashlib
import json

import numpy as np

from cablerobot.model.robot import Robot

__all__ = [
    "FINGERPRINT_FORMAT",
    "FINGERPRINT_QUANTUM",
    "IDENTITY_FIELDS",
    "IDENTITY_RTOL",
    "robot_differences",
    "robot_fingerprint",
    "same_robot",
    "short_fingerprint",
]

#: the fields that make a robot, with the words a message uses for them
IDENTITY_FIELDS: dict[str, str] = {
    "frame_anchors": "frame anchors",
    "platform_anchors": "platform anchors",
    "pulley_radii": "pulley radii",
    "pulley_rotations": "pulley frames",
    "drum_radii": "drum radii",
    "gear_ratios": "gear ratios",
    "motor_inertias": "motor inertias",
    "motor_torque_max": "motor torque limits",
    "motor_speed_max": "motor speed limits",
    "length_offsets": "length offsets",
    "EA": "cable stiffness EA",
    "damping": "cable damping",
    "f_min": "force limits f_min",
    "f_max": "force limits f_max",
    "platform_mass": "platform mass",
    "platform_cog": "centre of gravity",
    "platform_inertia": "platform inertia",
    "gravity": "gravity",
    "motor_torque_constant": "motor torque constant",
    "motor_resistance": "motor resistance",
}

#: relative tolerance of :func:`same_robot`, of each field's largest magnitude
IDENTITY_RTOL = 1e-8
#: quantum of :func:`robot_fingerprint`, relative to each field's power-of-ten scale
FINGERPRINT_QUANTUM = 1e-9
#: tag hashed with the content: another canonical form gets another tag
FINGERPRINT_FORMAT = "cablerobot-robot-identity/1"


def _field(robot: Robot, name: str) -> np.ndarray:
    return np.asarray(getattr(robot, name), dtype=float)


def _close(a: np.ndarray, b: np.ndarray, rtol: float) -> bool:
    if a.shape != b.shape:
        return False
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return bool(np.array_equal(a, b, equal_nan=True))
    scale = max(float(np.max(np.abs(a), initial=0.0)), float(np.max(np.abs(b), initial=0.0)))
    return bool(np.all(np.abs(a - b) <= rtol * scale))


def robot_differences(a: Robot, b: Robot, rtol: float = IDENTITY_RTOL) -> list[str]:
    """What makes ``a`` and ``b`` different robots, in words (empty: the same robot).

    Parameters
    ----------
    a, b : Robot
    rtol : float
        Tolerance relative to each field's largest magnitude (default :data:`IDENTITY_RTOL`).

    Returns
    -------
    list of str
        ``"motion pattern 3R3T vs 1R2T"``, ``"8 vs 4 cables"``, or the words of each differing field
        of :data:`IDENTITY_FIELDS` (``"frame anchors"``, ``"drum radii"``, ...).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> robot_differences(robot, robot.replace(drum_radii=robot.drum_radii * 1.2, name="other"))
    ['drum radii']
    """
    if a.motion_pattern != b.motion_pattern:
        return [f"motion pattern {a.motion_pattern} vs {b.motion_pattern}"]
    if a.m != b.m:
        return [f"{a.m} vs {b.m} cables"]
    return [words for name, words in IDENTITY_FIELDS.items()
            if not _close(_field(a, name), _field(b, name), rtol)]


def same_robot(a: Robot, b: Robot, rtol: float = IDENTITY_RTOL) -> bool:
    """True if ``a`` and ``b`` are the same robot by content (the module docstring says what counts).

    Parameters
    ----------
    a, b : Robot
    rtol : float
        Tolerance relative to each field's largest magnitude (default :data:`IDENTITY_RTOL`: float
        round-trip noise is equal, a 1 mm anchor move on a metre-sized robot is not).

    Returns
    -------
    bool

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> same_robot(robot, robot.replace(name="a copy", source="elsewhere.toml"))
    True
    >>> moved = robot.frame_anchors.copy()
    >>> moved[0, 0] += 1e-3
    >>> same_robot(robot, robot.replace(frame_anchors=moved))
    False
    """
    return not robot_differences(a, b, rtol)


def _canonical(values: np.ndarray) -> list[object]:
    """``[exponent, shape, integers]``: the values in units of ``FINGERPRINT_QUANTUM * 10**exponent``,
    the exponent the nearest power of ten of the field's largest magnitude."""
    v = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(v)):
        return ["nonfinite", list(v.shape), [repr(float(x)) for x in v.ravel()]]
    top = float(np.max(np.abs(v), initial=0.0))
    exp = int(np.round(np.log10(top))) if top > 0.0 else 0
    q = np.rint(v / (FINGERPRINT_QUANTUM * 10.0**exp)).astype(np.int64)
    return [exp, list(v.shape), [int(x) for x in q.ravel()]]


def robot_fingerprint(robot: Robot) -> str:
    """A stable content fingerprint of ``robot``: the sha256 (hex) of a canonical form of its fields.

    The canonical form holds the motion pattern, the number of cables and each field of
    :data:`IDENTITY_FIELDS` quantised to :data:`FINGERPRINT_QUANTUM` of its power-of-ten scale, as
    compact sorted JSON tagged :data:`FINGERPRINT_FORMAT`. The name, source, cable names, obstacles
    and platform mesh are left out, as in :func:`same_robot`.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    str
        64 hex digits.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> robot_fingerprint(robot) == robot_fingerprint(robot.replace(name="renamed"))
    True
    >>> robot_fingerprint(robot) == robot_fingerprint(robot.replace(platform_mass=14.0))
    False
    """
    doc = {
        "format": FINGERPRINT_FORMAT,
        "motion_pattern": robot.motion_pattern,
        "m": robot.m,
        "fields": {name: _canonical(_field(robot, name)) for name in IDENTITY_FIELDS},
    }
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def short_fingerprint(fingerprint: str) -> str:
    """The first 12 hex digits of a fingerprint, for messages.

    Examples
    --------
    >>> short_fingerprint("0123456789abcdef" * 4)
    '0123456789ab'
    """
    return str(fingerprint)[:12]
