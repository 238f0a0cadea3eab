"""The handling task generated for a robot (issue 19): poses, payload and timing from its own workspace.

:func:`scenario_for_robot` builds the paper's handling task (load an object, carry it through a rotated
pose, unload it with a short jam, go home) for any spatial robot, from the robot alone:

- **poses** from the wrench-feasible set of the platform with limits tightened by
  :data:`MARGIN_SHARE` of each cable's force range (up to what its drive pulls:
  :func:`cablerobot.control.parameters.usable_f_max`), on a grid over the robot's workspace box
  (:func:`cablerobot.analysis.workspace_grid.default_bounds`): home is the grid point deepest inside
  that set (the largest distance to an infeasible point, ties to the box centre); the pick and place
  poses lie :data:`MOVE_SHARE` of the box's smaller horizontal extent from home on the two diagonals
  and :data:`DROP_SHARE` of its height lower, each snapped to the nearest point at least
  :data:`DEPTH_CELLS` cells deep inside the set that holds the platform with the object; the carry
  pose is between them at home's height, rotated by :data:`CARRY_ROTATION_DEG` where that stays
  feasible with the object, else not rotated;
- **the object** hangs on a hook below the platform's lowest anchor (a rope of
  :data:`HOOK_LENGTH_SHARE` of the box height, at most 0.3 m); its mass is
  :data:`PAYLOAD_SHARE` of the largest mass the cables hold at home within the tightened limits, at
  most :data:`PAYLOAD_PLATFORM_RATIO` times the platform's mass (the paper: 15.2 kg on a 13.9 kg
  platform) and at most what they hold along the whole task (home, pick, carry, place and the moves);
- **timing** from the drives and the statics: the path speed is the smaller of
  :data:`CABLE_SPEED_SHARE` of the slowest drive's cable speed (``motor_speed_max R_D / i_G``) and the
  speed at which the shortest move's peak acceleration (quintic law: ``1.642 v^2 / d``) is
  :data:`ACCELERATION` (0.04 g: the plan is static, so the platform's inertia must stay small against the
  force margins; the paper's task, 0.34 m/s over about 0.5 m, has 0.37 m/s^2);
  the dwells and the load/unload/jam times are those of the bundled ``handling_short`` relative to the
  arrivals; eta is 0.8 (stiff) from shortly before each arrival until after loading / unloading, 0.2
  (soft) while travelling;
- **the plant**: the cable damping is at least :data:`CABLE_DAMPING_RATIO` of critical for the
  platform on its cables (``2 zeta sqrt(k m)``, ``k`` the median cable stiffness ``EA / l`` at home;
  robot files rarely state a measured damping, and a platform of 150 kg rings on CASPR's default of
  100 N s/m), and the model mismatch is the format's default (3 mm at the frame anchors, 1 mm at the
  platform, 0.5 % at the drums) scaled down for stiffer cables and narrower force ranges than
  copacabana's (:data:`REFERENCE_STIFFNESS`, :data:`REFERENCE_FORCE_RANGE`): a calibration error
  costs force in proportion to ``EA / l``, so the same error on cables ten times stiffer would
  leave no force range to control.

- **the controller**: the robot's rules (:mod:`cablerobot.control.parameters`), the export's too: among
  them a planning floor ``f_min`` of :data:`~cablerobot.control.parameters.F_MIN_SHARE` of the usable
  ``f_max`` where the robot file's is lower (CASPR's default of 0 N would let APC plan cables at the
  sensors' noise level); :func:`scenario_toml` writes them out so that they can be edited. The plant's
  sub-step is derived at run time (:mod:`cablerobot.simulation.stability`).

:func:`complete_scenario` derives what a scenario file leaves out the same way.
"""

from __future__ import annotations

import math
from itertools import pairwise
from typing import Any

import numpy as np

from cablerobot.errors import ScenarioError
from cablerobot.model.robot import Robot
from cablerobot.simulation.scenario import Scenario, scenario_from_dict
from cablerobot.simulation.trajectory import Trajectory

__all__ = [
    "CARRY_ROTATION_DEG",
    "DEPTH_CELLS",
    "DROP_SHARE",
    "ETA_HANDLE",
    "ETA_TRAVEL",
    "MARGIN_SHARE",
    "MOVE_SHARE",
    "PAYLOAD_PLATFORM_RATIO",
    "PAYLOAD_SHARE",
    "TASK_SECTIONS",
    "complete_scenario",
    "scenario_for_robot",
    "scenario_toml",
]

#: share of each cable's force range ``f_max - f_min`` kept from both limits when the poses are chosen
#: (then the smaller fallback where no pose keeps the first)
MARGIN_SHARE = 0.05
MARGIN_FALLBACK = 0.01
#: horizontal distance of pick and place from home: this share of the box's smaller horizontal extent
MOVE_SHARE = 0.12
#: pick and place lie this share of the box height below home
DROP_SHARE = 0.08
#: a chosen pose is at least this many grid cells from the nearest infeasible grid point
DEPTH_CELLS = 3.0
#: rotation of the carry pose (alpha, beta, gamma), degrees (handling_short's)
CARRY_ROTATION_DEG = (4.0, 0.0, 5.0)
#: the object's mass: this share of the largest mass the cables hold along the task
PAYLOAD_SHARE = 0.3
#: ... and at most this times the platform's mass
PAYLOAD_PLATFORM_RATIO = 1.1
#: the jam on unloading pulls down with this many times the object's weight (handling_short: 300 N on 15.2 kg)
JAM_WEIGHTS = 2.0
#: hook rope: this share of the box height, at most 0.3 m
HOOK_LENGTH_SHARE = 0.1
#: eta while travelling (soft) and while handling the object (stiff)
ETA_TRAVEL, ETA_HANDLE = 0.2, 0.8
#: peak path speed at most this share of the slowest drive's cable speed ...
CABLE_SPEED_SHARE = 0.2
#: ... and at most the speed whose quintic move peaks at this acceleration (m/s^2, 0.04 g)
ACCELERATION = 0.04 * 9.81
#: damping ratio of the platform on its cables that the generated plant has at least
CABLE_DAMPING_RATIO = 0.25
#: cable stiffness (N/m, median EA / l at home) and force range (N) of copacabana, for which the format's
#: default model mismatch is made: a stiffer robot, or one with a narrower range, gets it scaled down
REFERENCE_STIFFNESS = 2.4e5
REFERENCE_FORCE_RANGE = 650.0
#: grid points over the workspace box for the choice of the poses
GRID_POINTS = 1500
#: the top-level fields that make up the task (derived together where a file leaves them all out)
TASK_SECTIONS = ("trajectory", "object", "eta", "duration")


def _grid(robot: Robot) -> tuple[np.ndarray, tuple[int, int, int], np.ndarray]:
    """Grid positions (K, 3), the grid's shape and its cell sizes (3,) over the workspace box."""
    from cablerobot.analysis.workspace_grid import default_bounds

    bounds = default_bounds(robot, GRID_POINTS)
    axes = [np.linspace(lo, hi, k) for lo, hi, k in bounds]
    cells = np.array([(hi - lo) / max(k - 1, 1) for lo, hi, k in bounds])
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in mesh], axis=-1), tuple(len(a) for a in axes), cells


def _feasible(robot: Robot, poses: np.ndarray, mass: float, cog: np.ndarray, margin: float) -> np.ndarray:
    """Poses (K, 6) where the platform (and an object of ``mass`` kg at ``cog``) is held within the
    limits tightened by ``margin`` of the force range (bool (K,)); a singular or invalid pose counts
    as infeasible (:func:`cablerobot.analysis.workspace.evaluate_poses`)."""
    from cablerobot.analysis.workspace import evaluate_poses
    from cablerobot.control.parameters import usable_f_max

    top = usable_f_max(robot)
    span = top - robot.f_min
    if np.any(span <= 0.0):
        return np.zeros(len(poses), dtype=bool)
    lo, hi = robot.f_min + margin * span, top - margin * span
    got = evaluate_poses(robot, poses, [0.5], payload_mass=mass, payload_cog=cog, f_min=lo, f_max=hi,
                         keep_forces=False)  # fmt: skip
    return np.asarray(got["feasible"][0] & got["valid"])


def _pose(position: np.ndarray, rotation_deg: Any = (0.0, 0.0, 0.0)) -> np.ndarray:
    return np.concatenate([np.asarray(position, dtype=float), np.radians(np.asarray(rotation_deg, float))])


def _segments(points: list[np.ndarray], per: int = 8) -> np.ndarray:
    """Poses along the straight moves between consecutive ``points`` (their ends included)."""
    out = [points[0]]
    for a, b in pairwise(points):
        s = np.linspace(0.0, 1.0, per + 1)[1:, None]
        out.extend(a + s * (b - a))
    return np.array(out)


def _largest_mass(robot: Robot, poses: np.ndarray, cog: np.ndarray, margin: float) -> float:
    """The largest object mass (kg) held at every pose within the tightened limits (bisection)."""
    lo, hi = 0.0, 20.0 * max(robot.platform_mass, 1.0)
    if not _feasible(robot, poses, 0.0, cog, margin).all():
        return 0.0
    if _feasible(robot, poses, hi, cog, margin).all():
        return hi
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if _feasible(robot, poses, mid, cog, margin).all():
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-3 * max(hi, 1e-6):
            break
    return lo


def _snap(target: np.ndarray, positions: np.ndarray, ok: np.ndarray) -> np.ndarray | None:
    """The position among ``positions[ok]`` nearest to ``target`` (None if there is none)."""
    if not ok.any():
        return None
    cand = positions[ok]
    return cand[int(np.argmin(np.linalg.norm(cand - target, axis=1)))]


def _eta_knots(windows: list[tuple[float, float]], ramp: float = 1.0) -> list[dict[str, float]]:
    """Knots of an eta schedule: ETA_HANDLE inside the windows (ramps of ``ramp`` s before and after
    them), ETA_TRAVEL elsewhere; overlapping windows merge."""
    merged: list[list[float]] = []
    for a, b in sorted(windows):
        if merged and a - ramp <= merged[-1][1] + ramp:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    knots = [(0.0, ETA_TRAVEL)]
    for a, b in merged:
        a0 = max(a - ramp, knots[-1][0] + 1e-3)
        a = max(a, a0 + 1e-3)
        knots += [(a0, ETA_TRAVEL), (a, ETA_HANDLE), (b, ETA_HANDLE), (b + ramp, ETA_TRAVEL)]
    out: list[dict[str, float]] = []
    for t, v in knots:
        t = round(t, 3)
        if out and t <= out[-1]["time"]:
            continue
        out.append({"time": t, "value": v})
    return out


def _timing(home: np.ndarray, pick: np.ndarray, carry: np.ndarray, place: np.ndarray,
            speed: float) -> tuple[dict[str, Any], dict[str, float], float]:
    """The trajectory section, the object's times and the run's duration (handling_short's pattern)."""
    waypoints = [
        {"position": pick[:3].tolist(), "orientation_deg": np.degrees(pick[3:]).tolist(), "dwell": 2.6},
        {"position": carry[:3].tolist(), "orientation_deg": np.degrees(carry[3:]).tolist(), "dwell": 0.3},
        {"position": place[:3].tolist(), "orientation_deg": np.degrees(place[3:]).tolist(), "dwell": 2.2},
        {"position": home[:3].tolist(), "orientation_deg": np.degrees(home[3:]).tolist()},
    ]
    traj = {"home_position": home[:3].tolist(), "home_orientation_deg": [0.0, 0.0, 0.0], "initial_dwell": 1.0,
            "path_speed": speed, "angular_speed_deg": 30.0, "waypoints": waypoints}  # fmt: skip
    tr = Trajectory(home, [(pick, None, 2.6), (carry, None, 0.3), (place, None, 2.2), (home, None, 0.0)],
                    path_speed=speed, angular_speed=math.radians(30.0), initial_dwell=1.0)  # fmt: skip
    moves = [p for p in tr.phases if not p.is_dwell]
    arrive_pick, arrive_place = moves[0].t_end, moves[2].t_end
    load = round(arrive_pick + 0.7, 3)
    unload = round(arrive_place + 0.3, 3)
    times = {"load_time": load, "unload_time": unload}
    return traj, times, round(tr.duration + 0.5, 3)


def scenario_for_robot(robot: Robot, *, seed: int = 1) -> tuple[Scenario, list[str]]:
    """The handling task generated for ``robot`` (see the module docstring), and one note per derived
    value group (poses, object, timing, eta).

    Parameters
    ----------
    robot : Robot
        A spatial robot (3R3T).
    seed : int
        The scenario's seed (model mismatch and sensor noise).

    Returns
    -------
    scenario : Scenario
        ``robot`` names the robot's file (or bundled name); ``source`` is empty.
    notes : list of str

    Raises
    ------
    ScenarioError
        Not a spatial robot, drives that cannot pull a cable's ``f_max`` (with
        :data:`~cablerobot.control.parameters.DRIVE_SHARE`), no pose of its workspace box holds the
        platform within the tightened limits, no pick or place pose apart from home, or the cables
        cannot hold an object there (each one line naming the robot).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> sc, notes = scenario_for_robot(load_robot("copacabana"))
    >>> sc.object.mass > 0 and len(sc.trajectory.waypoints) == 4
    True
    """
    name = robot.name
    if robot.motion_pattern != "3R3T":
        raise ScenarioError(
            f"robot {name!r} is {robot.motion_pattern}: the handling task needs a spatial robot (3R3T)"
        )
    from cablerobot.control.parameters import DRIVE_SHARE, F_MIN_SHARE, f_min_floor, usable_f_max
    from cablerobot.model.plausibility import drive_force_limits

    weak = np.flatnonzero(usable_f_max(robot) < robot.f_max)
    if weak.size:
        i = int(weak[0])
        pull = float(drive_force_limits(robot)[i])
        raise ScenarioError(
            f"robot {name!r}: the drives cannot pull the cables' f_max ({robot.cable_label(i)}: "
            f"motor_torque_max i_G / R_D = {pull:.4g} N, {DRIVE_SHARE:g} x that is below f_max = "
            f"{robot.f_max[i]:.4g} N; {weak.size} of {robot.m} cables): a handling task would saturate them; "
            "give the robot's drive data (docs/robot-format.md) or a scenario file (--scenario)"
        )
    positions, shape, cells = _grid(robot)
    zero = np.zeros(3)
    poses = np.concatenate([positions, np.zeros_like(positions)], axis=1)
    for margin in (MARGIN_SHARE, MARGIN_FALLBACK):
        ok = _feasible(robot, poses, 0.0, zero, margin)
        if np.count_nonzero(ok) >= 3:
            break
    else:
        raise ScenarioError(
            f"robot {name!r}: fewer than 3 poses of its workspace box ({ok.size} tried, no rotation) hold "
            f"the platform within its force limits (kept {100 * MARGIN_FALLBACK:g} % of the range from "
            "them): no handling task can be derived; give a scenario file (--scenario) or check the design "
            "(cablerobot info, cablerobot workspace)"
        )
    from scipy.ndimage import distance_transform_edt

    depth = distance_transform_edt(ok.reshape(shape), sampling=cells / cells.min()).ravel()  # in cells
    lo, hi = positions.min(axis=0), positions.max(axis=0)
    centre = 0.5 * (lo + hi)
    ext = hi - lo
    score = depth - 1e-3 * np.linalg.norm((positions - centre) / np.maximum(ext, 1e-9), axis=1)
    k_home = int(np.argmax(score))
    home_p = positions[k_home]
    b_min = float(np.min(robot.platform_anchors[:, 2]))
    hook_length = round(min(0.3, HOOK_LENGTH_SHARE * float(ext[2])), 3)
    hook_point = np.array([0.0, 0.0, round(b_min - 0.05, 3)])
    cog = hook_point + np.array([0.0, 0.0, -hook_length])
    home = _pose(home_p)
    # the object: a share of what the cables hold at home; pick and place deep inside the set that holds it
    mass = min(PAYLOAD_SHARE * _largest_mass(robot, home[None, :], cog, margin),
               PAYLOAD_PLATFORM_RATIO * robot.platform_mass)  # fmt: skip
    if mass > 0.0:
        held = _feasible(robot, poses, mass, cog, margin)
        depth_held = distance_transform_edt(held.reshape(shape), sampling=cells / cells.min()).ravel()
    else:
        held, depth_held = ok, depth
    deep = depth_held >= DEPTH_CELLS
    if np.count_nonzero(deep) < 3:
        deep = held.copy()
    deep[k_home] = False
    a = MOVE_SHARE * float(min(ext[0], ext[1]))
    h = DROP_SHARE * float(ext[2])
    pick_p = _snap(home_p + np.array([a, -a, -h]), positions, deep)
    if pick_p is not None:
        deep &= ~np.all(positions == pick_p, axis=1)
    place_p = _snap(home_p + np.array([-a, a, -h]), positions, deep)
    if pick_p is None or place_p is None:
        raise ScenarioError(
            f"robot {name!r}: its wrench-feasible set holds no pick and place poses apart from home "
            f"{np.round(home_p, 3).tolist()} m; give a scenario file (--scenario)"
        )
    pick, place = _pose(pick_p), _pose(place_p)
    carry_p = 0.5 * (pick_p + place_p)
    carry_p[2] = home_p[2]
    rotated = _pose(carry_p, CARRY_ROTATION_DEG)
    path = _segments([home, pick, rotated, place, home])
    m_max = _largest_mass(robot, path, cog, margin)
    carry = rotated
    if m_max < mass:
        plain = _pose(carry_p)
        m_plain = _largest_mass(robot, _segments([home, pick, plain, place, home]), cog, margin)
        if m_plain > m_max:
            carry, m_max = plain, m_plain
    mass = round(min(mass, m_max), 2)  # the whole task holds the object
    if not mass >= 0.01 * robot.platform_mass:
        raise ScenarioError(
            f"robot {name!r}: the cables cannot hold an object at its pick and place poses within the force "
            f"limits (largest mass {m_max:.3g} kg with {100 * margin:g} % of the range kept); give a "
            "scenario file (--scenario)"
        )
    ratio = robot.drum_radii / robot.gear_ratios
    cable_speed = float(np.min(robot.motor_speed_max * ratio))
    d_min = float(min(np.linalg.norm(b[:3] - a_[:3]) for a_, b in pairwise([home, pick, carry, place, home])))
    speed = float(f"{min(CABLE_SPEED_SHARE * cable_speed, math.sqrt(ACCELERATION * d_min / 1.642)):.3g}")
    traj, times, duration = _timing(home, pick, carry, place, speed)
    load_end, unload_end = times["load_time"] + 1.0, times["unload_time"] + 1.0
    arrive_pick = times["load_time"] - 0.7
    arrive_place = times["unload_time"] - 0.3
    eta = _eta_knots([(arrive_pick - 0.1, load_end + 0.9), (arrive_place - 0.4, unload_end + 0.1)])
    obj = {
        "mass": mass, "hook_point": hook_point.tolist(), "hook_length": hook_length, "hook_stiffness": 5.0e4,
        "hook_damping": 500.0, "swing_damping": 1.0, "load_ramp": 1.0, "unload_ramp": 1.0,
        "jam_duration": 0.5, "jam_force": round(JAM_WEIGHTS * 9.81 * mass, 1), "jam_ramp": 0.05, **times,
    }  # fmt: skip
    plant, plant_note = _plant_section(robot, home)
    floored = f_min_floor(robot)
    where = f"pick {_rounded(pick_p)} m, place {_rounded(place_p)} m"
    data = {
        "format": "cablerobot-handling/1", "name": f"handling_{_slug(name)}",
        "description": f"handling task generated for {name}: {mass:g} kg, {where}",
        "robot": robot.source or name, "duration": duration, "seed": int(seed), "object": obj,
        "trajectory": traj, "eta": eta, "plant": plant,
    }  # fmt: skip
    rot = "rotated (4, 0, 5) deg" if carry is rotated else "not rotated (infeasible with the object)"
    notes = [
        f"poses: home {_rounded(home_p)} m (deepest point of the wrench-feasible set, limits kept "
        f"{100 * margin:g} % of the range inside), {where}, carry {rot}",
        f"object: {mass:g} kg on a {hook_length:g} m hook ({100 * PAYLOAD_SHARE:g} % of what the cables "
        f"hold at home, at most {PAYLOAD_PLATFORM_RATIO:g} x the platform's {robot.platform_mass:g} kg and "
        f"the {m_max:.3g} kg they hold along the task); pick and place chosen where they hold it",
        f"timing: path speed {speed:g} m/s (slowest drive's cable speed {cable_speed:.3g} m/s), load at "
        f"{times['load_time']:g} s, unload at {times['unload_time']:g} s with a 0.5 s jam, {duration:g} s "
        "in all",
        f"eta: {ETA_HANDLE:g} while loading and unloading, {ETA_TRAVEL:g} while travelling",
        plant_note,
    ]
    if np.any(floored > robot.f_min):
        notes.append(f"controller: f_min {float(np.max(floored)):g} N ({100 * F_MIN_SHARE:g} % of the usable "
                     f"f_max; the robot's is {float(np.min(robot.f_min)):g} N)")  # fmt: skip
    return scenario_from_dict(data, ""), notes


def _rounded(position: np.ndarray) -> list[float]:
    return np.round(position, 3).tolist()


def _plant_section(robot: Robot, home: np.ndarray) -> tuple[dict[str, Any], str]:
    """The ``[plant]`` values of the generated task (cable damping, model mismatch) and its note."""
    from cablerobot.control.parameters import usable_f_max
    from cablerobot.kinematics.inverse import cable_lengths
    from cablerobot.simulation.scenario import MismatchSection

    stiffness = float(np.median(robot.EA / cable_lengths(robot, home)))
    span = float(np.min(usable_f_max(robot) - robot.f_min))
    critical = 2.0 * math.sqrt(stiffness * robot.platform_mass)
    damping = float(f"{max(float(np.median(robot.damping)), CABLE_DAMPING_RATIO * critical):.3g}")
    shrink = min(1.0, REFERENCE_STIFFNESS / stiffness * span / REFERENCE_FORCE_RANGE)
    mm = MismatchSection()
    mismatch = {key: float(f"{getattr(mm, key) * shrink:.3g}")
                for key in ("frame_anchor_std", "platform_anchor_std", "drum_radius_rel_std")}  # fmt: skip
    mismatch["EA_rel_std"] = mm.EA_rel_std
    note = (
        f"plant: cable damping {damping:g} N s/m (at least {CABLE_DAMPING_RATIO:g} of critical on cables "
        f"of {stiffness:.3g} N/m), model mismatch {mismatch['frame_anchor_std'] * 1e3:g} mm at the frame "
        f"anchors and {mismatch['drum_radius_rel_std'] * 100:g} % at the drums (the defaults x {shrink:.3g} "
        "for this robot's stiffness and force range)"
    )
    return {"cable_damping": damping, "mismatch": mismatch}, note


def _slug(name: str) -> str:
    out = "".join(ch if ch.isalnum() else "_" for ch in name.lower()).strip("_")
    return out or "robot"


def complete_scenario(sc: Scenario, robot: Robot) -> tuple[Scenario, list[str]]:
    """``sc`` with the task derived for ``robot`` where the file leaves all of it out.

    A scenario file that sets none of :data:`TASK_SECTIONS` (``trajectory``, ``object``, ``eta``,
    ``duration``) gets the generated task (:func:`scenario_for_robot`); one that sets any of them keeps
    its own (the file's values, the format's defaults for the rest). The controller is derived per
    value anyway (:mod:`cablerobot.control.parameters`).

    Returns
    -------
    scenario : Scenario
    notes : list of str
        One line per derived value group (empty if nothing was derived).
    """
    if set(TASK_SECTIONS) & sc.model_fields_set:
        return sc, []
    gen, notes = scenario_for_robot(robot, seed=sc.seed)
    data = sc.model_dump(exclude={"source"}, exclude_none=True)
    derived = gen.model_dump(exclude={"source"}, exclude_none=True)
    for key in (*TASK_SECTIONS, "name", "description"):
        if key not in sc.model_fields_set:
            data[key] = derived[key]
    return scenario_from_dict(data, sc.source), notes


def scenario_toml(sc: Scenario, robot: Robot, notes: list[str], controller: str = "apc") -> str:
    """The scenario as a TOML file the user can edit and run again, with the derived controller values
    written out (``[controller]``) and the notes as comments at the top."""
    from pathlib import Path

    import tomli_w

    from cablerobot.model.io import bundled_robots
    from cablerobot.simulation.controller_setup import scenario_controller_parameters

    data = sc.model_dump(exclude={"source"}, exclude_none=True)
    if data.get("robot") not in bundled_robots() and data.get("robot"):  # a file: absolute, so that the
        data["robot"] = str(Path(data["robot"]).resolve())  # scenario file can move
    p = scenario_controller_parameters(robot, sc, controller if robot.m > robot.n else "std", check=False)
    ctl = dict(data.get("controller", {}))
    for key in ("kv", "kd", "output_limit", "force_margin", "integral_leak_time"):
        ctl[key] = float(getattr(p, key))
    if p.sources.get("f_min") == "robot: floor":  # the floor over the robot's f_min, written out
        ctl["f_min"] = float(p.f_min[0]) if np.all(p.f_min == p.f_min[0]) else [float(v) for v in p.f_min]
    if p.controller == "apc":
        ctl["kp"], ctl["ki"] = float(p.kp), float(p.ki)
    data["controller"] = ctl
    head = [f"# {line}" for line in (
        f"Handling scenario for robot {robot.name!r}, derived by cablerobot from the robot "
        "(docs/scenario-format.md). Edit and run again with --scenario.", *notes,
        "controller: kp and ki from control.tuning.suggest_gains, force_margin and output_limit from the "
        "robot's limits and drives (control/parameters.py); a limit left out is the robot's",
    )]  # fmt: skip
    return "\n".join(head) + "\n" + tomli_w.dumps(data)
