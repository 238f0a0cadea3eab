"""The immutable robot model.

A :class:`Robot` holds per-cable arrays (anchors, pulleys, winches, cable
properties) and the platform's inertial data, all in SI units. It is built
from a validated file description (:mod:`cablerobot.model.schema`) or directly;
its arrays are read-only, so a robot cannot change after validation.

Every robot is described in 3-D internally. A planar robot (``"1R2T"``) moves
in the world x-y plane with pose ``[x, y, phi]`` (rotation about world z); its
anchors have z = 0. A point-mass robot (``"3T"``) has pose ``[x, y, z]`` and no
orientation (its platform anchors are usually all zero). A planar point-mass
robot (``"2T"``) moves in the world x-y plane with pose ``[x, y]``: n = 2, all
anchors have z = 0 and the platform anchors are zero (CASPR's ``P_XY`` and,
after mapping the x-z plane onto x-y, ``P_XZ`` joints).
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from cablerobot.model.obstacles import Obstacle, TriangleMesh

__all__ = ["MOTION_PATTERNS", "PER_CABLE_FIELDS", "MotionPattern", "Robot", "cable_label"]

MotionPattern = Literal["3R3T", "1R2T", "3T", "2T"]

#: per motion pattern: (n, indices of the full pose [x, y, z, a, b, c] given by the
#: reduced pose). The same indices pick the rows of the full 6-row structure matrix
#: and of the full wrench [fx, fy, fz, mx, my, mz] that the pattern keeps.
MOTION_PATTERNS: dict[str, tuple[int, tuple[int, ...]]] = {
    "3R3T": (6, (0, 1, 2, 3, 4, 5)),
    "1R2T": (3, (0, 1, 5)),
    "3T": (3, (0, 1, 2)),
    "2T": (2, (0, 1)),
}

#: fields with one row per cable (leading axis m)
PER_CABLE_FIELDS = (
    "frame_anchors",
    "platform_anchors",
    "pulley_radii",
    "pulley_rotations",
    "drum_radii",
    "gear_ratios",
    "motor_inertias",
    "motor_torque_max",
    "motor_speed_max",
    "length_offsets",
    "EA",
    "damping",
    "f_min",
    "f_max",
)

#: every array field (per cable, then platform and gravity)
_ARRAY_FIELDS = (*PER_CABLE_FIELDS, "platform_cog", "platform_inertia", "gravity")


def cable_label(cable_names: tuple[str, ...], i: int) -> str:
    """``"cable k"`` (``k = i + 1``) for row ``i``, plus the cable's name when it is not ``str(k)``."""
    name = cable_names[i]
    return f"cable {i + 1}" if name == str(i + 1) else f"cable {i + 1} ({name!r})"


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)  # own copy
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Robot:
    """A cable-driven parallel robot.

    Per-cable arrays have a leading axis of length ``m`` (row ``i``, 0-based, in
    code). Everything a user reads numbers cables from 1, as the paper does:
    messages, tables and figures say "cable k" with ``k = i + 1`` (and add the
    file's cable name when it is not just that number), see :meth:`cable_label`.

    Parameters
    ----------
    name : str
        Robot name.
    motion_pattern : {"3R3T", "1R2T", "3T", "2T"}
        Spatial (n = 6), planar (n = 3), point-mass (n = 3) or point mass in
        the x-y plane (n = 2).
    cable_names : tuple of str, length m
        Names of the cables (e.g. ``"1"`` ... ``"8"``).
    frame_anchors : (m, 3) array, m
        Frame anchor ``a_i`` in world coordinates (the pulley's swivel point).
    platform_anchors : (m, 3) array, m
        Platform anchor ``b_i`` in platform coordinates.
    pulley_radii : (m,) array, m
        Pulley radius ``r_p`` (0 means no pulley: the standard model).
    pulley_rotations : (m, 3, 3) array
        Pulley frame ``R_Ai`` (z = swivel axis) in world coordinates.
    drum_radii, gear_ratios : (m,) arrays, m and 1
        Winch drum radius ``R_D`` and gear ratio ``i_G``.
    motor_inertias : (m,) array, kg m^2
        Motor rotor inertia (motor side).
    motor_torque_max, motor_speed_max : (m,) arrays, N m and rad/s
        Drive limits (motor side).
    length_offsets : (m,) array, m
        ``l_0``: cable length at motor angle zero, ``l = l_0 + R_D phi / i_G``.
    EA : (m,) array, N
        Axial cable stiffness (Young's modulus times cross-section).
    damping : (m,) array, N s
        Cable damping ``d_i`` (force per elongation rate).
    f_min, f_max : (m,) arrays, N
        Cable force limits.
    platform_mass : float, kg
    platform_cog : (3,) array, m
        Centre of gravity in platform coordinates.
    platform_inertia : (3, 3) array, kg m^2
        Inertia tensor about the centre of gravity, platform coordinates.
    gravity : (3,) array, m/s^2
        Gravitational acceleration in world coordinates (``[0, 0, -9.81]``
        for spatial robots; planar robots (``"1R2T"``, ``"2T"``) in a
        vertical plane use ``[0, -9.81, 0]``).
    motor_torque_constant, motor_resistance : float
        Motor constant ``k_t`` (N m / A) and winding resistance (Ohm) for the
        copper-loss energy figure.
    description : str
        Free text.
    obstacles : tuple of BoxObstacle or MeshObstacle
        Obstacles in world coordinates (:mod:`cablerobot.model.obstacles`), checked by
        :func:`cablerobot.analysis.interference.check_interference`; default none.
    platform_mesh : TriangleMesh or None
        The platform's shape in platform coordinates (m); None: the convex hull of
        the platform anchors stands for it.
    source : str
        Where the model came from (file path or bundled name).
    """

    name: str
    motion_pattern: MotionPattern
    cable_names: tuple[str, ...]
    frame_anchors: np.ndarray
    platform_anchors: np.ndarray
    pulley_radii: np.ndarray
    pulley_rotations: np.ndarray
    drum_radii: np.ndarray
    gear_ratios: np.ndarray
    motor_inertias: np.ndarray
    motor_torque_max: np.ndarray
    motor_speed_max: np.ndarray
    length_offsets: np.ndarray
    EA: np.ndarray
    damping: np.ndarray
    f_min: np.ndarray
    f_max: np.ndarray
    platform_mass: float
    platform_cog: np.ndarray
    platform_inertia: np.ndarray
    gravity: np.ndarray
    motor_torque_constant: float = 0.5
    motor_resistance: float = 1.0
    description: str = ""
    obstacles: tuple[Obstacle, ...] = ()
    platform_mesh: TriangleMesh | None = None
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        for name in _ARRAY_FIELDS:
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        object.__setattr__(self, "cable_names", tuple(str(c) for c in self.cable_names))
        object.__setattr__(self, "platform_mass", float(self.platform_mass))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        if self.motion_pattern not in MOTION_PATTERNS:
            raise ValueError(
                f"motion_pattern must be one of {sorted(MOTION_PATTERNS)}, got {self.motion_pattern!r}"
            )

    # ---- sizes -------------------------------------------------------------
    @property
    def m(self) -> int:
        """Number of cables."""
        return int(self.frame_anchors.shape[0])

    @property
    def n(self) -> int:
        """Degrees of freedom of the platform (6 spatial, 3 planar or point mass, 2 planar point mass)."""
        return MOTION_PATTERNS[self.motion_pattern][0]

    @property
    def redundancy(self) -> int:
        """Degree of redundancy ``rho = m - n``."""
        return self.m - self.n

    @property
    def pose_size(self) -> int:
        """Length of a pose vector (6 spatial, 3 planar and point mass, 2 planar point mass)."""
        return len(MOTION_PATTERNS[self.motion_pattern][1])

    @property
    def pose_indices(self) -> tuple[int, ...]:
        """Indices into the full pose ``[x, y, z, alpha, beta, gamma]`` of the pose entries."""
        return MOTION_PATTERNS[self.motion_pattern][1]

    @property
    def has_pulleys(self) -> bool:
        """True if any cable runs over a pulley of non-zero radius."""
        return bool(np.any(self.pulley_radii > 0.0))

    def cable_label(self, i: int) -> str:
        """Human-readable name of the cable in row ``i`` (0-based) for messages: 1-based.

        Examples
        --------
        >>> from cablerobot import load_robot
        >>> robot = load_robot("copacabana")
        >>> robot.cable_label(0)
        'cable 1'
        >>> robot.replace(cable_names=("A1",) + robot.cable_names[1:]).cable_label(0)
        "cable 1 ('A1')"
        """
        return cable_label(self.cable_names, i)

    # ---- comparison and derived robots ------------------------------------
    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Robot):
            return NotImplemented
        for f in dataclasses.fields(self):
            if not f.compare:
                continue
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray):
                if a.shape != b.shape or not np.array_equal(a, b):
                    return False
            elif a != b:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]

    def replace(self, **changes: object) -> Robot:
        """Return a copy with some fields changed (the original stays untouched).

        Examples
        --------
        >>> from cablerobot import load_robot
        >>> heavy = load_robot("copacabana").replace(platform_mass=30.0)
        >>> heavy.platform_mass
        30.0
        """
        return dataclasses.replace(self, **changes)

    def select_cables(self, indices: list[int] | tuple[int, ...], **changes: object) -> Robot:
        """A robot with only the cables ``indices`` (0-based, in that order), e.g. after a cable loss.

        Parameters
        ----------
        indices : sequence of int
            Cables to keep; a repeated index duplicates a cable (its name gets a ``_k`` suffix).
        **changes
            Further field changes, as in :meth:`replace`.

        Examples
        --------
        >>> from cablerobot import load_robot
        >>> r7 = load_robot("copacabana").select_cables([0, 1, 2, 3, 5, 6, 7])
        >>> r7.m, r7.redundancy, r7.cable_names[4]
        (7, 1, '6')
        """
        idx = [int(i) for i in indices]
        bad = [i for i in idx if not 0 <= i < self.m]
        if bad:
            raise IndexError(f"cable indices {bad} out of range for {self.m} cables")
        names = [self.cable_names[i] for i in idx]
        if len(set(names)) != len(names):
            counts = Counter(names)  # O(m), not names.count per cable
            names = [f"{n}_{k}" if counts[n] > 1 else n for k, n in enumerate(names)]
        fields: dict[str, object] = {k: getattr(self, k)[idx] for k in PER_CABLE_FIELDS}
        fields["cable_names"] = tuple(names)
        fields.update(changes)
        return self.replace(**fields)

    def __repr__(self) -> str:
        return (
            f"Robot(name={self.name!r}, motion_pattern={self.motion_pattern!r}, m={self.m}, n={self.n}, "
            f"pulleys={self.has_pulleys})"
        )
