"""Fast single-pose pulley kinematics for control loops (optional numba JIT).

The control loop needs the cable lengths and the structure matrix ``A^T`` at
one pose per cycle (1 kHz). :func:`cable_geometry` is general and batched but
costs ~100 us for a single pose; the kernels here do the same mathematics
(DESIGN.md 3.1, same formulas as :mod:`cablerobot.kinematics.inverse`) for one
pose in ~1 us when numba is installed (the ``fast`` extra), or in plain numpy
(a few tens of us) otherwise. Both give the same numbers to rounding.

numba is imported lazily on the first call that asks for it, never at import
time. Set the environment variable ``CABLEROBOT_DISABLE_NUMBA=1`` to force the
numpy path everywhere.

The helpers :func:`numba_available`, :func:`resolve_backend` and
:func:`jit_kernels` are shared with the statics kernels.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from cablerobot.errors import PoseError
from cablerobot.kinematics.inverse import SWIVEL_TOL, KinematicsModel, _check_model
from cablerobot.kinematics.poses import POSE_TEXT
from cablerobot.model.robot import Robot, cable_label

__all__ = [
    "Backend",
    "FastRobot",
    "fast_kinematics",
    "jit_kernels",
    "notice_cold_cache",
    "numba_available",
    "resolve_backend",
]

Backend = Literal["auto", "numba", "numpy"]

_PATTERN_CODES = {"3R3T": 0, "1R2T": 1, "3T": 2, "2T": 3}
#: pattern code -> pose entries (for messages)
_POSE_TEXT = {code: POSE_TEXT[name] for name, code in _PATTERN_CODES.items()}
_NUMBA_STATE: dict[str, Any] = {}


# ---------------------------------------------------------------------------
# backend selection
# ---------------------------------------------------------------------------
def numba_available() -> bool:
    """True if numba can be imported and is not disabled by ``CABLEROBOT_DISABLE_NUMBA``.

    The import is attempted once, on the first call.
    """
    if "ok" not in _NUMBA_STATE:
        if os.environ.get("CABLEROBOT_DISABLE_NUMBA", "").strip() not in ("", "0"):
            _NUMBA_STATE["ok"] = False
        else:
            try:
                import numba  # noqa: F401
            except ImportError:
                _NUMBA_STATE["ok"] = False
            else:
                _NUMBA_STATE["ok"] = True
    return bool(_NUMBA_STATE["ok"])


def resolve_backend(backend: str) -> Literal["numba", "numpy"]:
    """Map ``"auto"``/``"numba"``/``"numpy"`` to the backend that will run.

    Raises
    ------
    ValueError
        If ``backend`` is not one of the three names.
    ImportError
        If ``backend="numba"`` but numba is missing (install ``cablerobot[fast]``).
    """
    if backend not in ("auto", "numba", "numpy"):
        raise ValueError(f"backend must be 'auto', 'numba' or 'numpy', got {backend!r}")
    if backend == "numpy":
        return "numpy"
    if numba_available():
        return "numba"
    if backend == "numba":
        raise ImportError("backend='numba' needs numba: install the extra `pip install cablerobot[fast]`")
    return "numpy"


def jit_kernels(namespace: dict[str, Any], names: Sequence[str]) -> dict[str, Callable[..., Any]]:
    """Compile plain-Python loop kernels with ``numba.njit(cache=True)``.

    Kernels are compiled in the order given (callees first) and rebound in
    ``namespace`` (the module globals) so that numba resolves calls between
    kernels to compiled functions.

    Parameters
    ----------
    namespace : dict
        The ``globals()`` of the module that defines the kernels.
    names : sequence of str
        Kernel names, callees before callers.

    Returns
    -------
    dict
        Name -> compiled dispatcher.
    """
    import numba

    out = {}
    for name in names:
        func = namespace[name]
        disp = func if hasattr(func, "py_func") else numba.njit(cache=True)(func)
        namespace[name] = disp
        out[name] = disp
    notice_cold_cache(out.values())
    return out


#: called (once per process) with a one-line message when kernels are about to be compiled because
#: numba's cache lacks some of them; ``None``: say nothing. The CLI sets it when stderr is a terminal,
#: so that a first command does not sit silent for the compile.
compile_notice: Callable[[str], None] | None = None
_NOTICED: list[bool] = []


def notice_cold_cache(dispatchers: Iterable[Any]) -> bool:
    """Tell :data:`compile_notice` (once) if any of ``dispatchers`` has no numba cache index yet.

    Returns
    -------
    bool
        True if the notice was given now.
    """
    if compile_notice is None or _NOTICED:
        return False
    try:
        cold = any(not os.path.exists(d._cache._cache_file._index_path) for d in dispatchers)
    except AttributeError:  # not a caching numba dispatcher (or numba's internals moved): say nothing
        return False
    if cold:
        _NOTICED.append(True)
        compile_notice("compiling the numerical kernels (numba, first use only: up to a minute; cached "
                       "afterwards)")
    return cold


# ---------------------------------------------------------------------------
# robot arrays
# ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class FastRobot:
    """Contiguous float64 copies of the robot arrays the kernels need.

    Build once with :meth:`from_robot`, then call :func:`fast_kinematics`
    every cycle.

    Attributes
    ----------
    frame_anchors, platform_anchors : (m, 3) ndarray, m
    pulley_radii : (m,) ndarray, m
        Zero for every cable in the standard model.
    pulley_rotations : (m, 3, 3) ndarray
    pattern : int
        0 spatial (3R3T), 1 planar (1R2T), 2 point mass (3T), 3 point mass in
        the x-y plane (2T).
    pose_indices : tuple of int
        Entries of ``[x, y, z, alpha, beta, gamma]`` given by a pose.
    n, m : int
    """

    frame_anchors: np.ndarray
    platform_anchors: np.ndarray
    pulley_radii: np.ndarray
    pulley_rotations: np.ndarray
    pattern: int
    pose_indices: tuple[int, ...]
    n: int
    m: int
    cable_names: tuple[str, ...]

    @classmethod
    def from_robot(cls, robot: Robot, model: KinematicsModel = "pulley") -> FastRobot:
        """Arrays of ``robot`` for the kinematic ``model`` (``"pulley"`` or ``"standard"``)."""
        _check_model(model)
        rp = np.array(robot.pulley_radii, dtype=np.float64)
        if model == "standard":
            rp = np.zeros_like(rp)
        # own writeable copies: one numba signature (read-only arrays would compile another)
        return cls(
            frame_anchors=np.array(robot.frame_anchors, dtype=np.float64, order="C"),
            platform_anchors=np.array(robot.platform_anchors, dtype=np.float64, order="C"),
            pulley_radii=rp,
            pulley_rotations=np.array(robot.pulley_rotations, dtype=np.float64, order="C"),
            pattern=_PATTERN_CODES[robot.motion_pattern],
            pose_indices=tuple(robot.pose_indices),
            n=robot.n,
            m=robot.m,
            cable_names=tuple(robot.cable_names),
        )

    def cable_label(self, i: int) -> str:
        """1-based label of the cable in row ``i``, as :meth:`cablerobot.model.Robot.cable_label`."""
        return cable_label(self.cable_names, i)


# ---------------------------------------------------------------------------
# loop kernel (numba-compilable; also runs as plain Python)
# ---------------------------------------------------------------------------
def _ik_loops(pose6, a, b, rp, RA, pattern, swivel_tol, lengths, AT):  # pragma: no cover - jitted
    """Pulley IK and A^T at one full pose; returns 0 or an error code ``1000 * kind + cable``."""
    m = a.shape[0]
    ca, cb, cc = math.cos(pose6[3]), math.cos(pose6[4]), math.cos(pose6[5])
    sa, sb, sc = math.sin(pose6[3]), math.sin(pose6[4]), math.sin(pose6[5])
    R00 = cc * cb
    R01 = cc * sb * sa - sc * ca
    R02 = cc * sb * ca + sc * sa
    R10 = sc * cb
    R11 = sc * sb * sa + cc * ca
    R12 = sc * sb * ca - cc * sa
    R20 = -sb
    R21 = cb * sa
    R22 = cb * ca
    for i in range(m):
        bx, by, bz = b[i, 0], b[i, 1], b[i, 2]
        rbx = R00 * bx + R01 * by + R02 * bz
        rby = R10 * bx + R11 * by + R12 * bz
        rbz = R20 * bx + R21 * by + R22 * bz
        px = pose6[0] + rbx
        py = pose6[1] + rby
        pz = pose6[2] + rbz
        dx = px - a[i, 0]
        dy = py - a[i, 1]
        dz = pz - a[i, 2]
        r = rp[i]
        if r > 0.0:
            vx = RA[i, 0, 0] * dx + RA[i, 1, 0] * dy + RA[i, 2, 0] * dz
            vy = RA[i, 0, 1] * dx + RA[i, 1, 1] * dy + RA[i, 2, 1] * dz
            vz = RA[i, 0, 2] * dx + RA[i, 1, 2] * dy + RA[i, 2, 2] * dz
            rho = math.hypot(vx, vy)
            if rho < swivel_tol:
                return 1000 + i
            BM = math.sqrt((rho - r) ** 2 + vz * vz)
            if BM <= r:
                return 2000 + i
            gam = math.atan2(vy, vx)
            lf = math.sqrt(BM * BM - r * r)
            q1 = min(1.0, max(-1.0, lf / BM))
            # signed second angle, mod 2 pi: as in kinematics.inverse (tangent point also for rho < r_p)
            beta = (math.acos(q1) + math.atan2(rho - r, vz)) % (2.0 * math.pi)
            lengths[i] = lf + r * beta
            loc_r = r * (1.0 - math.cos(beta))
            lx = math.cos(gam) * loc_r
            ly = math.sin(gam) * loc_r
            lz = r * math.sin(beta)
            cx = a[i, 0] + RA[i, 0, 0] * lx + RA[i, 0, 1] * ly + RA[i, 0, 2] * lz
            cy = a[i, 1] + RA[i, 1, 0] * lx + RA[i, 1, 1] * ly + RA[i, 1, 2] * lz
            cz = a[i, 2] + RA[i, 2, 0] * lx + RA[i, 2, 1] * ly + RA[i, 2, 2] * lz
            ux = (cx - px) / lf
            uy = (cy - py) / lf
            uz = (cz - pz) / lf
        else:
            lf = math.sqrt(dx * dx + dy * dy + dz * dz)
            if lf <= 0.0:
                return 3000 + i
            lengths[i] = lf
            ux = -dx / lf
            uy = -dy / lf
            uz = -dz / lf
        if pattern == 0:
            AT[0, i] = ux
            AT[1, i] = uy
            AT[2, i] = uz
            AT[3, i] = rby * uz - rbz * uy
            AT[4, i] = rbz * ux - rbx * uz
            AT[5, i] = rbx * uy - rby * ux
        elif pattern == 1:
            AT[0, i] = ux
            AT[1, i] = uy
            AT[2, i] = rbx * uy - rby * ux
        elif pattern == 2:
            AT[0, i] = ux
            AT[1, i] = uy
            AT[2, i] = uz
        else:
            AT[0, i] = ux
            AT[1, i] = uy
    return 0


_KERNELS = ("_ik_loops",)
#: backend name -> IK kernel (resolved once)
_IK: dict[str, Callable[..., Any]] = {}
_PY_KERNELS = {name: globals()[name] for name in _KERNELS}


def _numba_kernels() -> dict[str, Callable[..., Any]]:
    if "kernels" not in _NUMBA_STATE:
        _NUMBA_STATE["kernels"] = jit_kernels(globals(), _KERNELS)
    return _NUMBA_STATE["kernels"]


# ---------------------------------------------------------------------------
# numpy implementation (same formulas, vectorised over cables)
# ---------------------------------------------------------------------------
def _ik_numpy(pose6, a, b, rp, RA, pattern, swivel_tol, lengths, AT):
    ca, cb, cc = np.cos(pose6[3:6])
    sa, sb, sc = np.sin(pose6[3:6])
    R = np.array(
        [
            [cc * cb, cc * sb * sa - sc * ca, cc * sb * ca + sc * sa],
            [sc * cb, sc * sb * sa + cc * ca, sc * sb * ca - cc * sa],
            [-sb, cb * sa, cb * ca],
        ]
    )
    rb = b @ R.T
    p = pose6[:3] + rb
    d = p - a
    v = np.einsum("mji,mj->mi", RA, d)
    has = rp > 0.0
    rho = np.hypot(v[:, 0], v[:, 1])
    bad = has & (rho < swivel_tol)
    if bad.any():
        return 1000 + int(np.argmax(bad))
    rho_eff = np.where(has, rho, 0.0)
    plain = np.sqrt(np.einsum("mi,mi->m", d, d))
    BM = np.where(has, np.sqrt((rho_eff - rp) ** 2 + v[:, 2] ** 2), plain)
    bad = has & (BM <= rp)
    if bad.any():
        return 2000 + int(np.argmax(bad))
    bad = ~has & (plain <= 0.0)
    if bad.any():
        return 3000 + int(np.argmax(bad))
    gam = np.where(has, np.arctan2(v[:, 1], v[:, 0]), 0.0)
    lf = np.sqrt(BM**2 - rp**2)
    # signed second angle, mod 2 pi: as in kinematics.inverse (tangent point also for rho < r_p)
    beta = np.mod(np.arccos(np.clip(lf / BM, -1.0, 1.0)) + np.arctan2(rho_eff - rp, v[:, 2]), 2.0 * np.pi)
    beta = np.where(has, beta, 0.0)
    lengths[:] = lf + rp * beta
    loc_r = rp * (1.0 - np.cos(beta))
    loc = np.stack([np.cos(gam) * loc_r, np.sin(gam) * loc_r, rp * np.sin(beta)], axis=-1)
    C = np.where(has[:, None], a + np.einsum("mij,mj->mi", RA, loc), a)
    u = (C - p) / lf[:, None]
    if pattern == 0:
        AT[:3] = u.T
        AT[3:] = np.cross(rb, u).T
    elif pattern == 1:
        AT[0] = u[:, 0]
        AT[1] = u[:, 1]
        AT[2] = rb[:, 0] * u[:, 1] - rb[:, 1] * u[:, 0]
    elif pattern == 2:
        AT[:] = u.T
    else:
        AT[:] = u[:, :2].T
    return 0


_IK_WHY = {
    1: "platform anchor lies on the pulley's swivel axis",
    2: "platform anchor lies inside the pulley",
    3: "platform anchor coincides with frame anchor",
}


def fast_kinematics(
    robot: FastRobot,
    pose: np.ndarray,
    backend: Backend = "auto",
    *,
    out: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Cable lengths and structure matrix at one pose (pulley or standard model).

    Same numbers as :func:`cablerobot.cable_lengths` and
    :func:`cablerobot.structure_matrix` (to rounding) without their batch and
    validation overhead; the pose is not checked for finiteness.

    Parameters
    ----------
    robot : FastRobot
        From :meth:`FastRobot.from_robot` (the kinematic model is chosen there).
    pose : (pose_size,) array_like
        One pose in the robot's convention.
    backend : {"auto", "numba", "numpy"}
        ``"auto"`` uses numba when available.
    out : (lengths (m,), AT (n, m)) ndarrays, optional
        Preallocated float64 outputs (written in place and returned).

    Returns
    -------
    lengths : (m,) ndarray, m
    AT : (n, m) ndarray

    Raises
    ------
    PoseError
        Platform anchor inside a pulley, on its swivel axis or at the frame anchor.

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot, structure_matrix
    >>> robot = load_robot("copacabana")
    >>> fr = FastRobot.from_robot(robot)
    >>> lengths, AT = fast_kinematics(fr, [0.1, 0.0, 1.0, 0.0, 0.0, 0.1])
    >>> bool(np.allclose(AT, structure_matrix(robot, [0.1, 0.0, 1.0, 0.0, 0.0, 0.1]), atol=1e-12))
    True
    """
    pose = np.asarray(pose, dtype=np.float64)
    if pose.shape != (len(robot.pose_indices),):
        raise PoseError(
            f"Expected `pose` with shape ({len(robot.pose_indices)},) ({_POSE_TEXT[robot.pattern]}), "
            f"got {pose.shape}"
        )
    if robot.pattern == 0:
        pose6 = pose if pose.flags.c_contiguous and pose.flags.writeable else np.array(pose)
    else:
        pose6 = np.zeros(6)
        pose6[list(robot.pose_indices)] = pose
    if out is None:
        lengths, AT = np.empty(robot.m), np.empty((robot.n, robot.m))
    else:
        lengths, AT = out
    kern = _IK.get(backend)
    if kern is None:
        kern = _IK.setdefault(
            backend, _numba_kernels()["_ik_loops"] if resolve_backend(backend) == "numba" else _ik_numpy
        )
    code = kern(
        pose6,
        robot.frame_anchors,
        robot.platform_anchors,
        robot.pulley_radii,
        robot.pulley_rotations,
        robot.pattern,
        SWIVEL_TOL,
        lengths,
        AT,
    )
    if code:
        kind, cable = divmod(int(code), 1000)
        raise PoseError(
            f"{robot.cable_label(cable)}: {_IK_WHY[kind]} at pose "
            f"{np.array2string(pose, precision=6)}"
        )
    return lengths, AT
