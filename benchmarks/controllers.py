"""Benchmark of ``StdController.step`` / ``ApcController.step`` on the default path against the baseline.

Run::

    .venv/bin/python benchmarks/controllers.py [--cycles 3000] [--repeats 3] [--baseline /tmp/baseline]

Times one ``step`` call from Python (``time.perf_counter`` around each call) along a 1 kHz
reference on copacabana: a smooth loop around the home pose with eta stepping 0.1 / 0.9 / 0.3,
force readings from the gravity distribution plus noise, encoder angles that follow the commands
(``phi += omega dt``, plus noise), supervisor on (the defaults users get), APC with a 10 N force
margin. Rows:

- the default path (``core="auto"``: one call into the compiled C core per step) for STD and APC;
- the numpy reference (``core="python"``, also what runs without a C compiler);
- the baseline, the code as it was when issue 10 was filed (``--baseline``, numba kernels), measured
  in a subprocess in the same run (its numba cache goes to a temporary folder and is warmed first).

Prints a markdown table: median, p99, p99.9 in us, and the ratio of the baseline APC median to each
row's median. Targets (issue 10): APC median <= 10 us and >= 7x the baseline, p99 <= 30 us; STD
median <= 5 us.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # the shared reference loop, also when this file runs in the baseline tree
from _reference_loop import reference_loop  # noqa: E402


def _inputs(cr, cycles: int, dt: float = 1e-3) -> dict:
    robot = cr.load_robot("copacabana")
    poses, eta = reference_loop(cycles, dt)
    rng = np.random.default_rng(0)
    f = np.asarray(cr.preload_forces(robot, poses, cr.gravity_wrench(robot, poses), 0.4).forces)
    f = f + rng.normal(0, 3.0, f.shape)
    phi0 = cr.motor_angles_from_lengths(robot, cr.cable_lengths(robot, poses[0]))
    noise = rng.normal(0, 1e-4, (cycles, robot.m))
    return {"robot": robot, "poses": poses, "eta": eta, "f": f, "phi0": phi0, "noise": noise, "dt": dt}


def _time(make, inp, repeats: int) -> tuple[list[float], float]:
    """Per-call microseconds of ``make().step`` over the inputs (``repeats`` timed passes after one
    untimed warm-up pass, a fresh controller per pass), and the share of steps run in C. The readings
    are written into two buffers before each timed call, as a host's sensor driver does."""
    dt, f, noise = inp["dt"], inp["f"], inp["noise"]
    samples: list[float] = []
    in_c = 0
    for rep in range(repeats + 1):
        ctl = make()
        phi = inp["phi0"].copy()
        enc, fm = np.empty_like(phi), np.empty(f.shape[1])  # the host's sensor buffers, filled in place
        for k in range(len(f)):
            np.add(phi, noise[k], out=enc)
            fm[:] = f[k]
            t0 = time.perf_counter()
            om = ctl.step(k * dt, enc, fm)
            t1 = time.perf_counter()
            phi += om * dt
            if rep:
                samples.append((t1 - t0) * 1e6)
                in_c += bool(getattr(ctl, "core_active", False))
    return samples, in_c / max(1, len(samples))


def measure(cycles: int, repeats: int, cores: tuple[str, ...]) -> dict:
    """``{"<kind>/<core>": (samples_us, share_in_c)}`` with the package importable here."""
    import inspect

    import cablerobot as cr
    from cablerobot.control import ApcController, SampledReference, StdController

    inp = _inputs(cr, cycles)
    robot = inp["robot"]
    ref = SampledReference(0.0, inp["dt"], inp["poses"], inp["eta"])
    out = {}
    for kind, cls in (("apc", ApcController), ("std", StdController)):
        has_core = "core" in inspect.signature(cls.__init__).parameters
        for core in cores:
            kw = {"force_margin": 10.0} if kind == "apc" else {}
            if has_core and core != "-":
                kw["core"] = core
            out[f"{kind}/{core}"] = _time(lambda c=cls, k=kw: c(robot, ref, **k), inp, repeats)
    return out


def _baseline(path: Path, cycles: int, repeats: int) -> dict | None:
    if not (path / "src" / "cablerobot").is_dir():
        return None
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, PYTHONPATH=str(path / "src"), NUMBA_CACHE_DIR=cache)
        env.pop("CABLEROBOT_DISABLE_CCORE", None)
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--cycles", str(cycles)]
        # warm the numba cache (a cold cache compiles for about a minute), then measure
        subprocess.run([*cmd, "--repeats", "0"], env=env, cwd=str(path), check=True, capture_output=True)
        res = subprocess.run(
            [*cmd, "--repeats", str(repeats)],
            env=env,
            cwd=str(path),
            check=True,
            capture_output=True,
            text=True,
        )
    return json.loads(res.stdout.strip().splitlines()[-1])


def _stats(us) -> tuple[float, float, float]:
    a = np.asarray(us)
    return float(np.median(a)), float(np.percentile(a, 99)), float(np.percentile(a, 99.9))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=3000, help="steps on the 1 kHz reference")
    parser.add_argument("--repeats", type=int, default=3, help="timed passes (fresh controller each)")
    parser.add_argument("--baseline", type=Path, default=Path("/tmp/baseline"), help="issue-10 baseline tree")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:  # inside the baseline: its default path (numba kernels), JSON on stdout
        res = measure(args.cycles, args.repeats, ("-",))
        print(json.dumps({k: v[0] for k, v in res.items()}))
        return 0
    from cablerobot import _ccore

    base = _baseline(args.baseline, args.cycles, args.repeats)
    res = measure(args.cycles, args.repeats, ("auto", "python"))
    rows = []
    for kind in ("apc", "std"):
        name = "ApcController" if kind == "apc" else "StdController"
        us, share = res[f"{kind}/auto"]
        rows.append((f'`{name}.step`, default `core="auto"` ({share:.0%} of steps in C)', us))
        rows.append((f'`{name}.step`, `core="python"` (numpy reference)', res[f"{kind}/python"][0]))
        if base is not None:
            rows.append((f"`{name}.step`, baseline (issue 10 filed, numba)", base[f"{kind}/-"]))
    ref_med = _stats(base["apc/-"])[0] if base is not None else None
    print(f"## Controller step from Python, copacabana, {args.cycles} steps x {args.repeats} at 1 kHz")
    print(f"\nC core available: {_ccore.available()}; supervisor on; APC force margin 10 N\n")
    print("| what | steps | median [us] | p99 [us] | p99.9 [us] | baseline APC median / median |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, us in rows:
        med, p99, p999 = _stats(us)
        ratio = f"{ref_med / med:.1f}x" if ref_med else "-"
        print(f"| {name} | {len(us)} | {med:.2f} | {p99:.2f} | {p999:.2f} | {ratio} |")
    print("\nTargets (issue 10): APC median <= 10 us (>= 7x the baseline), p99 <= 30 us; STD median <= 5 us.")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
