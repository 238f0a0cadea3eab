"""Closed loop on the first seconds of the default scenario (short for CI)."""

import numpy as np
import pytest

from cablerobot.simulation import run_handling

DURATION = 12.0  # s: home dwell and three moves with rotations, default mismatch
TOL = 5.0  # N: sensor bias (std 2 N) and noise let the true forces sit slightly off the limits


@pytest.fixture(scope="module")
def logs():
    return {c: run_handling(None, None, c, duration=DURATION) for c in ("std", "apc")}


def test_apc_forces_within_limits(logs):
    f = logs["apc"].forces_true
    assert f.min() >= 50.0 - TOL and f.max() <= 700.0 + TOL


def test_std_falls_below_fmin(logs):
    share = np.mean(np.any(logs["std"].forces_true < 50.0, axis=1))
    assert share > 0.05


def test_apc_pose_error_within_std_tolerance(logs):
    def err(log):
        return np.abs(log.target_pose - log.encoder_pose)[:, :3].max()

    assert err(logs["apc"]) <= 1.5 * err(logs["std"])


def test_apc_force_error_in_nullspace_along_run(logs):
    from cablerobot import structure_matrix

    log = logs["apc"]
    AT = structure_matrix(__import__("cablerobot").load_robot("copacabana"), log.target_pose[::50])
    e = log.forces_target[::50] - log.forces_measured[::50]
    assert np.abs(np.einsum("knm,km->kn", AT, e)).max() < 1e-6 * max(1.0, np.abs(e).max())


def test_reproducible_bit_for_bit():
    a = run_handling(None, None, "apc", duration=1.0, seed=7)
    b = run_handling(None, None, "apc", duration=1.0, seed=7)
    c = run_handling(None, None, "apc", duration=1.0, seed=8)
    assert np.array_equal(a.forces_true, b.forces_true) and np.array_equal(a.true_pose, b.true_pose)
    assert not np.array_equal(a.forces_true, c.forces_true)
