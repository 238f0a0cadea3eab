"""Issue 21's table: path time of the time-optimal plan per eta, with the dynamics and quasi-statically.

For a G-code rectangle on copacabana (tests/test_plan.py's program), per eta (and "any distribution"):

- **dynamic**: ``cablerobot.studies.plan.time_optimal_trajectory`` (dynamic wrench, forces, cable
  speeds, torques);
- **jerk-limited**: the path's own timing (ruckig; the cable speed limit as path speed, jerk 10 x the
  acceleration) as a planner without the dynamics would set it: the fastest one whose forces, evaluated
  with the dynamics at 1 kHz, stay inside ``[f_min, f_max]``, and the one as fast as the time-optimal
  plan: how far its forces leave the limits.

    python scripts/plan_table.py
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.test_plan import GCODE  # noqa: E402

from cablerobot import load_robot  # noqa: E402
from cablerobot.motion import PathLimits, TimedTrajectory, gcode_path, time_path  # noqa: E402
from cablerobot.studies import plan as P  # noqa: E402


def jerk_limited(robot, path, a_max: float) -> TimedTrajectory:
    """The path's jerk-limited timing (ruckig) with path acceleration ``a_max``, jerk ``10 a_max`` and the
    cable speed limit as path speed: a planner that knows no dynamics chooses these by hand."""
    v = float(np.min(robot.motor_speed_max * robot.drum_radii / robot.gear_ratios))
    return time_path(path, PathLimits(v, a_max, 10.0 * a_max), 1000.0)


def _worst(robot, traj, eta) -> float:
    return float(P.forces_along(robot, traj, eta=eta, any_distribution=eta is None).slack.min())


def safe_jerk_limited(robot, path, eta) -> tuple[TimedTrajectory, float]:
    """The fastest jerk-limited timing whose forces (with the dynamics) stay inside the limits (bisection on
    ``a_max``)."""
    lo, hi = 0.05, 200.0
    for _ in range(18):
        mid = (lo * hi) ** 0.5
        lo, hi = (mid, hi) if _worst(robot, jerk_limited(robot, path, mid), eta) >= -1e-6 else (lo, mid)
    return jerk_limited(robot, path, lo), lo


def at_duration(robot, path, duration: float) -> TimedTrajectory:
    """The jerk-limited timing whose duration is ``duration`` (bisection on ``a_max``)."""
    lo, hi = 0.05, 1e4
    for _ in range(30):
        mid = (lo * hi) ** 0.5
        lo, hi = (mid, hi) if jerk_limited(robot, path, mid).duration > duration else (lo, mid)
    return jerk_limited(robot, path, hi)


def main() -> int:
    robot = load_robot("copacabana")
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "square.nc"
        # no eta of its own ("any" is any distribution), and a feed of 10 m/s that the cable speeds cap anyway
        # (the jerk-limited timing keeps a programmed feed, the time-optimal one the robot's limits only)
        f.write_text(GCODE.replace("(ETA 0.3)", "").replace("F30000", "F600000"))
        path = gcode_path(f, robot)
    print(f"copacabana, G-code rectangle ({path.length:.2f} m, one 0.2 s dwell), margin 5 N, "
          "300 grid points\n")
    print("| eta | time-optimal with the dynamics (s) | fastest safe jerk-limited plan (s) | jerk-limited "
          "plan as fast as the time-optimal one: worst crossing of the limits, samples outside |")
    print("|---|---|---|---|")
    for eta in (None, 0.2, 0.5, 0.8):
        label = "any" if eta is None else f"{eta:g}"
        try:
            dyn = P.time_optimal_trajectory(robot, path, eta=eta)
        except Exception as exc:  # an eta the path cannot be held with
            print(f"| {label} | none: {str(exc)[:70]} | | |")
            continue
        safe, a = safe_jerk_limited(robot, path, eta)
        fast = at_duration(robot, path, dyn.duration)
        chk = P.forces_along(robot, fast, eta=eta, any_distribution=eta is None)
        print(f"| {label} | {dyn.duration:.3f} (margin {dyn.margin:.3g} N, {dyn.rounds} round(s)) | "
              f"{safe.duration:.3f} (a_max {a:.3g} m/s^2) | {max(0.0, -chk.slack.min()):.0f} N, "
              f"{100 * np.mean(chk.slack < -1e-6):.0f} % |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
