"""Inverse dynamics of the platform (statics/dynamics.py): Newton-Euler, angular rates, cable rates, plant."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from cablerobot import cable_lengths, gravity_wrench, load_robot, preload_forces
from cablerobot.simulation import _plant_kernel
from cablerobot.simulation.plant import Payload, Plant, PlantOptions, _gravity_wrench_c, _quat_from_matrix
from cablerobot.statics.dynamics import (
    angular_acceleration,
    angular_velocity,
    cable_accelerations,
    cable_velocities,
    dynamic_wrench,
    path_dynamics,
)

COPA = load_robot("copacabana")
PLANAR = load_robot("planar4")
POINT = load_robot("pointmass4")
G = np.array([0.0, 0.0, -9.81])

finite = st.floats(-1.0, 1.0, allow_nan=False)
vec6 = st.lists(finite, min_size=6, max_size=6).map(np.array)


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _unskew(S: np.ndarray) -> np.ndarray:
    return 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])


def _rot(angles: np.ndarray) -> np.ndarray:
    return Rotation.from_euler("xyz", angles).as_matrix()


def _omega_ref(angles: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """omega = gamma_dot e_z + beta_dot Rz e_y + alpha_dot Rz Ry e_x (elementary rotations from scipy)."""
    _, b, c = angles
    Rz = Rotation.from_euler("z", c).as_matrix()
    Ry = Rotation.from_euler("y", b).as_matrix()
    return rates[2] * np.array([0, 0, 1.0]) + rates[1] * Rz[:, 1] + rates[0] * (Rz @ Ry)[:, 0]


class Motion:
    """A smooth 6-D trajectory ``y(t) = y0 + A sin(k t + p)`` with exact derivatives."""

    def __init__(self, y0, amp, k, phase):
        self.y0, self.amp, self.k, self.phase = (np.asarray(v, float) for v in (y0, amp, k, phase))

    def y(self, t):
        return self.y0 + self.amp * np.sin(self.k * t + self.phase)

    def v(self, t):
        return self.amp * self.k * np.cos(self.k * t + self.phase)

    def a(self, t):
        return -self.amp * self.k**2 * np.sin(self.k * t + self.phase)


# ---- angular velocity and acceleration --------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(vec6, vec6)
def test_angular_velocity_is_skew_of_rdot_rt(pose, rate):
    pose = pose * np.array([1, 1, 1, 1.2, 1.2, 3.0])
    h = 1e-6
    Rd = (_rot(pose[3:] + h * rate[3:]) - _rot(pose[3:] - h * rate[3:])) / (2 * h)
    S = Rd @ _rot(pose[3:]).T
    w = angular_velocity(pose, rate)
    np.testing.assert_allclose(S, -S.T, atol=1e-8)  # a skew matrix
    np.testing.assert_allclose(w, _unskew(S), atol=1e-8)
    np.testing.assert_allclose(w, _omega_ref(pose[3:], rate[3:]), atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(vec6, vec6, vec6)
def test_angular_acceleration_is_derivative_of_omega(pose, rate, acc):
    pose = pose * np.array([1, 1, 1, 1.2, 1.2, 3.0])
    h = 1e-4

    def w(t):  # omega along y(t) = pose + rate t + acc t^2 / 2
        return angular_velocity(pose + rate * t + 0.5 * acc * t * t, rate + acc * t)

    wd = (-w(2 * h) + 8 * w(h) - 8 * w(-h) + w(-2 * h)) / (12 * h)
    np.testing.assert_allclose(angular_acceleration(pose, rate, acc), wd, atol=1e-8)


def test_angular_rates_reduced_patterns():
    np.testing.assert_allclose(angular_velocity([0.1, 0.2, 0.7], [1.0, 2.0, -3.0], robot=PLANAR),
                               [0, 0, -3.0])
    np.testing.assert_allclose(angular_acceleration([0.1, 0.2, 0.7], [1, 2, -3.0], [0, 0, 5.0], robot=PLANAR),
                               [0, 0, 5.0])
    np.testing.assert_allclose(angular_velocity([0.1, 0.2, 1.0], [1.0, 2.0, -3.0], robot=POINT), 0.0)
    with pytest.raises(ValueError, match=r"\(\.\.\., 6\)"):
        angular_velocity([0.0, 0.0, 0.0], [0.0, 0.0, 1.0])


# ---- Newton-Euler against an independent formulation -------------------------------------------------
def _composite(robot, m_p, c_p, I_p):
    """Platform + rigid payload as one body (mass, cog, inertia about that cog): parallel axis theorem."""
    mp, cp_, Ip = robot.platform_mass, np.asarray(robot.platform_cog), np.asarray(robot.platform_inertia)
    mb = mp + m_p
    cb = (mp * cp_ + m_p * c_p) / mb
    dp, do = cp_ - cb, c_p - cb
    Ib = Ip + I_p + mp * (dp @ dp * np.eye(3) - np.outer(dp, dp))
    Ib = Ib + m_p * (do @ do * np.eye(3) - np.outer(do, do))
    return mb, cb, Ib


def _newton_euler_about_origin(robot, y, v, a, m_p, c_p, I_p, ext):
    """w_c from Newton-Euler about the platform origin with the composite body's inertia there.

    omega from the elementary rotations, omega_dot by a 5-point difference of omega along the motion.
    """
    mb, cb, Ib = _composite(robot, m_p, c_p, I_p)
    R = _rot(y[3:])
    rho = R @ cb
    w = _omega_ref(y[3:], v[3:])
    h = 1e-4

    def om(t):
        return _omega_ref(y[3:] + v[3:] * t + 0.5 * a[3:] * t * t, v[3:] + a[3:] * t)

    wd = (-om(2 * h) + 8 * om(h) - 8 * om(-h) + om(-2 * h)) / (12 * h)
    Ic = R @ Ib @ R.T
    Io = Ic + mb * (rho @ rho * np.eye(3) - np.outer(rho, rho))
    F = mb * (a[:3] + np.cross(wd, rho) + np.cross(w, np.cross(w, rho)))
    M = Io @ wd + np.cross(w, Io @ w) + mb * np.cross(rho, a[:3])
    Fg = mb * G
    Mg = np.cross(rho, Fg)
    return np.concatenate([F - Fg, M - Mg]) - ext


@settings(max_examples=40, deadline=None)
@given(vec6, vec6, vec6, st.floats(0.0, 20.0), st.lists(finite, min_size=3, max_size=3), vec6)
def test_dynamic_wrench_matches_independent_newton_euler(pose, vel, acc, m_p, cog, ext):
    robot = COPA.replace(platform_cog=np.array([0.03, -0.05, 0.08]),
                         platform_inertia=np.array([[1.3, 0.1, -0.05], [0.1, 1.1, 0.02], [-0.05, 0.02, 0.5]]))
    y = np.array([0, 0, 1.0, 0, 0, 0]) + pose * np.array([0.4, 0.4, 0.4, 0.5, 0.5, 2.0])
    v = vel * np.array([2, 2, 2, 3, 3, 3.0])
    a = acc * np.array([10, 10, 10, 20, 20, 20.0])
    c_p = 0.3 * np.asarray(cog)
    I_p = np.array([[0.2, 0.01, 0.0], [0.01, 0.3, -0.02], [0.0, -0.02, 0.1]])
    got = dynamic_wrench(robot, y, v, a, payload_mass=m_p, payload_cog=c_p, payload_inertia=I_p, applied=ext)
    want = _newton_euler_about_origin(robot, y, v, a, m_p, c_p, I_p, ext)
    np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-6)


def test_dynamic_wrench_hand_checked_cases():
    r = COPA
    y = np.array([0.1, 0.0, 1.0, 0, 0, 0])
    # pure vertical acceleration: m (a - g)
    np.testing.assert_allclose(dynamic_wrench(r, y, np.zeros(6), [0, 0, 2.0, 0, 0, 0]),
                               [0, 0, 13.9 * 11.81, 0, 0, 0], atol=1e-12)
    # spin about z at constant rate with the cog off the axis: centripetal force -m w^2 rho toward the axis
    rc = r.replace(platform_cog=np.array([0.1, 0.0, 0.0]))
    w = dynamic_wrench(rc, np.array([0, 0, 1.0, 0, 0, 0]), [0, 0, 0, 0, 0, 2.0], np.zeros(6))
    np.testing.assert_allclose(w[:3], [-13.9 * 4.0 * 0.1, 0, 13.9 * 9.81], atol=1e-12)
    # batch and broadcasting
    ys = np.tile(y, (5, 1))
    assert dynamic_wrench(r, ys, np.zeros(6), np.zeros(6)).shape == (5, 6)
    with pytest.raises(ValueError, match="payload_mass"):
        dynamic_wrench(r, y, np.zeros(6), np.zeros(6), payload_mass=-1.0)
    with pytest.raises(ValueError, match="velocities"):
        dynamic_wrench(r, y, np.zeros(5), np.zeros(6))


@settings(max_examples=30, deadline=None)
@given(st.lists(finite, min_size=9, max_size=9).map(np.array), st.floats(0.0, 3.0))
def test_planar_dynamic_wrench_against_2d_newton_euler(x, m_p):
    robot = PLANAR.replace(platform_cog=np.array([0.05, -0.02, 0.0]))
    y, v, a = x[:3] * [0.4, 0.4, 1.0], x[3:6] * 2.0, x[6:] * 10.0
    c_p = np.array([0.02, 0.04, 0.0])
    mb, cb, Ib = _composite(robot, m_p, c_p, np.zeros((3, 3)))
    c, s = np.cos(y[2]), np.sin(y[2])
    rho = np.array([c * cb[0] - s * cb[1], s * cb[0] + c * cb[1]])
    perp = np.array([-rho[1], rho[0]])
    F = mb * (a[:2] + a[2] * perp - v[2] ** 2 * rho)
    Mz = Ib[2, 2] * a[2] + rho[0] * F[1] - rho[1] * F[0]
    g = np.asarray(robot.gravity)[:2]
    want = np.array([F[0] - mb * g[0], F[1] - mb * g[1], Mz - (rho[0] * mb * g[1] - rho[1] * mb * g[0])])
    np.testing.assert_allclose(dynamic_wrench(robot, y, v, a, payload_mass=m_p, payload_cog=c_p), want,
                               rtol=1e-10, atol=1e-10)


def test_point_mass_dynamic_wrench_is_m_a_minus_g():
    y, v, a = np.array([0.1, 0.2, 1.0]), np.array([1.0, -2.0, 0.5]), np.array([3.0, 1.0, -2.0])
    np.testing.assert_allclose(dynamic_wrench(POINT, y, v, a, payload_mass=0.5),
                               1.5 * (a - np.asarray(POINT.gravity)), atol=1e-12)


@pytest.mark.parametrize("name", ["copacabana", "planar4", "pointmass4"])
def test_zero_motion_is_todays_static_wrench(name, interior_poses):
    robot = load_robot(name).replace(platform_cog=np.array([0.02, -0.03, 0.01]))
    ys = interior_poses(robot, np.random.default_rng(3), 20)
    z = np.zeros(robot.pose_size)
    cog = np.array([0.05, 0.0, -0.1])
    ext = np.linspace(-1.0, 1.0, robot.n)
    got = dynamic_wrench(robot, ys, z, z, payload_mass=2.0, payload_cog=cog, applied=ext)
    np.testing.assert_array_equal(got, gravity_wrench(robot, ys, 2.0, cog, ext))
    if name == "copacabana":  # the plant's own static wrench (used to initialise it at rest)
        for y in ys[:3]:
            want = _gravity_wrench_c(robot, y, robot.platform_mass, robot.platform_cog)
            np.testing.assert_allclose(dynamic_wrench(robot, y, z, z), want, atol=1e-12)


def test_path_dynamics_split_is_exact():
    rng = np.random.default_rng(0)
    y = np.array([0.1, -0.1, 1.2, 0.1, -0.05, 0.3]) + 0.05 * rng.standard_normal((7, 6))
    d1, d2 = rng.standard_normal((7, 6)), rng.standard_normal((7, 6))
    sd, sdd = rng.random(7) * 2, rng.standard_normal(7) * 3
    kw = dict(payload_mass=3.0, payload_cog=[0.1, 0.0, -0.2], payload_inertia=np.diag([0.1, 0.1, 0.05]))
    pd = path_dynamics(COPA, y, d1, d2, **kw)
    want = dynamic_wrench(COPA, y, d1 * sd[:, None], d1 * sdd[:, None] + d2 * sd[:, None] ** 2, **kw)
    np.testing.assert_allclose(pd.m * sdd[:, None] + pd.c * sd[:, None] ** 2 + pd.g, want, rtol=1e-12,
                               atol=1e-9)


# ---- cable speeds and accelerations against finite differences of cable_lengths ---------------------
MOTIONS = {
    "copacabana": Motion([0.1, -0.1, 1.2, 0.05, -0.05, 0.1], [0.2, 0.15, 0.3, 0.1, 0.08, 0.2],
                         [1.3, 0.7, 1.1, 2.0, 1.7, 0.9], [0.1, 0.5, 0.9, 1.3, 1.7, 2.1]),
    "planar4": Motion([0.1, -0.1, 0.1], [0.2, 0.2, 0.2], [1.3, 0.7, 2.0], [0.1, 0.5, 0.9]),
    "pointmass4": Motion([0.1, -0.1, 1.3], [0.2, 0.2, 0.3], [1.3, 0.7, 1.1], [0.1, 0.5, 0.9]),
}


@pytest.mark.parametrize("model", ["pulley", "standard"])
@pytest.mark.parametrize("name", sorted(MOTIONS))
def test_cable_rates_against_finite_differences(name, model):
    robot, mo = load_robot(name), MOTIONS[name]
    t = np.linspace(0.0, 3.0, 13)
    h = 1e-4  # central differences: truncation ~ h^2 |l'''| ~ 1e-8, round-off ~ eps l / h^2 ~ 1e-7 m/s^2

    def L(tt):
        return cable_lengths(robot, mo.y(tt[:, None]), model)

    ld_fd = (L(t + h) - L(t - h)) / (2 * h)
    ldd_fd = (L(t + h) - 2 * L(t) + L(t - h)) / h**2
    y, v, a = mo.y(t[:, None]), mo.v(t[:, None]), mo.a(t[:, None])
    ld = cable_velocities(robot, y, v, model)
    ldd = cable_accelerations(robot, y, v, a, model)
    assert np.abs(ld).max() > 0.05 and np.abs(ldd).max() > 0.05  # the motion moves the cables
    np.testing.assert_allclose(ld, ld_fd, atol=1e-7)
    np.testing.assert_allclose(ldd, ldd_fd, atol=2e-5)


def test_cable_velocity_sign_pays_out_when_moving_away():
    # pointmass4's cables 1-3 come from above: moving down lengthens them
    ld = cable_velocities(POINT, [0.0, 0.0, 1.2], [0.0, 0.0, -1.0])
    assert np.all(ld[:3] > 0.0) and ld[3] < 0.0


# ---- the plant follows the trajectory when the computed forces are applied ----------------------------
class Quintic:
    """``y(t) = y0 + (y1 - y0) s(t / T)``, ``s`` the quintic law, with exact derivatives."""

    def __init__(self, y0, y1, T):
        self.y0, self.d, self.T = np.asarray(y0, float), np.asarray(y1, float) - np.asarray(y0, float), T

    def __call__(self, t):
        x = t / self.T
        s = x**3 * (10 - 15 * x + 6 * x * x)
        sd = 30 * x * x * (1 - x) ** 2 / self.T
        sdd = 60 * x * (1 - x) * (1 - 2 * x) / self.T**2
        return self.y0 + s * self.d, sd * self.d, sdd * self.d


def _follow(h: float, dynamic: bool = True) -> tuple[float, float]:
    """Integrate the plant's forward dynamics (its own ``evaluate``: rigid body with a rigid payload on
    elastic cables, no controller) with RK4 step ``h``; the unstretched lengths follow the feed-forward
    ``l_u(t) = EA l(y(t)) / (EA + f(t))`` with ``f(t)`` the preload distribution (eta 0.5) of the dynamic
    wrench (``dynamic=False``: of the static wrench). Returns the largest position error (m) and rotation
    error (rad) along the quintic trajectory.

    Forces alone (no cable elasticity) would leave the platform open-loop unstable (the error grows ~e^(20 t)
    on copacabana, since the cable directions turn with the pose), so the cables' stiffness is kept: on the
    trajectory every cable pulls exactly ``f(t)``.
    """
    robot = COPA.replace(platform_cog=np.array([0.02, -0.01, -0.05]))
    pay = Payload(mass=4.0, hook_point=(0.05, 0.02, -0.2), hook_length=0.0,
                  inertia=((0.05, 0.0, 0.0), (0.0, 0.04, 0.0), (0.0, 0.0, 0.02)))
    plant = Plant(robot, PlantOptions(locked_drives=True, cable_damping=0.0), payload=pay)
    plant.attach_payload()
    cp, RA, sp = plant.cp.copy(), plant.RA.copy(), plant.sp.copy()
    m = robot.m
    traj = Quintic([-0.15, 0.1, 0.9, 0.0, 0.0, 0.0], [0.15, -0.1, 1.3, 0.08, -0.06, 0.05], 1.5)
    kw = dict(payload_mass=pay.mass, payload_cog=np.array(pay.hook_point),
              payload_inertia=np.array(pay.inertia))
    n = round(traj.T / h)
    ts = np.arange(2 * n + 1) * (h / 2)  # every RK4 stage time
    y, v, a = traj(ts[:, None])
    if dynamic:
        w = dynamic_wrench(robot, y, v, a, **kw)
    else:
        w = gravity_wrench(robot, y, pay.mass, pay.hook_point)
    res = preload_forces(robot, y, w, 0.5)
    assert np.all(res.feasible)
    f = np.asarray(res.forces)
    lu = cp[:, 10] * cable_lengths(robot, y) / (cp[:, 10] + f)
    phi = (lu - cp[:, 9]) * cp[:, 8] / cp[:, 7]
    x = np.zeros(19 + 3 * m)
    dx, fp, fw, tau, ld = (np.zeros(19 + 3 * m), *(np.zeros(m) for _ in range(4)))

    def rhs(k, q):
        x[:13] = q
        x[13 : 13 + m] = phi[k]
        assert _plant_kernel.evaluate(x, np.zeros(m), 1.0, np.zeros(3), cp, RA, sp, dx, fp, fw, tau, ld) == -1
        return dx[:13].copy()

    q = np.zeros(13)
    q[:3], q[3:7] = y[0, :3], _quat_from_matrix(_rot(y[0, 3:]))
    err_p, err_r = 0.0, 0.0
    for i in range(n):
        k1 = rhs(2 * i, q)
        k2 = rhs(2 * i + 1, q + h / 2 * k1)
        k3 = rhs(2 * i + 1, q + h / 2 * k2)
        k4 = rhs(2 * i + 2, q + h * k3)
        q = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        q[3:7] /= np.linalg.norm(q[3:7])
        yk = y[2 * i + 2]
        err_p = max(err_p, float(np.linalg.norm(q[:3] - yk[:3])))
        dR = np.array(_plant_kernel._quat_matrix(q[3:7])) @ _rot(yk[3:]).T
        err_r = max(err_r, float(np.linalg.norm(Rotation.from_matrix(dR).as_rotvec())))
    return err_p, err_r


@pytest.mark.slow
def test_plant_follows_trajectory_under_dynamic_forces():
    e1 = _follow(4e-3)  # measured: 1.6e-7 m, 1.9e-7 rad
    e2 = _follow(2e-3)  # measured: 1.1e-8 m, 1.6e-8 rad (1 ms: 6.9e-10 m)
    assert e2[0] < 1e-7 and e2[1] < 1e-7, e2  # metres, radians
    assert e1[0] / e2[0] > 8.0 and e1[1] / e2[1] > 8.0, (e1, e2)  # RK4: ~16 when halving the step
    # the check can fail: the static wrench's forces (no inertial terms) leave the platform off the path
    es = _follow(4e-3, dynamic=False)  # measured: 6.9e-5 m, 1.6e-4 rad
    assert es[0] > 1e-5 and es[0] > 100 * e1[0], es
