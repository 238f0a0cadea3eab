"""Motor torques, copper losses and path energy."""

from __future__ import annotations

import numpy as np
import pytest

from cablerobot import load_robot
from cablerobot.analysis import copper_losses, motor_currents, motor_torques, path_energy


def test_torques_currents_and_losses_match_a_loop():
    robot = load_robot("copacabana").replace(
        drum_radii=np.linspace(0.04, 0.06, 8), gear_ratios=np.linspace(3.0, 6.0, 8)
    )
    rng = np.random.default_rng(0)
    f = rng.uniform(50, 700, (4, 8))
    tau = motor_torques(robot, f)
    P = copper_losses(robot, f)
    for b in range(4):
        total = 0.0
        for i in range(8):
            t = f[b, i] * robot.drum_radii[i] / robot.gear_ratios[i]
            assert tau[b, i] == pytest.approx(t, rel=1e-14)
            total += (t / robot.motor_torque_constant) ** 2 * robot.motor_resistance
        assert P[b] == pytest.approx(total, rel=1e-13)
    np.testing.assert_allclose(copper_losses(robot, f, per_cable=True).sum(-1), P, rtol=1e-14)
    np.testing.assert_allclose(motor_currents(robot, f, torque_constant=2.0), tau / 2.0)


def test_losses_scale_with_force_squared_and_parameters():
    robot = load_robot("copacabana")
    f = np.full(8, 100.0)
    p = copper_losses(robot, f)
    assert copper_losses(robot, 3 * f) == pytest.approx(9 * p)
    assert copper_losses(robot, f, resistance=4.0) == pytest.approx(p * 4.0 / robot.motor_resistance)
    kt = robot.motor_torque_constant
    assert copper_losses(robot, f, torque_constant=2.0) == pytest.approx(p * (kt / 2) ** 2)


def test_path_energy_is_exact_for_linear_power():
    t = np.array([0.0, 0.5, 2.0, 3.0])
    power = 4.0 + 2.0 * t
    assert path_energy(power, t) == pytest.approx(4.0 * 3.0 + 9.0)
    batch = np.stack([power, 2 * power])
    np.testing.assert_allclose(path_energy(batch, t), [21.0, 42.0])


def test_energy_errors_are_clear():
    robot = load_robot("copacabana")
    with pytest.raises(ValueError, match=r"forces.*\(\.\.\., 8\)"):
        motor_torques(robot, np.ones(3))
    with pytest.raises(ValueError, match="non-finite"):
        copper_losses(robot, [np.inf] * 8)
    with pytest.raises(ValueError, match="resistance"):
        copper_losses(robot, np.ones(8), resistance=0.0)
    with pytest.raises(ValueError, match="torque_constant"):
        motor_currents(robot, np.ones(8), torque_constant=-1.0)
    with pytest.raises(ValueError, match="strictly increasing"):
        path_energy([1.0, 2.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="samples"):
        path_energy([1.0, 2.0, 3.0], [0.0, 1.0])
