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
