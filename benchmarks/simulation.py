"""Closed-loop simulation speed: controller step times (STD, APC) and the real-time factor.

Run from the project root::

    .venv/bin/python benchmarks/simulation.py            # the whole handling task, about 10-20 s
    .venv/bin/python benchmarks/simulation.py --quick    # the first 10 s of it

For each controller the bundled handling scenario (copacabana, ~80 s simulated,
1 kHz control) is simulated once after a short warm-up run that pays for the numba
compilation (reported separately, "first run"). Rows:

- controller ``step`` wall time over every cycle of the run: median, p99, max (us);
- real-time factor: simulated time / wall time of the whole run (plant, controller,
  encoders' forward kinematics and logging).

Targets (issue 4): APC step median <= 50 us, p99 <= 200 us; the whole handling task
>= 20x faster than real time. BLAS threads are pinned to one. Prints a markdown table
and exits 1 if a target is missed (``--no-check`` to always exit 0).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402

from cablerobot import load_robot  # noqa: E402
from cablerobot.simulation import load_scenario  # noqa: E402
from cablerobot.studies.handling import run_handling_study  # noqa: E402
from cablerobot.studies.handling_summary import summarize_trace  # noqa: E402

TARGET_APC_MEDIAN_S = 50e-6
TARGET_APC_P99_S = 200e-6
TARGET_REAL_TIME_FACTOR = 20.0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="simulate the first 10 s only")
    p.add_argument("--duration", type=float, default=None, help="simulated seconds (default: whole scenario)")
    p.add_argument("--seed", type=int, default=None, help="seed (default: the scenario's)")
    p.add_argument("--no-check", action="store_true", help="exit 0 even if a target is missed")
    args = p.parse_args(argv)
    duration = 10.0 if args.quick and args.duration is None else args.duration
    robot = load_robot("copacabana")
    scenario = load_scenario(None)

    t0 = time.perf_counter()
    run_handling_study(robot, scenario, "both", seed=args.seed, duration=0.5)  # compile + caches
    first = time.perf_counter() - t0

    rows = []
    ok = True
    for c in ("std", "apc"):
        res = run_handling_study(robot, scenario, c, seed=args.seed, duration=duration)
        tr = res.traces[c]
        s = summarize_trace(robot, tr)
        st = s["step_time"]
        rtf = s["real_time_factor"]
        rows.append((c.upper(), st["steps"], st["median_s"], st["p99_s"], st["max_s"], s["simulated_time_s"],
                     tr.wall_time, rtf))
        if c == "apc":
            ok &= st["median_s"] <= TARGET_APC_MEDIAN_S and st["p99_s"] <= TARGET_APC_P99_S
        ok &= rtf >= TARGET_REAL_TIME_FACTOR

    seed = scenario.seed if args.seed is None else args.seed
    print(f"## Closed-loop simulation (copacabana, scenario {scenario.name!r}, seed {seed})\n")
    print("| controller | steps | step median us | step p99 us | step max us | simulated s | wall s | "
          "real-time factor |")
    print("|---|---|---|---|---|---|---|---|")
    for name, n, med, p99, mx, sim, wall, rtf in rows:
        print(f"| {name} | {n} | {1e6 * med:.1f} | {1e6 * p99:.1f} | {1e6 * mx:.1f} | {sim:.2f} | "
              f"{wall:.2f} | {rtf:.1f}x |")
    print(f"\nfirst (warm-up) run incl. numba compilation / cache load: {first:.1f} s")
    print(f"targets: APC step median <= {1e6 * TARGET_APC_MEDIAN_S:.0f} us, p99 <= "
          f"{1e6 * TARGET_APC_P99_S:.0f} us; real-time factor >= {TARGET_REAL_TIME_FACTOR:.0f}x: "
          + ("met" if ok else "MISSED"))
    return 0 if ok or args.no_check else 1


if __name__ == "__main__":
    raise SystemExit(main())
