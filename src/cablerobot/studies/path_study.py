"""The paper's path study (Fig. 3): force distributions along a straight path.

The platform moves on a straight line in pose space from ``start`` to ``end``;
at every pose the wrench ``w_c`` of gravity (platform plus an optional payload)
is distributed to the cables by adaptive preload control (``preload_forces``,
one series per solver and ``eta``) and by the closed-form baselines
(``closed_form_forces``, plain and improved). The study returns data only;
:mod:`cablerobot.studies.path_plots` draws it and
:mod:`cablerobot.studies.path_summary` condenses it (first infeasible pose per
series, eta = 0.5 against CF, largest force jump between neighbouring poses,
agreement of the solvers, time per pose) and tabulates it.

Path discretisation: ``k = ceil(max_j |end_j - start_j| / step)`` intervals, so
that no pose component (m or rad) changes by more than ``step`` between
neighbouring poses; the paper's vertical path z = 0..3 m with ``step = 0.001``
gives 3001 poses. Poses are numbered from 0 along the path ("pose k" is
``poses[k]``, row k of the CSV table); every index a user reads is such a path
index, whatever chunks the solvers ran in.

Poses that cannot be solved do not stop the study; each carries a status
(:data:`POSE_STATUSES`) and a message: ``"kinematics"`` where the pulley
kinematics is undefined (a platform anchor inside a pulley or on its swivel
axis), ``"singular"`` where ``A^T`` is rank deficient (``sigma_min <= RANK_TOL
sigma_max``: the cables cannot balance every wrench). No series is computed
there.

Any method of :func:`cablerobot.force_distribution` can be compared along the
path (:data:`STUDY_METHODS`: the paper's :data:`PATH_METHODS` first, then
``cfee``, ``acfee``, ``puncture``, ``dykstra``, ``barycentre`` (redundancy 2
only), ``weighted_sum``, ``min_2norm``, ``p_norm``, ``minimax``): the methods of
:data:`ETA_METHODS` once per ``eta``, every other once. The paper's methods run
as before (``preload_forces`` / ``closed_form_forces``), the others through
``force_distribution`` with the shared ``A^T`` (option ``p`` of ``p_norm`` via
``method_options``). Every series carries the equilibrium residual
``|A^T f - w_c|_inf`` and the margin to the limits per pose.

Robots without redundancy (``m = n``): the force distribution ``A^{-T} w_c`` is
unique, so every method and every ``eta`` give the same forces; the study runs
and warns once that ``eta`` cannot change the forces.

The pulley kinematics (``A^T``) and the wrench are computed once per pose and shared
by all methods; the times per pose in the summary are those of the force
distribution alone (the kinematics' time is reported separately). SLSQP and
COBYLA start from their default (``lam = 0``, no warm start), so each solve is
independent of its neighbours.

SLSQP and COBYLA are slow (COBYLA 16-80 ms per solve on an idle machine, about 100
iterations of scipy's COBYLA; several times that under load), so they can be run
on every ``slsqp_every``-th / ``cobyla_every``-th pose only (path indices
``0, every, 2 every, ...``; default: COBYLA on every 100th pose, 31 poses of the
paper's path per eta, SLSQP on every pose); ``every={"dykstra": 10, ...}`` does
the same for any method (measured on copacabana, per pose: dykstra ~0.9 ms,
p_norm with p != 2 ~1 ms, barycentre / weighted_sum ~0.2 ms, slsqp ~0.2 ms,
the closed forms, puncture, min_2norm, minimax and exact 8-20 us); every
other series is computed at every pose.

Default path (:func:`default_path`), derived from the frame box (the frame
anchors' bounding box, :func:`cablerobot.model.plausibility.frame_box`): the
bundled copacabana keeps the paper's path (x = y = 0, z = 0..3 m); another
spatial robot (``3R3T``, ``3T``) a vertical line through the box centre from 10 %
above the bottom of the box to 10 % below its top (a suspended robot, whose box
is flat in z, from below its anchors, see :func:`default_path`); a planar robot
(``1R2T``, ``2T``) a line across the box through its centre, perpendicular to
gravity, 10 % inside the box at both ends. Default step (:func:`default_step`):
1 mm, coarser on paths longer than 3 m so that a path has at most 3001 poses.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np

from cablerobot.errors import ModelError, PoseError
from cablerobot.kinematics import cable_geometry, structure_matrix
from cablerobot.model.robot import Robot

__all__ = [
    "DEFAULT_MAX_POSES",
    "DEFAULT_STEP",
    "MAX_PATH_POSES",
    "PATH_METHODS",
    "POSE_STATUSES",
    "STUDY_METHODS",
    "DefaultPath",
    "PathMethod",
    "PathSeries",
    "PathStudyResult",
    "check_path_study_options",
    "default_path",
    "default_step",
    "path_poses",
    "run_path_study",
]

PathMethod = Literal["exact", "slsqp", "cobyla", "cf", "icf"]
#: all methods of the study, in the order of the paper's discussion
PATH_METHODS: tuple[str, ...] = get_args(PathMethod)
#: methods that take ``eta`` (adaptive preload); ``cf``/``icf`` do not
ETA_METHODS: tuple[str, ...] = ("exact", "slsqp", "cobyla")


def _study_methods() -> tuple[str, ...]:
    from cablerobot.statics.distributions import METHODS

    return PATH_METHODS + tuple(m for m in METHODS if m not in PATH_METHODS)


#: every method the study accepts: the paper's (:data:`PATH_METHODS`), then the other methods of
#: :func:`cablerobot.force_distribution` in the order of its ``METHODS``
STUDY_METHODS: tuple[str, ...] = _study_methods()
#: largest number of poses a study accepts (guards against a mistyped ``step``)
MAX_PATH_POSES = 1_000_000
#: default step (m or rad) of a path, as in the paper
DEFAULT_STEP = 0.001
#: the default step grows on long paths so that a path has at most this many poses
DEFAULT_MAX_POSES = 3001
#: status of a pose: solved; pulley kinematics undefined; rank-deficient ``A^T``
POSE_STATUSES: tuple[str, ...] = ("ok", "kinematics", "singular")
#: inset of the default path from the ends of the frame box (fraction of the path's range)
DEFAULT_PATH_INSET = 0.1
_FULL_NAMES = ("x", "y", "z", "alpha", "beta", "gamma")

ProgressFn = Callable[[Iterable[Any], int, str], Iterable[Any]]


@dataclass(frozen=True)
class PathSeries:
    """One force-distribution method (and ``eta``) along the path.

    Attributes
    ----------
    method : str
        ``"exact"``, ``"slsqp"``, ``"cobyla"`` (adaptive preload) or ``"cf"``, ``"icf"``
        (closed form, improved closed form).
    eta : float or None
        Preload parameter; ``None`` for the closed-form methods.
    indices : (k,) ndarray of int
        Path indices of the poses this series was computed at (ascending).
    forces : (k, m) ndarray, N
        Cable forces at those poses (for an infeasible pose: the solver's best
        effort, see ``feasible``).
    feasible : (k,) ndarray of bool
    status : (k,) ndarray of str
        The solver's status per pose.
    violation : (k,) ndarray, N
        Largest limit violation of ``forces`` (0 where feasible).
    seconds : float
        Wall time of all solves of this series, s.
    every : int
        Subsampling of the path (1: every pose).
    residual : (k,) ndarray, N or None
        Equilibrium residual ``|A^T f - w_c|_inf`` per pose.
    margin : (k,) ndarray, N or None
        Smallest distance of any force to its limits per pose (negative: violation).
    """

    method: str
    eta: float | None
    indices: np.ndarray
    forces: np.ndarray
    feasible: np.ndarray
    status: np.ndarray
    violation: np.ndarray
    seconds: float
    every: int = 1
    residual: np.ndarray | None = None
    margin: np.ndarray | None = None

    @property
    def label(self) -> str:
        """Short name, e.g. ``"exact eta=0.5"`` or ``"cf"``."""
        return self.method if self.eta is None else f"{self.method} eta={self.eta:g}"

    @property
    def key(self) -> str:
        """Column-safe name, e.g. ``"exact_eta0.5"`` or ``"cf"``."""
        return self.method if self.eta is None else f"{self.method}_eta{self.eta:g}"

    @property
    def seconds_per_pose(self) -> float | None:
        """Mean wall time per solve, s (``None`` if nothing was solved)."""
        return self.seconds / len(self.indices) if len(self.indices) else None


@dataclass(frozen=True)
class PathStudyResult:
    """Result of :func:`run_path_study`.

    Poses are numbered from 0 along the path: "pose k" is ``poses[k]``.

    Attributes
    ----------
    robot_name : str
    m : int
        Number of cables.
    poses : (P, pose_size) ndarray
        The path, in the robot's pose convention (m, rad).
    axis_name : str
        Name of the pose component that varies along the path (``"z"`` for the paper's
        path), or ``"s"`` (path fraction 0..1) if several vary.
    axis_values : (P,) ndarray
        That component (or the path fraction) at every pose.
    step : float
        Actual step: largest change of a pose component between neighbours (m or rad).
    pose_status : (P,) ndarray of str
        Per pose one of :data:`POSE_STATUSES`: ``"ok"`` (solved), ``"kinematics"``
        (pulley kinematics undefined) or ``"singular"`` (``A^T`` rank deficient).
        The series hold the ``"ok"`` poses only.
    pose_messages : tuple of str, length P
        Why a pose was not solved (empty for ``"ok"``).
    f_min, f_max : float, N
    etas : tuple of float
    payload_mass : float, kg
    series : tuple of PathSeries
    cable_labels : tuple of str, length m
        :meth:`Robot.cable_label` of every cable (``"cable 1"``, ...): 1-based.
    eta_has_effect : bool
        False for a robot without redundancy (``m = n``): every eta gives the same forces.
    outside_frame_box : (P,) ndarray of bool
        Poses whose position lies outside the frame box
        (:func:`cablerobot.model.plausibility.poses_outside_frame_box`).
    options : dict
    """

    robot_name: str
    m: int
    poses: np.ndarray
    axis_name: str
    axis_values: np.ndarray
    step: float
    pose_status: np.ndarray
    pose_messages: tuple[str, ...]
    f_min: float
    f_max: float
    etas: tuple[float, ...]
    payload_mass: float
    series: tuple[PathSeries, ...]
    cable_labels: tuple[str, ...] = ()
    eta_has_effect: bool = True
    outside_frame_box: np.ndarray | None = None
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def n_poses(self) -> int:
        """Number of poses on the path."""
        return int(self.poses.shape[0])

    @property
    def solved(self) -> np.ndarray:
        """``(P,)`` bool: the pose was solved (status ``"ok"``)."""
        return self.pose_status == "ok"

    @property
    def kinematics_ok(self) -> np.ndarray:
        """``(P,)`` bool: the pulley kinematics is defined at the pose (status not ``"kinematics"``)."""
        return self.pose_status != "kinematics"

    @property
    def kinematics_messages(self) -> tuple[str, ...]:
        """Per pose: why the pulley kinematics is undefined (empty where it is defined)."""
        return tuple(m if st == "kinematics" else "" for m, st in zip(self.pose_messages, self.pose_status,
                                                                     strict=True))

    def get(self, method: str, eta: float | None = None) -> PathSeries:
        """The series of ``method`` (and ``eta``, for the adaptive methods).

        Raises
        ------
        KeyError
            If the study did not compute it.
        """
        for s in self.series:
            if s.method == method and (s.eta is None or eta is None or math.isclose(s.eta, eta)):
                if (s.eta is None) == (eta is None):
                    return s
        raise KeyError(f"no series for method={method!r}, eta={eta!r} in this study")

    def has(self, method: str, eta: float | None = None) -> bool:
        """Whether :meth:`get` would find the series."""
        try:
            self.get(method, eta)
        except KeyError:
            return False
        return True


@dataclass(frozen=True)
class DefaultPath:
    """The default path of a robot (:func:`default_path`).

    Attributes
    ----------
    start, end : (pose_size,) ndarray
        End poses, robot's convention (m, rad).
    description : str
        One line: what the path is and how it was derived.
    suspended : bool
        The robot counts as suspended (flat frame box): the path runs below the box.
    """

    start: np.ndarray
    end: np.ndarray
    description: str
    suspended: bool = False


def _is_bundled_copacabana(robot: Robot) -> bool:
    from cablerobot.model.io import load_robot

    return robot.name == "copacabana" and robot == load_robot("copacabana")


def default_path(robot: Robot) -> DefaultPath:
    """The default path of the path study, derived from the robot's frame box.

    * The bundled ``copacabana``: the paper's path, x = y = 0, z = 0..3 m, no rotation
      (the reproduce report relies on it).
    * Other spatial robots (``3R3T``, ``3T``): a vertical line through the centre
      of the frame box (:func:`cablerobot.model.plausibility.frame_box`), zero
      rotation, from 10 % above the bottom of the box to 10 % below its top. A
      suspended robot (:func:`cablerobot.analysis.workspace_grid.suspended_frame`: its box
      is lower than a quarter of its smaller width, all anchors at about one height) hangs
      below its anchors: the line then spans the width below the top of the box (not below z = 0
      when the anchors are above z = 0), again 10 % inside both ends.
    * Planar robots (``1R2T``, ``2T``): a line across the box through its centre,
      perpendicular to gravity (along x unless gravity points along x), zero
      rotation, 10 % inside the box at both ends.

    Positions are rounded to 1 mm.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    DefaultPath

    Raises
    ------
    ModelError
        If the frame anchors span no width along the path's axis (all on one point or line).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> p = default_path(load_robot("copacabana"))
    >>> p.start.tolist(), p.end.tolist()
    ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 3.0, 0.0, 0.0, 0.0])
    >>> p = default_path(load_robot("planar4"))
    >>> p.start.tolist(), p.end.tolist()
    ([-0.8, 0.0, 0.0], [0.8, 0.0, 0.0])
    """
    from cablerobot.analysis.workspace_grid import suspended_frame
    from cablerobot.model.plausibility import frame_box

    if _is_bundled_copacabana(robot):
        return DefaultPath(np.zeros(6), np.array([0.0, 0.0, 3.0, 0.0, 0.0, 0.0]),
                           "the paper's path on copacabana: x = y = 0, z = 0..3 m, no rotation")
    lo, hi = frame_box(robot)
    centre, ext = 0.5 * (lo + hi), hi - lo
    spatial = 2 in robot.pose_indices
    note = ""
    if spatial:
        axis = 2
        a, b = float(lo[2]), float(hi[2])
        if suspended_frame(robot):  # the same test as the workspace's default grid
            width = float(min(ext[0], ext[1]))
            a = float(hi[2]) - width
            if lo[2] >= 0.0 > a:
                a = 0.0
            note = (f"; a suspended robot (frame box z = {lo[2]:.4g}..{hi[2]:.4g} m, flat against its "
                    f"width {width:.4g} m): the line runs below the anchors, z = {a:.4g}..{b:.4g} m "
                    "before the inset")
        kind = "vertical line through the frame box centre"
    else:
        g = np.abs(np.asarray(robot.gravity, dtype=float)[:2])
        axis = 1 if g[0] > g[1] else 0
        a, b = float(lo[axis]), float(hi[axis])
        kind = "line across the frame box through its centre, perpendicular to gravity"
    if not b > a:
        raise ModelError(f"robot {robot.name!r}: the frame anchors span no width along "
                         f"{_FULL_NAMES[axis]} ({a:g}..{b:g} m), so no default path can be derived; "
                         "give --from and --to")
    inset = DEFAULT_PATH_INSET * (b - a)
    full_start = np.zeros(6)
    full_start[:3] = centre
    full_end = full_start.copy()
    full_start[axis], full_end[axis] = a + inset, b - inset
    idx = list(robot.pose_indices)
    start, end = np.round(full_start[idx], 3) + 0.0, np.round(full_end[idx], 3) + 0.0  # mm; no -0.0
    fixed = ", ".join(f"{_FULL_NAMES[k]} = {full_start[k]:.4g}" for k in range(3)
                      if k in idx and k != axis)
    text = (f"{kind} ({fixed} m), {_FULL_NAMES[axis]} = {start[idx.index(axis)]:.4g}.."
            f"{end[idx.index(axis)]:.4g} m ({100 * DEFAULT_PATH_INSET:g} % inside the box at both ends), "
            f"no rotation{note}")
    return DefaultPath(start, end, text, suspended=bool(note))


def default_step(start: Sequence[float], end: Sequence[float], max_poses: int = DEFAULT_MAX_POSES) -> float:
    """Default step of a path: :data:`DEFAULT_STEP` (1 mm), coarser if the path would get more poses.

    Parameters
    ----------
    start, end : (pose_size,) array_like
        End poses (m, rad).
    max_poses : int
        Largest number of poses the default step gives.

    Returns
    -------
    float
        ``max(DEFAULT_STEP, span / (max_poses - 1))``, ``span`` the largest change of a pose component.

    Examples
    --------
    >>> default_step([0, 0, 0], [0, 0, 3.0]), default_step([0, 0, 0], [0, 0, 6.0])
    (0.001, 0.002)
    """
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    if a.shape != b.shape or a.size == 0:  # path_poses names the problem
        return DEFAULT_STEP
    span = float(np.max(np.abs(b - a)))
    return max(DEFAULT_STEP, span / (max_poses - 1)) if math.isfinite(span) else DEFAULT_STEP


def _pose_names(robot: Robot) -> tuple[str, ...]:
    names = tuple(_FULL_NAMES[i] for i in robot.pose_indices)
    if robot.motion_pattern == "1R2T":
        names = tuple("phi" if n == "gamma" else n for n in names)
    return names


def path_poses(robot: Robot, start: Sequence[float], end: Sequence[float], step: float) -> np.ndarray:
    """Poses on the straight line from ``start`` to ``end``.

    Parameters
    ----------
    robot : Robot
    start, end : (pose_size,) array_like
        End poses in the robot's convention (m, rad).
    step : float
        Largest change of any pose component between neighbouring poses (m or rad).

    Returns
    -------
    (P, pose_size) ndarray
        ``P = ceil(max_j |end_j - start_j| / step) + 1`` poses, ``start`` and ``end`` included.

    Raises
    ------
    ValueError
        On a wrong shape, non-finite values, ``step <= 0``, equal end poses or more than
        :data:`MAX_PATH_POSES` poses.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> path_poses(load_robot("copacabana"), [0, 0, 0, 0, 0, 0], [0, 0, 3, 0, 0, 0], 0.001).shape
    (3001, 6)
    """
    size = robot.pose_size
    a = np.asarray(start, dtype=float)
    b = np.asarray(end, dtype=float)
    for name, v in (("start", a), ("end", b)):
        if v.shape != (size,):
            raise ValueError(f"{name} pose must have {size} components for robot {robot.name!r}, "
                             f"got shape {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{name} pose must be finite, got {v.tolist()}")
    if not (math.isfinite(step) and step > 0.0):
        raise ValueError(f"step must be a positive number (m or rad), got {step}")
    span = float(np.max(np.abs(b - a)))
    if span == 0.0:
        raise ValueError("start and end pose are equal: the path is empty")
    k = math.ceil(span / step - 1e-9)
    if k + 1 > MAX_PATH_POSES:
        raise ValueError(f"step {step} gives {k + 1} poses, more than the limit {MAX_PATH_POSES}")
    t = np.linspace(0.0, 1.0, k + 1)
    return a + t[:, None] * (b - a)


def _kinematics_status(robot: Robot, poses: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Per pose: is the pulley kinematics defined, and if not, why (messages without batch indices)."""
    try:
        cable_geometry(robot, poses)
    except PoseError:
        pass
    else:
        return np.ones(len(poses), dtype=bool), [""] * len(poses)
    ok = np.ones(len(poses), dtype=bool)
    msgs = [""] * len(poses)
    for k, pose in enumerate(poses):
        try:
            cable_geometry(robot, pose)
        except PoseError as exc:
            ok[k] = False
            msgs[k] = str(exc)
    return ok, msgs


def _rank_ratio(AT: np.ndarray) -> np.ndarray:
    """``sigma_min / sigma_max`` of every ``A^T`` ``(..., n, m)`` (0 for a zero matrix)."""
    s = np.linalg.svd(AT, compute_uv=False)
    smax = s[..., 0]
    return np.where(smax > 0.0, s[..., -1] / np.where(smax > 0.0, smax, 1.0), 0.0)


def _singular_message(ratio: float, rank_tol: float) -> str:
    return (f"structure matrix A^T is rank deficient: sigma_min / sigma_max = {ratio:.3g} <= rank_tol = "
            f"{rank_tol:g} (singular pose: the cables cannot balance every wrench)")


def _strip_batch_index(msg: str) -> str:
    """A statics message without its ``at batch index (...)`` (an index into a chunk, not the path)."""
    import re

    return re.sub(r"\s*at batch index \([0-9, ]*\)", "", msg)


def check_path_study_options(
    robot: Robot,
    etas: Sequence[float],
    f_min: float | None,
    f_max: float | None,
    payload_mass: float,
    methods: Sequence[str],
    cobyla_every: int,
    slsqp_every: int,
    every: Mapping[str, int] | None = None,
    method_options: Mapping[str, Mapping[str, Any]] | None = None,
) -> tuple[tuple[float, ...], float, float, tuple[str, ...]]:
    """Check the options of :func:`run_path_study` before any work (ValueError naming the option).

    Returns
    -------
    etas : tuple of float
    f_min, f_max : float, N
        The limits used.
    methods : tuple of str
    """
    etas_t = tuple(float(e) for e in etas)
    if not etas_t:
        raise ValueError("etas must hold at least one value in [0, 1]")
    for e in etas_t:
        if not (math.isfinite(e) and 0.0 <= e <= 1.0):
            raise ValueError(f"eta must lie in [0, 1], got {e}")
    if len(set(etas_t)) != len(etas_t):
        raise ValueError(f"etas must be distinct, got {list(etas_t)}")
    lo = float(np.min(robot.f_min)) if f_min is None else float(f_min)
    hi = float(np.max(robot.f_max)) if f_max is None else float(f_max)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo < hi):
        raise ValueError(f"force limits must satisfy 0 <= f_min < f_max (N), got f_min={lo}, f_max={hi}")
    if not (math.isfinite(payload_mass) and payload_mass >= 0.0):
        raise ValueError(f"payload_mass must be >= 0 kg, got {payload_mass}")
    meths = tuple(str(m) for m in methods)
    if not meths:
        raise ValueError(f"methods must name at least one of {list(STUDY_METHODS)}")
    for m in meths:
        if m not in STUDY_METHODS:
            raise ValueError(f"unknown method {m!r}; choose from {','.join(STUDY_METHODS)}")
    if len(set(meths)) != len(meths):
        raise ValueError(f"methods must be distinct: a method is named twice in {','.join(meths)}")
    if "barycentre" in meths and robot.m - robot.n != 2:
        raise ValueError(f"method barycentre needs redundancy 2 (a feasible polygon); robot {robot.name!r} "
                         f"has m = {robot.m} cables, n = {robot.n}, redundancy {robot.m - robot.n}")
    checks = [("cobyla_every", cobyla_every), ("slsqp_every", slsqp_every)]
    for m, v in dict(every or {}).items():
        if m not in STUDY_METHODS:
            raise ValueError(f"every: unknown method {m!r}; choose from {','.join(STUDY_METHODS)}")
        checks.append((f"every[{m!r}]", v))
    for name, v in checks:
        if isinstance(v, bool) or not isinstance(v, (int, np.integer, float)) or int(v) != v or v < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {v}")
    for m in dict(method_options or {}):
        if m not in STUDY_METHODS or m in PATH_METHODS:
            raise ValueError(f"method_options: {m!r} is not one of {list(STUDY_METHODS[len(PATH_METHODS):])}")
    return etas_t, lo, hi, meths


def _chunk_size(method: str) -> int:
    return {"slsqp": 50, "cobyla": 5}.get(method, 1000)


def _warn_outside(robot: Robot, poses: np.ndarray, outside: np.ndarray) -> None:
    from cablerobot.model.plausibility import pose_box

    k = np.flatnonzero(outside)
    lo, hi = pose_box(robot)
    box = " x ".join(f"[{a:.4g}, {b:.4g}]" for j, (a, b) in enumerate(zip(lo, hi, strict=True))
                     if j in robot.pose_indices)
    warnings.warn(
        f"path of robot {robot.name!r} leaves its frame box {box} m (frame anchors' bounding box; below the "
        "anchors for a suspended robot): "
        f"{len(k)} of {len(poses)} poses outside, pose {k[0]} to pose {k[-1]} (poses numbered from 0 along "
        "the path); check the units and the end poses",
        UserWarning, stacklevel=3,
    )


def run_path_study(
    robot: Robot,
    start: Sequence[float] | None = None,
    end: Sequence[float] | None = None,
    step: float | None = None,
    etas: Sequence[float] = (0.2, 0.5, 0.8),
    f_min: float | None = None,
    f_max: float | None = None,
    payload_mass: float = 0.0,
    methods: Sequence[str] = PATH_METHODS,
    cobyla_every: int = 100,
    slsqp_every: int = 1,
    progress: ProgressFn | None = None,
    *,
    check_frame_box: bool = True,
    every: Mapping[str, int] | None = None,
    method_options: Mapping[str, Mapping[str, Any]] | None = None,
) -> PathStudyResult:
    """Force distributions of every method along a straight path.

    Parameters
    ----------
    robot : Robot
    start, end : (pose_size,) array_like, optional
        End poses of the path (m, rad); the paper: ``[0, 0, 0, 0, 0, 0]`` to ``[0, 0, 3, 0, 0, 0]``.
        Default (both omitted): :func:`default_path`.
    step : float, optional
        Largest change of a pose component between neighbouring poses (m or rad); default
        :func:`default_step` (1 mm, coarser on paths over 3 m).
    etas : sequence of float
        Preload parameters in [0, 1] for the adaptive methods.
    f_min, f_max : float, optional
        Force limits, N (default: the robot's, [50, 700] N for the bundled copacabana as in the paper).
    payload_mass : float
        Payload at the platform's centre of gravity, kg.
    methods : sequence of str
        Any of :data:`STUDY_METHODS` (default: the paper's, :data:`PATH_METHODS`).
    cobyla_every, slsqp_every : int
        Solve COBYLA / SLSQP only at path indices ``0, every, 2 every, ...``.
    progress : callable, optional
        ``progress(items, total, desc)`` wrapping an iterable (e.g. a tqdm bar), called once.
    check_frame_box : bool
        Warn (one :class:`UserWarning`) if the path leaves the frame box; the count is in
        ``outside_frame_box`` either way.
    every : mapping of str to int, optional
        Subsampling per method (e.g. ``{"dykstra": 10}``); overrides ``cobyla_every`` /
        ``slsqp_every`` for those methods.
    method_options : mapping of str to mapping, optional
        Options passed to :func:`cablerobot.force_distribution` per method outside
        :data:`PATH_METHODS` (e.g. ``{"p_norm": {"p": 3}}``).

    Returns
    -------
    PathStudyResult
        Poses that cannot be solved (pulley kinematics undefined, rank-deficient ``A^T``)
        carry a status instead of stopping the study.

    Warns
    -----
    UserWarning
        One line each: the path leaves the frame box; the robot has no redundancy (``m = n``),
        so an eta cannot change the forces on it.

    Raises
    ------
    ValueError
        On invalid options (see :func:`path_poses`; etas outside [0, 1], bad limits,
        unknown methods, ``barycentre`` on a robot whose redundancy is not 2, negative payload,
        ``*_every < 1``, only one of ``start``/``end``).
    ModelError
        A bad value in ``method_options`` (from :func:`cablerobot.force_distribution`).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> res = run_path_study(load_robot("copacabana"), [0, 0, 1, 0, 0, 0], [0, 0, 1.2, 0, 0, 0],
    ...                      step=0.1, methods=("exact", "cf"))
    >>> res.n_poses, [s.label for s in res.series]
    (3, ['exact eta=0.2', 'exact eta=0.5', 'exact eta=0.8', 'cf'])
    """
    from cablerobot.model.plausibility import poses_outside_frame_box
    from cablerobot.statics import (
        RANK_TOL,
        closed_form_forces,
        eta_has_effect,
        gravity_wrench,
        preload_forces,
    )

    etas_t, lo, hi, meths = check_path_study_options(
        robot, etas, f_min, f_max, payload_mass, methods, cobyla_every, slsqp_every, every, method_options
    )
    from cablerobot.statics.distributions import force_distribution

    m_opts = {k: dict(v) for k, v in dict(method_options or {}).items()}
    path_note, suspended = "", False
    if start is None and end is None:
        dp = default_path(robot)
        start, end, path_note, suspended = dp.start, dp.end, dp.description, dp.suspended
    elif start is None or end is None:
        raise ValueError("give both start and end poses, or neither (the robot's default path)")
    if step is None:
        step = default_step(start, end)
    poses = path_poses(robot, start, end, step)
    n_poses = len(poses)
    outside = np.asarray(poses_outside_frame_box(robot, poses), dtype=bool)
    if check_frame_box and outside.any():
        _warn_outside(robot, poses, outside)
    has_effect = eta_has_effect(robot)
    if not has_effect and any(m in ETA_METHODS for m in meths):
        warnings.warn(
            f"robot {robot.name!r} has no redundancy (m = n = {robot.m}): an eta cannot change the forces on "
            f"this robot; every eta ({', '.join(f'{e:g}' for e in etas_t)}) and every method gives the "
            "unique distribution A^-T w_c",
            UserWarning, stacklevel=2,
        )
    kin_ok, msgs = _kinematics_status(robot, poses)
    status = np.where(kin_ok, "ok", "kinematics").astype("<U10")
    varying = np.flatnonzero(np.abs(poses[-1] - poses[0]) > 0.0)
    if len(varying) == 1:
        axis_name = _pose_names(robot)[int(varying[0])]
        # rounded to 12 decimals so that summaries read z = 2.959, not 2.9589999999999996
        axis_values = np.round(poses[:, int(varying[0])], 12)
    else:
        axis_name = "s"
        axis_values = np.linspace(0.0, 1.0, n_poses)
    actual_step = round(float(np.max(np.abs(poses[-1] - poses[0]))) / max(n_poses - 1, 1), 15)

    w_all = np.zeros((n_poses, robot.n))
    AT_all = np.zeros((n_poses, robot.n, robot.m))
    t0 = time.perf_counter()
    kin_idx = np.flatnonzero(kin_ok)
    if len(kin_idx):
        AT_all[kin_idx] = structure_matrix(robot, poses[kin_idx])
        w_all[kin_idx] = gravity_wrench(robot, poses[kin_idx], payload_mass=payload_mass)
        # singular poses, by the SVD criterion the statics use (the strictest of their rank tests)
        ratio = _rank_ratio(AT_all[kin_idx])
        for k, r in zip(kin_idx[ratio <= RANK_TOL], ratio[ratio <= RANK_TOL], strict=True):
            status[k] = "singular"
            msgs[k] = _singular_message(float(r), RANK_TOL)
    kin_seconds = time.perf_counter() - t0
    valid_idx = np.flatnonzero(status == "ok")

    every_of = {"cobyla": int(cobyla_every), "slsqp": int(slsqp_every),
                **{k: int(v) for k, v in dict(every or {}).items()}}
    plan: list[tuple[str, float | None, int]] = []
    for meth in meths:
        if meth in ETA_METHODS:
            plan.extend((meth, e, every_of.get(meth, 1)) for e in etas_t)
        else:
            plan.append((meth, None, every_of.get(meth, 1)))

    tasks: list[tuple[int, np.ndarray]] = []
    for j, (meth, _eta, ev) in enumerate(plan):
        idx = valid_idx[valid_idx % ev == 0]
        size = _chunk_size(meth)
        tasks.extend((j, idx[a : a + size]) for a in range(0, len(idx), size))
    it: Iterable[tuple[int, np.ndarray]] = tasks
    if progress is not None:
        it = progress(tasks, len(tasks), "path study")

    def solve(meth: str, eta: float | None, chunk: np.ndarray) -> Any:
        if meth in ETA_METHODS:
            return preload_forces(robot, None, w_all[chunk], eta, f_min=lo, f_max=hi, method=meth,
                                  AT=AT_all[chunk])
        if meth in ("cf", "icf"):
            return closed_form_forces(robot, None, w_all[chunk], f_min=lo, f_max=hi,
                                      improved=(meth == "icf"), AT=AT_all[chunk])
        return force_distribution(robot, None, w_all[chunk], meth, f_min=lo, f_max=hi, AT=AT_all[chunk],
                                  **m_opts.get(meth, {}))

    late_bad: dict[int, str] = {}  # poses a solver still found singular: path index -> message

    def solve_safe(meth: str, eta: float | None, chunk: np.ndarray) -> list[tuple[np.ndarray, Any]]:
        """Solve a chunk; if a pose in it is singular after all, pose by pose (it is left out)."""
        try:
            return [(chunk, solve(meth, eta, chunk))]
        except PoseError:
            out = []
            for k in chunk:
                try:
                    out.append((np.array([k]), solve(meth, eta, np.array([k]))))
                except PoseError as exc:
                    late_bad.setdefault(int(k), _strip_batch_index(str(exc)))
            return out

    # one untimed solve per method first, so that JIT compilation is not counted as solve time
    if len(valid_idx):
        for meth in meths:
            solve_safe(meth, etas_t[0] if meth in ETA_METHODS else None, valid_idx[:2])

    parts: list[list[tuple[np.ndarray, Any]]] = [[] for _ in plan]
    seconds = [0.0] * len(plan)
    for j, chunk in it:
        meth, eta, _ev = plan[j]
        t0 = time.perf_counter()
        parts[j].extend(solve_safe(meth, eta, chunk))
        seconds[j] += time.perf_counter() - t0
    for k, msg in late_bad.items():
        status[k], msgs[k] = "singular", msg
    drop = np.array(sorted(late_bad), dtype=int)

    series = []
    for j, (meth, eta, ev) in enumerate(plan):
        if parts[j]:
            idx = np.concatenate([c for c, _ in parts[j]])
            forces = np.concatenate([np.asarray(r.forces, dtype=float).reshape(len(c), robot.m)
                                     for c, r in parts[j]])
            feas = np.concatenate([_per_pose(r.feasible, len(c), bool) for c, r in parts[j]])
            stat = np.concatenate([_per_pose(np.asarray(r.status).astype(str), len(c), None)
                                   for c, r in parts[j]])
            viol = np.concatenate([_per_pose(_violation(r), len(c), float) for c, r in parts[j]])
            keep = ~np.isin(idx, drop)
            idx, forces, feas, stat, viol = idx[keep], forces[keep], feas[keep], stat[keep], viol[keep]
            resid = np.abs(np.einsum("knm,km->kn", AT_all[idx], forces) - w_all[idx]).max(axis=-1)
            marg = np.minimum(forces - lo, hi - forces).min(axis=-1)
        else:
            idx = np.zeros(0, dtype=int)
            forces = np.zeros((0, robot.m))
            feas = np.zeros(0, dtype=bool)
            stat = np.zeros(0, dtype=str)
            viol = np.zeros(0)
            resid = np.zeros(0)
            marg = np.zeros(0)
        if forces.shape != (len(idx), robot.m) or not np.all(np.isfinite(forces)):
            raise RuntimeError(f"{meth} returned forces of shape {forces.shape} or non-finite values "
                               f"for {len(idx)} poses")
        series.append(PathSeries(meth, eta, idx.astype(int), forces, feas.copy(), stat.copy(), viol.copy(),
                                 seconds[j], ev, resid, marg))
    return PathStudyResult(
        robot_name=robot.name,
        m=robot.m,
        poses=poses,
        axis_name=axis_name,
        axis_values=axis_values,
        step=actual_step,
        pose_status=status,
        pose_messages=tuple(msgs),
        f_min=lo,
        f_max=hi,
        etas=etas_t,
        payload_mass=float(payload_mass),
        series=tuple(series),
        cable_labels=tuple(robot.cable_label(i) for i in range(robot.m)),
        eta_has_effect=has_effect,
        outside_frame_box=outside,
        options={"methods": list(meths), "cobyla_every": int(cobyla_every), "slsqp_every": int(slsqp_every),
                 **({"every": {k: int(v) for k, v in dict(every).items()}} if every else {}),
                 **({"method_options": m_opts} if m_opts else {}),
                 "pose_names": list(_pose_names(robot)), "motion_pattern": robot.motion_pattern,
                 "n": robot.n, "path": path_note or "given start and end poses",
                 "default_path": bool(path_note), "suspended_default_path": suspended,
                 "kinematics_seconds_per_pose": kin_seconds / max(len(kin_idx), 1)},
    )


def _violation(r: Any) -> np.ndarray:
    """Largest limit violation per pose (0 where feasible) of a preload or distribution result."""
    if hasattr(r, "violation"):
        return np.asarray(r.violation, dtype=float)
    margin = np.asarray(r.margin, dtype=float)
    return np.where(np.asarray(r.feasible, dtype=bool), 0.0, np.maximum(-margin, 0.0))


def _per_pose(values: Any, n: int, dtype: Any) -> np.ndarray:
    """A result field as a ``(n,)`` array (a scalar field is broadcast)."""
    a = np.asarray(values) if dtype is None else np.asarray(values, dtype=dtype)
    return np.broadcast_to(a.reshape(-1) if a.size == n else a, (n,))
