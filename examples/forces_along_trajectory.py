"""Forces along your own trajectory: the exact preload on a path of your choice, pose by pose and as a batch.

What it shows
-------------
A horizontal circle of radius 0.4 m at z = 1.5 m on the bundled COPacabana robot, with the platform
turning about z by up to 10 degrees and a 15.2 kg payload, sampled with a quintic (rest-to-rest) time law:

- ``cr.PreloadPlanner``: prepared once, one call per pose (what a control loop does each cycle), at
  eta = 0.2 (low preload) and 0.8 (high preload);
- ``cr.preload_forces`` on the whole path at once (a batch ``(k, 6)`` in, ``(k, 8)`` out) gives the same
  forces; ``A^T f = w_c`` is checked at every pose;
- the result as ``forces.csv`` (time, pose, forces of cables 1..8 per eta) and ``forces.png`` (needs
  matplotlib, the ``plot`` extra; skipped with a message without it).

Run it
------
``python examples/forces_along_trajectory.py [--out DIR] [--small]`` (``--small``: 60 poses instead of 600).
"""

from __future__ import annotations

import numpy as np
from _common import parse_args

import cablerobot as cr

ETAS = (0.2, 0.8)


def circle_path(count: int, duration: float = 6.0) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and poses ``(count, 6)`` of the circle, rest to rest."""
    t = np.linspace(0.0, duration, count)
    s, _ = cr.quintic(t / duration)  # 0 -> 1 with zero speed and acceleration at both ends
    phi = 2.0 * np.pi * s
    poses = np.zeros((count, 6))
    poses[:, 0] = 0.4 * np.cos(phi) - 0.4  # starts and ends at x = 0
    poses[:, 1] = 0.4 * np.sin(phi)
    poses[:, 2] = 1.5
    poses[:, 5] = np.radians(10.0) * np.sin(phi)
    return t, poses


def main() -> None:
    args = parse_args(__doc__, "forces_along_trajectory")
    robot = cr.load_robot("copacabana")
    t, poses = circle_path(60 if args.small else 600)
    w_c = cr.gravity_wrench(robot, poses, payload_mass=15.2)  # (k, 6): the platform and the payload
    planner = cr.PreloadPlanner(robot)
    AT = cr.structure_matrix(robot, poses)  # (k, 6, 8)

    forces = {}
    for eta in ETAS:
        f = np.empty((len(t), robot.m))
        for k in range(len(t)):  # one call per pose, as in a control cycle
            res = planner.solve(poses[k], w_c[k], eta)
            if not res.feasible:
                print(f"t = {t[k]:.2f} s, eta = {eta}: no feasible distribution ({res.status})")
            f[k] = res.forces
        batch = cr.preload_forces(robot, poses, w_c, eta)  # the whole path at once
        assert np.allclose(batch.forces, f, atol=1e-6), "planner and batch disagree"
        assert np.allclose(np.einsum("kij,kj->ki", AT, f), w_c, atol=1e-6)
        forces[eta] = f
        lo, hi = f.min(axis=0), f.max(axis=0)
        print(f"eta = {eta}: forces {f.min():.1f}..{f.max():.1f} N; per cable min/max: "
              + ", ".join(f"{robot.cable_label(i)} {lo[i]:.0f}/{hi[i]:.0f}" for i in range(robot.m)))

    header = ["t_s", "x", "y", "z", "alpha", "beta", "gamma"] + [
        f"f{i + 1}_eta{eta:g}" for eta in ETAS for i in range(robot.m)
    ]
    table = np.column_stack([t, poses, *(forces[eta] for eta in ETAS)])
    np.savetxt(args.out / "forces.csv", table, delimiter=",", header=",".join(header), comments="",
               fmt="%.10g")
    print(f"wrote {args.out / 'forces.csv'} ({table.shape[0]} rows)")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print('no matplotlib: forces.png skipped (pip install "cablerobot[plot]")')
        return
    fig, axes = plt.subplots(1, len(ETAS), figsize=(11, 4), sharey=True)
    for ax, eta in zip(axes, ETAS, strict=True):
        for i in range(robot.m):
            ax.plot(t, forces[eta][:, i], label=robot.cable_label(i))
        ax.axhline(robot.f_min[0], color="r", ls="--", lw=0.8)
        ax.axhline(robot.f_max[0], color="r", ls="--", lw=0.8)
        ax.set(title=f"exact preload, eta = {eta:g}", xlabel="t [s]")
    axes[0].set_ylabel("cable force [N]")
    axes[-1].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(args.out / "forces.png", dpi=90)
    plt.close(fig)
    print(f"wrote {args.out / 'forces.png'}")


if __name__ == "__main__":
    main()
