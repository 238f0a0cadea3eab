"""Benchmark of the prepared one-pose APIs (issue 10, item 3) against today's public one-pose calls.

Run::

    .venv/bin/python benchmarks/planner.py [--robot copacabana] [--poses 2000] [--eta 0.2]

Times, call by call with ``time.perf_counter_ns`` in one process on the same poses (random interior
poses of the robot, its gravity wrench):

* ``PreloadPlanner.solve`` (and with ``out=``) vs ``preload_forces(robot, pose, w, eta)``;
* ``KinematicsPlanner.lengths_and_structure`` vs ``cable_lengths`` + ``structure_matrix``.

Prints a markdown table (median and p99 in us, ratio of the medians) and the machine load, and
checks the issue's target for the preload call (median <= 30 us and >= 35x ``preload_forces``).
Which implementation the planners use is printed (compiled C core or the fallback).
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import numpy as np

import cablerobot as cr
from cablerobot import _ccore

TARGET_US = 30.0
TARGET_RATIO = 35.0


def sample_poses(robot: cr.Robot, k: int, seed: int = 1) -> np.ndarray:
    """Central 60 % of the frame anchors' box, small angles."""
    rng = np.random.default_rng(seed)
    a = robot.frame_anchors
    c, h = (a.min(0) + a.max(0)) / 2, (a.max(0) - a.min(0)) / 2 * 0.6
    pos = rng.uniform(c - h, c + h, (k, 3))
    if robot.motion_pattern == "3R3T":
        return np.column_stack([pos, rng.uniform(-0.1, 0.1, (k, 3))])
    if robot.motion_pattern == "1R2T":
        return np.column_stack([pos[:, :2], rng.uniform(-0.2, 0.2, k)])
    return pos[:, : robot.pose_size]


def per_call_us(fn: Callable[[int], object], k: int, warmup: int = 50) -> np.ndarray:
    """Durations of ``fn(i)`` for ``i = 0 .. k-1`` in microseconds."""
    for i in range(min(warmup, k)):
        fn(i)
    out = np.empty(k)
    clock = time.perf_counter_ns
    for i in range(k):
        t0 = clock()
        fn(i)
        out[i] = clock() - t0
    return out / 1e3


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="copacabana")
    ap.add_argument("--poses", type=int, default=2000)
    ap.add_argument("--eta", type=float, default=0.2)
    args = ap.parse_args(argv)

    robot = cr.load_robot(args.robot)
    poses = sample_poses(robot, args.poses)
    w = cr.gravity_wrench(robot, poses)
    eta = args.eta
    planner, kin = cr.PreloadPlanner(robot), cr.KinematicsPlanner(robot)
    out = np.empty(robot.m)
    kout = (np.empty(robot.m), np.empty((robot.n, robot.m)))
    k_slow = min(args.poses, 500)  # the public calls take ~1 ms each

    # same answers first (the benchmark times what the tests check)
    for i in range(0, k_slow, 25):
        a, b = planner.solve(poses[i], w[i], eta), cr.preload_forces(robot, poses[i], w[i], eta)
        assert a.status == b.status and np.allclose(a.forces, b.forces, rtol=1e-9, atol=1e-9), i

    load_before = os.getloadavg()
    t = {
        "PreloadPlanner.solve": per_call_us(lambda i: planner.solve(poses[i], w[i], eta), args.poses),
        "PreloadPlanner.solve(out=)": per_call_us(
            lambda i: planner.solve(poses[i], w[i], eta, out=out), args.poses
        ),
        "preload_forces (one pose)": per_call_us(
            lambda i: cr.preload_forces(robot, poses[i], w[i], eta), k_slow
        ),
        "KinematicsPlanner.lengths_and_structure": per_call_us(
            lambda i: kin.lengths_and_structure(poses[i], out=kout), args.poses
        ),
        "cable_lengths + structure_matrix": per_call_us(
            lambda i: (cr.cable_lengths(robot, poses[i]), cr.structure_matrix(robot, poses[i])), k_slow
        ),
    }
    load_after = os.getloadavg()

    impl = "compiled C core" if planner.compiled else f"fallback ({_ccore.reason()})"
    print(f"robot {robot.name} (m = {robot.m}, n = {robot.n}), eta = {eta}, planners: {impl}")
    loads = f"{load_before[0]:.2f} / {load_after[0]:.2f}"
    print(f"load average (1 min) before / after: {loads}, {os.cpu_count()} cpus")
    print()
    print("| call | calls | median us | p99 us | ratio to the planner (medians) |")
    print("|---|---|---|---|---|")
    ref = {"preload": float(np.median(t["PreloadPlanner.solve"])),
           "kin": float(np.median(t["KinematicsPlanner.lengths_and_structure"]))}  # fmt: skip
    for name, us in t.items():
        base = ref["kin"] if ("Kinematics" in name or "cable_lengths" in name) else ref["preload"]
        med = float(np.median(us))
        print(f"| {name} | {us.size} | {med:.2f} | {np.percentile(us, 99):.2f} | {med / base:.1f}x |")
    med = ref["preload"]
    ratio = float(np.median(t["preload_forces (one pose)"])) / med
    ok = med <= TARGET_US and ratio >= TARGET_RATIO
    print()
    print(
        f"target (issue 10): PreloadPlanner.solve median <= {TARGET_US:g} us and >= {TARGET_RATIO:g}x "
        f"preload_forces: {med:.2f} us, {ratio:.0f}x -> {'met' if ok else 'NOT met'}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
