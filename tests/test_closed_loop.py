"""Closed loop on the bundled compressed handling task ``handling_short`` (14.5 s: loading, carry, jam)."""

import numpy as np
import pytest

from cablerobot.simulation import run_handling

TOL = 5.0  # N: sensor bias (std 2 N) and noise let the true forces sit slightly off the limits


@pytest.fixture(scope="module")
def logs():
    return {c: run_handling(None, "handling_short", c) for c in ("std", "apc")}


def test_short_scenario_has_loading_jam_unloading(logs):
    log = logs["apc"]
    assert log.duration <= 15.0
    assert log.load_share.max() == pytest.approx(1.0) and log.load_share[-1] == 0.0
    assert log.jam_force.max() > 250.0


def test_apc_forces_within_limits_outside_jam(logs):
    log = logs["apc"]
    a, b = log.jam_window
    outside = (log.t < a) | (log.t > b + 0.1)
    f = log.forces_true[outside]
    assert f.min() >= 50.0 - TOL and f.max() <= 700.0 + TOL
    assert log.forces_true[~outside].max() > 700.0 + TOL  # the jam itself is not held inside the limits


def test_std_falls_below_fmin(logs):
    share = np.mean(np.any(logs["std"].forces_true < 50.0, axis=1))
    assert share > 0.02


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


def test_negative_seed_is_a_scenario_error():
    from cablerobot.errors import ScenarioError

    with pytest.raises(ScenarioError, match="seed must be an integer >= 0, got -1"):
        run_handling(None, None, "apc", duration=0.01, seed=-1)
