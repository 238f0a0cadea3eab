"""Tests of the unified force-distribution API (``cablerobot.statics.distributions``)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog, minimize
from scipy.spatial import ConvexHull, HalfspaceIntersection
from tests.fuzz.strategies import inner_poses, named_robot

import cablerobot as cr
from cablerobot.errors import ModelError
from cablerobot.statics.distributions import METHODS, force_distribution
from cablerobot.statics.feasibility import force_distribution_exists

ROBOTS = ("copacabana", "planar4", "pointmass4", "wirex:CoGiRo.wcrfx", "caspr:CAROCA")


_robot = named_robot


def _poses(robot: cr.Robot, k: int, seed: int) -> np.ndarray:
    return inner_poses(robot, k, np.random.default_rng(seed))


def _case(name: str, k: int = 6, seed: int = 1):
    robot = _robot(name)
    poses = _poses(robot, k, seed)
    payload = np.random.default_rng(seed + 7).uniform(0.0, 5.0, k)
    w = np.stack(
        [cr.gravity_wrench(robot, p, payload_mass=float(q)) for p, q in zip(poses, payload, strict=True)]
    )
    return robot, poses, w


def _methods(robot: cr.Robot) -> list[str]:
    return [m for m in METHODS if m != "barycentre" or robot.redundancy == 2]


@pytest.mark.parametrize("name", ROBOTS)
def test_every_method_balances_and_is_honest(name):
    robot, poses, w = _case(name)
    AT = cr.structure_matrix(robot, poses)
    exists, _ = force_distribution_exists(AT, w, robot.f_min, robot.f_max)
    for method in _methods(robot):
        res = force_distribution(robot, poses, w, method)
        f = res.forces
        assert f.shape == (len(poses), robot.m) and np.all(np.isfinite(f)), method
        scale = np.maximum(1.0, np.abs(AT).max((-1, -2)) * np.abs(f).max(-1))
        resid = np.abs(np.einsum("bnm,bm->bn", AT, f) - w).max(-1)
        assert np.all(resid <= 1e-9 * scale), (method, resid)
        viol = np.maximum(f - robot.f_max, robot.f_min - f).max(-1)
        feas = np.asarray(res.feasible)
        assert np.all(viol[feas] <= res.tol), method
        assert np.allclose(res.margin, -viol), method
        # a feasible result implies the LP oracle finds one too
        assert np.all(exists[feas]), method
        # the methods that are complete find one whenever the LP does
        if method in ("exact", "minimax", "puncture", "dykstra", "barycentre", "min_2norm", "weighted_sum"):
            assert np.array_equal(feas, exists), (method, feas, exists)
        assert np.all(np.isin(res.status, ("optimal", "feasible", "infeasible", "violated")))


def _lp_minimax(AT, w, lo, hi):
    """Independent LP: maximise s with lo + s <= f <= hi - s, A^T f = w."""
    n, m = AT.shape
    c = np.zeros(m + 1)
    c[-1] = -1.0
    A_ub = np.block([[np.eye(m), np.ones((m, 1))], [-np.eye(m), np.ones((m, 1))]])
    b_ub = np.concatenate([hi, -lo])
    r = linprog(
        c,
        A_ub=A_ub,
        b_ub=b_ub,
        A_eq=np.hstack([AT, np.zeros((n, 1))]),
        b_eq=w,
        bounds=(None, None),
        method="highs",
    )
    assert r.status == 0
    return r.x[-1]


@pytest.mark.parametrize("name", ("copacabana", "planar4", "caspr:CAROCA"))
def test_minimax_matches_independent_lp(name):
    robot, poses, w = _case(name, k=5, seed=3)
    AT = cr.structure_matrix(robot, poses)
    res = force_distribution(robot, poses, w, "minimax")
    for b in range(len(poses)):
        s = _lp_minimax(AT[b], w[b], robot.f_min, robot.f_max)
        assert res.margin[b] == pytest.approx(s, abs=1e-6 * robot.f_max.max())


@pytest.mark.parametrize("name", ("copacabana", "pointmass4", "wirex:CoGiRo.wcrfx"))
def test_min_2norm_matches_qp(name):
    robot, poses, w = _case(name, k=4, seed=5)
    AT = cr.structure_matrix(robot, poses)
    res = force_distribution(robot, poses, w, "min_2norm")
    k = float(robot.f_max.max())  # scale the QP to order 1 for SLSQP
    for b in np.flatnonzero(res.feasible):
        bounds = list(zip(robot.f_min / k, robot.f_max / k, strict=True))
        cons = [{"type": "eq", "fun": lambda x, b=b: AT[b] @ x - w[b] / k, "jac": lambda x, b=b: AT[b]}]
        x0 = np.clip(np.linalg.pinv(AT[b]) @ w[b] / k, robot.f_min / k, robot.f_max / k)
        r = minimize(
            lambda x: 0.5 * x @ x,
            x0,
            jac=lambda x: x,
            bounds=bounds,
            constraints=cons,
            method="SLSQP",
            options={"ftol": 1e-15, "maxiter": 1000},
        )
        assert r.success, r.message
        np.testing.assert_allclose(res.forces[b], k * r.x, atol=1e-5 * k)


def test_min_2norm_closed_form_when_no_bound_active():
    robot, poses, w = _case("copacabana", k=4, seed=9)
    AT = cr.structure_matrix(robot, poses)
    res = force_distribution(robot, poses, w, "min_2norm", f_min=-1e5, f_max=1e5)
    ref = np.einsum("bmn,bn->bm", np.linalg.pinv(AT), w)
    np.testing.assert_allclose(res.forces, ref, rtol=1e-9, atol=1e-9)
    assert np.all(res.feasible)


def test_p_norm_1_equals_sum_lp():
    """With f >= f_min >= 0, |f|_1 = sum f: the p = 1 optimum has the optimal value of a HiGHS LP."""
    robot, poses, w = _case("copacabana", k=4, seed=11)
    AT = cr.structure_matrix(robot, poses)
    a = force_distribution(robot, poses, w, "p_norm", p=1.0)
    assert np.all(a.feasible)
    for b in range(len(poses)):
        r = linprog(
            np.ones(robot.m),
            A_eq=AT[b],
            b_eq=w[b],
            bounds=np.column_stack([robot.f_min, robot.f_max]),
            method="highs",
        )
        assert a.forces[b].sum() == pytest.approx(r.fun, rel=1e-5)
    # p = 3: its 3-norm is no larger than that of the 2-norm optimum (and vice versa for the 2-norm)
    c = force_distribution(robot, poses, w, "p_norm", p=3.0)
    d = force_distribution(robot, poses, w, "min_2norm")
    assert np.all(c.feasible) and np.all(d.feasible)
    assert np.all(np.linalg.norm(c.forces, 3, axis=-1) <= np.linalg.norm(d.forces, 3, axis=-1) * (1 + 1e-6))
    assert np.all(np.linalg.norm(d.forces, axis=-1) <= np.linalg.norm(c.forces, axis=-1) * (1 + 1e-9))


@pytest.mark.parametrize("name", ("copacabana", "planar4", "wirex:CoGiRo.wcrfx"))
def test_dykstra_converges_to_projection_of_mean_force(name):
    """Dykstra's limit is the projection of f_m: the exact method at eta = 0.5."""
    robot, poses, w = _case(name, k=20, seed=13)
    # random per-cable upper limits: CF fails and several bounds are active at the projection
    # (plain alternating projections, without Dykstra's corrections, miss it by up to several N here)
    rng = np.random.default_rng(0)
    f_max = robot.f_min + rng.uniform(0.2, 1.0, (20, robot.m)) * (robot.f_max - robot.f_min)
    d = force_distribution(robot, poses, w, "dykstra", f_max=f_max)
    e = force_distribution(robot, poses, w, "exact", eta=0.5, f_max=f_max)
    cf = force_distribution(robot, poses, w, "cf", f_max=f_max)
    ok = np.asarray(e.feasible)
    assert np.any(ok & ~np.asarray(cf.feasible))  # the case is not trivial
    np.testing.assert_array_equal(np.asarray(d.feasible), ok)
    np.testing.assert_allclose(d.forces[ok], e.forces[ok], atol=1e-4 * robot.f_max.max())


@pytest.mark.parametrize("name", ("copacabana", "caspr:CAROCA"))
def test_dykstra_and_puncture_feasible_where_lp_says_so_hard_cases(name):
    """Near the workspace border (heavy payloads), against the LP oracle."""
    robot = _robot(name)
    poses = _poses(robot, 12, 17)
    w = np.stack(
        [
            cr.gravity_wrench(robot, p, payload_mass=m)
            for p, m in zip(poses, np.linspace(0, 250, 12), strict=True)
        ]
    )
    exists, _ = force_distribution_exists(cr.structure_matrix(robot, poses), w, robot.f_min, robot.f_max)
    for method in ("dykstra", "puncture"):
        res = force_distribution(robot, poses, w, method)
        np.testing.assert_array_equal(np.asarray(res.feasible), exists, err_msg=method)


def test_puncture_is_entry_point_on_line_from_min_norm_solution():
    robot, poses, w = _case("copacabana", k=6, seed=19)
    AT = cr.structure_matrix(robot, poses)
    p = force_distribution(robot, poses, w, "puncture")
    icf = force_distribution(robot, poses, w, "icf")
    assert np.all(p.feasible) and np.all(icf.feasible)
    fp = np.einsum("bmn,bn->bm", np.linalg.pinv(AT), w)
    for b in range(len(poses)):
        d = icf.forces[b] - fp[b]
        s = d @ (p.forces[b] - fp[b]) / (d @ d)
        assert 0.0 <= s <= 1.0 + 1e-12
        np.testing.assert_allclose(p.forces[b], fp[b] + s * d, atol=1e-8 * robot.f_max.max())
        if s > 0:  # f_p infeasible: the entry point is on the boundary, just before it still violates
            assert abs(p.margin[b]) <= 1e-6 * robot.f_max.max()
            before = fp[b] + (s - 1e-6) * d
            assert np.minimum(before - robot.f_min, robot.f_max - before).min() < 0
    # low forces: never more total force than the improved closed form it aims at
    assert np.all(p.forces.sum(-1) <= icf.forces.sum(-1) + 1e-9)


def _polygon(robot, AT, w, inner_f):
    """Vertices (counter-clockwise) of the feasible polygon in an SVD nullspace basis, by scipy (qhull)."""
    fp = np.linalg.pinv(AT) @ w
    N = np.linalg.svd(AT)[2][robot.n :].T
    G = np.vstack([N, -N])
    h = np.concatenate([robot.f_max - fp, fp - robot.f_min])
    hs = HalfspaceIntersection(np.column_stack([G, -h]), N.T @ (inner_f - fp))
    hull = ConvexHull(hs.intersections)
    return fp, N, hs.intersections[hull.vertices]


def test_weighted_sum_is_vertex_mean():
    robot, poses, w = _case("caspr:CAROCA", k=3, seed=31)
    AT = cr.structure_matrix(robot, poses)
    res = force_distribution(robot, poses, w, "weighted_sum")
    mm = force_distribution(robot, poses, w, "minimax")
    assert np.all(res.feasible)
    for b in range(len(poses)):
        fp, N, v = _polygon(robot, AT[b], w[b], mm.forces[b])
        np.testing.assert_allclose(res.forces[b], fp + N @ v.mean(0), atol=1e-7 * robot.f_max.max())


def test_barycentre_is_polygon_centroid():
    robot, poses, w = _case("copacabana", k=3, seed=23)
    AT = cr.structure_matrix(robot, poses)
    res = force_distribution(robot, poses, w, "barycentre")
    mm = force_distribution(robot, poses, w, "minimax")
    assert np.all(res.feasible)
    for b in range(len(poses)):
        fp, N, v = _polygon(robot, AT[b], w[b], mm.forces[b])
        x, y = v[:, 0], v[:, 1]
        cr_ = x * np.roll(y, -1) - np.roll(x, -1) * y
        area = cr_.sum() / 2
        cen = np.array([((x + np.roll(x, -1)) * cr_).sum(), ((y + np.roll(y, -1)) * cr_).sum()]) / (6 * area)
        np.testing.assert_allclose(res.forces[b], fp + N @ cen, atol=1e-7 * robot.f_max.max())


def test_batch_equals_loop():
    robot, poses, w = _case("copacabana", k=6, seed=29)
    P, W = poses.reshape(2, 3, -1), w.reshape(2, 3, -1)
    for method in ("exact", "puncture", "dykstra", "barycentre", "minimax", "p_norm", "icf", "weighted_sum"):
        res = force_distribution(robot, P, W, method)
        assert res.forces.shape == (2, 3, robot.m) and np.shape(res.feasible) == (2, 3)
        for i in range(2):
            for j in range(3):
                one = force_distribution(robot, P[i, j], W[i, j], method)
                assert isinstance(one.feasible, bool) and one.forces.shape == (robot.m,)
                np.testing.assert_allclose(res.forces[i, j], one.forces, atol=1e-7 * robot.f_max.max())
                assert res.feasible[i, j] == one.feasible
                assert res.status[i, j] == one.status


def test_infeasible_is_flagged_with_the_cable():
    robot = _robot("copacabana")
    pose = np.array([0.0, 0.0, 1.0, 0, 0, 0])
    w = cr.gravity_wrench(robot, pose, payload_mass=2000.0)
    for method in _methods(robot):
        res = force_distribution(robot, pose, w, method)
        assert not res.feasible and res.margin < 0, method
        assert "cable " in res.message and method in res.message


def test_bad_method_and_barycentre_redundancy_errors():
    robot = _robot("planar4")
    pose, w = np.zeros(3), np.zeros(3)
    with pytest.raises(ModelError, match="'nope'"):
        force_distribution(robot, pose, w, "nope")
    with pytest.raises(ModelError, match=r"barycentre.*redundancy 1"):
        force_distribution(robot, pose, w, "barycentre")
    with pytest.raises(ModelError, match=r"dykstra.*p"):
        force_distribution(robot, pose, w, "dykstra", p=3)
    with pytest.raises(ModelError, match=r"p_norm.*p must be"):
        force_distribution(robot, pose, w, "p_norm", p=0.5)


def test_finish_never_passes_a_claimed_but_violating_result():
    """The common check demotes a method's "optimal" claim when limits or equilibrium fail."""
    from cablerobot.statics.distributions import _finish

    robot, poses, w = _case("copacabana", k=3, seed=37)
    AT = cr.structure_matrix(robot, poses)
    pinv = np.linalg.pinv(AT)
    lo = np.broadcast_to(robot.f_min, (3, robot.m))
    hi = np.broadcast_to(robot.f_max, (3, robot.m))
    good = force_distribution(robot, poses, w, "minimax").forces
    bad = good.copy()
    bad[1] = hi[1] + 5.0  # outside the limits (and off balance; the polish cannot rescue it)
    res = _finish(robot, "test", bad, np.full(3, "optimal"), AT, pinv, w, lo, hi, 700.0, (3,))
    assert res.feasible.tolist() == [True, False, True]
    assert res.status[1] == "violated" and "batch index (1,)" in res.message
    # a few dykstra iterations only: not converged, never reported feasible unless the limits hold
    tight = np.repeat(
        0.97 * force_distribution(robot, poses, w, "cf").forces.max(-1, keepdims=True), robot.m, -1
    )
    d = force_distribution(robot, poses, w, "dykstra", f_max=tight, max_iter=2)
    f = d.forces
    viol = np.maximum(f - tight, robot.f_min - f).max(-1)
    assert np.all(viol[np.asarray(d.feasible)] <= d.tol)


def test_no_redundancy_gives_the_unique_distribution_for_every_method():
    robot = _robot("copacabana").select_cables(range(6))
    poses = _poses(robot, 4, 41)
    w = np.stack([cr.gravity_wrench(robot, p) for p in poses])
    AT = cr.structure_matrix(robot, poses)
    unique = np.linalg.solve(AT, w[..., None])[..., 0]
    ok = np.all((unique >= robot.f_min) & (unique <= robot.f_max), axis=-1)
    for method in _methods(robot):
        res = force_distribution(robot, poses, w, method)
        np.testing.assert_allclose(res.forces, unique, rtol=1e-9, atol=1e-9, err_msg=method)
        np.testing.assert_array_equal(np.asarray(res.feasible), ok, err_msg=method)
        assert set(np.asarray(res.status)[~ok].tolist()) <= {"infeasible"}, method
