"""Controllers: position law, force error in the nullspace, no NaN commands."""

import numpy as np

from cablerobot import cable_lengths, load_robot, motor_angles_from_lengths, structure_matrix
from cablerobot.control import ApcController, SampledReference, StdController, SupervisorOptions

ROBOT = load_robot("copacabana")
Y = np.array([0.05, -0.05, 1.1, 0.02, -0.01, 0.03])


def _ref(eta=0.3):
    return SampledReference(0.0, 1e-3, Y[None, :], np.array([eta]))


def test_std_is_eq10():
    ctl = StdController(ROBOT, _ref(), kv=16.7)
    phi_d = motor_angles_from_lengths(ROBOT, cable_lengths(ROBOT, Y))
    phi = phi_d + np.linspace(-0.1, 0.1, 8)
    np.testing.assert_allclose(ctl.step(0.0, phi, np.full(8, 100.0)), 16.7 * (phi_d - phi), atol=1e-9)


def test_apc_force_error_in_nullspace():
    rng = np.random.default_rng(3)
    # random forces every cycle would be implausible jumps for the supervisor: checks off
    ctl = ApcController(ROBOT, _ref(0.5), supervision=SupervisorOptions(enabled=False))
    phi = motor_angles_from_lengths(ROBOT, cable_lengths(ROBOT, Y))
    AT = structure_matrix(ROBOT, Y)
    for _ in range(20):
        f = rng.uniform(100, 400, 8)
        ctl.step(0.0, phi, f)
        assert ctl.feasible
        err = ctl.forces_target - f
        np.testing.assert_allclose(AT @ err, 0.0, atol=1e-8 * np.abs(err).max())
        assert np.all(ctl.forces_target >= 50 - 1e-9) and np.all(ctl.forces_target <= 700 + 1e-9)


def test_apc_sign_reels_in_when_force_too_low():
    ctl = ApcController(ROBOT, _ref(0.8))
    phi = motor_angles_from_lengths(ROBOT, cable_lengths(ROBOT, Y))
    f = np.full(8, 60.0)  # far below the eta = 0.8 reference
    AT = structure_matrix(ROBOT, Y)
    f = f - np.linalg.pinv(AT) @ (AT @ f - np.array([0, 0, 13.9 * 9.81, 0, 0, 0]))
    omega = ctl.step(0.0, phi, f)
    mask = ctl.forces_target > f + 1.0
    assert mask.any() and np.all(omega[mask] < 0.0)


def test_infeasible_and_nan_inputs_never_command_nan():
    ctl = ApcController(ROBOT, _ref(0.5))
    phi = motor_angles_from_lengths(ROBOT, cable_lengths(ROBOT, Y))
    f_big = np.full(8, 1500.0)
    f_big[0] = 50.0  # a huge wrench: no distribution inside the limits
    omega = ctl.step(0.0, phi, f_big)
    assert not ctl.feasible and np.all(np.isfinite(omega))
    assert np.all(ctl.forces_target >= 50.0) and np.all(ctl.forces_target <= 700.0)
    bad = np.full(8, 200.0)
    bad[2] = np.nan
    assert np.all(np.isfinite(ctl.step(1e-3, phi, bad)))
