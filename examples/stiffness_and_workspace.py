"""Stiffness and workspace from Python: what preload buys, pose by pose and over a grid.

What it shows
-------------
On the bundled COPacabana robot at eta = 0.2 and 0.8 (exact preload for gravity):

- ``cr.stiffness_matrix`` (elastic plus geometric part, ``(6, 6)``), ``cr.translational_stiffness``
  (the stiffness against a force in the worst direction, and that direction) and ``cr.natural_frequencies``
  with ``cr.mass_matrix``, at one pose;
- ``cr.compute_workspace`` on a small grid (positions times two orientations): which positions are
  wrench-feasible at every orientation, the capacity margin (the smallest distance of any force to its
  limits) and the mean stiffness, per eta; the result as ``workspace.npz`` (``cablerobot view
  --workspace`` reads it; ``view_from_python.py`` shows it in 3-D).

Run it
------
``python examples/stiffness_and_workspace.py [--out DIR] [--small]`` (``--small``: a 5 x 5 x 4 grid,
else 11 x 11 x 9). Needs Dask (the ``distributed`` extra); ``compute_workspace(..., client=...)`` runs
the same chunks on a Dask cluster.
"""

from __future__ import annotations

import numpy as np
from _common import parse_args

import cablerobot as cr
from cablerobot.studies.workspace import save_workspace_results

ETAS = (0.2, 0.8)


def main() -> None:
    args = parse_args(__doc__, "stiffness_and_workspace")
    robot = cr.load_robot("copacabana")
    pose = np.array([0.2, 0.1, 1.4, 0.0, 0.0, np.radians(5.0)])
    w_c = cr.gravity_wrench(robot, pose)
    M = cr.mass_matrix(robot, pose)
    for eta in ETAS:
        f = cr.preload_forces(robot, pose, w_c, eta).forces
        K = cr.stiffness_matrix(robot, pose, f)  # (6, 6), N/m, N/rad, N m/rad
        K_geo = cr.stiffness_matrix(robot, pose, f, part="geometric")
        k_min, direction = cr.translational_stiffness(robot, K)
        freqs = cr.natural_frequencies(robot, K, M)
        print(f"eta = {eta}: forces {f.min():.0f}..{f.max():.0f} N; translational stiffness "
              f"{k_min / 1e3:.1f} kN/m in direction {np.round(direction, 2).tolist()}; geometric part "
              f"{np.linalg.norm(K_geo) / np.linalg.norm(K):.2%} of |K|; lowest natural frequency "
              f"{np.min(freqs):.1f} Hz")

    k = (5, 5, 4) if args.small else (11, 11, 9)
    grid = cr.WorkspaceGrid.from_bounds(
        robot, [(-1.0, 1.0, k[0]), (-1.0, 1.0, k[1]), (0.5, 2.0, k[2])],
        orientations=[[0.0, 0.0, 0.0], [0.0, 0.0, np.radians(5.0)]],
    )
    res = cr.compute_workspace(robot, grid, ETAS, scheduler="sync")  # or a Dask client: client=...
    total = res.total_orientation_feasible  # (E, *positions): feasible at every orientation
    for j, eta in enumerate(res.etas):
        feas = res.feasible[j]
        margin = np.where(feas, res.margin[j], np.nan)
        print(f"eta = {eta:g}: {int(total[j].sum())} of {total[j].size} positions feasible at both "
              f"orientations; largest capacity margin {np.nanmax(margin):.0f} N; mean stiffness "
              f"{np.nanmean(res.stiffness[j]) / 1e3:.0f} kN/m")
    files = save_workspace_results(res, args.out)  # workspace.npz, summary.json (+ parquet with pyarrow)
    print(f"wrote {', '.join(str(f) for f in files)} ({grid.size} poses x {len(ETAS)} etas)")


if __name__ == "__main__":
    main()
