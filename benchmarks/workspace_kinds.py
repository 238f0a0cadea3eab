"""Workspace kinds, interference and hull volumes: time per pose and convergence (issue 12).

Run from the project root::

    .venv/bin/python benchmarks/workspace_kinds.py [--poses 4096] [--repeats 5]

Prints three markdown tables:

1. time per pose of :func:`cablerobot.analysis.evaluate_poses` per workspace kind (feasible, wrench-set with a
   64-vertex box of applied wrenches, closure, feasible + interference), one eta, on copacabana and WireX
   IPAnema2 (median and range over ``--repeats`` calls on the same ``--poses`` poses of the default grid);
2. :func:`cablerobot.check_interference` on those poses of copacabana: without obstacles, with a box
   obstacle and with the same box as a 12-triangle mesh;
3. copacabana's total orientation workspace (0 and 10 deg yaw, eta 0.5) on cubic grids of 10 to 40 points
   per axis: grid volume, hull (marching-cubes) volume, surface and whether the hull is watertight.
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
from cablerobot.analysis import WorkspaceGrid, compute_workspace, evaluate_poses  # noqa: E402
from cablerobot.analysis.workspace_hull import grid_volume, workspace_mesh  # noqa: E402
from cablerobot.analysis.wrench_sets import WrenchSet  # noqa: E402
from cablerobot.model.obstacles import BoxObstacle, MeshObstacle, TriangleMesh  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "community"


def _timed(fn, repeats: int) -> list[float]:
    fn()  # warm-up
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def _us(ts: list[float], n: int) -> str:
    a = np.array(ts) / n * 1e6
    return f"{np.median(a):.1f} ({a.min():.1f}-{a.max():.1f})"


def _grid_poses(robot: cr.Robot, n: int) -> np.ndarray:
    grid = WorkspaceGrid.default(robot)
    return grid.flat_poses(0, min(n, grid.size))


def kinds_table(poses_n: int, repeats: int) -> str:
    rows = ["| kind | copacabana us/pose | IPAnema2 us/pose |", "|---|---:|---:|"]
    robots = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robots["copacabana"] = cr.load_robot("copacabana")
        robots["IPAnema2"] = cr.load_robot(DATA / "wirex" / "IPAnema2.wcrfx")
    cases = {
        "feasible": {},
        "wrench-set (64 vertices)": {"kind": "wrench-set"},
        "closure": {"kind": "closure"},
        "feasible + interference": {"interference": 0.0},
    }
    cells: dict[str, list[str]] = {k: [] for k in cases}
    for robot in robots.values():
        poses = _grid_poses(robot, poses_n)
        box = WrenchSet.box([20.0, 20.0, 20.0, 2.0, 2.0, 2.0])
        for name, kw in cases.items():
            kw = dict(kw, wrench_set=box) if kw.get("kind") == "wrench-set" else kw
            ts = _timed(lambda r=robot, q=poses, kw=kw: evaluate_poses(r, q, [0.5], keep_forces=False, **kw),
                        repeats)
            cells[name].append(_us(ts, poses.shape[0]))
    for name, c in cells.items():
        rows.append(f"| {name} | {c[0]} | {c[1]} |")
    return "\n".join(rows)


def interference_table(poses_n: int, repeats: int) -> str:
    robot = cr.load_robot("copacabana")
    poses = _grid_poses(robot, poses_n)
    lo, hi = np.array([0.3, 0.3, 1.6]), np.array([0.9, 0.9, 1.8])
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    faces = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],
                      [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    cases = {
        "no obstacles": (),
        "one box obstacle": (BoxObstacle("box", lo, hi),),
        "the same box as a 12-triangle mesh": (MeshObstacle("mesh", TriangleMesh(corners, faces)),),
    }
    rows = [f"| check_interference, copacabana, {poses.shape[0]} poses | clearance 0: s "
            "| clearance 0.05 m: s |", "|---|---:|---:|"]
    for name, obs in cases.items():
        c = []
        for clearance in (0.0, 0.05):
            ts = _timed(lambda obs=obs, cl=clearance: cr.check_interference(robot, poses, clearance=cl,
                                                                            obstacles=obs), repeats)
            c.append(f"{np.median(ts):.3f} ({min(ts):.3f}-{max(ts):.3f})")
        rows.append(f"| {name} | {c[0]} | {c[1]} |")
    return "\n".join(rows)


def volume_table() -> str:
    robot = cr.load_robot("copacabana")
    rows = ["| grid points per axis | grid volume m^3 | hull volume m^3 | surface m^2 | watertight |",
            "|---:|---:|---:|---:|---:|"]
    for n in (10, 16, 20, 28, 40):
        grid = WorkspaceGrid.from_bounds(robot, [(-1.5, 2.2, n), (-1.1, 1.1, n), (0.0, 2.7, n)],
                                         [[0.0, 0.0, 0.0], [0.0, 0.0, np.radians(10.0)]])
        res = compute_workspace(robot, grid, [0.5], keep_forces=False)
        mask = res.total_orientation_feasible[0]
        mesh = workspace_mesh(mask, grid.axes)
        rows.append(f"| {n} | {grid_volume(mask, grid.axes):.3f} | {mesh.volume:.3f} | {mesh.area:.2f} | "
                    f"{mesh.watertight} |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--poses", type=int, default=4096)
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args(argv)
    print("## time per pose per workspace kind (evaluate_poses, one eta, one thread)\n")
    print(kinds_table(args.poses, args.repeats))
    print("\n## interference check\n")
    print(interference_table(args.poses, args.repeats))
    print("\n## hull volume against grid size (total orientation workspace, 0 and 10 deg yaw, eta 0.5)\n")
    print(volume_table())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
