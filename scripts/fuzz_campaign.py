"""Large fuzz campaign: the properties of ``tests/fuzz`` with a big, random (not derandomized) budget.

Runs each fuzz test file in its own pytest process under the hypothesis profile
``campaign`` (registered in ``tests/conftest.py``) with
``max_examples = 100 * scale``, so every property runs ``scale`` times its CI
budget (``tests/fuzz/strategies.py:examples``). Prints a markdown table: test
cases per property (passing / failing / invalid, summed over hypothesis'
phases, from its statistics), outcome, seconds spent in the cases, and totals.

Usage (from the project root)::

    .venv/bin/python scripts/fuzz_campaign.py --scale 80 --workers 2 --logs /tmp/fuzz-logs

A failing property prints hypothesis' falsifying example; ``--logs DIR`` keeps
one log per file. Exit code 1 if any property failed or a file timed out.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_CASES = re.compile(r"(\d+) passing, (\d+) failing, and (\d+) invalid test cases?")
_NODE = re.compile(r"^(\S+::\S+):$")
_PHASE = re.compile(r"during \w+ phase \(([\d.]+) seconds\)")
_FAILED = re.compile(r"^FAILED (\S+?)(?: - .*)?$", re.MULTILINE)


@dataclass
class Outcome:
    """Figures of one property."""

    node: str
    passing: int = 0
    failing: int = 0
    invalid: int = 0
    seconds: float = 0.0
    outcome: str = "passed"

    @property
    def cases(self) -> int:
        return self.passing + self.failing + self.invalid


def collect(paths: list[str]) -> list[str]:
    """Test files under ``paths`` (folders are globbed for ``test_*.py``)."""
    files: list[str] = []
    for p in paths:
        q = ROOT / p
        files += sorted(str(f.relative_to(ROOT)) for f in q.glob("test_*.py")) if q.is_dir() else [p]
    if not files:
        raise SystemExit(f"no test files under {paths}")
    return files


def parse_statistics(log: str) -> list[Outcome]:
    """Per property: test cases (summed over hypothesis' phases) and the seconds spent in them."""
    out: list[Outcome] = []
    for line in log.splitlines():
        if (m := _NODE.match(line.strip())) is not None:
            out.append(Outcome(m.group(1)))
        elif out and (m := _PHASE.search(line)) is not None:
            out[-1].seconds += float(m.group(1))
        elif out and (m := _CASES.search(line)) is not None:
            out[-1].passing += int(m.group(1))
            out[-1].failing += int(m.group(2))
            out[-1].invalid += int(m.group(3))
    return out


def run_file(path: str, max_examples: int, timeout: float) -> tuple[str, list[Outcome], str, float]:
    """Run one test file under the campaign profile: (path, outcomes per property, log, seconds)."""
    env = dict(os.environ, HYPOTHESIS_PROFILE="campaign", CABLEROBOT_FUZZ_MAX_EXAMPLES=str(max_examples))
    cmd = [sys.executable, "-m", "pytest", path, "-q", "-rf", "-p", "no:cacheprovider", "-p", "no:xdist",
           "--hypothesis-show-statistics", "--tb=short"]
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout,
                              check=False)
    except subprocess.TimeoutExpired as exc:
        raw = exc.stdout or b""
        log = (raw.decode() if isinstance(raw, bytes) else raw) + f"\nTIMEOUT after {timeout:.0f} s (hang?)"
        return path, [Outcome(path, outcome="TIMEOUT")], log, time.perf_counter() - t0
    log = proc.stdout + proc.stderr
    results = parse_statistics(log)
    failed = set(_FAILED.findall(log))
    for r in results:
        if r.node in failed or r.failing:
            r.outcome = "FAILED"
    results += [Outcome(node, outcome="FAILED") for node in failed - {r.node for r in results}]
    if proc.returncode not in (0, 1):  # 1: some test failed (listed); anything else: pytest itself failed
        results.append(Outcome(path, outcome=f"pytest exit {proc.returncode}"))
    return path, results, log, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("paths", nargs="*", default=["tests/fuzz"], help="test files or folders")
    ap.add_argument("--scale", type=int, default=80, help="multiple of the CI budget (default 80)")
    ap.add_argument("--workers", type=int, default=2, help="parallel pytest processes (default 2)")
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per file (hang limit)")
    ap.add_argument("--logs", type=Path, default=None, help="folder for one log per test file")
    args = ap.parse_args(argv)
    if args.scale < 1 or args.workers < 1:
        ap.error("--scale and --workers must be >= 1")

    files = collect(args.paths)
    files.sort(key=lambda f: -(ROOT / f).stat().st_size)  # biggest first keeps the pool busy
    max_examples = 100 * args.scale
    print(f"fuzz campaign: {len(files)} files, max_examples = {max_examples} (scale {args.scale}), "
          f"{args.workers} workers", file=sys.stderr)
    t0 = time.perf_counter()
    results: list[Outcome] = []
    logs: dict[str, str] = {}
    with ThreadPoolExecutor(args.workers) as pool:
        for path, res, log, dt in pool.map(lambda f: run_file(f, max_examples, args.timeout), files):
            results += res
            logs[path] = log
            print(f"  {sum(r.cases for r in res):7d} cases {dt:7.1f} s  {path}", file=sys.stderr)
    wall = time.perf_counter() - t0
    if args.logs is not None:
        args.logs.mkdir(parents=True, exist_ok=True)
        for path, log in logs.items():
            (args.logs / (Path(path).stem + ".log")).write_text(log, "utf-8")

    print(f"max_examples = {max_examples} (scale {args.scale}), {args.workers} workers\n")
    print("| property | test cases | passing | failing | invalid (filtered) | outcome | time in cases (s) |")
    print("|---|---:|---:|---:|---:|---|---:|")
    for r in sorted(results, key=lambda r: r.node):
        node = r.node.replace("tests/fuzz/", "")
        print(f"| `{node}` | {r.cases} | {r.passing} | {r.failing} | {r.invalid} | {r.outcome} "
              f"| {r.seconds:.1f} |")
    bad = [r for r in results if r.outcome != "passed"]
    print(f"| **total ({len(results)} properties)** | {sum(r.cases for r in results)} "
          f"| {sum(r.passing for r in results)} | {sum(r.failing for r in results)} "
          f"| {sum(r.invalid for r in results)} | {len(bad)} failed | {wall:.1f} wall |")
    for path, log in logs.items():
        if any(r.outcome != "passed" and r.node.startswith(path) for r in results):
            print(f"\n### {path}\n\n```\n{log[-6000:]}\n```")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
