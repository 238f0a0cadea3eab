"""Time-optimal path parameterisation under cable limits, with the preload (issue 21, item 3).

A geometric path ``y(s)``, ``s in [s_0, s_N]``, is given at the grid points ``s_0 < ... < s_N`` with
``y'(s_i)`` and ``y''(s_i)``. Along it (:func:`cablerobot.statics.dynamics.path_dynamics`)
``w_c = m(s) s_ddot + c(s) s_dot^2 + g(s)``, the cable speeds are ``l_dot = l'(s) s_dot`` and the
cable accelerations ``l_ddot = l'(s) s_ddot + l''(s) s_dot^2``. In the variables ``u = s_ddot``,
``x = s_dot^2`` (and the cable forces ``f``) every limit is linear, per grid point ``i``:

* forces: ``A^T(s_i) f = m_i u + c_i x + g_i`` with ``f_min + margin <= f <= f_max - margin``
  (a distribution exists);
* APC variant (``eta`` given): the exact preload distribution of :func:`cablerobot.preload_forces`
  at ``eta`` stays within ``[f_min + margin, f_max - margin]``. For ``margin > 0`` that holds iff the
  affine projection ``f_aff = f_ref + A^{T+}(w_c - A^T f_ref)`` lies there (a projection strictly
  inside the box has no active limit, so it is ``f_aff``; conversely ``f_aff`` inside is the
  projection), and ``f_aff`` is affine in ``(u, x)``: a linear constraint, no bisection needed;
* cable speed: ``x <= (v_max,j / |l'_j(s_i)|)^2`` with ``v_max = omega_max R_D / i_G`` from the
  robot's drive data (``motor_speed_max``, ``drum_radii``, ``gear_ratios``);
* drive torque: ``|J_m k l_ddot_j - f_j / k| <= tau_max,j`` with ``k = i_G / R_D`` (motor side, the
  plant's ``J_m domega/dt = tau + f R_D / i_G``; guidance friction neglected).

Discretisation (TOPP-RA, Pham and Pham 2018, "collocation"): ``u_i`` is constant on
``[s_i, s_{i+1}]``, so ``x`` is linear there, ``x_{i+1} = x_i + 2 (s_{i+1} - s_i) u_i``; the
constraints are imposed at the grid points on ``(u_i, x_i)`` only (between them the timing is
interpolated, see :func:`timing_violations`, and may exceed a limit by a discretisation error that
vanishes with the grid step). Backward pass: the controllable sets ``K_i = [lo_i, hi_i]`` of ``x_i``
(two LPs per point, HiGHS through :func:`scipy.optimize.linprog`) from ``K_N = {x_end}``; forward
pass: greedily the largest ``u_i`` with ``x_i + 2 Delta_i u_i in K_{i+1}`` from ``x_0 = x_start``
(one LP per point). Times: ``t_{i+1} = t_i + 2 Delta_i / (s_dot_i + s_dot_{i+1})``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.optimize import linprog

from cablerobot.errors import InfeasibleError
from cablerobot.kinematics.inverse import cable_geometry, structure_matrix_from_geometry
from cablerobot.model.robot import Robot
from cablerobot.statics.dynamics import cable_accelerations, cable_velocities, path_dynamics
from cablerobot.statics.feasibility import force_distribution_exists
from cablerobot.statics.preload import preload_forces

__all__ = ["PathConstraints", "TimingCheck", "ToppResult", "time_optimal_timing", "timing_violations"]

#: relative tolerance of the LPs' bounds when a forward step sits on a controllable set's boundary
_REL = 1e-7


@dataclass(frozen=True)
class ToppResult:
    """A time-optimal timing of a path.

    Attributes
    ----------
    s : (N+1,) ndarray
        Grid of the path parameter.
    t : (N+1,) ndarray, s
        Time at each grid point (``t[0] = 0``); ``duration = t[-1]``.
    s_dot : (N+1,) ndarray, 1/s
    s_ddot : (N,) ndarray, 1/s^2
        Constant on ``[s_i, s_{i+1}]``.
    controllable : (N+1, 2) ndarray, 1/s^2
        ``[lo_i, hi_i]`` of ``x = s_dot^2`` from the backward pass.
    active : tuple of str, length N+1
        The limit that decides ``s_ddot`` at each point (``"f_max cable 3"``, ``"f_min cable 5"``,
        ``"speed cable 2"``, ``"torque cable 1"``; ``"brake: ..."`` when the point is on the braking
        curve (the step is limited by the controllable set ahead; the label names the limit of the
        strongest deceleration at the point); ``"end"`` at the last point).
    forces : (N+1, m) ndarray, N
        A distribution at each point (APC variant: the preload distribution).
    """

    s: np.ndarray
    t: np.ndarray
    s_dot: np.ndarray
    s_ddot: np.ndarray
    controllable: np.ndarray
    active: tuple[str, ...]
    forces: np.ndarray

    @property
    def duration(self) -> float:
        """Total time (s)."""
        return float(self.t[-1])


class PathConstraints:
    """The linear constraints of the timing at the grid points of a path (see the module docstring).

    Parameters
    ----------
    robot : Robot
    s : (N+1,) array_like
        Strictly increasing path parameter.
    poses, dposes_ds, d2poses_ds2 : (N+1, robot.pose_size) array_like
        ``y(s_i)``, ``y'(s_i)``, ``y''(s_i)``.
    eta : float or (N+1,) array_like, optional
        APC variant: preload level (schedule along ``s``); None: any distribution.
    margin : float, N
        Distance kept from both force limits (>= 0; the APC variant needs > 0 for its exactness).
    f_min, f_max : (m,) array_like, N, optional
        Force limits; default the robot's.
    speed_limits, torque_limits : bool
        Include the drives' cable speed and torque limits.
    payload_mass, payload_cog, payload_inertia, applied
        As :func:`cablerobot.statics.dynamics.dynamic_wrench`.
    """

    def __init__(
        self,
        robot: Robot,
        s: np.ndarray,
        poses: np.ndarray,
        dposes_ds: np.ndarray,
        d2poses_ds2: np.ndarray,
        *,
        eta: float | np.ndarray | None = None,
        margin: float = 0.0,
        f_min: np.ndarray | None = None,
        f_max: np.ndarray | None = None,
        speed_limits: bool = True,
        torque_limits: bool = True,
        payload_mass: float = 0.0,
        payload_cog: np.ndarray | None = None,
        payload_inertia: np.ndarray | None = None,
        applied: np.ndarray | None = None,
    ) -> None:
        s = np.asarray(s, dtype=float)
        if s.ndim != 1 or s.size < 2 or np.any(np.diff(s) <= 0.0):
            raise ValueError("`s` must be a strictly increasing 1-D grid with at least 2 points")
        k = robot.pose_size
        arrs = [np.asarray(a, dtype=float) for a in (poses, dposes_ds, d2poses_ds2)]
        for a, name in zip(arrs, ("poses", "dposes_ds", "d2poses_ds2"), strict=True):
            if a.shape != (s.size, k):
                raise ValueError(f"Expected `{name}` with shape ({s.size}, {k}), got {a.shape}")
        if not margin >= 0.0:
            raise ValueError(f"margin must be >= 0 N, got {margin!r}")
        self.robot, self.s = robot, s
        self.poses, self.d1, self.d2 = arrs
        m = robot.m
        self.f_lo = np.broadcast_to(robot.f_min if f_min is None else np.asarray(f_min, float), (m,)) + margin
        self.f_hi = np.broadcast_to(robot.f_max if f_max is None else np.asarray(f_max, float), (m,)) - margin
        if np.any(self.f_lo >= self.f_hi):
            raise ValueError("the margin leaves no force range: f_min + margin >= f_max - margin")
        self.margin = float(margin)
        pd = path_dynamics(robot, *arrs, payload_mass=payload_mass, payload_cog=payload_cog,
                           payload_inertia=payload_inertia, applied=applied)
        self.m_s, self.c_s, self.g_s = pd
        self.AT = structure_matrix_from_geometry(robot, cable_geometry(robot, arrs[0]))
        self.l1 = cable_velocities(robot, arrs[0], arrs[1])  # dl/ds
        self.l2 = cable_accelerations(robot, arrs[0], arrs[1], arrs[2])  # d2l/ds2
        self.eta = None if eta is None else np.broadcast_to(np.asarray(eta, dtype=float), s.shape)
        if self.eta is not None:
            if np.any((self.eta < 0.0) | (self.eta > 1.0)):
                raise ValueError("eta must lie in [0, 1]")
            e = self.eta[:, None]
            fmin0, fmax0 = self.f_lo - margin, self.f_hi + margin
            self.f_ref = e * fmax0 + (1.0 - e) * fmin0
            self.P = np.linalg.pinv(self.AT)  # (N+1, m, n)
        self.speed_limits, self.torque_limits = speed_limits, torque_limits
        self.v_max = robot.motor_speed_max * robot.drum_radii / robot.gear_ratios  # m/s of cable
        self.k = robot.gear_ratios / robot.drum_radii  # rad of motor per m of cable
        with np.errstate(divide="ignore"):
            xs = np.where(np.abs(self.l1) > 0.0, (self.v_max / np.abs(self.l1)) ** 2, np.inf)
        self.x_speed_cable = np.argmin(xs, axis=1)
        self.x_speed = xs.min(axis=1) if speed_limits else np.full(s.size, np.inf)

    @property
    def N(self) -> int:
        """Number of intervals."""
        return self.s.size - 1

    def _lp(self, i: int, c: np.ndarray, x_bounds: tuple[float, float | None],
            nxt: tuple[float, float, float] | None, u_fixed: float | None = None) -> object:
        """One LP at grid point ``i`` over ``z = (u, x, f)``; ``nxt = (2 Delta, lo, hi)`` adds
        ``lo <= x + 2 Delta u <= hi``."""
        robot, m = self.robot, self.robot.m
        if self.eta is None:
            A_eq = np.hstack([-self.m_s[i][:, None], -self.c_s[i][:, None], self.AT[i]])
            b_eq = self.g_s[i]
        else:
            P, fr = self.P[i], self.f_ref[i]
            A_eq = np.hstack([-(P @ self.m_s[i])[:, None], -(P @ self.c_s[i])[:, None], np.eye(m)])
            b_eq = fr + P @ (self.g_s[i] - self.AT[i] @ fr)
        rows, rhs = [], []
        if self.torque_limits:
            J, k = robot.motor_inertias, self.k
            T = np.hstack([(J * k * self.l1[i])[:, None], (J * k * self.l2[i])[:, None], -np.diag(1.0 / k)])
            rows += [T, -T]
            rhs += [robot.motor_torque_max, robot.motor_torque_max]
        if nxt is not None:
            two_d, lo, hi = nxt
            r = np.zeros((2, 2 + m))
            r[0, :2], r[1, :2] = (two_d, 1.0), (-two_d, -1.0)
            rows.append(r)
            rhs.append(np.array([hi, -lo]))
        A_ub = np.vstack(rows) if rows else None
        b_ub = np.concatenate(rhs) if rhs else None
        u_b = (None, None) if u_fixed is None else (u_fixed, u_fixed)
        bounds = [u_b, x_bounds, *zip(self.f_lo, self.f_hi, strict=True)]
        return linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs")

    def x_range(self, i: int, nxt: tuple[float, float, float] | None = None) -> tuple[float, float] | None:
        """``[min, max]`` of ``x`` admissible at point ``i`` (for some ``u``; with ``nxt`` as in the
        backward pass); None if none is."""
        m = self.robot.m
        hi_b = None if not np.isfinite(self.x_speed[i]) else float(self.x_speed[i])
        c = np.zeros(2 + m)
        c[1] = -1.0
        c[1] = 1.0
        r_lo = self._lp(i, c, (0.0, hi_b), nxt)
        if r_lo.status != 0:
            return None
        c[1] = -1.0
        r_hi = self._lp(i, c, (0.0, hi_b), nxt)
        return float(r_lo.x[1]), (float(r_hi.x[1]) if r_hi.status == 0 else np.inf)  # 3: unbounded

    def u_range(self, i: int, x: float) -> tuple[float, float] | None:
        """``[min, max]`` of ``u = s_ddot`` admissible at point ``i`` for ``s_dot^2 = x`` (None: none)."""
        m = self.robot.m
        c = np.zeros(2 + m)
        c[0] = -1.0
        r_hi = self._lp(i, c, (x, x), None)
        c[0] = 1.0
        r_lo = self._lp(i, c, (x, x), None)
        if r_hi.status != 0 or r_lo.status != 0:
            return None
        return float(r_lo.x[0]), float(r_hi.x[0])

    def _label(self, i: int, res: object, x: float) -> str:
        """The binding limit of an LP solution at point ``i`` (largest dual)."""
        robot, m = self.robot, self.robot.m
        if self.speed_limits and x >= self.x_speed[i] * (1.0 - 1e-6):
            return f"speed {robot.cable_label(int(self.x_speed_cable[i]))}"
        pre = "APC " if self.eta is not None else ""
        cands: list[tuple[float, str]] = []
        up, lo = np.abs(res.upper.marginals[2:]), np.abs(res.lower.marginals[2:])
        for j in range(m):
            cands.append((up[j], f"{pre}f_max {robot.cable_label(j)}"))
            cands.append((lo[j], f"{pre}f_min {robot.cable_label(j)}"))
        if self.torque_limits:
            ine = np.abs(res.ineqlin.marginals)
            for j in range(m):
                cands.append((max(ine[j], ine[m + j]), f"torque {robot.cable_label(j)}"))
            if ine.size > 2 * m:
                cands.append((max(ine[2 * m], ine[2 * m + 1]), "ahead"))
        elif res.ineqlin.marginals.size:
            cands.append((float(np.abs(res.ineqlin.marginals).max()), "ahead"))
        val, name = max(cands, key=lambda c: c[0])
        return name if val > 0.0 else "none"


def time_optimal_timing(
    robot: Robot,
    s: np.ndarray,
    poses: np.ndarray,
    dposes_ds: np.ndarray,
    d2poses_ds2: np.ndarray,
    *,
    x_start: float = 0.0,
    x_end: float = 0.0,
    **options: object,
) -> ToppResult:
    """The fastest timing of a path under the cable force (or APC), speed and torque limits.

    Parameters
    ----------
    robot : Robot
    s : (N+1,) array_like
        Grid of the path parameter (strictly increasing).
    poses, dposes_ds, d2poses_ds2 : (N+1, robot.pose_size) array_like
        ``y``, ``dy/ds`` and ``d2y/ds2`` at the grid points.
    x_start, x_end : float, 1/s^2
        ``s_dot^2`` at the start and the end (default: from rest to rest).
    **options
        Of :class:`PathConstraints` (``eta``, ``margin``, ``f_min``, ``f_max``, ``speed_limits``,
        ``torque_limits``, the payload and ``applied``).

    Returns
    -------
    ToppResult

    Raises
    ------
    InfeasibleError
        No timing exists (e.g. the path cannot be held at rest at some point, or ``x_end`` is not
        reachable): the message names the first grid point concerned.

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> s = np.linspace(0.0, 1.0, 21)
    >>> a, b = np.array([0, 0, 0.5, 0, 0, 0]), np.array([0, 0, 1.5, 0, 0, 0])
    >>> y = a + s[:, None] * (b - a)
    >>> res = time_optimal_timing(robot, s, y, np.tile(b - a, (21, 1)), np.zeros((21, 6)))
    >>> bool(0.1 < res.duration < 2.0), res.active[-1]
    (True, 'end')
    """
    pc = options.pop("constraints", None)
    if pc is None:
        pc = PathConstraints(robot, s, poses, dposes_ds, d2poses_ds2, **options)  # type: ignore[arg-type]
    return _solve(pc, float(x_start), float(x_end))


def _solve(pc: PathConstraints, x_start: float, x_end: float) -> ToppResult:
    N, m, s = pc.N, pc.robot.m, pc.s
    ds = np.diff(s)
    K = np.zeros((N + 1, 2))
    for i, xe in ((0, x_start), (N, x_end)):  # a rest before the start / after the end must be holdable
        if xe == 0.0 and pc._lp(i, np.zeros(2 + m), (0.0, 0.0), None, u_fixed=0.0).status != 0:
            raise InfeasibleError(f"time-optimal timing: the platform cannot be held at rest at grid point "
                                  f"{i} (s = {s[i]:g}, pose {pc.poses[i]}) within the limits")
    if pc.u_range(N, x_end) is None:
        raise InfeasibleError(f"time-optimal timing: s_dot^2 = {x_end:g} is not admissible at the end of the "
                              f"path (grid point {N}, s = {s[N]:g})")
    K[N] = (x_end, x_end)
    for i in range(N - 1, -1, -1):
        rng = pc.x_range(i, (2.0 * ds[i], K[i + 1, 0], K[i + 1, 1]))
        if rng is None:
            raise InfeasibleError(f"time-optimal timing: no admissible speed at grid point {i} "
                                  f"(s = {s[i]:g}); the path cannot be held there within the limits")
        K[i] = rng
    if not (K[0, 0] - 1e-9 <= x_start <= K[0, 1] * (1 + _REL) + 1e-12):
        raise InfeasibleError(f"time-optimal timing: s_dot^2 = {x_start:g} at the start is outside the "
                              f"controllable set [{K[0, 0]:g}, {K[0, 1]:g}]")
    x = np.zeros(N + 1)
    u = np.zeros(N)
    f = np.zeros((N + 1, m))
    active: list[str] = []
    x[0] = min(max(x_start, K[0, 0]), K[0, 1])
    c = np.zeros(2 + m)
    c[0] = -1.0
    for i in range(N):
        lo, hi = K[i + 1]
        res = None
        xi = x[i]
        for attempt in range(6):  # a point on the boundary of K_i may miss K_{i+1} by the LPs' tolerance
            res = pc._lp(i, c, (xi, xi), (2.0 * ds[i], lo, hi * (1.0 + _REL * 10**attempt) + 1e-12))
            if res.status == 0:
                break
            xi = x[i] * (1.0 - _REL * 10**attempt)
        if res is None or res.status != 0:
            raise InfeasibleError(f"time-optimal timing: the forward pass found no step at grid point {i} "
                                  f"(s = {s[i]:g}, s_dot^2 = {x[i]:g})")
        x[i] = xi
        u[i] = res.x[0]
        f[i] = res.x[2:]
        x[i + 1] = min(max(x[i] + 2.0 * ds[i] * u[i], 0.0), max(hi, 0.0))
        u[i] = (x[i + 1] - x[i]) / (2.0 * ds[i])
        name = pc._label(i, res, x[i])
        if name == "ahead":  # on the braking curve: name the limit of the strongest deceleration here
            cmin = -c
            rb = pc._lp(i, cmin, (x[i], x[i]), None)
            name = "brake: " + (pc._label(i, rb, x[i]) if rb.status == 0 else "?")
        active.append(name)
    rN = pc._lp(N, np.zeros(2 + m), (x[N], x[N]), None)
    f[N] = rN.x[2:] if rN.status == 0 else np.nan
    active.append("end")
    sd = np.sqrt(np.maximum(x, 0.0))
    dt = 2.0 * ds / np.maximum(sd[:-1] + sd[1:], 1e-300)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    return ToppResult(s.copy(), t, sd, u, K, tuple(active), f)


class TimingCheck(NamedTuple):
    """Limits along a timed path, per evaluated point (see :func:`timing_violations`).

    Attributes
    ----------
    force : (K,) ndarray, N
        Force variant: the smallest achievable largest violation of ``[f_min + margin, f_max -
        margin]`` (negative: the largest distance inside); APC variant: the largest violation of that
        box by the preload distribution at ``eta``.
    speed : (K,) ndarray
        ``max_j |l_dot_j| / v_max,j``.
    torque : (K,) ndarray
        ``max_j |tau_j| / tau_max,j`` with the distribution above (force variant: the least-violation
        distribution, not necessarily the one that minimises the torque).
    """

    force: np.ndarray
    speed: np.ndarray
    torque: np.ndarray


def timing_violations(
    robot: Robot,
    poses: np.ndarray,
    dposes_ds: np.ndarray,
    d2poses_ds2: np.ndarray,
    s_dot: np.ndarray,
    s_ddot: np.ndarray,
    *,
    eta: float | np.ndarray | None = None,
    margin: float = 0.0,
    f_min: np.ndarray | None = None,
    f_max: np.ndarray | None = None,
    payload_mass: float = 0.0,
    payload_cog: np.ndarray | None = None,
    payload_inertia: np.ndarray | None = None,
    applied: np.ndarray | None = None,
) -> TimingCheck:
    """Re-evaluate the limits along a timed path (e.g. densely between the grid points of a timing).

    Parameters
    ----------
    robot : Robot
    poses, dposes_ds, d2poses_ds2 : (K, robot.pose_size) array_like
        Path points and their derivatives in ``s``.
    s_dot, s_ddot : (K,) array_like
        Timing at those points (1/s, 1/s^2).
    eta, margin, f_min, f_max, payload_mass, payload_cog, payload_inertia, applied
        As :class:`PathConstraints`.

    Returns
    -------
    TimingCheck
    """
    m = robot.m
    lo = np.broadcast_to(robot.f_min if f_min is None else np.asarray(f_min, float), (m,))
    hi = np.broadcast_to(robot.f_max if f_max is None else np.asarray(f_max, float), (m,))
    sd = np.asarray(s_dot, dtype=float)
    sdd = np.asarray(s_ddot, dtype=float)
    pd = path_dynamics(robot, poses, dposes_ds, d2poses_ds2, payload_mass=payload_mass,
                       payload_cog=payload_cog, payload_inertia=payload_inertia, applied=applied)
    w = pd.m * sdd[:, None] + pd.c * (sd**2)[:, None] + pd.g
    AT = structure_matrix_from_geometry(robot, cable_geometry(robot, poses))
    if eta is None:
        _, margin_f = force_distribution_exists(AT, w, lo + margin, hi - margin)
        force = -np.asarray(margin_f, dtype=float)
        res = preload_forces(robot, None, w, 0.5, lo + margin, hi - margin, AT=AT)  # least violation
    else:
        res = preload_forces(robot, None, w, np.broadcast_to(np.asarray(eta, float), sd.shape), lo, hi, AT=AT)
        f = np.asarray(res.forces)
        force = np.maximum(f - (hi - margin), (lo + margin) - f).max(axis=-1)
    f = np.asarray(res.forces)
    l1 = cable_velocities(robot, poses, dposes_ds)
    l2 = cable_accelerations(robot, poses, dposes_ds, d2poses_ds2)
    v_max = robot.motor_speed_max * robot.drum_radii / robot.gear_ratios
    speed = (np.abs(l1) * sd[:, None] / v_max).max(axis=-1)
    k = robot.gear_ratios / robot.drum_radii
    tau = robot.motor_inertias * k * (l1 * sdd[:, None] + l2 * (sd**2)[:, None]) - f / k
    torque = (np.abs(tau) / robot.motor_torque_max).max(axis=-1)
    return TimingCheck(force, speed, torque)
