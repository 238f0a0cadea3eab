"""The LP oracle and the exact solver's feasibility verdicts on 10,000 random cases.

Tolerance band: the two may disagree only where the oracle's margin is within
``1e-6 * max(|f_min|, |f_max|)`` of zero (HiGHS solves to ~1e-7 relative; the exact
solver accepts violations up to ``1e-9`` relative). Outside the band they must agree.
"""

from __future__ import annotations

import numpy as np
import pytest

from cablerobot import force_distribution_exists, gravity_wrench, load_robot, preload_forces, structure_matrix

BAND = 1e-6


def _cases(name, k, seed):
    robot = load_robot(name)
    rng = np.random.default_rng(seed)
    if name == "copacabana":
        lo, hi = np.array([-0.7, -0.7, 0.0, -0.3, -0.3, -0.3]), np.array([0.7, 0.7, 2.9, 0.3, 0.3, 0.3])
    else:
        lo, hi = np.array([-0.7, -0.7, -0.5]), np.array([0.7, 0.7, 0.5])
    poses = lo + (hi - lo) * rng.random((k, robot.pose_size))
    ext = rng.normal(0, 0.3 * robot.f_max.mean(), (k, robot.n))
    ext[:, 3 if robot.n == 6 else 2 :] *= 0.05
    w = gravity_wrench(robot, poses, rng.uniform(0, 10, k), external_wrench=ext)
    return robot, poses, w, rng.random(k)


@pytest.mark.parametrize(("name", "k"), [("copacabana", 8000), ("planar4", 2000)])
def test_exact_feasibility_equals_lp_oracle(name, k):
    robot, poses, w, eta = _cases(name, k, 0)
    AT = structure_matrix(robot, poses)
    ok, margin = force_distribution_exists(AT, w, robot.f_min, robot.f_max)
    res = preload_forces(robot, None, w, eta, AT=AT)
    band = BAND * robot.f_max.max()
    outside = np.abs(margin) > band
    assert 0.2 < ok.mean() < 0.8  # both verdicts well represented
    disagree = (res.feasible != ok) & outside
    assert not disagree.any(), np.flatnonzero(disagree)[:5]
    # the exact solver's infeasible forces reach the LP's best violation, and its margin never beats the LP
    bad = ~res.feasible
    np.testing.assert_allclose(res.violation[bad], -margin[bad], atol=band)
    assert np.all(res.margin <= margin + band)


def test_oracle_single_pose_batches_and_errors():
    robot = load_robot("copacabana")
    pose = np.array([0, 0, 1.0, 0, 0, 0])
    AT = structure_matrix(robot, pose)
    w = gravity_wrench(robot, pose)
    ok, margin = force_distribution_exists(AT, w, 50.0, 700.0)
    assert ok is True and isinstance(margin, float) and margin > 100
    # tighter limits than the margin allows -> infeasible with the predicted deficit
    mid = 375.0
    ok2, margin2 = force_distribution_exists(AT, w, mid - 1.0, mid + 1.0)
    assert ok2 is False and margin2 < 0
    # chunking does not change the answer
    poses = np.tile(pose, (7, 1))
    poses[:, 2] = np.linspace(0.5, 2.95, 7)
    ATb, wb = structure_matrix(robot, poses), gravity_wrench(robot, poses)
    a = force_distribution_exists(ATb, wb, 50, 700)
    b = force_distribution_exists(ATb, wb, 50, 700, chunk=2)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_allclose(a[1], b[1], atol=1e-6)
    with pytest.raises(ValueError, match="f_min"):
        force_distribution_exists(AT, w, 700.0, 50.0)
    with pytest.raises(ValueError, match="w_c"):
        force_distribution_exists(AT, w[:3], 50.0, 700.0)


def test_oracle_rejects_a_non_positive_chunk():
    robot = load_robot("copacabana")
    pose = [0, 0, 1.0, 0, 0, 0]
    AT, w = structure_matrix(robot, pose), gravity_wrench(robot, pose)
    for chunk in (0, -3, 2.5):
        with pytest.raises(ValueError, match="chunk"):
            force_distribution_exists(AT, w, 50.0, 700.0, chunk=chunk)
