"""Plant sanity: energy conservation, rest under a static distribution, slack cables."""

import re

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


# ---- the state and the entry checks ------------------------------------------------------------
def _plants(robot, options=None):
    """``{"c": compiled plant (if the core is built), "numpy": the reference}``."""
    from cablerobot.simulation import plant as plant_mod

    out = {}
    if plant_mod.use_compiled():
        out["c"] = Plant(robot, options)
        assert out["c"].compiled
    real = plant_mod.use_compiled
    plant_mod.use_compiled = lambda: False
    try:
        out["numpy"] = Plant(robot, options)
    finally:
        plant_mod.use_compiled = real
    assert not out["numpy"].compiled
    return out


def _moved_state(plant, rng) -> np.ndarray:
    x = plant.x.copy()
    m = plant.m
    x[0:3] += [0.01, -0.02, 0.005]
    x[7:10] = [0.05, -0.03, 0.02]
    x[10:13] = [0.1, -0.05, 0.2]
    x[13 : 13 + m] += rng.normal(0.0, 0.01, m)
    x[13 + m : 13 + 2 * m] = rng.normal(0.0, 0.5, m)
    return x


def test_assigned_state_is_the_one_integrated(robot):
    """``plant.x = new`` goes into the buffer the integrator reads: the same run as writing it in place,
    on the compiled and the numpy plant (the compiled one used to keep integrating its old buffer)."""
    rng = np.random.default_rng(7)
    f = static_distribution(robot, POSE, 0.3)
    omega = rng.normal(0.0, 1.0, robot.m)
    runs = {}
    for kind, plant in _plants(robot).items():
        for how in ("assign", "in_place"):
            plant.set_rest(POSE, f)
            x_new = _moved_state(plant, np.random.default_rng(3))
            buffer = plant.x
            if how == "assign":
                plant.x = list(x_new)  # any real array_like of the right size
            else:
                plant.x[:] = x_new
            assert plant.x is buffer and np.array_equal(plant.x, x_new)
            if how == "assign":  # the forces were evaluated at the new state
                assert np.abs(plant.f_plat - f).max() > 1.0
            for _ in range(5):
                plant.advance(omega, 1e-3)
            runs[kind, how] = np.concatenate([plant.x, plant.f_plat, plant.tau])
    for kind in ("c", "numpy"):
        if (kind, "assign") in runs:
            np.testing.assert_array_equal(runs[kind, "assign"], runs[kind, "in_place"])
    if ("c", "assign") in runs:
        np.testing.assert_allclose(runs["c", "assign"], runs["numpy", "assign"], rtol=1e-10, atol=1e-10)
    assert np.abs(runs["numpy", "assign"][:3] - (POSE[:3] + np.array([0.01, -0.02, 0.005]))).max() < 0.01


def test_assigning_a_wrong_state_is_refused(robot):
    from cablerobot.errors import ModelError, PoseError

    for plant in _plants(robot).values():
        plant.set_rest(POSE, static_distribution(robot, POSE, 0.3))
        x0, f0 = plant.x.copy(), plant.f_plat.copy()
        nx = 19 + 3 * robot.m
        bad_nan = x0.copy()
        bad_nan[20] = np.nan
        bad_q = x0.copy()
        bad_q[3:7] = 0.0
        for bad, fragment in (
            (np.zeros(nx - 1), rf"shape \({nx},\)"),
            (np.zeros((1, nx)), rf"shape \({nx},\)"),
            (x0.astype(complex), "dtype complex"),
            (["a"] * nx, "dtype <U1"),
            (bad_nan, "finite: entry 20 is nan"),
            (bad_q, "unit quaternion"),
        ):
            with pytest.raises(ModelError, match=r"^Plant\.x") as exc:
                plant.x = bad
            assert re.search(fragment, str(exc.value)), exc.value
        far = x0.copy()
        far[0:3] = robot.frame_anchors[0] - robot.platform_anchors[0]  # anchor 1 at its pulley
        with pytest.raises(PoseError, match="geometry invalid"):
            plant.x = far
        np.testing.assert_array_equal(plant.x, x0)  # every refusal kept the state ...
        np.testing.assert_allclose(plant.f_plat, f0, rtol=1e-12)  # ... and its forces
        with pytest.raises(AttributeError):
            plant.f_plat = np.zeros(robot.m)  # outputs are the plant's buffers: not assignable


def test_advance_refuses_durations_beyond_the_substep_cap(robot):
    from cablerobot import _ccore
    from cablerobot.errors import ModelError
    from cablerobot.simulation.plant import MAX_SUBSTEPS

    if _ccore.available():
        assert _ccore.load().lib.CR_SIM_MAX_SUBSTEPS == MAX_SUBSTEPS
    for plant in _plants(robot).values():
        plant.set_rest(POSE, static_distribution(robot, POSE, 0.3))
        x0 = plant.x.copy()
        for bad in (1e12, 1e308, MAX_SUBSTEPS * 5e-4 * 1.001):
            with pytest.raises(ModelError, match=rf"duration .* at most {MAX_SUBSTEPS} \(50 s\)"):
                plant.advance(np.zeros(robot.m), bad)
        for bad in (np.nan, -1e-3, 0.0, "1", True, np.array([1e-3]), None):
            with pytest.raises(ModelError, match=r"duration must be a finite number of seconds > 0, got"):
                plant.advance(np.zeros(robot.m), bad)
        with pytest.raises(ModelError, match=r"omega_cmd must have shape \(8,\)"):
            plant.advance(np.zeros(robot.m + 1), 1e-3)
        with pytest.raises(ModelError, match=r"jam must be two force vectors"):
            plant.advance(np.zeros(robot.m), 1e-3, jam=(np.zeros(3), np.zeros(2)))
        np.testing.assert_array_equal(plant.x, x0)  # nothing integrated
        assert plant._substeps(MAX_SUBSTEPS * 5e-4) == MAX_SUBSTEPS  # the cap itself is allowed
        plant.advance([0.0] * robot.m, 1e-3, jam=([0.0, 0.0, 1.0], [0.0, 0.0, 2.0]))  # array_likes work
        plant.advance(np.zeros(robot.m), np.array(1e-3))  # as do numpy scalars
        plant.advance(np.zeros(robot.m), np.float32(1e-3))


def test_plants_in_threads_give_the_single_thread_results(robot):
    """One plant per thread (each owns its state and buffers): four threads, the single-thread runs."""
    import threading

    f = static_distribution(robot, POSE, 0.3)
    commands = np.random.default_rng(11).normal(0.0, 2.0, (4, 40, robot.m))

    def run(i: int) -> np.ndarray:
        plant = Plant(robot)
        plant.set_rest(POSE, f)
        for om in commands[i]:
            plant.advance(om, 1e-3)
        return np.concatenate([plant.x, plant.f_plat])

    want = [run(i) for i in range(4)]
    got: list = [None] * 4
    threads = [threading.Thread(target=lambda i=i: got.__setitem__(i, run(i))) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)
