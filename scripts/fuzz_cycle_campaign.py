"""Long fuzz campaign of the control cycle (issue 18): seeded sequences with faults, both paths.

Runs ``--sequences`` cases of ``tests/fuzz/cycle_cases.py`` (robots copacabana, planar4, pointmass4,
box8 in turn, STD and APC, 2-150 cycles, 0-12 faults each, a third of them on the first cycle, the
hold as zero speed or a bounded deceleration) on the numpy reference and, where it is built, the
compiled core; checks the cycle contract on each (commands finite and within the speed limits, a
hold is the safe response, every untrusted input has a finding) and that C equals the reference.
Prints a markdown table: sequences, cycles, faults injected per kind, untrusted inputs, findings,
holds, pose errors, violations (contract) and mismatches (C vs numpy), seconds. Exit code 1 if
any sequence violates the contract or the paths disagree (the first few are printed with their
seed and faults, to replay with ``--seed S --sequences 1``).

Usage (from the project root)::

    .venv/bin/python scripts/fuzz_cycle_campaign.py --sequences 20000 --seed 1
"""

from __future__ import annotations

import argparse
import collections
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.fuzz import cycle_cases as cc  # noqa: E402

from cablerobot import _ccore  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sequences", type=int, default=2000)
    p.add_argument("--seed", type=int, default=1, help="seed of the first sequence (one seed per sequence)")
    p.add_argument("--max-cycles", type=int, default=150)
    args = p.parse_args(argv)
    cores = ("python", "c") if _ccore.available() else ("python",)
    totals: collections.Counter[str] = collections.Counter()
    kinds: collections.Counter[str] = collections.Counter()
    bad: list[str] = []
    t0 = time.perf_counter()
    for j in range(args.sequences):
        seed = args.seed + j
        rng = np.random.default_rng(seed)
        name = cc.ROBOTS[seed % len(cc.ROBOTS)]
        kind = ("std", "apc")[(seed // len(cc.ROBOTS)) % 2]
        decel = (math.inf, 800.0, 50.0)[seed % 3]
        case = cc.make_case(rng, name, kind, int(rng.integers(2, args.max_cycles + 1)),
                            int(rng.integers(0, 13)), decel)
        kinds.update(f for _, f, _ in case.faults)
        traces = {core: cc.run(case, core) for core in cores}
        for core, tr in traces.items():
            try:
                figures = cc.check(case, tr)
            except AssertionError as exc:
                totals["violations"] += 1
                bad.append(f"seed {seed} ({name}, {kind}, {core}): {exc}; faults {case.faults}")
                continue
            if core == cores[-1]:
                totals.update(figures)
        if len(traces) == 2:
            try:
                cc.assert_same(traces["c"], traces["python"], "")
            except AssertionError as exc:
                totals["mismatches"] += 1
                bad.append(f"seed {seed} ({name}, {kind}): C != numpy: {str(exc).splitlines()[0]}")
        totals["sequences"] += 1
    seconds = time.perf_counter() - t0
    print(f"| paths | {' + '.join(cores)} |\n|---|---|")
    for key in ("sequences", "cycles", "faults", "untrusted_inputs", "findings", "holds", "clock_stretches",
                "pose_errors", "violations", "mismatches"):
        print(f"| {key.replace('_', ' ')} | {totals[key]} |")
    print(f"| seconds | {seconds:.1f} |")
    print("\nfaults injected per kind: " + ", ".join(f"{k} {kinds[k]}" for k in cc.FAULT_KINDS))
    for line in bad[:10]:
        print(line)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
