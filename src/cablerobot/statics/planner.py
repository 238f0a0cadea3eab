"""Prepared one-pose APIs on the compiled C core: :class:`PreloadPlanner`, :class:`KinematicsPlanner`.

:func:`cablerobot.preload_forces`, :func:`cablerobot.cable_lengths` and
:func:`cablerobot.structure_matrix` are batched and validate everything; for one pose they cost
0.2-1.5 ms, almost all of it Python. A planner is built once per robot (geometry copied into a C
workspace, limits checked, buffers allocated) and then answers one pose per call in a few
microseconds through ``cablerobot._cr_core`` (``src/cablerobot/core_c``, the same mathematics as
the Python reference, DESIGN.md 3.1-3.3). Per call Python checks the shapes and the magnitude of
``pose`` and ``w_c`` (at most ``MAX_MAGNITUDE`` = 1e12, as the batch functions); the core checks
finiteness, ``eta`` and the geometry and returns a status. Where it refuses an argument the
planner runs the batch functions' own checks (:func:`~cablerobot.kinematics.poses.check_poses`,
the input checks of :func:`~cablerobot.preload_forces`), so both raise the same errors naming the
same argument.

Without the compiled core (no C compiler at install, or ``CABLEROBOT_DISABLE_CCORE=1``), or for a
robot with more cables than the core takes (``m > CR_MAX_CABLES`` = 32), the planners call the
numpy reference functions instead: same results, one ``UserWarning`` naming the reason
(:func:`cablerobot._ccore.serves`).

Threads: a planner on the compiled core writes its own C workspace and buffers in every call, so
one planner must not be shared between threads; :meth:`PreloadPlanner.copy` and
:meth:`KinematicsPlanner.copy` give each thread its own (sharing the read-only robot data; about
15 us). The compiled calls release the GIL: copies run in parallel and give exactly the
single-thread results. A :class:`PlannerResult` is a frozen dataclass holding its own forces array
(or the caller's ``out``) and may be handed to other threads.

Where the core and :func:`~cablerobot.preload_forces` differ (documented in ``cr_core.h``): a QR
solution that misses ``A^T f = w_c`` is refused as singular by the core where Python retries with
an SVD. (An infeasible ``rho >= 3`` problem gets the least-violation distribution on both: the
core's simplex, Python's LP.)
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from cablerobot import _ccore
from cablerobot.errors import PoseError
from cablerobot.kinematics.inverse import KinematicsModel, _check_model
from cablerobot.kinematics.poses import POSE_TEXT, check_poses
from cablerobot.model.robot import Robot
from cablerobot.model.schema import MAX_MAGNITUDE
from cablerobot.statics._checks import _limits, prepare
from cablerobot.statics.exact import FEAS_RTOL
from cablerobot.statics.preload import UNIQUE_NOTE, force_scale, preload_forces

__all__ = ["KinematicsPlanner", "PlannerResult", "PreloadPlanner"]

# cr_status codes (cr_core.h)
_OK, _INFEASIBLE, _ITERATION_CAP, _SINGULAR, _INVALID = 0, 1, 2, 3, 20
_POSE_WHY = {
    11: "platform anchor lies on the pulley's swivel axis",
    12: "platform anchor lies inside the pulley",
    13: "platform anchor coincides with frame anchor",
}


@dataclass(frozen=True, eq=False, slots=True)
class PlannerResult:
    """The force distribution at one pose from :meth:`PreloadPlanner.solve`.

    The fields of :class:`cablerobot.PreloadResult` for one pose that a control loop needs;
    the message is composed only when read.

    Attributes
    ----------
    forces : (m,) ndarray, N
        Cable forces; ``A^T f = w_c`` holds (also when infeasible). The ``out`` array if one
        was passed.
    feasible : bool
        All forces within ``[f_min - tol, f_max + tol]``.
    status : str
        ``"optimal"``, ``"feasible"``, ``"infeasible"`` or ``"violated"``
        (:data:`cablerobot.STATUS_CODES`).
    margin : float, N
        Smallest distance of any force to its limits; negative = violation.
    violation : float, N
        Largest limit violation, 0 if feasible.
    iterations : int
        Exact solver's active-set steps (0 interior).
    tol : float, N
        Absolute feasibility tolerance used.
    labels : tuple of str
        Cable labels (``robot.cable_label``) for the message.
    note : str
        Appended to the message (e.g. for ``m = n``).
    """

    forces: np.ndarray
    feasible: bool
    status: str
    margin: float
    violation: float
    iterations: int
    tol: float
    labels: tuple[str, ...]
    note: str = ""

    @property
    def message(self) -> str:
        """Summary as :attr:`cablerobot.PreloadResult.message` (names the worst cable)."""
        if self.feasible:
            msg = f"exact: feasible (smallest margin {self.margin:.6g} N)"
        else:
            cable = int(np.argmin(np.minimum(self.forces - self._f_min, self._f_max - self.forces)))
            msg = (
                f"exact: {self.status}; largest limit violation {max(-self.margin, 0.0):.6g} N "
                f"({self.labels[cable]})"
            )
        return f"{msg}; {self.note}" if self.note else msg

    # limits for the message (set by the planner; not part of the value)
    _f_min: np.ndarray | None = field(default=None, repr=False)
    _f_max: np.ndarray | None = field(default=None, repr=False)


def _beyond(x: np.ndarray) -> bool:
    """True if an entry of ``x`` is beyond +-MAX_MAGNITUDE (infinities included).

    The per-call magnitude check of the compiled path (a few hundred ns for a pose); NaN is not
    caught here but by the core, which refuses non-finite inputs.
    """
    v = x.tolist()
    return max(v) > MAX_MAGNITUDE or min(v) < -MAX_MAGNITUDE


def _check_pose(robot: Robot, p: np.ndarray) -> None:
    """The batch functions' pose check (:func:`check_poses`) for the argument ``pose``."""
    check_poses(robot, p, "pose")


def _check_out(out: np.ndarray, shape: tuple[int, ...], name: str) -> None:
    if type(out) is not np.ndarray or out.shape != shape or out.dtype != np.float64:
        got = f"{out.dtype} array of shape {out.shape}" if isinstance(out, np.ndarray) else type(out).__name__
        raise ValueError(f"Expected `{name}` a float64 ndarray with shape {shape}, got {got}")


def _pose_error(robot: Robot, code: int, cable: int, pose: np.ndarray) -> PoseError:
    text = np.array2string(np.asarray(pose, dtype=float), precision=6)
    if code in _POSE_WHY:
        return PoseError(f"{robot.cable_label(cable)}: {_POSE_WHY[code]} at pose {text}")
    if code == _SINGULAR:
        return PoseError(
            f"structure matrix A^T is rank deficient at pose {text} (singular pose: the cables cannot "
            "balance every wrench)"
        )
    _check_pose(robot, pose)  # non-finite or too large: the batch functions' message
    return PoseError(f"`pose` {text} is too large for the kinematics (the cable lengths overflow)")


class _CoreHandle:
    """A C workspace for one robot (kinematic model applied) and its pointer-cast buffers."""

    def __init__(self, module, robot: Robot, model: KinematicsModel) -> None:
        ffi, lib = module.ffi, module.lib
        self.ffi, self.lib = ffi, lib
        m, n = robot.m, robot.n
        size = lib.cr_workspace_size(m, n)
        if size == 0:
            raise ValueError(f"m = {m}, n = {n} outside the core's range (m <= {lib.CR_MAX_CABLES})")
        rp = np.array(robot.pulley_radii, dtype=np.float64)
        if model == "standard":
            rp[:] = 0.0
        geo = [
            np.ascontiguousarray(robot.frame_anchors, dtype=np.float64),
            np.ascontiguousarray(robot.platform_anchors, dtype=np.float64),
            rp,
            np.ascontiguousarray(robot.pulley_rotations, dtype=np.float64),
        ]
        cp = [ffi.cast("const double *", ffi.from_buffer(x)) for x in geo]
        crobot = ffi.new("cr_robot *", [m, _ccore.PATTERN_CODES[robot.motion_pattern], *cp])
        self.mem = ffi.new("unsigned char[]", size)
        self.ws = ffi.new("cr_workspace *")
        self.info = ffi.new("cr_info *")
        status = lib.cr_workspace_init(self.ws, self.mem, size, crobot)
        if status != _OK:
            raise ValueError(f"the core refused the geometry of robot {robot.name!r} (status {status})")

    def buffer(self, *shape: int) -> tuple[np.ndarray, object]:
        """A zeroed float64 array and its ``double *`` (kept alive by the array)."""
        arr = np.zeros(shape, dtype=np.float64)
        return arr, self.pointer(arr)

    def pointer(self, arr: np.ndarray) -> object:
        """The ``double *`` of a C-contiguous float64 array (checked once, here; the array must
        outlive the pointer)."""
        if type(arr) is not np.ndarray or arr.dtype != np.float64 or not arr.flags.c_contiguous:
            raise TypeError(f"the C core needs a C-contiguous float64 ndarray, got {arr!r:.60}")
        return self.ffi.cast("double *", self.ffi.from_buffer(arr))


def _core_for(robot: Robot, model: KinematicsModel, what: str) -> _CoreHandle | None:
    """A C workspace for ``robot``, or None (and the one warning why) where the numpy path runs."""
    if not _ccore.serves(what, robot.m, robot.name, stacklevel=3):
        return None
    try:
        return _CoreHandle(_ccore.load(), robot, model)
    except ValueError as exc:
        warnings.warn(
            f"{what}: robot {robot.name!r} runs without the C core: {exc}", UserWarning, stacklevel=3
        )
        return None


class PreloadPlanner:
    """Exact preload at one pose per call, prepared once per robot (the fast :func:`preload_forces`).

    Parameters
    ----------
    robot : Robot
    f_min, f_max : float or (m,) array_like, N, optional
        Force limits (default the robot's); checked once here.
    model : {"pulley", "standard"}
        Kinematic model for ``A^T``.

    Attributes
    ----------
    compiled : bool
        True if calls go to the compiled C core, False on the numpy fallback (no core, or
        ``m > CR_MAX_CABLES``).

    Raises
    ------
    ValueError
        Unknown ``model``, limits of the wrong shape or non-finite, ``f_min >= f_max`` (names the
        cable).

    Warns
    -----
    UserWarning
        Once per process, where the numpy fallback runs: the core is not built, or the robot has
        more cables than it takes (names ``m`` and ``CR_MAX_CABLES``).

    Notes
    -----
    Same forces, flags and status as ``preload_forces(robot, pose, w_c, eta, f_min, f_max,
    method="exact", model=model)`` (to rounding), except the documented cases of the module
    docstring; the same input checks and errors. No plausibility warnings (e.g. angles over 2 pi)
    are issued.

    **Not safe to share between threads**: each call writes the planner's C workspace and
    buffers. Give every thread its own :meth:`copy` (shares the robot and the limits, owns its
    workspace and buffers). Results (frozen, own arrays) may be handed to other threads.

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot, gravity_wrench, preload_forces
    >>> robot = load_robot("copacabana")
    >>> planner = PreloadPlanner(robot)
    >>> pose = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    >>> w = gravity_wrench(robot, pose)
    >>> res = planner.solve(pose, w, 0.2)
    >>> res.status, bool(np.allclose(res.forces, preload_forces(robot, pose, w, 0.2).forces))
    ('optimal', True)
    >>> out = np.empty(robot.m)
    >>> planner.solve(pose, w, 0.2, out=out).forces is out
    True
    >>> other = planner.copy()  # e.g. for a second thread
    >>> bool(np.array_equal(other.solve(pose, w, 0.2).forces, out))
    True
    """

    def __init__(
        self,
        robot: Robot,
        f_min: float | np.ndarray | None = None,
        f_max: float | np.ndarray | None = None,
        model: KinematicsModel = "pulley",
    ) -> None:
        _check_model(model)
        lo, hi = _limits(robot, f_min, "f_min"), _limits(robot, f_max, "f_max")
        if lo.shape != (robot.m,) or hi.shape != (robot.m,):
            raise ValueError(
                f"Expected `f_min` and `f_max` scalar or with shape ({robot.m},), got {lo.shape}, {hi.shape}"
            )
        bad = np.flatnonzero(lo >= hi)
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"f_min must be < f_max: {robot.cable_label(i)} has f_min = {lo[i]:g} N >= "
                f"f_max = {hi[i]:g} N"
            )
        # read-only data, shared by every copy of the planner
        self.robot, self.model = robot, model
        self.m, self.n = robot.m, robot.n
        self._pose_shape = (robot.pose_size,)
        self._w_shape = (robot.n,)
        self._f_shape = (robot.m,)
        self._labels = tuple(robot.cable_label(i) for i in range(robot.m))
        self._note = UNIQUE_NOTE if robot.m == robot.n else ""
        self._tol = FEAS_RTOL * force_scale(lo, hi)
        self._lo = np.array(lo, dtype=np.float64, order="C")
        self._hi = np.array(hi, dtype=np.float64, order="C")
        self._lo.flags.writeable = False
        self._hi.flags.writeable = False
        self._AT0 = np.zeros((robot.n, robot.m))  # stands for A^T in the w_c / eta checks of prepare
        self._AT0.flags.writeable = False
        self._bind(_core_for(robot, model, "PreloadPlanner"))

    def _bind(self, core: _CoreHandle | None) -> None:
        """Own buffers (and C workspace) of this planner; the limits are only read by the core."""
        self._core = core
        if core is not None:
            self._p_lo, self._p_hi = core.pointer(self._lo), core.pointer(self._hi)
            self._pose, self._p_pose = core.buffer(*self._pose_shape)
            self._w, self._p_w = core.buffer(*self._w_shape)
            self._f, self._p_f = core.buffer(*self._f_shape)
            self._cycle = core.lib.cr_preload_cycle

    def copy(self) -> PreloadPlanner:
        """A planner for the same robot, limits and model with its own workspace and buffers.

        For another thread: the copy shares the read-only data (robot, limits, labels) and gives
        the same results; building it costs about 15 us (no checks, no warning).
        """
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        c = self._core
        new._bind(None if c is None else _CoreHandle(_ccore.load(), self.robot, self.model))
        return new

    @property
    def compiled(self) -> bool:
        """True if :meth:`solve` runs in the compiled C core."""
        return self._core is not None

    @property
    def f_min(self) -> np.ndarray:
        """(m,) ndarray, N: lower force limits (read-only)."""
        return self._lo

    @property
    def f_max(self) -> np.ndarray:
        """(m,) ndarray, N: upper force limits (read-only)."""
        return self._hi

    def solve(
        self, pose: np.ndarray, w_c: np.ndarray, eta: float, *, out: np.ndarray | None = None
    ) -> PlannerResult:
        """Exact preload at one pose.

        Parameters
        ----------
        pose : (robot.pose_size,) array_like
            Pose in the robot's convention (m, rad), finite, entries within +-1e12.
        w_c : (robot.n,) array_like
            Wrench the cables exert on the platform (N, N m), e.g. :func:`cablerobot.gravity_wrench`;
            finite, entries within +-1e12 (as :func:`~cablerobot.preload_forces`).
        eta : float
            Preload level in [0, 1]: ``f_ref = eta f_max + (1 - eta) f_min``.
        out : (m,) ndarray of float64, optional
            Written with the forces and returned as ``forces`` (no array allocated per call).

        Returns
        -------
        PlannerResult

        Raises
        ------
        PoseError
            Wrong shape, non-finite or too large ``pose``, invalid pose for the kinematic model
            (names the cable, 1-based), rank-deficient ``A^T`` (singular pose).
        ValueError
            Wrong shape, non-finite or too large ``w_c``, ``eta`` outside [0, 1], ``out`` not a
            float64 array of shape (m,). The same messages as :func:`~cablerobot.preload_forces`.
        """
        p = np.asarray(pose, dtype=np.float64)
        w = np.asarray(w_c, dtype=np.float64)
        if p.shape != self._pose_shape:
            raise PoseError(
                f"Expected `pose` with shape {self._pose_shape} ({POSE_TEXT[self.robot.motion_pattern]}), "
                f"got {p.shape}"
            )
        if w.shape != self._w_shape:
            raise ValueError(f"Expected `w_c` with shape {self._w_shape}, got {w.shape}")
        if out is not None:
            _check_out(out, self._f_shape, "out")
        if self._core is None:
            self._check_inputs(p, w, eta)
            return self._solve_fallback(p, w, eta, out)
        if _beyond(p) or _beyond(w):
            self._check_inputs(p, w, eta)
        self._pose[:] = p
        self._w[:] = w
        info = self._core.info
        st = self._cycle(self._core.ws, self._p_pose, self._p_w, eta, self._p_lo, self._p_hi, self._p_f, info)
        if st > _ITERATION_CAP:
            raise self._error(st, info, p, w, eta)
        if out is None:
            forces = self._f.copy()
        else:
            out[:] = self._f
            forces = out
        v = info.violation
        if st == _OK:
            status, feasible = "optimal", True
        elif st == _INFEASIBLE:
            status, feasible = "infeasible", False
        else:  # iteration cap: trust only the limits (as preload_forces' status 2)
            feasible = v <= self._tol
            status = "feasible" if feasible else "violated"
        return PlannerResult(
            forces,
            feasible,
            status,
            -v,
            0.0 if feasible else max(v, 0.0),
            info.iterations,
            info.tolerance,
            self._labels,
            self._note,
            self._lo,
            self._hi,
        )

    def _check_inputs(self, p: np.ndarray, w: np.ndarray, eta: float) -> None:
        """The input checks of :func:`preload_forces` on one pose (raise their errors)."""
        _check_pose(self.robot, p)
        prepare(self.robot, None, w, eta, self._lo, self._hi, self.model, self._AT0)

    def _error(self, st: int, info, p: np.ndarray, w: np.ndarray, eta: float) -> Exception:
        if st != _INVALID:
            return _pose_error(self.robot, st, info.cable, p)
        self._check_inputs(p, w, eta)  # raises the batch functions' error for the bad argument
        return _pose_error(self.robot, st, info.cable, p)  # a finite pose whose lengths overflow

    def _solve_fallback(
        self, p: np.ndarray, w: np.ndarray, eta: float, out: np.ndarray | None
    ) -> PlannerResult:
        res = preload_forces(self.robot, p, w, eta, self._lo, self._hi, "exact", model=self.model)
        if out is None:
            forces = res.forces
        else:
            out[:] = res.forces
            forces = out
        return PlannerResult(
            forces,
            bool(res.feasible),
            str(res.status),
            float(res.margin),
            float(res.violation),
            int(res.iterations),
            res.tol,
            self._labels,
            self._note,
            self._lo,
            self._hi,
        )


class KinematicsPlanner:
    """Cable lengths and ``A^T`` at one pose per call (fast :func:`cable_lengths` + :func:`structure_matrix`).

    Parameters
    ----------
    robot : Robot
    model : {"pulley", "standard"}

    Attributes
    ----------
    compiled : bool
        True if calls go to the compiled C core, False on the numpy fallback (no core, or
        ``m > CR_MAX_CABLES``).

    Warns
    -----
    UserWarning
        Once per process, where the numpy fallback runs: the core is not built, or the robot has
        more cables than it takes (names ``m`` and ``CR_MAX_CABLES``).

    Notes
    -----
    **Not safe to share between threads**: each call writes the planner's C workspace and
    buffers. Give every thread its own :meth:`copy` (shares the robot, owns its workspace and
    buffers).

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot, cable_lengths, structure_matrix
    >>> robot = load_robot("copacabana")
    >>> kin = KinematicsPlanner(robot)
    >>> pose = [0.1, 0.0, 1.0, 0.0, 0.0, 0.1]
    >>> lengths, AT = kin.lengths_and_structure(pose)
    >>> bool(np.allclose(lengths, cable_lengths(robot, pose)))
    True
    >>> bool(np.allclose(AT, structure_matrix(robot, pose)))
    True
    """

    def __init__(self, robot: Robot, model: KinematicsModel = "pulley") -> None:
        _check_model(model)
        # read-only data, shared by every copy of the planner
        self.robot, self.model = robot, model
        self.m, self.n = robot.m, robot.n
        self._pose_shape = (robot.pose_size,)
        self._out_shapes = ((robot.m,), (robot.n, robot.m))
        core = _core_for(robot, model, "KinematicsPlanner")
        if core is None:
            from cablerobot.kinematics.fast import FastRobot

            self._fast = FastRobot.from_robot(robot, model)
        self._bind(core)

    def _bind(self, core: _CoreHandle | None) -> None:
        """Own buffers (and C workspace) of this planner."""
        self._core = core
        if core is not None:
            self._pose, self._p_pose = core.buffer(*self._pose_shape)
            self._l, self._p_l = core.buffer(self.m)
            self._AT, self._p_AT = core.buffer(self.n, self.m)
            self._ik = core.lib.cr_ik

    def copy(self) -> KinematicsPlanner:
        """A planner for the same robot and model with its own workspace and buffers.

        For another thread: the copy shares the read-only robot data and gives the same results;
        building it costs about 15 us (no checks, no warning).
        """
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        c = self._core
        new._bind(None if c is None else _CoreHandle(_ccore.load(), self.robot, self.model))
        return new

    @property
    def compiled(self) -> bool:
        """True if calls run in the compiled C core."""
        return self._core is not None

    def lengths_and_structure(
        self, pose: np.ndarray, *, out: tuple[np.ndarray, np.ndarray] | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Cable lengths and structure matrix at one pose.

        Parameters
        ----------
        pose : (robot.pose_size,) array_like
            Pose in the robot's convention (m, rad), finite, entries within +-1e12.
        out : (lengths (m,), AT (n, m)) float64 ndarrays, optional
            Written in place and returned (no arrays allocated per call).

        Returns
        -------
        lengths : (m,) ndarray, m
        AT : (n, m) ndarray
            Column ``i`` = ``[u_i; (R b_i) x u_i]`` reduced to the motion pattern.

        Raises
        ------
        PoseError
            Wrong shape, non-finite or too large pose (the messages of
            :func:`~cablerobot.cable_lengths`); invalid pose for the kinematic model (names the
            cable, 1-based).
        ValueError
            ``out`` not two float64 arrays of shapes (m,) and (n, m).
        """
        p = np.asarray(pose, dtype=np.float64)
        if p.shape != self._pose_shape:
            raise PoseError(
                f"Expected `pose` with shape {self._pose_shape} ({POSE_TEXT[self.robot.motion_pattern]}), "
                f"got {p.shape}"
            )
        if out is not None:
            if not isinstance(out, tuple) or len(out) != 2:
                raise ValueError(f"Expected `out` a tuple (lengths, AT), got {type(out).__name__}")
            _check_out(out[0], self._out_shapes[0], "out[0]")
            _check_out(out[1], self._out_shapes[1], "out[1]")
        if self._core is None:
            from cablerobot.kinematics.fast import fast_kinematics

            _check_pose(self.robot, p)
            lengths, AT = fast_kinematics(self._fast, p, "numpy")
            if out is None:
                return lengths, AT
            out[0][:], out[1][:] = lengths, AT
            return out
        if _beyond(p):
            _check_pose(self.robot, p)
        self._pose[:] = p
        info = self._core.info
        st = self._ik(self._core.ws, self._p_pose, self._p_l, self._p_AT, info)
        if st != _OK:
            raise _pose_error(self.robot, st, info.cable, p)
        if out is None:
            return self._l.copy(), self._AT.copy()
        out[0][:], out[1][:] = self._l, self._AT
        return out
