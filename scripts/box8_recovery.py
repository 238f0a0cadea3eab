"""APC's pose accuracy after an infeasible stretch on box8, per ``integral_leak_time``, and STD's.

box8 (``tests/data/box8.toml``) runs ``handling_short``'s motions; its rotated carry pose is infeasible for a
moment. Printed per run, from 1 s after APC's last infeasible cycle on (jam window excluded): RMS and final
rotation error, RMS position error, and APC's force tracking RMS ``f_tar - f_meas``. Run::

    .venv/bin/python scripts/box8_recovery.py [--tau 0 1]
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np

from cablerobot import load_robot
from cablerobot.simulation import load_scenario, run_handling

BOX8 = Path(__file__).resolve().parents[1] / "tests" / "data" / "box8.toml"


def _errors(log, sel) -> tuple[float, float, float]:
    e = log.target_pose - log.true_pose
    rot = np.linalg.norm(np.mod(e[:, 3:] + np.pi, 2 * np.pi) - np.pi, axis=1)
    pos = np.linalg.norm(e[:, :3], axis=1)
    return 1e3 * np.sqrt(np.mean(rot[sel] ** 2)), 1e3 * rot[-1], 1e3 * np.sqrt(np.mean(pos[sel] ** 2))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tau", type=float, nargs="+", default=[0.0, 1.0],
                        help="integral_leak_time values, s")
    args = parser.parse_args()
    warnings.simplefilter("ignore", UserWarning)
    robot, sc = load_robot(BOX8), load_scenario("handling_short")
    std = run_handling(robot, sc, "std")
    print("| controller | integral_leak_time | rotation RMS / end [mrad] | position RMS [mm] | "
          "force tracking RMS [N] |")
    print("|---|---|---|---|---|")
    for tau in args.tau:
        c = sc.controller.model_copy(update={"integral_leak_time": tau})
        apc = run_handling(robot, sc.model_copy(update={"controller": c}), "apc")
        last_bad = apc.t[np.flatnonzero(~apc.feasible)[-1]] if np.any(~apc.feasible) else 0.0
        a, b = apc.jam_window
        sel = (apc.t > last_bad + 1.0) & ((apc.t < a) | (apc.t > b + 0.5))
        r, r_end, p = _errors(std, sel)
        print(f"| STD | - | {r:.1f} / {r_end:.1f} | {p:.1f} | - |")
        r, r_end, p = _errors(apc, sel)
        ft = np.sqrt(np.mean((apc.forces_target - apc.forces_measured) ** 2))
        print(f"| APC | {tau:g} s | {r:.1f} / {r_end:.1f} | {p:.1f} | {ft:.1f} |")


if __name__ == "__main__":
    main()
