"""How often the closed form (CF) and the improved closed form (ICF) find a distribution the LP says exists.

Random poses in the frame box (seeded; small rotations for robots with orientation), gravity of the platform
plus a random payload up to 20 kg, the robot's limits. Prints a markdown table: the poses where a
distribution exists (the LP oracle, HiGHS), and how many of them CF and ICF solve. Run::

    .venv/bin/python scripts/closed_form_success.py [--poses 2000] [--seed 1]
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

import cablerobot as cr
from cablerobot.errors import PoseError


def _robots() -> list[tuple[str, cr.Robot]]:
    copa = cr.load_robot("copacabana")
    return [
        ("copacabana (rho 2)", copa),
        ("copacabana, cables 1-7 (rho 1)", copa.select_cables(range(7))),
        ("planar4 (rho 1)", cr.load_robot("planar4")),
        ("pointmass4 (rho 1)", cr.load_robot("pointmass4")),
    ]


def _valid_poses(robot: cr.Robot, k: int, rng: np.random.Generator) -> np.ndarray:
    lo, hi = robot.frame_anchors.min(axis=0), robot.frame_anchors.max(axis=0)
    out = []
    while len(out) < k:
        full = np.concatenate([lo + rng.uniform(0.1, 0.9, 3) * (hi - lo), rng.uniform(-0.1, 0.1, 3)])
        pose = full[list(robot.pose_indices)]
        try:
            AT = cr.structure_matrix(robot, pose)
        except PoseError:
            continue
        if np.linalg.svd(AT, compute_uv=False)[-1] > 1e-6:
            out.append(pose)
    return np.array(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    print("| robot | poses | a distribution exists (LP) | CF solves | ICF solves |")
    print("|---|---|---|---|---|")
    for label, robot in _robots():
        poses = _valid_poses(robot, args.poses, rng)
        payload = rng.uniform(0.0, 20.0, len(poses))
        w = cr.gravity_wrench(robot, poses, payload_mass=payload)
        AT = cr.structure_matrix(robot, poses)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            exists, _ = cr.force_distribution_exists(AT, w, robot.f_min, robot.f_max)
            cf = cr.closed_form_forces(robot, poses, w).feasible
            icf = cr.closed_form_forces(robot, poses, w, improved=True).feasible
        exists = np.asarray(exists, dtype=bool)
        assert not np.any(icf & ~exists) and not np.any(cf & ~exists), "a closed form beat the LP"
        print(f"| {label} | {len(poses)} | {int(exists.sum())} | {int(cf.sum())} | {int(icf.sum())} |")


if __name__ == "__main__":
    main()
