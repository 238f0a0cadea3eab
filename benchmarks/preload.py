"""Benchmark of the preload chain: per control cycle and for the path study.

Run::

    .venv/bin/python benchmarks/preload.py [--poses 2000] [--slsqp 300] [--cobyla 30]

Prints a markdown table:

* per cycle (one pose, in-process): pulley IK + ``A^T`` (:func:`fast_kinematics`)
  + nullspace + particular solution + exact preload (:func:`preload_exact`),
  median and p99, with numba and with the pure-numpy backend;
* the same poses solved by SLSQP and COBYLA (``scipy.optimize.minimize``, the
  paper's solvers; solver call only, given ``N`` and ``f_p``), and the ratios
  to the numba chain;
* batch throughput of :func:`preload_forces` for the paper's path study:
  3001 poses (z = 0 ... 3 m, 1 mm) x 3 eta.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cablerobot import gravity_wrench, load_robot, preload_forces
from cablerobot.kinematics.fast import FastRobot, fast_kinematics, numba_available
from cablerobot.statics.exact import preload_exact
from cablerobot.statics.nullspace import pseudo_inverse_and_nullspace
from cablerobot.statics.scipy_methods import solve_scipy_one


def _stats(samples: list[float]) -> tuple[float, float]:
    a = np.asarray(samples) * 1e6
    return float(np.median(a)), float(np.percentile(a, 99))


def _poses(k: int, rng: np.random.Generator) -> np.ndarray:
    """Half on the paper's vertical path (interior part), half random interior poses."""
    h = k // 2
    path = np.zeros((h, 6))
    path[:, 2] = np.linspace(0.3, 2.0, h)
    rnd = np.column_stack(
        [rng.uniform(-0.4, 0.4, (k - h, 2)), rng.uniform(0.5, 1.8, k - h), rng.uniform(-0.1, 0.1, (k - h, 3))]
    )
    return np.vstack([path, rnd])


def time_chain(robot, poses, eta, backend):
    fr = FastRobot.from_robot(robot)
    w = gravity_wrench(robot, poses)
    fmin, fmax = np.array(robot.f_min), np.array(robot.f_max)
    fref = eta * fmax + (1 - eta) * fmin
    out = (np.empty(robot.m), np.empty((robot.n, robot.m)))
    for i in range(20):  # warm up (JIT, caches)
        _, AT = fast_kinematics(fr, poses[i], backend, out=out)
        preload_exact(AT, w[i], fref, fmin, fmax, backend=backend)
    samples, feasible = [], 0
    for i in range(len(poses)):
        t0 = time.perf_counter()
        _, AT = fast_kinematics(fr, poses[i], backend, out=out)
        sol = preload_exact(AT, w[i], fref, fmin, fmax, backend=backend)
        samples.append(time.perf_counter() - t0)
        feasible += int(sol.status) == 0
    return _stats(samples), feasible


def time_scipy(robot, poses, eta, method):
    from cablerobot import structure_matrix

    w = gravity_wrench(robot, poses)
    AT = structure_matrix(robot, poses)
    pinv, N = pseudo_inverse_and_nullspace(AT)
    fp = np.einsum("kmn,kn->km", pinv, w)
    fmin, fmax = np.array(robot.f_min), np.array(robot.f_max)
    fref = eta * fmax + (1 - eta) * fmin
    samples, ok = [], 0
    for i in range(len(poses)):
        lam0 = np.zeros(N.shape[-1])
        t0 = time.perf_counter()
        _lam, success, _, _ = solve_scipy_one(method, N[i], fp[i], fref, fmin, fmax, lam0)
        samples.append(time.perf_counter() - t0)
        ok += int(success)
    return _stats(samples), ok


def time_batch(robot, backend, repeats=5):
    z = np.arange(0.0, 3.0 + 5e-4, 1e-3)
    poses = np.zeros((len(z), 6))
    poses[:, 2] = z
    w = gravity_wrench(robot, poses)
    eta = np.array([0.2, 0.5, 0.8])[:, None]
    preload_forces(robot, poses, w, eta, backend=backend)  # warm up
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = preload_forces(robot, poses, w, eta, backend=backend)
        samples.append(time.perf_counter() - t0)
    return float(np.median(samples)), res


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=2000, help="poses for the per-cycle chain")
    parser.add_argument("--slsqp", type=int, default=300, help="poses for SLSQP")
    parser.add_argument("--cobyla", type=int, default=30, help="poses for COBYLA")
    parser.add_argument("--eta", type=float, default=0.2)
    args = parser.parse_args(argv)
    robot = load_robot("copacabana")
    rng = np.random.default_rng(0)
    poses = _poses(args.poses, rng)
    rows = []
    backends = (["numba"] if numba_available() else []) + ["numpy"]
    chain = {}
    for be in backends:
        (med, p99), feas = time_chain(robot, poses, args.eta, be)
        chain[be] = med
        rows.append((f"chain IK + A^T + N + exact ({be})", len(poses), med, p99, f"{feas} feasible"))
    ref = chain[backends[0]]
    sub = poses[np.linspace(0, len(poses) - 1, args.slsqp).astype(int)]
    (med, p99), ok = time_scipy(robot, sub, args.eta, "slsqp")
    rows.append(("SLSQP solve only", len(sub), med, p99, f"{ok} reported success"))
    sub = poses[np.linspace(0, len(poses) - 1, args.cobyla).astype(int)]
    (med_c, p99_c), ok_c = time_scipy(robot, sub, args.eta, "cobyla")
    rows.append(("COBYLA solve only", len(sub), med_c, p99_c, f"{ok_c} reported success"))
    print(f"## Preload benchmark (copacabana, eta = {args.eta}, numba: {numba_available()})\n")
    print("| what | poses | median [us] | p99 [us] | ratio to chain (median) | note |")
    print("|---|---:|---:|---:|---:|---|")
    for name, k, med_, p99_, note in rows:
        print(f"| {name} | {k} | {med_:.1f} | {p99_:.1f} | {med_ / ref:.1f}x | {note} |")
    print()
    print("| path study batch (3001 poses x 3 eta) | time [s] | per distribution [us] | feasible |")
    print("|---|---:|---:|---:|")
    for be in backends:
        t, res = time_batch(robot, be)
        n = res.status.size
        print(f"| preload_forces ({be}) | {t:.4f} | {t / n * 1e6:.2f} | {int(np.sum(res.feasible))} of {n} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
