"""Every robot we know of through every layer: the community files (``tests/data/community``), the bundled
ones.

Per robot: it loads; its cable lengths at an interior pose equal an independent computation (the pulley's
leaving point found by root-finding the tangency condition on the pulley circle, not by the package's closed
form); ``FK(IK(y)) = y``; the forces at that pose satisfy ``A^T f = w_c`` inside the limits or are
flagged infeasible; and the default `study` and `workspace` commands run (coarse, to stay in budget).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation
from tests.community_data import COMMUNITY as DATA

import cablerobot as cr

ROOT = Path(__file__).resolve().parents[1]
WIREX = sorted((DATA / "wirex").glob("*.wcrfx"))
CASPR = sorted(p.parent for p in (DATA / "caspr").glob("*/*_cables.xml"))
SOURCES = [*cr.bundled_robots(), *(str(p) for p in WIREX), *(str(p) for p in CASPR)]
IDS = [Path(s).stem if "/" in s else s for s in SOURCES]



def _load(source: str) -> cr.Robot:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return cr.load_robot(source)


def _rotation(robot: cr.Robot, pose: np.ndarray) -> np.ndarray:
    full = np.zeros(6)
    full[list(robot.pose_indices)] = pose
    return Rotation.from_euler("xyz", full[3:]).as_matrix(), full[:3]


def _reference_lengths(robot: cr.Robot, pose: np.ndarray) -> np.ndarray:
    """Cable lengths from the geometry alone: straight line, or wrap + tangent found by root-finding."""
    R, r = _rotation(robot, pose)
    out = np.empty(robot.m)
    for i in range(robot.m):
        p = r + R @ robot.platform_anchors[i]
        a, rp = robot.frame_anchors[i], robot.pulley_radii[i]
        if rp == 0.0:
            out[i] = np.linalg.norm(p - a)
            continue
        v = robot.pulley_rotations[i].T @ (p - a)  # pulley frame: z = swivel axis
        q = np.array([np.hypot(v[0], v[1]), v[2]])  # the platform point in the swivel plane (x', z)

        def circle(beta: float, rp: float = rp) -> tuple[np.ndarray, np.ndarray]:
            c = rp * np.array([1.0 - np.cos(beta), np.sin(beta)])  # enters at the origin, centre (rp, 0)
            return c, rp * np.array([np.sin(beta), np.cos(beta)])  # point and direction of travel

        def cross(beta: float, q: np.ndarray = q) -> float:
            c, t = circle(beta)
            d = q - c
            return t[0] * d[1] - t[1] * d[0]

        grid = np.linspace(0.0, 2.0 * np.pi, 2001)
        vals = np.array([cross(b) for b in grid])
        roots = [brentq(cross, grid[k], grid[k + 1], xtol=1e-15)
                 for k in range(len(grid) - 1) if vals[k] * vals[k + 1] < 0.0]
        roots += [grid[k] for k in range(len(grid)) if vals[k] == 0.0]
        # the leaving point: the cable leaves in the direction of travel (towards the platform point)
        good = [b for b in roots if np.dot(circle(b)[1], q - circle(b)[0]) > 0.0]
        assert len(good) == 1, f"cable {i + 1}: {len(good)} tangent points"
        beta = good[0]
        out[i] = rp * beta + np.linalg.norm(q - circle(beta)[0])
    return out


def _interior_pose(robot: cr.Robot) -> np.ndarray:
    """A well-conditioned pose: the best of seeded candidates in (for suspended robots: below) the frame."""
    lo, hi = robot.frame_anchors.min(axis=0), robot.frame_anchors.max(axis=0)
    span = np.maximum(hi - lo, 1e-3 * max(float(np.max(hi - lo)), 1e-3))
    lo_z = lo[2] - (span[2] if np.ptp(robot.frame_anchors[:, 2]) < 0.25 * max(span[:2]) else 0.0)
    rng = np.random.default_rng(7)
    best, best_sigma = None, -1.0
    for _ in range(300):
        pos = lo + rng.uniform(0.25, 0.75, 3) * span
        pos[2] = lo_z + rng.uniform(0.25, 0.75) * (hi[2] - lo_z) if hi[2] > lo_z else lo[2]
        full = np.concatenate([pos, rng.uniform(-0.05, 0.05, 3)])
        pose = full[list(robot.pose_indices)]
        try:
            AT = cr.structure_matrix(robot, pose)
        except cr.PoseError:
            continue
        sigma = float(np.linalg.svd(AT, compute_uv=False)[-1])
        if sigma > best_sigma:
            best, best_sigma = pose, sigma
    assert best is not None and best_sigma > 1e-6, f"{robot.name}: no well-conditioned pose found"
    return best


@pytest.fixture(scope="module", params=SOURCES, ids=IDS)
def robot_and_pose(request) -> tuple[cr.Robot, np.ndarray]:
    robot = _load(request.param)
    return robot, _interior_pose(robot)


def test_loads_with_a_valid_model(robot_and_pose):
    robot, _ = robot_and_pose
    assert robot.m >= robot.n and robot.m == len(robot.cable_names)
    for name in ("frame_anchors", "platform_anchors", "pulley_radii", "f_min", "f_max", "EA"):
        assert np.all(np.isfinite(getattr(robot, name))), name
    assert np.all(robot.f_min < robot.f_max) and robot.platform_mass > 0


def test_lengths_equal_an_independent_computation(robot_and_pose):
    robot, pose = robot_and_pose
    np.testing.assert_allclose(cr.cable_lengths(robot, pose), _reference_lengths(robot, pose),
                               rtol=1e-10, atol=1e-9 * max(1.0, float(np.ptp(robot.frame_anchors))))


def test_forward_kinematics_inverts_inverse_kinematics(robot_and_pose):
    robot, pose = robot_and_pose
    res = cr.forward_kinematics(robot, cr.cable_lengths(robot, pose), guess=pose + 0.01)
    assert res.success, res
    scale = max(1.0, float(np.ptp(robot.frame_anchors)))
    np.testing.assert_allclose(res.pose, pose, atol=1e-7 * scale)


def test_forces_hold_the_platform_or_are_flagged(robot_and_pose):
    robot, pose = robot_and_pose
    AT = cr.structure_matrix(robot, pose)
    w_c = cr.gravity_wrench(robot, pose)
    res = cr.preload_forces(robot, pose, w_c, eta=0.5)
    if res.feasible:
        scale = float(np.max(np.abs(res.forces)))
        np.testing.assert_allclose(AT @ res.forces, w_c, atol=1e-8 * scale)
        assert np.all(res.forces >= robot.f_min - 1e-6 * scale)
        assert np.all(res.forces <= robot.f_max + 1e-6 * scale)
    else:
        assert res.message and not np.any(np.isnan(res.forces))
    exists, margin = cr.force_distribution_exists(AT, w_c, robot.f_min, robot.f_max)
    if abs(margin) > 1e-6 * float(np.max(robot.f_max)):  # the LP and the solver may differ on the boundary
        assert bool(res.feasible) == bool(exists)


#: robots whose default commands also draw their figures (the rest: --no-figures where there is one)
_FIGURES = {"copacabana", "planar4", "pointmass4", "CoGiRo", "2DIPAnema2", "Example_point_XZ",
            "NIST_ROBOCRANE"}


@pytest.mark.parametrize("source", SOURCES, ids=IDS)
def test_default_study_runs(source, tmp_path, capsys):
    from cablerobot.cli.main import main

    out = tmp_path / "study"
    code = main(["study", source, "--step", "0.02", "--methods", "exact,cf,icf", "--no-progress",
                 "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 0, err
    assert {"path_study.csv", "summary.json", "path_study.png"} <= {p.name for p in out.iterdir()}
    assert "Traceback" not in err
    assert all(line.startswith("cablerobot: ") for line in err.splitlines() if line)


@pytest.mark.parametrize("source", SOURCES, ids=IDS)
def test_default_workspace_runs(source, tmp_path, capsys):
    from cablerobot.cli.main import main

    out = tmp_path / "ws"
    label = Path(source).stem if "/" in source else source
    figures = [] if label in _FIGURES else ["--no-figures"]
    code = main(["workspace", source, "--eta", "0.5", "--no-progress", "--workers", "1", *figures,
                 "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 0, err
    names = {p.name for p in out.iterdir()}
    assert "summary.json" in names and (bool(figures) or any(n.endswith(".png") for n in names))
    assert "Traceback" not in err
    assert all(line.startswith("cablerobot: ") for line in err.splitlines() if line)
