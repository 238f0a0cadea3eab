"""Time-optimal path parameterisation (statics/topp.py): bang-bang structure, dense re-evaluation, 5 % faster
violates, APC variant, toppra."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from cablerobot import force_distribution_exists, load_robot, preload_forces, structure_matrix
from cablerobot.errors import InfeasibleError
from cablerobot.statics.dynamics import dynamic_wrench
from cablerobot.statics.topp import PathConstraints, time_optimal_timing, timing_violations

COPA = load_robot("copacabana")
#: copacabana's default path (z = 0..3 m), trimmed to where the platform can be held at rest (z = 3 cannot)
A = np.array([0.0, 0.0, 0.1, 0.0, 0.0, 0.0])
B = np.array([0.0, 0.0, 2.9, 0.0, 0.0, 0.0])
#: the part of it where the APC distribution at rest (eta 0.2 and 0.5) keeps 5 N from the limits
B_APC = np.array([0.0, 0.0, 2.1, 0.0, 0.0, 0.0])


def line(n: int, b: np.ndarray = B) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    s = np.linspace(0.0, 1.0, n + 1)
    return s, A + s[:, None] * (b - A), np.tile(b - A, (n + 1, 1)), np.zeros((n + 1, 6))


def dense(res, n_fine: int, b: np.ndarray = B):
    """The timing interpolated as the discretisation assumes: u constant, s_dot^2 linear on each interval."""
    s = res.s
    N = s.size - 1
    sf = np.linspace(0.0, 1.0, n_fine + 1)
    i = np.minimum(np.searchsorted(s, sf, side="right") - 1, N - 1)
    x = res.s_dot[i] ** 2 + 2.0 * res.s_ddot[i] * (sf - s[i])
    _, y, d1, d2 = line(n_fine, b)
    return y, d1, d2, np.sqrt(np.maximum(x, 0.0)), res.s_ddot[i]


@pytest.fixture(scope="module")
def force_timing():
    s, y, d1, d2 = line(60)
    pc = PathConstraints(COPA, s, y, d1, d2)
    return pc, time_optimal_timing(COPA, s, y, d1, d2, constraints=pc)


def test_profile_touches_a_limit_at_every_point(force_timing):
    pc, res = force_timing
    N = res.s.size - 1
    assert res.t[0] == 0.0 and np.all(np.diff(res.t) > 0) and res.s_dot[0] == 0.0 and res.s_dot[-1] == 0.0
    off = []
    for i in range(N):
        x, u = res.s_dot[i] ** 2, res.s_ddot[i]
        if x >= pc.x_speed[i] * (1 - 1e-6):  # on the cable speed limit
            assert res.active[i].startswith("speed")
            continue
        lo, hi = pc.u_range(i, x)
        if min(abs(u - lo), abs(u - hi)) > 1e-6 * max(1.0, abs(hi), abs(lo)):
            off.append(i)
            continue
        # an independent check that a force limit is touched: no distribution keeps a margin
        AT = structure_matrix(COPA, pc.poses[i])
        w = pc.m_s[i] * u + pc.c_s[i] * x + pc.g_s[i]
        _, margin = force_distribution_exists(AT, w, COPA.f_min, COPA.f_max)
        assert abs(margin) < 1e-3, (i, margin, res.active[i])
    # bang-bang within the discretisation: only the switch points from accelerating to the speed limit or
    # to braking lie between the extreme accelerations
    assert len(off) <= 3, off
    kinds = {a.split(" ")[0] for a in res.active[:-1]}
    assert {"f_max", "speed", "brake:"} <= kinds, kinds
    assert res.active[-1] == "end"


def test_dense_reevaluation_stays_inside_the_limits(force_timing):
    """10x finer grid with the interpolated timing: measured 2.3 N (N = 60) and 1.2 N (N = 120) over f_max at
    worst, out of a 650 N range, i.e. a discretisation error that halves with the step; speed 7e-5 over."""
    _, res = force_timing
    chk = timing_violations(COPA, *dense(res, 600))
    assert chk.force.max() <= 0.01 * (700.0 - 50.0)  # stated tolerance: 1 % of the force range
    assert chk.speed.max() <= 1.001 and chk.torque.max() <= 1.0
    s, y, d1, d2 = line(120)
    fine = time_optimal_timing(COPA, s, y, d1, d2)
    chk2 = timing_violations(COPA, *dense(fine, 1200))
    assert chk2.force.max() < 0.7 * chk.force.max()  # shrinks with the grid step
    assert abs(fine.duration - res.duration) < 0.01 * res.duration


@pytest.mark.parametrize("variant", [{}, {"eta": 0.5, "margin": 5.0}])
def test_five_percent_faster_violates(variant, force_timing):
    s, y, d1, d2 = line(60, B_APC if variant else B)
    res = force_timing[1] if not variant else time_optimal_timing(COPA, s, y, d1, d2, **variant)
    u = res.s_ddot  # grid points 0..N-1 (s_ddot at the last point is not part of the timing)
    y, d1, d2, sd = y[:-1], d1[:-1], d2[:-1], res.s_dot[:-1]
    ok = timing_violations(COPA, y, d1, d2, sd, u, **variant)
    assert ok.force.max() <= 1e-4 and ok.speed.max() <= 1.0 + 1e-6  # at the grid points: inside
    k = 1.05  # t -> t / k: s_dot * k, s_ddot * k^2
    bad = timing_violations(COPA, y, d1, d2, k * sd, k * k * u, **variant)
    assert bad.speed.max() > 1.04, bad.speed.max()  # the cable speed limit is active mid-path
    # and the forces at the start (accelerating) and end (braking): the force variant needs more than the
    # limits (> 5 N over, measured ~30 N); the APC variant's preload is pushed onto a limit (its 5 N margin
    # is used up: violation of the shrunk box = 5 N)
    assert bad.force.max() > (5.0 if not variant else 4.9), bad.force.max()


def test_apc_variant_keeps_the_preload_inside_with_margin():
    s, y, d1, d2 = line(60, B_APC)
    T = {}
    for eta in (0.2, 0.5):
        res = time_optimal_timing(COPA, s, y, d1, d2, eta=eta, margin=5.0)
        T[eta] = res.duration
        assert all(a.startswith(("APC", "brake: APC", "speed", "end")) for a in res.active), res.active
        chk = timing_violations(COPA, *dense(res, 600, B_APC), eta=eta, margin=5.0)
        assert chk.force.max() <= 5.0  # the exact preload stays within [f_min, f_max]
        # the grid points: the APC forces returned are the package's preload distribution
        u = np.append(res.s_ddot, 0.0)
        w = dynamic_wrench(COPA, y, d1 * res.s_dot[:, None], d1 * u[:, None])
        pre = preload_forces(COPA, y, w, eta)
        np.testing.assert_allclose(pre.forces[:-1], res.forces[:-1], atol=1e-3)  # LP tolerance
        assert pre.forces[:-1].min() >= 55.0 - 1e-3 and pre.forces[:-1].max() <= 695.0 + 1e-3
    unconstrained = time_optimal_timing(COPA, s, y, d1, d2).duration
    assert T[0.2] > T[0.5] > unconstrained  # eta matters, and APC costs time over "some distribution"


def test_apc_constraint_is_the_affine_projection():
    """The preload distribution lies in the shrunk box iff the affine projection does (margin > 0)."""
    rng = np.random.default_rng(1)
    pose = np.array([0.1, -0.2, 1.2, 0.05, 0.0, -0.05])
    AT = structure_matrix(COPA, pose)
    P = np.linalg.pinv(AT)
    agree = 0
    for _ in range(200):
        w = dynamic_wrench(COPA, pose, np.zeros(6), rng.normal(0, 8, 6) * [1, 1, 1, 0.3, 0.3, 0.3])
        eta, margin = rng.uniform(0.1, 0.9), 5.0
        fref = eta * COPA.f_max + (1 - eta) * COPA.f_min
        faff = fref + P @ (w - AT @ fref)
        f = preload_forces(COPA, pose, w, eta).forces
        ins_f, ins_aff = (bool(np.all(v >= 50 + margin - 1e-9) and np.all(v <= 700 - margin + 1e-9))
                          for v in (f, faff))
        assert ins_f == ins_aff
        agree += ins_f
    assert 20 < agree < 180  # both cases occur


def test_unholdable_path_is_refused():
    s = np.linspace(0, 1, 11)
    a, b = np.array([0, 0, 2.0, 0, 0, 0.0]), np.array([0, 0, 3.0, 0, 0, 0.0])
    with pytest.raises(InfeasibleError, match="held at rest at grid point 10"):
        time_optimal_timing(COPA, s, a + s[:, None] * (b - a), np.tile(b - a, (11, 1)), np.zeros((11, 6)))


def _zonotope(AT, lo, hi):
    """H-representation of the wrench set {A^T f : lo <= f <= hi} (hyperplane shifting)."""
    n, m = AT.shape
    H, h = [], []
    for cols in itertools.combinations(range(m), n - 1):
        c = np.linalg.svd(AT[:, cols].T)[2][-1]
        p = c @ AT
        for cc, pp in ((c, p), (-c, -p)):
            H.append(cc)
            h.append(np.sum(np.maximum(pp * lo, pp * hi)))
    return np.array(H), np.array(h)


@pytest.mark.parametrize("apc", [False, True])
def test_against_toppra(apc):
    ta = pytest.importorskip("toppra")
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    ta.setup_logging("WARNING")
    s, y, d1, d2 = line(60, B_APC if apc else B)
    eta, margin = 0.5, 5.0
    lo, hi = COPA.f_min + margin, COPA.f_max - margin
    fref = eta * COPA.f_max + (1 - eta) * COPA.f_min

    def F(q):
        AT = structure_matrix(COPA, q)
        if apc:  # f_aff = (I - P A^T) f_ref + P w within [lo, hi]
            P = np.linalg.pinv(AT)
            return np.vstack([P, -P])
        return _zonotope(AT, lo, hi)[0]

    def g(q):
        AT = structure_matrix(COPA, q)
        if apc:
            P = np.linalg.pinv(AT)
            f0 = fref - P @ (AT @ fref)
            return np.concatenate([hi - f0, f0 - lo])
        return _zonotope(AT, lo, hi)[1]

    cons = constraint.SecondOrderConstraint(
        lambda q, qd, qdd: dynamic_wrench(COPA, q, qd, qdd), F, g, dof=6,
        discretization_scheme=constraint.DiscretizationType.Collocation)
    inst = algo.TOPPRA([cons], ta.SplineInterpolator(s, y), gridpoints=s,
                       parametrizer="ParametrizeConstAccel")
    _, sd, _ = inst.compute_parameterization(0, 0)
    T_ref = float(np.sum(2 * np.diff(s) / (sd[:-1] + sd[1:])))
    kw = {"eta": eta} if apc else {}
    res = time_optimal_timing(COPA, s, y, d1, d2, margin=margin, speed_limits=False, torque_limits=False,
                              **kw)
    assert abs(res.duration - T_ref) < 0.01 * T_ref, (res.duration, T_ref)  # measured: 1e-8 relative
