"""Workspace grid, evaluation against the LP oracle, summary and the preload trade-off."""

from __future__ import annotations

import numpy as np
import pytest

from cablerobot import load_robot
from cablerobot.analysis import WorkspaceGrid

pytestmark = []


# ---- grid -------------------------------------------------------------------------------------------
def test_grid_poses_order_and_shape():
    robot = load_robot("copacabana")
    ori = [[0.0, 0.0, 0.0], [0.1, -0.1, 0.2]]
    g = WorkspaceGrid.from_bounds(robot, [(-0.5, 0.5, 3), (0.0, 0.0, 1), (1.0, 2.0, 2)], ori)
    assert g.shape == (2, 3, 1, 2) and g.size == 12
    poses = g.poses()
    assert poses.shape == (2, 3, 1, 2, 6)
    np.testing.assert_allclose(poses[1, 2, 0, 1], [0.5, 0.0, 2.0, 0.1, -0.1, 0.2])
    np.testing.assert_allclose(poses[0, 0, 0, 0], [-0.5, 0.0, 1.0, 0.0, 0.0, 0.0])
    assert g.spacing == (0.5, 0.0, 1.0)
    assert g.cell_measure == (0.5, 2)


def test_planar_and_point_mass_grids():
    g = WorkspaceGrid.from_bounds(load_robot("planar4"), [(-0.2, 0.2, 3), (-0.1, 0.1, 2)], [[0.0], [0.3]])
    assert g.poses().shape == (2, 3, 2, 3)
    assert g.axis_names == ("x", "y")
    g3 = WorkspaceGrid.from_bounds(load_robot("pointmass4"), [(-0.2, 0.2, 2), (0, 0, 1), (1, 1.5, 2)])
    assert g3.poses().shape == (1, 2, 1, 2, 3)


@pytest.mark.parametrize(
    ("bounds", "match"),
    [
        ([(-0.5, 0.5, 0), (0, 0, 1), (1, 2, 2)], "x: empty grid"),
        ([(-0.5, 0.5, 3), (0, 0, -2), (1, 2, 2)], "y: empty grid"),
        ([(-0.5, 0.5, 3), (0, 0, 1), (2, 1, 2)], "z: reversed bounds"),
        ([(-0.5, np.nan, 3), (0, 0, 1), (1, 2, 2)], "x: bounds must be finite"),
        ([(-0.5, 0.5, 3), (0, np.inf, 1), (1, 2, 2)], "y: bounds must be finite"),
        ([(-0.5, 0.5, 3), (0, 1, 1), (1, 2, 2)], "count 1 needs min == max"),
        ([(-0.5, -0.5, 3), (0, 0, 1), (1, 2, 2)], "needs min < max"),
        ([(-0.5, 0.5, 2.5), (0, 0, 1), (1, 2, 2)], "integer"),
        ([(-0.5, 0.5, 3), (0, 0, 1)], "3 \\(min, max, count\\) triples"),
        ([(-0.5, 0.5, 10**5), (0, 1, 10**5), (1, 2, 2)], "more than the limit"),
    ],
)
def test_bad_grids_give_clear_errors(bounds, match):
    with pytest.raises(ValueError, match=match):
        WorkspaceGrid.from_bounds(load_robot("copacabana"), bounds)


def test_bad_orientations_give_clear_errors():
    robot = load_robot("copacabana")
    b = [(-0.5, 0.5, 3), (0, 0, 1), (1, 2, 2)]
    with pytest.raises(ValueError, match=r"shape \(o, 3\)"):
        WorkspaceGrid.from_bounds(robot, b, [[0.0, 0.1]])
    with pytest.raises(ValueError, match="finite"):
        WorkspaceGrid.from_bounds(robot, b, [[0.0, np.nan, 0.0]])


# ---- evaluation -------------------------------------------------------------------------------------
def test_feasibility_equals_lp_oracle_on_every_grid_point():
    from cablerobot.analysis import compute_workspace

    robot = load_robot("copacabana")
    # crosses the border of the feasible region (x beyond 1 m, z up to 2.6 m), tilted orientations
    grid = WorkspaceGrid.from_bounds(robot, [(-0.6, 1.4, 6), (-0.8, 0.8, 3), (0.2, 2.6, 5)],
                                     [[0.0, 0.0, 0.0], [0.2, -0.1, 0.3]])
    res = compute_workspace(robot, grid, [0.0, 0.5, 1.0], payload_mass=5.0, chunk=50, verify=True,
                            scheduler="sync")
    assert res.oracle is not None
    assert 0.1 < res.oracle.mean() < 0.9  # both kinds of points present
    for e in range(3):
        np.testing.assert_array_equal(res.feasible[e], res.oracle)
    assert res.oracle_disagreements == 0
    # NaN convention: figures exactly where feasible
    assert np.array_equal(np.isfinite(res.stiffness), res.feasible)
    assert np.array_equal(np.isfinite(res.power), res.feasible)
    assert np.all(res.margin[res.feasible] >= -1e-6)


def test_point_values_match_independent_computation():
    from cablerobot import gravity_wrench, preload_forces, structure_matrix
    from cablerobot.analysis import copper_losses, evaluate_poses, stiffness_matrix, translational_stiffness

    robot = load_robot("copacabana")
    poses = np.array([[0.1, -0.2, 1.1, 0.05, 0.0, -0.1], [0.0, 0.3, 1.6, 0.0, 0.0, 0.0]])
    out = evaluate_poses(robot, poses, [0.3, 0.9], payload_mass=2.0)
    for e, eta in enumerate([0.3, 0.9]):
        for i, pose in enumerate(poses):
            w = gravity_wrench(robot, pose, payload_mass=2.0)
            r = preload_forces(robot, pose, w, eta)
            assert out["feasible"][e, i] == r.feasible
            np.testing.assert_allclose(out["forces"][e, i], r.forces, rtol=1e-9, atol=1e-8)
            np.testing.assert_allclose(structure_matrix(robot, pose) @ out["forces"][e, i], w, atol=1e-6)
            K = stiffness_matrix(robot, pose, r.forces)
            assert out["stiffness"][e, i] == pytest.approx(translational_stiffness(robot, K)[0], rel=1e-9)
            assert out["power"][e, i] == pytest.approx(copper_losses(robot, r.forces), rel=1e-12)


def test_invalid_kinematics_points_are_marked_not_raised():
    from cablerobot.analysis import evaluate_poses

    robot = load_robot("copacabana")
    a = robot.frame_anchors[0]
    poses = np.array([[0.0, 0.0, 1.0, 0, 0, 0], [*(a - robot.platform_anchors[0]), 0, 0, 0]])  # on an anchor
    out = evaluate_poses(robot, poses, [0.5])
    assert out["valid"].tolist() == [True, False]
    assert out["feasible"].tolist() == [[True, False]]
    assert np.isnan(out["margin"][0, 1]) and np.isnan(out["stiffness"][0, 1])


# ---- study helpers ----------------------------------------------------------------------------------
def test_stiffness_grows_with_eta_along_the_default_path():
    from cablerobot.studies.workspace import vertical_path_tradeoff

    robot = load_robot("copacabana")
    etas = np.linspace(0.0, 1.0, 6)
    tr = vertical_path_tradeoff(robot, etas=etas, count=35)
    assert tr.feasible.all()  # z in [0.3, 2.0] is inside the workspace
    assert np.all(np.diff(tr.stiffness, axis=0) >= -1e-9 * tr.stiffness[:-1])
    assert np.all(tr.stiffness[-1] > tr.stiffness[0])  # strictly stiffer with full preload, everywhere
    assert np.all(np.diff(tr.power, axis=0) >= -1e-9)  # and it costs power
    assert np.all(np.diff(tr.energy) > 0)
    assert np.all(np.diff(tr.displacement, axis=0) <= 1e-15)
    assert np.all(tr.lowest_frequency > 1.0)
    np.testing.assert_allclose(tr.axis, np.linspace(0.3, 2.0, 35))


def test_tradeoff_along_a_trajectory_and_its_figure(tmp_path):
    from cablerobot.analysis import copper_losses, path_energy
    from cablerobot.studies.workspace import preload_tradeoff, vertical_path_tradeoff
    from cablerobot.studies.workspace_plots import plot_preload_tradeoff

    robot = load_robot("copacabana")
    t = np.linspace(0.0, 4.0, 21)
    poses = np.zeros((21, 6))
    poses[:, 0] = 0.3 * np.sin(t)
    poses[:, 2] = 0.8 + 0.15 * t
    poses[:, 5] = 0.02 * t
    tr = preload_tradeoff(robot, poses, [0.2, 0.8], times=t, payload_mass=3.0)
    assert tr.feasible.all()
    assert tr.stiffness.shape == tr.power.shape == (2, 21)
    from cablerobot import gravity_wrench, preload_forces

    f = preload_forces(robot, poses, gravity_wrench(robot, poses, payload_mass=3.0), 0.8).forces
    np.testing.assert_allclose(tr.energy[1], path_energy(copper_losses(robot, f), t), rtol=1e-12)
    fig = plot_preload_tradeoff([vertical_path_tradeoff(robot, etas=[0.2, 0.8], count=10), tr],
                                ["vertical path", "trajectory"])
    fig.savefig(tmp_path / "tradeoff.png")
    assert (tmp_path / "tradeoff.png").stat().st_size > 10_000
    with pytest.raises(ValueError, match="labels"):
        plot_preload_tradeoff(tr, ["a", "b"])
    with pytest.raises(ValueError, match="times must have shape"):
        preload_tradeoff(robot, poses, [0.5], times=t[:-1])
