"""Trajectories and eta schedules."""

import numpy as np
import pytest

from cablerobot.errors import ScenarioError
from cablerobot.simulation import EtaSchedule, Trajectory


def test_peak_speed_and_endpoints():
    tr = Trajectory([0, 0, 1, 0, 0, 0], [([0.5, 0, 1, 0, 0, 0], None, 1.0)], path_speed=0.34)
    t = np.linspace(0, tr.duration, 20001)
    v = tr.velocities(t)
    assert np.max(np.abs(v[:, 0])) == pytest.approx(0.34, rel=1e-4)
    P = tr.poses(t)
    assert P[0, 0] == 0.0 and P[-1, 0] == pytest.approx(0.5)
    # velocity is the derivative of the pose (finite differences)
    np.testing.assert_allclose(np.gradient(P[:, 0], t), v[:, 0], atol=1e-4)


def test_dwell_is_rest():
    tr = Trajectory([0, 0, 1, 0, 0, 0], [([0, 0.2, 1, 0, 0, 0.1], 2.0, 3.0)], initial_dwell=1.0)
    assert tr.at_rest(0.0, 1.0) and tr.at_rest(3.0, 6.0) and not tr.at_rest(0.5, 1.5)


def test_eta_schedule_smooth_and_bounded():
    sch = EtaSchedule([0, 1, 2, 3], [0.2, 0.8, 0.8, 0.2])
    t = np.linspace(-1, 4, 5001)
    e = sch(t)
    assert e.min() >= 0.2 - 1e-12 and e.max() <= 0.8 + 1e-12
    assert np.max(np.abs(np.diff(e))) < 2e-3
    with pytest.raises(ScenarioError):
        EtaSchedule([0, 1], [0.2, 1.2])
