"""Force-distribution methods side by side: feasible share and time per pose (issue 12).

Run from the project root::

    .venv/bin/python benchmarks/distributions.py [--poses 200] [--robots copacabana caspr:CAROCA]

For each robot, ``--poses`` random poses in the inner part of the frame box (suspended robots: 1-2 m below
the anchors) with a random payload of 0-150 kg; every method of
:func:`cablerobot.force_distribution` solves the whole batch in one call. Prints a markdown table per
robot: the feasible share (beside the LP oracle's, :func:`cablerobot.force_distribution_exists`) and the
time per pose (median and range over ``--repeats`` calls; COBYLA on a tenth of the poses, it takes ~60 ms
each). Every method of ``METHODS`` is a row, the energy-efficient closed forms ``cfee`` / ``acfee`` included,
with the mean force sum over the feasible poses (what the energy-efficient methods lower).
A robot ``wirex:FILE`` / ``caspr:NAME`` is read from the repository's ``tests/data/community``.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import cablerobot as cr  # noqa: E402
from cablerobot.statics.distributions import METHODS  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "community"


def _robot(name: str) -> cr.Robot:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if name.startswith("wirex:"):
            return cr.load_robot(DATA / "wirex" / name[6:])
        if name.startswith("caspr:"):
            return cr.load_robot(DATA / "caspr" / name[6:])
        return cr.load_robot(name)


def _case(robot: cr.Robot, k: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``k`` random poses in the inner part of the frame box and their gravity wrenches (0-150 kg payload)."""
    rng = np.random.default_rng(seed)
    a = robot.frame_anchors
    c, span = a.mean(axis=0), np.ptp(a, axis=0)
    lo, hi = c - 0.2 * span, c + 0.2 * span
    if span[2] < 0.5 and robot.motion_pattern in ("3R3T", "3T"):  # suspended: all anchors at one height
        lo[2], hi[2] = a[:, 2].max() - 2.0, a[:, 2].max() - 1.0
    if robot.pose_size == 3 and robot.motion_pattern != "3T":  # planar [x, y, phi]
        poses = np.column_stack([rng.uniform(lo[:2], hi[:2], (k, 2)), rng.uniform(-0.1, 0.1, k)])
    elif robot.pose_size == 3:
        poses = rng.uniform(lo, hi, (k, 3))
    else:
        poses = np.column_stack([rng.uniform(lo, hi, (k, 3)), rng.uniform(-0.05, 0.05, (k, 3))])
    payload = rng.uniform(0.0, 150.0, k)
    w = np.stack(
        [cr.gravity_wrench(robot, p, payload_mass=float(q)) for p, q in zip(poses, payload, strict=True)]
    )
    return poses, w


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--poses", type=int, default=200)
    p.add_argument("--robots", nargs="+", default=["copacabana", "caspr:CAROCA"])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    for name in args.robots:
        robot = _robot(name)
        poses, w = _case(robot, args.poses, args.seed)
        AT = cr.structure_matrix(robot, poses)
        oracle = np.asarray(cr.force_distribution_exists(AT, w, robot.f_min, robot.f_max)[0], dtype=bool)
        head = f"{name}: {robot.name} (m = {robot.m}, n = {robot.n})"
        print(f"\n## {head}, {len(poses)} poses, 0-150 kg payload\n")
        print(f"LP oracle: a feasible distribution exists at {100 * oracle.mean():.1f} % of the poses\n")
        print("| method | feasible | time per pose [us], median | range over runs [us] | "
              "agrees with the LP | mean sum f where feasible [N] |")
        print("|---|---:|---:|---:|---:|---:|")
        for method in METHODS:
            k = max(1, len(poses) // 10) if method == "cobyla" else len(poses)
            if method == "barycentre" and robot.m - robot.n != 2:
                print(f"| {method} | (redundancy 2 only) | | | | |")
                continue
            times = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                res = cr.force_distribution(robot, poses[:k], w[:k], method)
                times.append((time.perf_counter() - t0) / k)
            feas = np.asarray(res.feasible)
            agree = np.mean(feas == oracle[:k])
            us = 1e6 * np.asarray(times)
            fsum = res.forces[feas].sum(axis=-1).mean() if feas.any() else float("nan")
            label = f"{method} (first {k} poses)" if k < len(poses) else method
            print(f"| {label} | {100 * feas.mean():.1f} % | {np.median(us):.1f} | "
                  f"{us.min():.1f}-{us.max():.1f} | {100 * agree:.1f} % | {fsum:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
