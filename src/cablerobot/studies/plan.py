"""Planning a programmed path: its time-optimal timing under the cable limits, and the forces along a timing.

:func:`time_optimal_trajectory` splits a :class:`~cablerobot.motion.path.Path` at its stops (corners
without a blend, dwells), times each section from rest to rest with
:func:`~cablerobot.statics.topp.time_optimal_timing` (the dynamic wrench of the platform and payload,
the force limits or, with an eta, APC's exact preload inside the limits with a margin, the drives'
speed and torque limits) and joins the sections, with the dwells, into one
:class:`~cablerobot.motion.timed.TimedTrajectory`. :func:`forces_along` evaluates any timed trajectory
densely: the dynamic wrench, the preload distribution at each sample, whether it lies inside the
limits and which cable and limit is closest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cablerobot.errors import InfeasibleError
from cablerobot.model.robot import Robot
from cablerobot.motion.path import Path
from cablerobot.motion.timed import TimedTrajectory
from cablerobot.statics import preload_forces
from cablerobot.statics.dynamics import dynamic_wrench
from cablerobot.statics.topp import ToppResult, time_optimal_timing

__all__ = [
    "DEFAULT_ETA",
    "DEFAULT_POINTS",
    "MAX_ROUNDS",
    "ForcesAlong",
    "PlannedTiming",
    "forces_along",
    "path_sections",
    "time_optimal_trajectory",
]

#: grid points of the time-optimal parameterisation over the path's length (sections get their share)
DEFAULT_POINTS = 300
#: eta of the spans of a program before its first eta (``M100``, ``(ETA e)``, a waypoint's ``eta``)
DEFAULT_ETA = 0.5


def path_sections(path: Path) -> list[tuple[float, float, float]]:
    """The stretches of ``path`` between stops: ``(s_from, s_to, dwell_after)`` each (m, m, s).

    A stop is a joint of spans with ``stop_after`` (a corner without a blend or a dwell); each
    section is timed from rest to rest.
    """
    cuts = [0.0]
    dwells = []
    for j, stop in enumerate(path.stop_after):
        if stop:
            cuts.append(float(path.s_start[j + 1]))
            dwells.append(float(path.dwell_after[j]))
    cuts.append(path.length)
    dwells.append(float(path.dwell_end))
    return [(a, b, d) for a, b, d in zip(cuts[:-1], cuts[1:], dwells, strict=True) if b > a]


@dataclass(frozen=True)
class PlannedTiming:
    """A time-optimal timing of a path, checked densely.

    Attributes
    ----------
    trajectory : TimedTrajectory
    sections : list of ToppResult
        One per section between stops.
    margin : float, N
        The margin the parameterisation kept from the force limits (the one asked for, raised where the
        dense check found the limits crossed between grid points).
    check : ForcesAlong
        The forces at every sample of ``trajectory``.
    rounds : int
        Parameterisations computed (1: the first one passed the dense check).
    share_within_margin : float
        Share of the samples whose forces keep the margin asked for from the limits (the grid points
        do; between them the forces may use the margin, never cross the limits).
    """

    trajectory: TimedTrajectory
    sections: list[ToppResult]
    margin: float
    check: ForcesAlong
    rounds: int
    share_within_margin: float

    @property
    def duration(self) -> float:
        """Total time (s), dwells included."""
        return self.trajectory.duration


#: parameterisations :func:`time_optimal_trajectory` computes at most while the dense check fails
MAX_ROUNDS = 5


def time_optimal_trajectory(
    robot: Robot,
    path: Path,
    *,
    eta: float | None = None,
    margin: float = 5.0,
    points: int = DEFAULT_POINTS,
    payload_mass: float = 0.0,
    payload_cog: np.ndarray | None = None,
    rate_hz: float = 1000.0,
) -> PlannedTiming:
    """The fastest timing of ``path`` on ``robot`` under the cable force, speed and torque limits.

    The limits (with ``margin``) hold at the grid points of the parameterisation (TOPP-RA's collocation:
    ``s_ddot`` constant per interval, the constraints at the grid points); the result is then sampled
    every ``1 / rate_hz`` s by that law and the forces checked at every sample (:func:`forces_along`).
    Between grid points the forces may use up the margin; where they cross a force limit itself
    (curvature, switching accelerations), the margin is raised by the worst crossing plus 1 N and the
    path parameterised again (at most :data:`MAX_ROUNDS` times), so that the returned timing keeps the
    robot's limits at every sample.

    Parameters
    ----------
    robot : Robot
    path : Path
        Of the robot's motion pattern.
    eta : float, optional
        APC variant: the exact preload at this eta stays inside ``[f_min + margin, f_max - margin]``;
        default the path's own eta (G-code ``M100``/``(ETA e)``, waypoint ``eta``; :data:`DEFAULT_ETA`
        before the first) if it has one, else any distribution inside the limits.
    margin : float, N
        Distance kept from both force limits.
    points : int
        Grid points per section (a section of the path's full length gets ``points``; shorter ones
        proportionally fewer, at least 20).
    payload_mass : float, kg
    payload_cog : (3,) array_like, optional
        Payload centre of gravity in platform coordinates (m).
    rate_hz : float, Hz
        Samples of the result, on the path with the parameterisation's own law (``s_ddot`` constant
        between grid points): poses, velocities ``y' s_dot``, accelerations ``y' s_ddot + y'' s_dot^2``.

    Returns
    -------
    PlannedTiming

    Raises
    ------
    InfeasibleError
        A section cannot be timed (e.g. a pose where the platform cannot be held at rest), or the dense
        check still fails after :data:`MAX_ROUNDS` parameterisations.
    """
    if path.motion_pattern != robot.motion_pattern:
        raise ValueError(f"the path is for a {path.motion_pattern} robot, robot {robot.name!r} is "
                         f"{robot.motion_pattern}")
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz must be a positive number, got {rate_hz!r}")
    kept = float(margin)
    for rounds in range(1, MAX_ROUNDS + 1):
        traj, sections = _parameterise(robot, path, eta, kept, points, payload_mass, payload_cog, rate_hz)
        any_distribution = traj.eta is None
        check = forces_along(robot, traj, payload_mass=payload_mass, payload_cog=payload_cog,
                             any_distribution=any_distribution)
        worst = float(check.slack.min(initial=np.inf))
        if worst >= -1e-6:
            planning = forces_along(robot, traj, payload_mass=payload_mass, payload_cog=payload_cog,
                                    margin=margin, any_distribution=any_distribution)
            return PlannedTiming(traj, sections, kept, check, rounds,
                                 float(np.mean(planning.slack >= -1e-6)))
        kept += -worst + 1.0
    raise InfeasibleError(f"the time-optimal timing of the path on robot {robot.name!r} crosses the force "
                          f"limits between grid points by {-worst:.3g} N after {MAX_ROUNDS} rounds (margin "
                          f"{kept:.3g} N); give more --points")


def _parameterise(robot, path, eta, margin, points, payload_mass, payload_cog,
                  rate_hz) -> tuple[TimedTrajectory, list[ToppResult]]:  # fmt: skip
    """One parameterisation of every section, joined and sampled (see :func:`time_optimal_trajectory`)."""
    points = max(2, int(points))
    ts: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    vs: list[np.ndarray] = []
    accs: list[np.ndarray] = []
    es: list[np.ndarray] = []
    results: list[ToppResult] = []
    offset = float(path.dwell_start)
    p = robot.pose_size
    step = 1.0 / float(rate_hz)
    if offset > 0.0:  # a dwell at the start, sampled at the rate
        hold = np.append(np.arange(0.0, offset, step), offset)[:-1]
        ts.append(hold)
        ys.append(np.repeat(path.evaluate(0.0).pose, hold.size, axis=0))
        vs.append(np.zeros((hold.size, p)))
        accs.append(np.zeros((hold.size, p)))
        es.append(np.repeat(_eta_at(path, eta, np.array([0.0])), hold.size))
    for a, b, dwell in path_sections(path):
        n = max(20, round(points * (b - a) / max(path.length, 1e-12)))
        # span joints are grid points on both sides (the point itself evaluates the span after it): the
        # curvature may jump there (a line into an arc, an arc into a line)
        joints = path.s_start[(path.s_start > a) & (path.s_start < b)]
        eps = 1e-6 * (b - a)
        s = np.unique(np.concatenate([np.linspace(a, b, n + 1), joints, joints - eps]))
        s = s[np.concatenate([[True], np.diff(s) > 0.1 * eps])]
        pt = path.evaluate(s)
        schedule = _eta_at(path, eta, s)
        opts = {"margin": margin, "payload_mass": payload_mass, "payload_cog": payload_cog}
        if not np.all(np.isnan(schedule)):
            opts["eta"] = schedule
        res = time_optimal_timing(robot, s, pt.pose, pt.d_ds, pt.d2_ds2, **opts)
        results.append(res)
        # the samples: the grid points, or every step, on the path itself with the parameterisation's own
        # law between grid points (s_ddot constant per interval)
        local = np.arange(0.0, res.duration + 0.5 * step, step)
        local = np.minimum(local, res.duration)
        sk, sdk, sddk = _section_state(res, local)
        pk = path.evaluate(sk)
        t = offset + local
        first = 1 if ts and np.isclose(t[0], ts[-1][-1]) else 0
        ts.append(t[first:])
        ys.append(pk.pose[first:])
        vs.append((pk.d_ds * sdk[:, None])[first:])
        accs.append((pk.d_ds * sddk[:, None] + pk.d2_ds2 * (sdk**2)[:, None])[first:])
        es.append(_eta_at(path, eta, sk)[first:])
        offset = float(t[-1])
        if dwell > 0.0:  # at rest, sampled at the rate
            hold = offset + np.append(np.arange(step, dwell, step), dwell)
            offset += dwell
            ts.append(hold)
            ys.append(np.repeat(pk.pose[-1:], hold.size, axis=0))
            vs.append(np.zeros((hold.size, p)))
            accs.append(np.zeros((hold.size, p)))
            es.append(np.repeat(_eta_at(path, eta, sk[-1:]), hold.size))
    eta_all = np.concatenate(es)
    traj = TimedTrajectory(np.concatenate(ts), np.concatenate(ys), np.concatenate(vs), np.concatenate(accs),
                           eta=None if np.all(np.isnan(eta_all)) else eta_all,
                           motion_pattern=robot.motion_pattern)
    return traj, results


def _section_state(res: ToppResult, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``s``, ``s_dot``, ``s_ddot`` at times ``t`` (from the section's start) of a parameterisation, by its
    own law: ``s_ddot`` constant on each interval between grid points."""
    i = np.clip(np.searchsorted(res.t, t, side="right") - 1, 0, max(res.s_ddot.size - 1, 0))
    tau = t - res.t[i]
    sdd = res.s_ddot[i] if res.s_ddot.size else np.zeros_like(t)
    sd = np.maximum(res.s_dot[i] + sdd * tau, 0.0)
    s = np.minimum(res.s[i] + res.s_dot[i] * tau + 0.5 * sdd * tau**2, res.s[-1])
    at_end = t >= res.t[-1]
    s[at_end], sd[at_end] = res.s[-1], 0.0
    sdd = np.where(at_end, 0.0, sdd)
    return s, sd, sdd


def _eta_at(path: Path, eta: float | None, s: np.ndarray) -> np.ndarray:
    if eta is not None:
        return np.full(s.shape, float(eta))
    own = path.eta(s)
    if own is None:
        return np.full(s.shape, np.nan)
    return np.where(np.isnan(own), DEFAULT_ETA, own)  # spans before the program's first eta


@dataclass(frozen=True)
class ForcesAlong:
    """Cable forces along a timed trajectory (``k`` samples, ``m`` cables).

    Attributes
    ----------
    t : (k,) ndarray, s
    wrench : (k, n) ndarray
        The dynamic wrench ``w_c`` the cables exert.
    forces : (k, m) ndarray, N
        The preload distribution at each sample's eta (0.5 where the trajectory has none).
    feasible : (k,) bool ndarray
        The preload distribution lies within ``[f_min, f_max]`` (the solver's tolerance).
    limiting_cable : (k,) int ndarray
        The cable (from 0) closest to (or furthest beyond) a limit.
    limiting_side : (k,) ndarray of str
        ``"f_min"`` or ``"f_max"``.
    slack : (k,) ndarray, N
        Its distance to that limit (negative: beyond it); with ``any_distribution`` the best distance any
        distribution achieves.
    """

    t: np.ndarray
    wrench: np.ndarray
    forces: np.ndarray
    feasible: np.ndarray
    limiting_cable: np.ndarray
    limiting_side: np.ndarray
    slack: np.ndarray


def forces_along(
    robot: Robot,
    traj: TimedTrajectory,
    *,
    eta: float | None = None,
    payload_mass: float = 0.0,
    payload_cog: np.ndarray | None = None,
    margin: float = 0.0,
    any_distribution: bool = False,
) -> ForcesAlong:
    """The dynamic wrench and the preload distribution at every sample of ``traj``.

    Parameters
    ----------
    robot : Robot
    traj : TimedTrajectory
    eta : float, optional
        Preload parameter (default the trajectory's eta, else 0.5).
    payload_mass : float, kg
    payload_cog : (3,) array_like, optional
    margin : float, N
        ``slack`` is measured to ``[f_min + margin, f_max - margin]`` (APC's planning limits; the
        preload itself is the one at eta over the robot's limits, as the controller computes it).
    any_distribution : bool
        ``slack`` is the largest achievable smallest distance of any distribution to the limits
        (:func:`~cablerobot.statics.feasibility.force_distribution_exists`), not the preload's.

    Returns
    -------
    ForcesAlong
    """
    traj.check_robot(robot)
    w = dynamic_wrench(robot, traj.poses, traj.velocities, traj.accelerations, payload_mass=payload_mass,
                       payload_cog=payload_cog)
    if eta is not None:
        etas = np.full(len(traj), float(eta))
    elif traj.eta is not None:
        etas = np.clip(np.asarray(traj.eta, dtype=float), 0.0, 1.0)
    else:
        etas = np.full(len(traj), 0.5)
    lo_m = np.asarray(robot.f_min, dtype=float) + margin  # APC's planning limits
    hi_m = np.maximum(np.asarray(robot.f_max, dtype=float) - margin, lo_m + 1.0)
    # the preload at eta over the robot's limits (as the controller computes it), measured to the planning
    # limits (as statics.topp plans it)
    res = preload_forces(robot, traj.poses, w, etas)
    f = np.asarray(res.forces, dtype=float)
    lo, hi = np.broadcast_to(lo_m, f.shape), np.broadcast_to(hi_m, f.shape)
    to_min, to_max = f - lo, hi - f
    slack_all = np.minimum(to_min, to_max)
    cable = np.argmin(slack_all, axis=1)
    rows = np.arange(len(f))
    side = np.where(to_min[rows, cable] <= to_max[rows, cable], "f_min", "f_max")
    slack = slack_all[rows, cable]
    # the exact preload may return forces clamped to the limits where none lies inside: the violation counts
    violation = np.broadcast_to(np.asarray(res.violation, dtype=float), slack.shape)
    slack = np.where(violation > 0.0, np.minimum(slack, -violation), slack)
    if any_distribution:
        from cablerobot.kinematics import structure_matrix
        from cablerobot.statics.feasibility import force_distribution_exists

        _, best = force_distribution_exists(structure_matrix(robot, traj.poses), w, lo_m, hi_m)
        slack = np.asarray(best, dtype=float)
    return ForcesAlong(traj.t.copy(), w, f, np.asarray(res.feasible, dtype=bool), cable, side, slack)
