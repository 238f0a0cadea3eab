"""The interrupt matrix of issue 20: every command x SIGINT/SIGTERM/SIGKILL x moment, plus a full disk.

Runs each command of tests/interrupt_cases.py uninterrupted once (the reference), then once per signal and
moment, and once with a signal in a folder of the user's (``--force``), and once with every file limited in
size (RLIMIT_FSIZE, a full disk); prints one markdown row per case and exits 1 if any case failed.

    python scripts/interrupt_matrix.py                 # all commands (about 10 minutes)
    python scripts/interrupt_matrix.py handling info   # some
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests import interrupt_cases as ic  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("commands", nargs="*", default=list(ic.COMMANDS), help="commands (default: all)")
    args = ap.parse_args()
    bad = [c for c in args.commands if c not in ic.COMMANDS]
    if bad:
        ap.error(f"unknown command(s) {bad}; expected some of {list(ic.COMMANDS)}")
    failed = 0
    print("| command | fault | exit | outcome | check |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="cablerobot-interrupts-") as tmp:
        base = Path(tmp)
        for command in args.commands:
            t0 = time.perf_counter()
            code, err = ic.run_to_end(command, base / command / "reference")
            if code != 0:
                print(f"| {command} | none | {code} | the uninterrupted run failed | {err.strip()[-200:]} |")
                failed += 1
                continue
            ref = ic.output_files(base / command / "reference")
            cases = [(f, m, False) for f in ic.SIGNALS for m in ic.MOMENTS]
            cases.append(("SIGINT", "first-write", True))
            for fault, moment, existing in cases:
                o = ic.interrupt(command, fault, moment, base / command / f"{fault}-{moment}-{existing}", ref,
                                 existing=existing)
                print(o.row() + (" (in the user's folder)" if existing else ""), flush=True)
                failed += not o.ok
            out = base / command / "disk-full"
            biggest = max((base / command / "reference" / f).stat().st_size for f in ref)
            code, err = ic.disk_full(command, out, biggest // 2)  # the largest file cannot be written
            line = err.strip().splitlines()[-1] if err.strip() else ""
            ok = code == 2 and "Traceback" not in err and line.startswith("cablerobot: error: ") and \
                ic.state(out) != "complete"
            print(f"| {command} | files limited to {biggest // 2000} kB (a full disk) | {code} | "
                  f"{ic.state(out)}: {line[:90]} | "
                  f"{'ok' if ok else 'FAILED'} |", flush=True)
            failed += not ok
            print(f"<!-- {command}: {time.perf_counter() - t0:.0f} s -->", flush=True)
    print(f"\n{failed} failed" if failed else "\nall cases passed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
