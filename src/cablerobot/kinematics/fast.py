"""Fast pulley kinematics without batch overhead: one pose for control loops, or a batch in C.

The control loop needs the cable lengths and the structure matrix ``A^T`` at
one pose per cycle (1 kHz). :func:`cable_geometry` is general and batched but
costs ~100 us for a single pose; :func:`fast_kinematics` does the same
mathematics (DESIGN.md 3.1, same formulas as :mod:`cablerobot.kinematics.inverse`)
for one pose in the compiled C core (``cr_ik``, ``src/cablerobot/core_c``) in a
few microseconds, and :func:`fast_kinematics_batch` loops over a batch of poses
inside C (``cr_batch_ik``; the GIL is released during the call). Without the
compiled core (no C compiler at install, or ``CABLEROBOT_DISABLE_CCORE=1``) the
readable references run instead: :func:`_ik_loops` (plain Python loops, one
pose) and :func:`_ik_numpy` (numpy, vectorised over the cables); all give the
same numbers to rounding.

Backends (``backend=`` here and in :mod:`cablerobot.statics`): ``"auto"`` (the C
core if available, else numpy), ``"c"`` (the C core; ImportError without it),
``"numpy"`` (the reference). ``"numba"`` is a deprecated alias of ``"auto"``
(numba is no longer used; one ``DeprecationWarning``).
"""

from __future__ import annotations

import math
import threading
import warnings
import weakref
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from cablerobot import _ccore
from cablerobot.errors import PoseError
from cablerobot.kinematics.inverse import SWIVEL_TOL, KinematicsModel, _check_model
from cablerobot.kinematics.poses import POSE_TEXT
from cablerobot.model.robot import Robot, cable_label

__all__ = [
    "Backend",
    "FastRobot",
    "c_workspace",
    "fast_kinematics",
    "fast_kinematics_batch",
    "resolve_backend",
]

Backend = Literal["auto", "c", "numpy", "numba"]

_PATTERN_CODES = dict(_ccore.PATTERN_CODES)
#: pattern code -> pose entries (for messages)
_POSE_TEXT = {code: POSE_TEXT[name] for name, code in _PATTERN_CODES.items()}
_BACKENDS = ("auto", "c", "numpy", "numba")
_DEPRECATED: list[bool] = []


# ---------------------------------------------------------------------------
# backend selection
# ---------------------------------------------------------------------------
def resolve_backend(backend: str) -> Literal["c", "numpy"]:
    """Map ``"auto"``/``"c"``/``"numpy"`` (and the deprecated ``"numba"``) to the backend that will run.

    Returns
    -------
    {"c", "numpy"}
        ``"c"``: the compiled core's batch kernels; ``"numpy"``: the Python reference.

    Raises
    ------
    ValueError
        If ``backend`` is not one of the names.
    ImportError
        If ``backend="c"`` but the compiled core is not available (see :func:`cablerobot._ccore.reason`).

    Warns
    -----
    DeprecationWarning
        Once per process for ``backend="numba"`` (an alias of ``"auto"``: numba is no longer used).
    """
    if backend == "auto":
        return "c" if _ccore.available() else "numpy"
    if backend == "numpy":
        return "numpy"
    if backend == "c":
        if not _ccore.available():
            raise ImportError(f"backend='c' needs the compiled C core: {_ccore.reason()}")
        return "c"
    if backend == "numba":
        if not _DEPRECATED:
            _DEPRECATED.append(True)
            warnings.warn(
                "backend='numba' is deprecated: numba is no longer used; it means backend='auto' (the "
                "compiled C core when available)",
                DeprecationWarning,
                stacklevel=3,
            )
        return "c" if _ccore.available() else "numpy"
    raise ValueError(f"backend must be one of {', '.join(map(repr, _BACKENDS))}, got {backend!r}")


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
        # own contiguous float64 copies (the C core reads them through pointers)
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
# reference loop kernel (plain Python; the C core's cr_ik is its port)
# ---------------------------------------------------------------------------
def _ik_loops(pose6, a, b, rp, RA, pattern, swivel_tol, lengths, AT):
    """Pulley IK and A^T at one full pose; returns 0 or an error code ``1000 * kind + cable``.

    The readable reference of ``cr_ik`` (``core_c/cr_kinematics.c``), one cable at a time.
    """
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
_PY_KERNELS = {name: globals()[name] for name in _KERNELS}


# ---------------------------------------------------------------------------
# the compiled core (cr_ik, cr_batch_ik)
# ---------------------------------------------------------------------------
def c_workspace(
    m: int,
    pattern: int,
    frame_anchors: np.ndarray | None = None,
    platform_anchors: np.ndarray | None = None,
    pulley_radii: np.ndarray | None = None,
    pulley_rotations: np.ndarray | None = None,
) -> Any:
    """A C workspace (``cr_workspace``) for ``m`` cables and motion pattern code ``pattern``.

    Without geometry (zero anchors, standard model) it serves the statics kernels, which use only
    its sizes ``m``, ``n`` and scratch memory. The returned cffi object keeps its memory alive.

    Raises
    ------
    ValueError
        If the core refuses the sizes or the geometry (e.g. ``m > CR_MAX_CABLES``).
    """
    core = _ccore.load()
    if core is None:  # pragma: no cover - callers check _ccore.available() first
        raise ImportError(f"the compiled C core is not available: {_ccore.reason()}")
    ffi, lib = core.ffi, core.lib
    n = lib.cr_pattern_dof(int(pattern))
    size = lib.cr_workspace_size(int(m), n)
    if size == 0:
        raise ValueError(f"m = {m}, n = {n} outside the C core's range (n <= m <= {lib.CR_MAX_CABLES})")
    zeros = np.zeros((m, 3))
    a = np.ascontiguousarray(zeros if frame_anchors is None else frame_anchors, dtype=np.float64)
    b = np.ascontiguousarray(zeros if platform_anchors is None else platform_anchors, dtype=np.float64)
    rp = ffi.NULL if pulley_radii is None else ffi.from_buffer("double[]", np.ascontiguousarray(pulley_radii,
                                                                                                 np.float64))
    RA = ffi.NULL if pulley_rotations is None else ffi.from_buffer(
        "double[]", np.ascontiguousarray(pulley_rotations, np.float64))
    robot = ffi.new("cr_robot *", [int(m), int(pattern), ffi.from_buffer("double[]", a),
                                   ffi.from_buffer("double[]", b), rp, RA])
    mem = ffi.new("unsigned char[]", size)
    ws = ffi.gc(ffi.new("cr_workspace *"), lambda _ws, _mem=mem: None)  # the destructor keeps mem alive
    if lib.cr_workspace_init(ws, mem, size, robot) != 0:
        raise ValueError(f"the C core refused the geometry of {m} cables (non-finite or negative values)")
    return ws


#: per thread: FastRobot -> its C workspace and info struct (a workspace serves one call at a time)
_LOCAL = threading.local()


def _robot_ws(robot: FastRobot) -> tuple[Any, Any]:
    """This thread's ``(workspace, cr_info)`` for ``robot`` (created on first use)."""
    last = getattr(_LOCAL, "last", None)
    if last is not None and last[0] is robot:
        return last[1]
    cache = getattr(_LOCAL, "ws", None)
    if cache is None:
        cache = _LOCAL.ws = weakref.WeakKeyDictionary()
    pair = cache.get(robot)
    if pair is None:
        ws = c_workspace(robot.m, robot.pattern, robot.frame_anchors, robot.platform_anchors,
                         robot.pulley_radii, robot.pulley_rotations)
        pair = cache[robot] = (ws, _ccore.load().ffi.new("cr_info *"))
    _LOCAL.last = (robot, pair)
    return pair


#: cr_status of a pose error -> error kind of the reference kernels (1000 * kind + cable)
_C_KIND = {11: 1, 12: 2, 13: 3}
_C_INVALID = 20


def _ik_c(robot: FastRobot, pose: np.ndarray, lengths: np.ndarray, AT: np.ndarray) -> int:
    """``cr_ik`` at one pose (in the robot's convention); 0 or ``1000 * kind + cable`` (kind 4: the
    pose is non-finite or its lengths overflow)."""
    core = _ccore.load()
    fb = core.ffi.from_buffer
    ws, info = _robot_ws(robot)
    st = core.lib.cr_ik(ws, fb("double[]", pose), fb("double[]", lengths), fb("double[]", AT), info)
    if st == 0:
        return 0
    return 1000 * _C_KIND.get(st, 4) + max(int(info.cable), 0)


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


def _pose_error(robot: FastRobot, code: int, pose: np.ndarray, where: str = "") -> PoseError:
    kind, cable = divmod(int(code), 1000)
    text = np.array2string(np.asarray(pose, dtype=float), precision=6)
    if kind == 4:
        return PoseError(f"pose{where} {text} is non-finite or too large for the kinematics "
                         "(lengths overflow)")
    return PoseError(f"{robot.cable_label(cable)}: {_IK_WHY[kind]} at pose{where} {text}")


def _writable(x: np.ndarray) -> bool:
    return type(x) is np.ndarray and x.dtype == np.float64 and x.flags.c_contiguous and x.flags.writeable


def _pose6(robot: FastRobot, pose: np.ndarray) -> np.ndarray:
    if robot.pattern == 0:
        return pose if pose.flags.c_contiguous and pose.flags.writeable else np.array(pose)
    pose6 = np.zeros(6)
    pose6[list(robot.pose_indices)] = pose
    return pose6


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
    backend : {"auto", "c", "numpy"}
        ``"auto"``: the C core (``cr_ik``) when available, else the numpy reference
        (``"numba"``: deprecated alias of ``"auto"``).
    out : (lengths (m,), AT (n, m)) ndarrays, optional
        Preallocated float64 outputs (written in place and returned).

    Returns
    -------
    lengths : (m,) ndarray, m
    AT : (n, m) ndarray

    Raises
    ------
    PoseError
        Platform anchor inside a pulley, on its swivel axis or at the frame anchor (names the
        cable); with the C core also a non-finite pose.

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
    if out is None:
        lengths, AT = np.empty(robot.m), np.empty((robot.n, robot.m))
    else:
        lengths, AT = out
    if resolve_backend(backend) == "c":
        p = pose if pose.flags.c_contiguous else np.ascontiguousarray(pose)
        if _writable(lengths) and _writable(AT):
            code = _ik_c(robot, p, lengths, AT)
        else:  # outputs the core cannot write through a pointer: go through own buffers
            lb, ab = np.empty(robot.m), np.empty((robot.n, robot.m))
            code = _ik_c(robot, p, lb, ab)
            if not code:
                lengths[...], AT[...] = lb, ab
    else:
        code = _ik_numpy(_pose6(robot, pose), robot.frame_anchors, robot.platform_anchors, robot.pulley_radii,
                         robot.pulley_rotations, robot.pattern, SWIVEL_TOL, lengths, AT)
    if code:
        raise _pose_error(robot, code, pose)
    return lengths, AT


def fast_kinematics_batch(
    robot: FastRobot,
    poses: np.ndarray,
    backend: Backend = "auto",
    *,
    errors: Literal["raise", "mark"] = "raise",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cable lengths and structure matrices at a batch of poses, looped inside C (``cr_batch_ik``).

    Parameters
    ----------
    robot : FastRobot
    poses : (..., pose_size) array_like
        Poses in the robot's convention (m, rad).
    backend : {"auto", "c", "numpy"}
        ``"numpy"`` (or no C core): :func:`_ik_numpy` pose by pose (the reference).
    errors : {"raise", "mark"}
        ``"raise"``: a PoseError for the first invalid pose (names the batch index and the cable);
        ``"mark"``: return its code instead (lengths and ``A^T`` of that pose are zero).

    Returns
    -------
    lengths : (..., m) ndarray, m
    AT : (..., n, m) ndarray
    code : (...) ndarray of int
        0, or ``1000 * kind + cable`` (0-based row): kind 1 swivel axis, 2 inside the pulley,
        3 at the frame anchor, 4 non-finite pose or overflow (C core only).

    Raises
    ------
    PoseError
        Wrong pose shape; with ``errors="raise"`` an invalid pose.
    """
    poses = np.asarray(poses, dtype=np.float64)
    ps = len(robot.pose_indices)
    if poses.ndim == 0 or poses.shape[-1] != ps:
        raise PoseError(
            f"Expected `poses` with shape (..., {ps}) ({_POSE_TEXT[robot.pattern]}), got {poses.shape}"
        )
    batch = poses.shape[:-1]
    flat = np.ascontiguousarray(poses.reshape(-1, ps))
    B, m, n = flat.shape[0], robot.m, robot.n
    lengths, AT = np.zeros((B, m)), np.zeros((B, n, m))
    code = np.zeros(B, dtype=np.int64)
    if resolve_backend(backend) == "c":
        core = _ccore.load()
        ffi = core.ffi
        status, cable = np.empty(B, dtype=np.intc), np.empty(B, dtype=np.intc)
        bad = core.lib.cr_batch_ik(_robot_ws(robot)[0], B, ffi.from_buffer("double[]", flat),
                                   ffi.from_buffer("double[]", lengths), ffi.from_buffer("double[]", AT),
                                   ffi.from_buffer("int[]", status), ffi.from_buffer("int[]", cable))
        if bad:
            kind = np.vectorize(lambda s: _C_KIND.get(int(s), 4), otypes=[np.int64])(status)
            code = np.where(status != 0, 1000 * kind + np.maximum(cable, 0), 0)
    else:
        for i in range(B):
            c = _ik_numpy(_pose6(robot, flat[i]), robot.frame_anchors, robot.platform_anchors,
                          robot.pulley_radii, robot.pulley_rotations, robot.pattern, SWIVEL_TOL,
                          lengths[i], AT[i])
            if c:
                lengths[i], AT[i], code[i] = 0.0, 0.0, c
    if errors == "raise" and code.any():
        i = int(np.flatnonzero(code)[0])
        idx = np.unravel_index(i, batch) if batch else ()
        raise _pose_error(robot, int(code[i]), flat[i], f" at batch index {tuple(int(k) for k in idx)}")
    return lengths.reshape(*batch, m), AT.reshape(*batch, n, m), code.reshape(batch)
