"""Check a handling plan before it runs (issue 19 item 2): forces and drive speeds at every control pose.

:func:`check_plan` puts the scenario's planned trajectory through the statics before the closed-loop
simulation: at every control cycle's target pose, with that cycle's eta and the object as far as it
hangs on the hook then (the load and unload ramps), the exact preload
(:func:`cablerobot.statics.preload_forces`) within the controller's limits (the robot's rules and the
scenario's values: :mod:`cablerobot.control.parameters`), and the cable speeds of the reference
against what the drives can wind (``motor_speed_max R_D / i_G``). It finds

- **errors**: a pose where no force distribution within ``[f_min, f_max]`` holds the platform (the
  cable with the largest violation is named), a singular or invalid pose, a cable faster than its
  drive; the run is stopped on the first (``cablerobot handling`` / ``faults``: one line and exit
  code 2; ``--force`` runs it anyway and marks the summary);
- **warnings**: stretches where a distribution exists only outside APC's planning limits
  ``[f_min + force_margin, f_max - force_margin]`` (APC clamps there).

The jam's window is left out of both (the jam is the fault that pushes cables beyond their limits,
as in the paper's experiment).

Memory is bounded: a scenario of more than :data:`PLAN_MAX_POSES` control cycles is checked at every
:func:`plan_stride`-th cycle (e.g. every 4th, 4 ms apart at 1 kHz, for an 800 s scenario), so that
the check holds at most about that many poses (some 2.8 kB each on copacabana).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cablerobot.errors import PoseError
from cablerobot.model.robot import Robot
from cablerobot.simulation.scenario import Scenario

__all__ = ["PLAN_MAX_POSES", "PLAN_SLOW_INTERVAL", "PlanCheck", "PlanFinding", "check_plan", "plan_stride"]

#: the most control poses the plan check holds at a time; longer scenarios are checked at a stride
PLAN_MAX_POSES = 200_000
#: seconds between the poses the plan check takes on the numpy path (robots the compiled core does not serve)
PLAN_SLOW_INTERVAL = 0.01


def plan_stride(sc: Scenario, robot: Robot | None = None) -> int:
    """Every how many control cycles :func:`check_plan` checks ``sc`` by default.

    1 up to :data:`PLAN_MAX_POSES` cycles, then proportionally more; for a robot whose preload the
    compiled core does not compute (more than ``CR_MAX_CABLES`` cables, or no core: the numpy path takes
    some milliseconds per pose) at least every :data:`PLAN_SLOW_INTERVAL` s.

    Examples
    --------
    >>> from cablerobot.simulation import load_scenario
    >>> plan_stride(load_scenario("handling_default"))
    1
    """
    from cablerobot import _ccore

    dt = float(sc.control_period)
    cycles = round(sc.total_duration() / dt) + 1
    stride = max(1, -(-cycles // PLAN_MAX_POSES))
    if robot is not None and robot.m > _ccore.max_cables():
        stride = max(stride, round(PLAN_SLOW_INTERVAL / dt))
    return stride


@dataclass(frozen=True)
class PlanFinding:
    """One finding of :func:`check_plan`.

    Attributes
    ----------
    t : float, s
        First time of the stretch.
    kind : {"infeasible", "singular", "speed", "clamp"}
    cable : int
        0-based row of the cable concerned (-1 for none).
    pose : (6,) ndarray
        Target pose at ``t`` (m, rad).
    text : str
        One line for the user.
    until : float, s
        Last time of the stretch.
    """

    t: float
    kind: str
    cable: int
    pose: np.ndarray = field(repr=False)
    text: str
    until: float


@dataclass(frozen=True)
class PlanCheck:
    """What :func:`check_plan` found (``errors`` stop the run, ``warnings`` do not)."""

    errors: list[PlanFinding]
    warnings: list[PlanFinding]
    poses_checked: int

    @property
    def ok(self) -> bool:
        """True if nothing stops the run."""
        return not self.errors


def _stretches(bad: np.ndarray) -> list[tuple[int, int]]:
    """``(first, last)`` indices of the runs of True in ``bad``."""
    idx = np.flatnonzero(bad)
    if idx.size == 0:
        return []
    cut = np.flatnonzero(np.diff(idx) > 1)
    starts = np.concatenate([[idx[0]], idx[cut + 1]])
    ends = np.concatenate([idx[cut], [idx[-1]]])
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def _pose_text(pose: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.4g}" for v in pose) + "]"


def check_plan(robot: Robot, sc: Scenario, controller: str = "apc", *, every: int | None = None) -> PlanCheck:
    """The plan check of the module docstring, for the scenario ``sc`` on ``robot``.

    Parameters
    ----------
    robot : Robot
        The controller's model (a spatial robot).
    sc : Scenario
    controller : {"apc", "std"}
        The controller whose limits the forces are checked against.
    every : int, optional
        Check every ``every``-th control cycle (default :func:`plan_stride`: all of them up to
        :data:`PLAN_MAX_POSES` cycles on a robot the compiled core serves).

    Returns
    -------
    PlanCheck

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> from cablerobot.simulation import load_scenario
    >>> chk = check_plan(load_robot("copacabana"), load_scenario("handling_short"), every=10)
    >>> chk.ok, chk.poses_checked
    (True, 1451)
    """
    from cablerobot.kinematics.inverse import cable_lengths
    from cablerobot.simulation.controller_setup import scenario_controller_parameters
    from cablerobot.simulation.runner import _Events
    from cablerobot.statics import gravity_wrench, preload_forces

    kind = controller if robot.m > robot.n else "std"
    p = scenario_controller_parameters(robot, sc, kind, check=False)
    dt = float(sc.control_period)
    total = sc.total_duration()
    stride = plan_stride(sc, robot) if every is None else max(1, int(every))
    t = np.arange(0, round(total / dt) + 1, stride) * dt
    traj = sc.build_trajectory()
    poses = traj.poses(t)
    etas = np.clip(sc.eta_schedule()(t), 0.0, 1.0)
    ev = _Events(sc)
    share = ev.shares(t)
    o = sc.object
    mass = share * (o.mass if o is not None else 0.0)
    cog = None if o is None else np.asarray(o.hook_point) - np.array([0.0, 0.0, o.hook_length])
    jam = (t >= ev.jam[0]) & (t <= ev.jam[1]) if o is not None else np.zeros(t.size, dtype=bool)
    errors: list[PlanFinding] = []
    warnings_: list[PlanFinding] = []
    # singular or invalid poses: the kinematics one pose at a time where the batch refuses
    try:
        lengths = cable_lengths(robot, poses)
        valid = np.ones(t.size, dtype=bool)
    except PoseError:
        valid = np.ones(t.size, dtype=bool)
        lengths = np.full((t.size, robot.m), np.nan)
        for k in range(t.size):
            try:
                lengths[k] = cable_lengths(robot, poses[k])
            except PoseError as exc:
                valid[k] = False
                if not any(e.kind == "singular" for e in errors):
                    text = f"plan check: t = {t[k]:.3f} s, target pose {_pose_text(poses[k])}: {exc}"
                    errors.append(PlanFinding(float(t[k]), "singular", -1, poses[k], text, float(t[k])))
    w = gravity_wrench(robot, poses, payload_mass=mass, payload_cog=cog)  # the object at rest below the hook
    vi = np.flatnonzero(valid)
    if vi.size:
        try:
            full = preload_forces(robot, poses[vi], w[vi], etas[vi], f_min=p.f_min, f_max=p.f_max)
            lo = p.f_min + p.force_margin  # APC's planning limits
            hi = np.maximum(p.f_max - p.force_margin, lo + 1.0)
            planned = preload_forces(robot, poses[vi], w[vi], etas[vi], f_min=lo, f_max=hi)
        except PoseError as exc:  # a singular structure matrix
            text = f"plan check: {exc}"
            errors.append(PlanFinding(float(t[vi[0]]), "singular", -1, poses[vi[0]], text, float(t[vi[-1]])))
            return PlanCheck(errors, warnings_, int(t.size))
        f_full = np.asarray(full.forces)
        bad = np.zeros(t.size, dtype=bool)
        bad[vi] = ~np.asarray(full.feasible, dtype=bool)
        clamp = np.zeros(t.size, dtype=bool)
        clamp[vi] = ~np.asarray(planned.feasible, dtype=bool)
        for a, b in _stretches(bad & ~jam):
            j = int(np.searchsorted(vi, a))
            over = np.maximum(f_full[j] - p.f_max, p.f_min - f_full[j])
            c = int(np.argmax(over))
            key = "f_max" if f_full[j, c] > p.f_max[c] else "f_min"
            limit = p.f_max[c] if key == "f_max" else p.f_min[c]
            text = (
                f"plan check: t = {t[a]:.3f}..{t[b]:.3f} s, target pose {_pose_text(poses[a])} (eta "
                f"{etas[a]:.2f}, object {mass[a]:.3g} kg): no force distribution within the limits; the "
                f"least-violating one misses {robot.cable_label(c)}'s {key} = {limit:.4g} N by "
                f"{over[c]:.3g} N"
            )
            errors.append(PlanFinding(float(t[a]), "infeasible", c, poses[a], text, float(t[b])))
            break
        for a, b in _stretches(clamp & ~bad & ~jam):
            text = (
                f"plan check: t = {t[a]:.3f}..{t[b]:.3f} s: a force distribution exists only outside APC's "
                f"planning limits (force margin {p.force_margin:.3g} N): APC clamps there"
            )
            warnings_.append(PlanFinding(float(t[a]), "clamp", -1, poses[a], text, float(t[b])))
    # drive speeds: the reference's cable speeds against what each drive winds
    if t.size >= 2 and np.all(np.isfinite(lengths)):
        speed = np.abs(np.diff(lengths, axis=0)) / (t[1] - t[0])
        limit = np.asarray(robot.motor_speed_max * robot.drum_radii / robot.gear_ratios, dtype=float)
        fast = speed > limit
        if fast.any():
            k, c = (int(x) for x in np.argwhere(fast)[0])
            text = (
                f"plan check: t = {t[k]:.3f} s, target pose {_pose_text(poses[k])}: {robot.cable_label(c)} "
                f"moves at {speed[k, c]:.3g} m/s, faster than its drive winds (motor_speed_max R_D / i_G = "
                f"{limit[c]:.3g} m/s)"
            )
            errors.append(PlanFinding(float(t[k]), "speed", c, poses[k], text, float(t[k])))
    return PlanCheck(errors, warnings_, int(t.size))
