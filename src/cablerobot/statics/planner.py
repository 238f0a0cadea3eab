"""Prepared one-pose APIs on the compiled C core: :class:`PreloadPlanner`, :class:`KinematicsPlanner`.

:func:`cablerobot.preload_forces`, :func:`cablerobot.cable_lengths` and
:func:`cablerobot.structure_matrix` are batched and validate everything; for one pose they cost
0.2-1.5 ms, almost all of it Python. A planner is built once per robot (geometry copied into a C
workspace, limits checked, buffers allocated) and then answers one pose per call in a few
microseconds through ``cablerobot._cr_core`` (``src/cablerobot/core_c``, the same mathematics as
the Python reference, DESIGN.md 3.1-3.3). Per call only the shapes are checked in Python; the core
checks finiteness, ``eta`` and the geometry and returns a status that is mapped here to this
package's errors and flags.

Without the compiled core (no C compiler at install, or ``CABLEROBOT_DISABLE_CCORE=1``) the
planners call the numpy reference functions instead: same results, one ``UserWarning`` on first use.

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
from cablerobot.kinematics.poses import POSE_TEXT
from cablerobot.model.robot import Robot
from cablerobot.statics._checks import _limits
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


def _pose_error(robot: Robot, code: int, cable: int, pose: np.ndarray) -> PoseError:
    text = np.array2string(np.asarray(pose, dtype=float), precision=6)
    if code in _POSE_WHY:
        return PoseError(f"{robot.cable_label(cable)}: {_POSE_WHY[code]} at pose {text}")
    if code == _SINGULAR:
        return PoseError(
            f"structure matrix A^T is rank deficient at pose {text} (singular pose: the cables cannot "
            "balance every wrench)"
        )
    return PoseError(f"`pose` has non-finite values: {text}")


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
        return arr, self.ffi.cast("double *", self.ffi.from_buffer(arr))


def _core_for(robot: Robot, model: KinematicsModel, what: str) -> _CoreHandle | None:
    module = _ccore.load()
    if module is None:
        _ccore.warn_fallback(what, stacklevel=3)
        return None
    try:
        return _CoreHandle(module, robot, model)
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
        True if calls go to the compiled C core, False on the numpy fallback.

    Raises
    ------
    ValueError
        Unknown ``model``, limits of the wrong shape or non-finite, ``f_min >= f_max`` (names the
        cable).

    Notes
    -----
    Same forces, flags and status as ``preload_forces(robot, pose, w_c, eta, f_min, f_max,
    method="exact", model=model)`` (to rounding), except the documented cases of the module
    docstring. Per call only the shapes of ``pose`` and ``w_c`` are checked in Python; no
    plausibility warnings (e.g. angles over 2 pi) are issued. Not thread-safe: one planner per
    thread.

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
        self.robot, self.model = robot, model
        self.m, self.n = robot.m, robot.n
        self._pose_shape = (robot.pose_size,)
        self._w_shape = (robot.n,)
        self._labels = tuple(robot.cable_label(i) for i in range(robot.m))
        self._note = UNIQUE_NOTE if robot.m == robot.n else ""
        self._tol = FEAS_RTOL * force_scale(lo, hi)
        self._core = _core_for(robot, model, "PreloadPlanner")
        if self._core is not None:
            c = self._core
            self._lo, self._p_lo = c.buffer(robot.m)
            self._hi, self._p_hi = c.buffer(robot.m)
            self._lo[:], self._hi[:] = lo, hi
            self._pose, self._p_pose = c.buffer(robot.pose_size)
            self._w, self._p_w = c.buffer(robot.n)
            self._f, self._p_f = c.buffer(robot.m)
            self._cycle = c.lib.cr_preload_cycle
        else:
            self._lo, self._hi = lo, hi
        self._lo.flags.writeable = False
        self._hi.flags.writeable = False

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
            Pose in the robot's convention (m, rad).
        w_c : (robot.n,) array_like
            Wrench the cables exert on the platform (N, N m), e.g. :func:`cablerobot.gravity_wrench`.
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
            Wrong shape or non-finite ``pose``, invalid pose for the kinematic model (names the
            cable, 1-based), rank-deficient ``A^T`` (singular pose).
        ValueError
            Wrong shape or non-finite ``w_c``, ``eta`` outside [0, 1].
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
        if self._core is None:
            return self._solve_fallback(p, w, eta, out)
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

    def _error(self, st: int, info, p: np.ndarray, w: np.ndarray, eta: float) -> Exception:
        if st != _INVALID:
            return _pose_error(self.robot, st, info.cable, p)
        if not np.all(np.isfinite(p)):
            return PoseError(f"`pose` has non-finite values: {p}")
        if not np.all(np.isfinite(w)):
            return ValueError(f"`w_c` has non-finite values: {w}")
        return ValueError(f"eta must lie in [0, 1], got {eta!r}")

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
        self.robot, self.model = robot, model
        self.m, self.n = robot.m, robot.n
        self._pose_shape = (robot.pose_size,)
        self._core = _core_for(robot, model, "KinematicsPlanner")
        if self._core is not None:
            c = self._core
            self._pose, self._p_pose = c.buffer(robot.pose_size)
            self._l, self._p_l = c.buffer(robot.m)
            self._AT, self._p_AT = c.buffer(robot.n, robot.m)
            self._ik = c.lib.cr_ik
        else:
            from cablerobot.kinematics.fast import FastRobot

            self._fast = FastRobot.from_robot(robot, model)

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
            Pose in the robot's convention (m, rad).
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
            Wrong shape or non-finite pose; invalid pose for the kinematic model (names the
            cable, 1-based).
        """
        p = np.asarray(pose, dtype=np.float64)
        if p.shape != self._pose_shape:
            raise PoseError(
                f"Expected `pose` with shape {self._pose_shape} ({POSE_TEXT[self.robot.motion_pattern]}), "
                f"got {p.shape}"
            )
        if self._core is None:
            from cablerobot.kinematics.fast import fast_kinematics

            if not np.all(np.isfinite(p)):
                raise PoseError(f"`pose` has non-finite values: {p}")
            lengths, AT = fast_kinematics(self._fast, p)
            if out is None:
                return lengths, AT
            out[0][:], out[1][:] = lengths, AT
            return out
        self._pose[:] = p
        info = self._core.info
        st = self._ik(self._core.ws, self._p_pose, self._p_l, self._p_AT, info)
        if st != _OK:
            raise _pose_error(self.robot, st, info.cable, p)
        if out is None:
            return self._l.copy(), self._AT.copy()
        out[0][:], out[1][:] = self._l, self._AT
        return out
