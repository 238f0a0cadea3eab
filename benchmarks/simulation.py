"""Closed-loop simulation speed: controller step times (STD, APC) and the real-time factor.

Run from the project root::

    .venv/bin/python benchmarks/simulation.py                 # the whole handling task, this tree only
    .venv/bin/python benchmarks/simulation.py --quick         # the first 10 s of it
    .venv/bin/python benchmarks/simulation.py --baseline /tmp/baseline --rounds 3   # beside another tree

For each controller the bundled handling scenario (copacabana, ~80 s simulated, 1 kHz control) is
simulated after a short warm-up run (reported separately, "first run"). Rows:

- controller ``step`` wall time over every cycle of the run: median, p99, max (us);
- real-time factor: simulated time / wall time of the whole run (plant, controller, encoders'
  forward kinematics and logging).

With ``--baseline DIR`` the same measurement runs on the source tree ``DIR`` (its own
``benchmarks/simulation.py`` in a subprocess with ``PYTHONPATH=DIR/src``), interleaved with this
tree's, ``--rounds`` times; the table gives every round and the ratio of this tree's real-time
factor to the baseline's of the same round (the machine's speed swings, so compare within a round).

Targets (issue 10): APC step median <= 10 us, p99 <= 30 us; real-time factor >= 20x; with a
baseline: APC real-time factor >= 5x the baseline's (median over the rounds). BLAS threads are pinned
to one. Prints a markdown table and exits 1 if a target is missed (``--no-check`` to always exit 0).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import re  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from cablerobot import load_robot  # noqa: E402
from cablerobot.simulation import load_scenario  # noqa: E402
from cablerobot.studies.handling import run_handling_study  # noqa: E402
from cablerobot.studies.handling_summary import summarize_trace  # noqa: E402

TARGET_APC_MEDIAN_S = 10e-6
TARGET_APC_P99_S = 30e-6
TARGET_REAL_TIME_FACTOR = 20.0
TARGET_APC_RATIO = 5.0

#: a row of this script's (and the baseline's) table: name, steps, median, p99, max, simulated, wall, rtf
_ROW = re.compile(
    r"^\| (STD|APC) \| (\d+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+)x \|"
)


def measure(duration: float | None, seed: int | None) -> dict[str, dict[str, float]]:
    """This tree: ``{"STD"|"APC": {"median_us", "p99_us", "max_us", "rtf", "wall", "sim", "steps"}}``."""
    robot = load_robot("copacabana")
    scenario = load_scenario(None)
    out = {}
    for c in ("std", "apc"):
        res = run_handling_study(robot, scenario, c, seed=seed, duration=duration)
        tr = res.traces[c]
        s = summarize_trace(robot, tr)
        st = s["step_time"]
        out[c.upper()] = {
            "steps": st["steps"],
            "median_us": 1e6 * st["median_s"],
            "p99_us": 1e6 * st["p99_s"],
            "max_us": 1e6 * st["max_s"],
            "sim": s["simulated_time_s"],
            "wall": tr.wall_time,
            "rtf": s["real_time_factor"],
        }
    return out


def measure_baseline(tree: Path, duration: float | None, seed: int | None) -> dict[str, dict[str, float]]:
    """The baseline tree's own benchmark in a subprocess (``PYTHONPATH=tree/src``), parsed."""
    script = tree / "benchmarks" / "simulation.py"
    cmd = [sys.executable, str(script), "--no-check"]
    if duration is not None:
        cmd += ["--duration", str(duration)]
    if seed is not None:
        cmd += ["--seed", str(seed)]
    env = dict(os.environ, PYTHONPATH=str(tree / "src"))
    res = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, timeout=3600)
    if res.returncode != 0:
        raise SystemExit(f"baseline benchmark failed ({script}): {res.stderr.strip().splitlines()[-1:]}")
    out = {}
    for line in res.stdout.splitlines():
        mt = _ROW.match(line)
        if mt:
            name, steps, med, p99, mx, sim, wall, rtf = mt.groups()
            out[name] = {
                "steps": int(steps),
                "median_us": float(med),
                "p99_us": float(p99),
                "max_us": float(mx),
                "sim": float(sim),
                "wall": float(wall),
                "rtf": float(rtf),
            }
    if set(out) != {"STD", "APC"}:
        raise SystemExit(f"could not read the baseline's table from {script}:\n{res.stdout}")
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="simulate the first 10 s only")
    p.add_argument("--duration", type=float, default=None, help="simulated seconds (default: whole scenario)")
    p.add_argument("--seed", type=int, default=None, help="seed (default: the scenario's)")
    p.add_argument(
        "--baseline",
        type=Path,
        default=None,
        help="source tree to compare with (its benchmarks/simulation.py, PYTHONPATH=DIR/src)",
    )
    p.add_argument(
        "--rounds", type=int, default=1, help="interleaved rounds (this tree, baseline) (default 1)"
    )
    p.add_argument("--no-check", action="store_true", help="exit 0 even if a target is missed")
    args = p.parse_args(argv)
    duration = 10.0 if args.quick and args.duration is None else args.duration
    if args.baseline is not None and not (args.baseline / "benchmarks" / "simulation.py").is_file():
        p.error(f"--baseline: no benchmarks/simulation.py in {args.baseline}")
    if args.rounds < 1:
        p.error("--rounds must be >= 1")
    scenario = load_scenario(None)

    t0 = time.perf_counter()
    run_handling_study(load_robot("copacabana"), scenario, "both", seed=args.seed, duration=0.5)  # caches
    first = time.perf_counter() - t0

    ours, base = [], []
    for _ in range(args.rounds):
        ours.append(measure(duration, args.seed))
        if args.baseline is not None:
            base.append(measure_baseline(args.baseline, duration, args.seed))

    seed = scenario.seed if args.seed is None else args.seed
    print(f"## Closed-loop simulation (copacabana, scenario {scenario.name!r}, seed {seed})\n")
    print(
        "| controller | steps | step median us | step p99 us | step max us | simulated s | wall s | "
        "real-time factor |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name in ("STD", "APC"):
        r = ours[-1][name]
        print(
            f"| {name} | {r['steps']} | {r['median_us']:.1f} | {r['p99_us']:.1f} | {r['max_us']:.1f} | "
            f"{r['sim']:.2f} | {r['wall']:.2f} | {r['rtf']:.1f}x |"
        )
    ok = True
    apc = ours[-1]["APC"]
    ok &= apc["median_us"] <= 1e6 * TARGET_APC_MEDIAN_S and apc["p99_us"] <= 1e6 * TARGET_APC_P99_S
    ok &= all(o[n]["rtf"] >= TARGET_REAL_TIME_FACTOR for o in ours for n in ("STD", "APC"))
    ratio_apc = None
    if base:
        print(f"\n### Beside the baseline ({args.baseline}), {args.rounds} interleaved round(s)\n")
        print(
            "| round | controller | step median us (this / baseline) | step p99 us (this / baseline) | "
            "real-time factor (this / baseline) | RTF ratio |"
        )
        print("|---|---|---|---|---|---|")
        ratios: dict[str, list[float]] = {"STD": [], "APC": []}
        for i, (o, b) in enumerate(zip(ours, base, strict=True)):
            for name in ("STD", "APC"):
                ro, rb = o[name], b[name]
                ratio = ro["rtf"] / rb["rtf"]
                ratios[name].append(ratio)
                print(
                    f"| {i + 1} | {name} | {ro['median_us']:.1f} / {rb['median_us']:.1f} | "
                    f"{ro['p99_us']:.1f} / {rb['p99_us']:.1f} | {ro['rtf']:.1f}x / {rb['rtf']:.1f}x | "
                    f"{ratio:.2f}x |"
                )
        for name in ("STD", "APC"):
            r = ratios[name]
            print(
                f"\n{name}: RTF ratio median {statistics.median(r):.2f}x (range {min(r):.2f}-{max(r):.2f}x)",
                end="",
            )
        print()
        ratio_apc = statistics.median(ratios["APC"])
        ok &= ratio_apc >= TARGET_APC_RATIO
    print(f"\nfirst (warm-up) run: {first:.1f} s")
    print(
        f"targets: APC step median <= {1e6 * TARGET_APC_MEDIAN_S:.0f} us, "
        f"p99 <= {1e6 * TARGET_APC_P99_S:.0f} us; "
        f"real-time factor >= {TARGET_REAL_TIME_FACTOR:.0f}x"
        + (f"; APC real-time factor >= {TARGET_APC_RATIO:.0f}x the baseline's" if base else "")
        + ": "
        + ("met" if ok else "MISSED")
    )
    return 0 if ok or args.no_check else 1


if __name__ == "__main__":
    raise SystemExit(main())
