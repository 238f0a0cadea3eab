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


def test_right_hand_side_against_independent_newton_euler():
    # The kernel integrates Newton-Euler about the platform origin; the reference below works about
    # the centre of gravity, gets the cable rates by finite differences of the pulley IK and uses a
    # cog offset, a full inertia and a rigid object with its own inertia off the cog (the bundled
    # robot has its cog at the origin, so the offset terms are not exercised elsewhere).
    from scipy.spatial.transform import Rotation

    from cablerobot import cable_geometry

    rob = load_robot("copacabana").replace(
        platform_cog=np.array([0.02, -0.01, 0.05]),
        platform_inertia=np.array([[1.3, 0.05, -0.02], [0.05, 1.4, 0.03], [-0.02, 0.03, 0.45]]),
    )
    pay = Payload(mass=6.0, hook_length=0.0, hook_point=(0.05, 0.03, -0.2),
                  inertia=((0.1, 0.0, 0.01), (0.0, 0.12, 0.0), (0.01, 0.0, 0.05)))  # fmt: skip
    plant = Plant(rob, PlantOptions(), pay)
    plant.set_rest(POSE, static_distribution(rob, POSE, 0.4))
    plant.attach_payload()
    rng = np.random.default_rng(1)
    m = rob.m
    x = plant.x
    x[7:10] = [0.05, -0.03, 0.02]
    x[10:13] = [0.1, -0.05, 0.2]
    x[13 : 13 + m] += rng.normal(0.0, 0.02, m)
    x[13 + m : 13 + 2 * m] = rng.normal(0.0, 0.5, m)
    x[13 + 2 * m :] += rng.normal(0.0, 0.01, m + 6)
    x[13 + 3 * m :] = 0.0
    omc = rng.normal(0.0, 1.0, m)
    dx = np.empty_like(x)
    bad = plant._pk["evaluate"](x, omc, 1.0, np.zeros(3), plant.cp, plant.RA, plant.sp, dx,
                                plant.f_plat, plant.f_winch, plant.tau, plant.ldot, plant._ws)  # fmt: skip
    assert bad < 0
    tr = plant.robot
    R, r, v, w = plant.rotation(), x[0:3], x[7:10], x[10:13]
    geo = cable_geometry(tr, plant.pose())

    def pose_at(s):
        Rs = Rotation.from_rotvec(w * s).as_matrix() @ R
        return np.concatenate([r + v * s, Rotation.from_matrix(Rs).as_euler("xyz")])

    h = 1e-6
    ld = (cable_geometry(tr, pose_at(h)).lengths - cable_geometry(tr, pose_at(-h)).lengths) / (2 * h)
    phi, om, z = x[13 : 13 + m], x[13 + m : 13 + 2 * m], x[13 + 2 * m : 13 + 3 * m]
    lu = tr.length_offsets + tr.drum_radii * phi / tr.gear_ratios
    lud = tr.drum_radii * om / tr.gear_ratios
    e = geo.lengths - lu
    f = np.where(e > 0, np.maximum(0.0, tr.EA / lu * e + tr.damping * (ld - lud)), 0.0)
    np.testing.assert_allclose(plant.f_plat, f, atol=1e-6)
    assert f.min() > 50.0 and np.abs(tr.damping * (ld - lud)).max() > 1.0  # damping term matters
    mp, mo = tr.platform_mass, pay.mass
    cp_, co = tr.platform_cog, np.array(pay.hook_point)
    mb = mp + mo
    cb = (mp * cp_ + mo * co) / mb
    Ib = tr.platform_inertia + np.array(pay.inertia)
    for mass, c in ((mp, cp_), (mo, co)):
        dd = c - cb
        Ib = Ib + mass * (dd @ dd * np.eye(3) - np.outer(dd, dd))
    rho, Iw = R @ cb, R @ Ib @ R.T
    fu = f[:, None] * geo.unit_vectors
    alpha = np.linalg.solve(Iw, np.cross(geo.rb - rho, fu).sum(0) - np.cross(w, Iw @ w))
    a_o = (fu.sum(0) + mb * tr.gravity) / mb - np.cross(alpha, rho) - np.cross(w, np.cross(w, rho))
    np.testing.assert_allclose(dx[7:10], a_o, atol=1e-6)
    np.testing.assert_allclose(dx[10:13], alpha, atol=1e-6)
    # drive: PI torque (limited) plus the cable force through drum and gear, which pays out
    tau = np.clip(0.3 * (omc - om) + z, -tr.motor_torque_max, tr.motor_torque_max)
    np.testing.assert_allclose(dx[13 + m : 13 + 2 * m], (tau + f * tr.drum_radii / tr.gear_ratios)
                               / tr.motor_inertias, rtol=1e-9, atol=1e-4)  # fmt: skip
    np.testing.assert_allclose(dx[13 : 13 + m], om)


def test_unbraked_drive_pays_out(robot):
    # no motor torque: the cable tension turns the drum so that cable is paid out (phi grows)
    plant = Plant(robot, PlantOptions())
    plant.set_rest(POSE, static_distribution(robot, POSE, 0.3))
    phi0 = plant.motor_angles.copy()
    plant.set_torque_limit(2, 0.0)
    plant.advance(np.zeros(robot.m), 0.01)
    assert plant.motor_angles[2] > phi0[2] + 1e-3
    assert plant.f_plat[2] < static_distribution(robot, POSE, 0.3)[2]
