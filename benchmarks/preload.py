"""Benchmark of the preload chain: this tree (C core) beside the baseline (numba) in the same run.

Run from the project root::

    .venv/bin/python benchmarks/preload.py [--poses 10000] [--repeat 7] [--baseline /tmp/baseline]

Each code base runs in its own subprocess (``--worker``; the baseline with
``PYTHONPATH=<baseline>/src``, its numba kernels warmed up before timing), alternately, on the
same inputs (fixed seeds). Prints markdown tables:

* batch kinematics on ``--poses`` poses (copacabana): this tree's ``fast_kinematics_batch``
  (``cr_batch_ik``, one C call) and ``cable_geometry`` + ``structure_matrix_from_geometry``
  (numpy, both trees); the baseline's numba ``fast_kinematics`` looped over the poses;
* batch preload on ``--poses`` poses per redundancy (rho = 0 square6, 1 planar4, 2 copacabana,
  3 copacabana9; gravity with a random payload, eta = 0.5): ``preload_exact`` on a batch of
  ``A^T`` (QR pseudo-inverse and nullspace, exact projection; C batch kernels vs numba kernels);
  and ``preload_forces`` for the paper's path study (3001 poses x 3 eta);
* the per-cycle chain (one pose, in-process): ``fast_kinematics`` + ``preload_exact``,
  median and p99;
* SLSQP / COBYLA (the paper's solvers, solve only) beside the chain, this tree only.

Batch rows give the median (and the fastest) of ``--repeat`` runs; ratio = baseline / tree
(> 1: this tree is faster). The machine's speed swings ~2x: run it several times.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve()
ROOT = HERE.parents[1]

#: robots of the batch preload rows, by redundancy
RHO_ROBOTS = {0: "square6", 1: "planar4", 2: "copacabana", 3: "copacabana9"}


def _robot(name: str):
    import cablerobot as cr

    if name == "square6":
        return cr.load_robot("copacabana").select_cables(range(6))
    if name == "copacabana9":
        return cr.load_robot("copacabana").select_cables([*range(8), 3])
    return cr.load_robot(name)


def _interior(robot, k: int, rng: np.random.Generator) -> np.ndarray:
    a = robot.frame_anchors
    c, h = (a.min(0) + a.max(0)) / 2, (a.max(0) - a.min(0)) / 2 * 0.5
    if robot.motion_pattern == "3R3T":
        h = h * np.array([1.0, 1.0, 0.6])
        c = c - np.array([0.0, 0.0, 0.2 * h[2]])
    pos = rng.uniform(c - h, c + h, (k, 3))
    if robot.motion_pattern == "3R3T":
        return np.column_stack([pos, rng.uniform(-0.05, 0.05, (k, 3))])
    if robot.motion_pattern == "1R2T":
        return np.column_stack([pos[:, :2], rng.uniform(-0.1, 0.1, k)])
    return pos[:, : robot.pose_size]


def _times(fn, repeat: int) -> tuple[float, float]:
    fn()  # warm up (caches, JIT of the baseline)
    t = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        t.append(time.perf_counter() - t0)
    return float(np.median(t)), float(np.min(t))


def _per_call(fn, k: int) -> tuple[float, float]:
    for i in range(min(k, 50)):
        fn(i)
    s = np.empty(k)
    for i in range(k):
        t0 = time.perf_counter()
        fn(i)
        s[i] = time.perf_counter() - t0
    return float(np.median(s) * 1e6), float(np.percentile(s, 99) * 1e6)


def _kernels_only(kind: str, AT: np.ndarray, w: np.ndarray, fref, lo, hi):
    """The compiled batch kernels without the Python around them (no least-violation LP):
    tree ``cr_batch_pinv_nullspace`` + ``cr_batch_project``, baseline the numba kernels."""
    B, n, m = AT.shape
    F = [np.ascontiguousarray(np.broadcast_to(x, (B, m))) for x in (fref, lo, hi)]
    tol, it = 1e-9 * max(1.0, float(np.abs(hi).max())), 20 * m
    if kind == "tree":
        from cablerobot.statics import _cbatch

        def run() -> None:
            P, N, _ = _cbatch.pinv_nullspace(AT, 1e-10)
            _cbatch.project(N, np.einsum("bmn,bn->bm", P, w), *F, tol, it)
    else:
        from cablerobot.statics._jit import kernels

        k = kernels("numba")
        flat = np.ascontiguousarray(AT)

        def run() -> None:
            P, N, bad = np.empty((B, m, n)), np.empty((B, m, m - n)), np.zeros(B, dtype=np.int64)
            k["qr_pinv_nullspace_batch"](flat, 1e-10, P, N, bad)
            fp = np.einsum("bmn,bn->bm", P, w)
            lam, f = np.empty((B, m - n)), np.empty((B, m))
            st, its = np.empty(B, dtype=np.int64), np.empty(B, dtype=np.int64)
            k["project_batch"](N, fp, *F, tol, it, lam, f, st, its)

    return run


def worker(kind: str, poses_n: int, repeat: int, chain_n: int) -> dict:
    """Timings of the code base on sys.path (``kind``: "tree" or "baseline")."""
    import cablerobot as cr
    from cablerobot.kinematics.fast import FastRobot, fast_kinematics
    from cablerobot.kinematics.inverse import cable_geometry, structure_matrix_from_geometry
    from cablerobot.statics.exact import preload_exact

    backend = "c" if kind == "tree" else "numba"
    out: dict = {"version": cr.__file__}
    rng = np.random.default_rng(0)
    robot = cr.load_robot("copacabana")
    fr = FastRobot.from_robot(robot)
    poses = _interior(robot, poses_n, rng)
    if kind == "tree":
        from cablerobot.kinematics.fast import fast_kinematics_batch

        out["ik: fast_kinematics_batch (C, one call)"] = _times(
            lambda: fast_kinematics_batch(fr, poses), repeat
        )
    else:
        lb, ab = np.empty(robot.m), np.empty((robot.n, robot.m))

        def loop() -> None:
            for p in poses:
                fast_kinematics(fr, p, "numba", out=(lb, ab))

        out["ik: fast_kinematics looped (numba)"] = _times(loop, repeat)
    out["ik: cable_geometry + structure_matrix (numpy)"] = _times(
        lambda: structure_matrix_from_geometry(robot, cable_geometry(robot, poses)), repeat
    )
    for rho, name in RHO_ROBOTS.items():
        rob = _robot(name)
        P = _interior(rob, poses_n, np.random.default_rng(rho + 1))
        AT = cr.structure_matrix(rob, P)
        w = cr.gravity_wrench(rob, P, payload_mass=np.random.default_rng(9).uniform(0, 5, poses_n))
        lo, hi = np.asarray(rob.f_min, float), np.asarray(rob.f_max, float)
        fref = 0.5 * (lo + hi)
        res = preload_exact(AT, w, fref, lo, hi, backend=backend)
        feas = int(np.sum(np.asarray(res.status) == 0))
        out[f"preload_exact batch, rho = {rho} ({name}, {feas} feasible)"] = _times(
            lambda AT=AT, w=w, fref=fref, lo=lo, hi=hi: preload_exact(AT, w, fref, lo, hi, backend=backend),
            repeat,
        )
        if rho:
            out[f"kernels only: QR pinv + N, projection, rho = {rho}"] = _times(
                _kernels_only(kind, AT, w, fref, lo, hi), repeat
            )
    z = np.arange(0.0, 3.0 + 5e-4, 1e-3)
    path = np.zeros((len(z), 6))
    path[:, 2] = z
    wp = cr.gravity_wrench(robot, path)
    eta = np.array([0.2, 0.5, 0.8])[:, None]
    out["preload_forces path study (3001 poses x 3 eta)"] = _times(
        lambda: cr.preload_forces(robot, path, wp, eta, backend=backend), repeat
    )
    # the per-cycle chain
    cp = _interior(robot, chain_n, np.random.default_rng(5))
    wc = cr.gravity_wrench(robot, cp)
    lo, hi = np.asarray(robot.f_min, float), np.asarray(robot.f_max, float)
    fref = 0.2 * hi + 0.8 * lo
    buf = (np.empty(robot.m), np.empty((robot.n, robot.m)))

    def cycle(i: int) -> None:
        _, AT1 = fast_kinematics(fr, cp[i], backend, out=buf)
        preload_exact(AT1, wc[i], fref, lo, hi, backend=backend)

    out["cycle"] = _per_call(cycle, chain_n)
    if kind == "tree":
        from cablerobot.statics.nullspace import pseudo_inverse_and_nullspace
        from cablerobot.statics.scipy_methods import solve_scipy_one

        AT = cr.structure_matrix(robot, cp)
        pinv, N = pseudo_inverse_and_nullspace(AT)
        fp = np.einsum("kmn,kn->km", pinv, wc)
        for method, k in (("slsqp", 300), ("cobyla", 30)):
            out[f"scipy {method}"] = _per_call(
                lambda i, method=method: solve_scipy_one(method, N[i], fp[i], fref, lo, hi, np.zeros(2)), k
            )
    return out


def _run(kind: str, args, baseline: Path) -> dict:
    env = dict(os.environ)
    cwd = ROOT
    if kind == "baseline":
        env["PYTHONPATH"] = str(baseline / "src")
        cwd = baseline
    cmd = [
        sys.executable,
        str(HERE),
        "--worker",
        kind,
        "--poses",
        str(args.poses),
        "--repeat",
        str(args.repeat),
        "--chain",
        str(args.chain),
    ]
    res = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=10_000, help="poses per batch row")
    parser.add_argument("--repeat", type=int, default=7, help="timed runs per batch row")
    parser.add_argument("--chain", type=int, default=2000, help="poses of the per-cycle chain")
    parser.add_argument("--baseline", type=Path, default=Path("/tmp/baseline"), help="baseline source tree")
    parser.add_argument("--rounds", type=int, default=1, help="tree/baseline alternations (median over them)")
    parser.add_argument("--worker", choices=["tree", "baseline"], help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        print(json.dumps(worker(args.worker, args.poses, args.repeat, args.chain)))
        return 0
    have_base = (args.baseline / "src" / "cablerobot").is_dir()
    runs: dict[str, list[dict]] = {"tree": [], "baseline": []}
    for _ in range(args.rounds):
        runs["tree"].append(_run("tree", args, args.baseline))
        if have_base:
            runs["baseline"].append(_run("baseline", args, args.baseline))

    def med(kind: str, key: str) -> tuple[float, float] | None:
        vals = [r[key] for r in runs[kind] if key in r]
        return tuple(np.median(np.array(vals), axis=0)) if vals else None

    tree, base = runs["tree"][0], runs["baseline"][0] if runs["baseline"] else {}
    print(
        f"## Preload benchmark: this tree (C core) vs baseline {args.baseline if have_base else '(absent)'} "
        f"(numba), same run, {args.rounds} round(s)\n"
    )
    print(
        f"Batch rows: {args.poses} poses, median of {args.repeat} runs (fastest in brackets); "
        "ratio = baseline / tree.\n"
    )
    print("| what | tree [ms] | baseline [ms] | ratio |")
    print("|---|---:|---:|---:|")
    t_ik = med("tree", "ik: fast_kinematics_batch (C, one call)")
    b_ik = med("baseline", "ik: fast_kinematics looped (numba)")
    print(
        f"| batch IK + A^T: tree `fast_kinematics_batch` (C) vs baseline numba `fast_kinematics` loop "
        f"| {t_ik[0] * 1e3:.2f} ({t_ik[1] * 1e3:.2f}) | "
        + (f"{b_ik[0] * 1e3:.2f} ({b_ik[1] * 1e3:.2f}) | {b_ik[0] / t_ik[0]:.1f}x |" if b_ik else "- | - |")
    )
    keys = [k for k in tree if k.startswith(("ik: cable", "preload_exact", "kernels only", "preload_forces"))]
    for key in keys:
        t = med("tree", key)
        # the baseline row with the same meaning (its feasible count is part of the key)
        bkey = next((k for k in base if k.split(" (")[0] == key.split(" (")[0]), None)
        b = med("baseline", bkey) if bkey else None
        cells = f"{b[0] * 1e3:.2f} ({b[1] * 1e3:.2f}) | {b[0] / t[0]:.1f}x" if b else "- | -"
        print(f"| {key} | {t[0] * 1e3:.2f} ({t[1] * 1e3:.2f}) | {cells} |")
    print()
    print("| per-cycle chain (one pose): fast_kinematics + preload_exact | median [us] | p99 [us] |")
    print("|---|---:|---:|")
    t = med("tree", "cycle")
    print(f"| tree (C core) | {t[0]:.1f} | {t[1]:.1f} |")
    b = med("baseline", "cycle")
    if b:
        print(f"| baseline (numba) | {b[0]:.1f} | {b[1]:.1f} |")
        print(f"| ratio baseline / tree | {b[0] / t[0]:.1f}x | {b[1] / t[1]:.1f}x |")
    for method in ("slsqp", "cobyla"):
        s = med("tree", f"scipy {method}")
        print(
            f"| {method.upper()} solve only (tree; {s[0] / t[0]:.0f}x the chain) | {s[0]:.1f} | {s[1]:.1f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
