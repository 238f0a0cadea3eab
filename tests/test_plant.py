"""Plant sanity: energy conservation, rest under a static distribution, slack cables."""

import numpy as np
import pytest

from cablerobot import load_robot
from cablerobot.simulation import Payload, Plant, PlantOptions, static_distribution

POSE = np.array([0.1, -0.1, 1.0, 0.05, 0.0, 0.05])


@pytest.fixture(scope="module")
def robot():
    return load_robot("copacabana")


@pytest.mark.parametrize(("substep", "tol"), [(5e-4, 2e-5), (2.5e-4, 1e-6)])
def test_energy_conserved_without_damping(robot, substep, tol):
    # locked drives, no damping: platform + cable energy is conserved; kinetic energy ~0.03 J,
    # drift below 2e-5 J with the default 0.5 ms sub-step, 1e-6 J with 0.25 ms (RK4: ~h^4)
    plant = Plant(robot, PlantOptions(locked_drives=True, cable_damping=0.0, substep=substep))
    plant.set_rest(POSE, static_distribution(robot, POSE, 0.3))
    plant.x[7:10] = [0.05, -0.03, 0.02]
    plant.x[10:13] = [0.1, -0.05, 0.2]
    e0 = plant.energy()
    energies = []
    for _ in range(1000):
        plant.advance(np.zeros(robot.m), 1e-3)
        energies.append(plant.energy())
    assert np.max(np.abs(np.array(energies) - e0)) < tol
    assert np.abs(plant.pose() - POSE).max() > 1e-4  # it really moved


def test_energy_drifts_with_damping(robot):
    plant = Plant(robot, PlantOptions(locked_drives=True, cable_damping=500.0))
    plant.set_rest(POSE, static_distribution(robot, POSE, 0.3))
    plant.x[7:10] = [0.05, -0.03, 0.02]
    e0 = plant.energy()
    plant.advance(np.zeros(robot.m), 0.2)
    assert plant.energy() < e0 - 1e-3


@pytest.mark.parametrize("locked", [True, False])
def test_rest_under_static_distribution(robot, locked):
    plant = Plant(robot, PlantOptions(locked_drives=locked))
    f = static_distribution(robot, POSE, 0.4)
    plant.set_rest(POSE, f)
    np.testing.assert_allclose(plant.f_plat, f, rtol=1e-9)
    plant.advance(np.zeros(robot.m), 1.0)
    assert np.abs(plant.pose() - POSE).max() < 1e-9
    np.testing.assert_allclose(plant.f_plat, f, rtol=1e-6)


def test_slack_cable_pulls_nothing(robot):
    plant = Plant(robot, PlantOptions(locked_drives=True))
    f = static_distribution(robot, POSE, 0.3)
    plant.set_rest(POSE, f)
    m = robot.m
    plant.x[13] += 200.0  # pay out 2 m of cable 0: slack
    plant.x[7:10] = [0.0, 0.0, 0.3]  # moving, so the damping term would be non-zero
    plant.advance(np.zeros(m), 1e-4)
    assert plant.f_plat[0] == 0.0
    assert np.all(plant.f_plat[1:] >= 0.0)


def test_rigid_payload_weight(robot):
    # rigid payload fully loaded: the platform at rest needs the extra weight
    pay = Payload(mass=10.0, hook_length=0.0, hook_point=(0.0, 0.0, 0.0))
    plant = Plant(robot, PlantOptions(locked_drives=True), pay)
    w = np.array([0, 0, (robot.platform_mass + 10.0) * 9.81, 0, 0, 0])
    pose = np.array([0.0, 0.0, 1.0, 0, 0, 0])
    f = static_distribution(robot, pose, 0.4, w_c=w)
    plant.set_rest(pose, f)
    plant.attach_payload()
    plant.advance(np.zeros(robot.m), 0.5, load_share=(1.0, 1.0))
    assert np.abs(plant.pose() - pose).max() < 1e-9


def test_pendulum_payload_hangs(robot):
    pay = Payload(mass=5.0, hook_length=0.3)
    plant = Plant(robot, PlantOptions(), pay)
    pose = np.array([0.0, 0.0, 1.2, 0, 0, 0])
    plant.set_rest(pose, static_distribution(robot, pose, 0.3))
    plant.attach_payload()
    plant.advance(np.zeros(robot.m), 0.5, load_share=(0.0, 1.0))
    z_obj = plant.payload_position[2]
    assert z_obj == pytest.approx(1.2 - 0.55 - 0.3, abs=5e-3)
