"""Numerical edge cases of the statics: singular poses, point-like feasible sets, eta at 0 and 1,
degenerate limits, huge and tiny magnitudes.

References are independent of the solver under test: an LP (scipy HiGHS) for the
smallest largest limit violation, optimality inequalities that any feasible
distribution must satisfy, and exact scaling laws.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

import cablerobot as cr
from cablerobot.errors import PoseError

statics = pytest.importorskip("cablerobot.statics")
if not hasattr(cr, "preload_forces"):  # pragma: no cover - while the statics layer is being built
    pytest.skip("cablerobot.preload_forces not available yet", allow_module_level=True)

from cablerobot.kinematics.inverse import ANCHOR_TOL  # noqa: E402
from cablerobot.statics.nullspace import RANK_TOL  # noqa: E402

Y_COPA = np.array([0.1, -0.05, 1.2, 0.05, -0.03, 0.02])


def minimax_violation(AT: np.ndarray, w: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """LP reference: min over f with A^T f = w of the largest limit violation (negative: margin)."""
    n, m = AT.shape
    c = np.zeros(m + 1)
    c[-1] = 1.0
    eye = np.eye(m)
    A_ub = np.block([[-eye, -np.ones((m, 1))], [eye, -np.ones((m, 1))]])
    b_ub = np.concatenate([-lo, hi])
    A_eq = np.hstack([AT, np.zeros((n, 1))])
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=w, bounds=[(None, None)] * (m + 1), method="highs")
    assert res.status == 0, res.message
    return float(res.x[-1])


def _wrench(robot, pose):
    return cr.gravity_wrench(robot, pose)


def _assert_balanced(robot, pose, w, f, rtol=1e-9):
    AT = cr.structure_matrix(robot, pose)
    scale = max(1.0, float(np.max(np.abs(f))), float(np.max(np.abs(w))))
    np.testing.assert_allclose(AT @ f, w, rtol=0, atol=rtol * scale)


# ---------------------------------------------------------------------------------------------
# rank-deficient structure matrices
# ---------------------------------------------------------------------------------------------


def _parallel_planar_robot() -> cr.Robot:
    """planar4 with every frame anchor 2 m above its platform anchor: at pose 0 all cables are parallel."""
    r = cr.load_robot("planar4")
    return r.replace(frame_anchors=r.platform_anchors + np.array([0.0, 2.0, 0.0]) + 0.0)


def _coplanar_pointmass_robot() -> cr.Robot:
    """pointmass4 with the bottom anchor lifted into the plane of the three top ones (z = 2.5)."""
    r = cr.load_robot("pointmass4")
    a = r.frame_anchors.copy()
    a[3] = [0.3, 0.2, 2.5]
    return r.replace(frame_anchors=a)


def test_parallel_cables_make_AT_rank_deficient_and_preload_says_so():
    r = _parallel_planar_robot()
    pose = np.zeros(3)
    AT = cr.structure_matrix(r, pose)
    np.testing.assert_allclose(AT[0], 0.0, atol=1e-15)  # no cable pulls sideways
    assert np.linalg.matrix_rank(AT) == 2
    with pytest.raises(PoseError, match=r"rank deficient.*rank_tol"):
        cr.nullspace(AT)
    with pytest.raises(PoseError, match="rank deficient"):
        cr.preload_forces(r, pose, _wrench(r, pose), 0.5)


def test_coplanar_pointmass_pose_is_singular():
    r = _coplanar_pointmass_robot()
    pose = np.array([0.05, 0.02, 2.5])  # in the plane of all four anchors
    AT = cr.structure_matrix(r, pose)
    np.testing.assert_allclose(AT[2], 0.0, atol=1e-15)
    with pytest.raises(PoseError, match="rank deficient"):
        cr.preload_forces(r, pose, _wrench(r, pose), 0.3)
    # slightly off the plane A^T has full rank again, and its smallest singular value grows with the offset
    for dz in (1e-3, 1e-1):
        AT2 = cr.structure_matrix(r, pose - np.array([0.0, 0.0, dz]))
        s = np.linalg.svd(AT2, compute_uv=False)
        assert s[-1] / s[0] > RANK_TOL
        N = cr.nullspace(AT2)
        np.testing.assert_allclose(AT2 @ N, 0.0, atol=1e-12)


def _matrix_with_singular_values(n: int, m: int, s: np.ndarray, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    U, _ = np.linalg.qr(rng.standard_normal((n, n)))
    V, _ = np.linalg.qr(rng.standard_normal((m, m)))
    S = np.zeros((n, m))
    S[np.arange(n), np.arange(n)] = s
    return U @ S @ V.T


@pytest.mark.parametrize("ratio", [1e-9, 1e-11, 0.0])
def test_rank_tolerance_is_the_named_parameter(ratio):
    s = np.array([3.0, 2.0, 1.0, 0.5, 0.1, 3.0 * ratio])
    AT = _matrix_with_singular_values(6, 8, s)
    if ratio > RANK_TOL:
        N = cr.nullspace(AT)
        np.testing.assert_allclose(AT @ N, 0.0, atol=1e-12)
        np.testing.assert_allclose(N.T @ N, np.eye(2), atol=1e-12)
    else:
        with pytest.raises(PoseError, match=f"rank_tol = {RANK_TOL:g}"):
            cr.nullspace(AT)
    # a looser or tighter tolerance moves the decision
    if ratio > 0:
        with pytest.raises(PoseError):
            cr.nullspace(AT, rank_tol=ratio * 10)
        assert cr.nullspace(AT, rank_tol=ratio / 10).shape == (8, 2)
    with pytest.raises(ValueError, match="rank_tol"):
        cr.nullspace(AT, rank_tol=-1.0)


def test_rank_deficient_batch_names_the_batch_index():
    good = cr.structure_matrix(cr.load_robot("copacabana"), Y_COPA)
    bad = good.copy()
    bad[:, 3] = bad[:, 2]  # two identical columns: still rank 6 -> make a row zero instead
    bad[5] = 0.0
    with pytest.raises(PoseError, match=r"batch index \(1,\)"):
        cr.nullspace(np.stack([good, bad, good]))


def test_far_pose_rank_deficiency_is_caught_by_every_path():
    """1e9 m away every cable is parallel to x: sigma_min / sigma_max = 1.5e-11 < RANK_TOL. The QR-diagonal
    test alone passed it, and the closed forms returned forces off balance by 136 N (found by fuzzing)."""
    r = cr.load_robot("copacabana")
    pose = np.array([1e9, -0.2139, 0.4983, 0.0, 0.0, 0.0])
    w = _wrench(r, pose)
    AT = cr.structure_matrix(r, pose)
    s = np.linalg.svd(AT, compute_uv=False)
    assert s[-1] / s[0] < RANK_TOL
    with pytest.raises(PoseError, match="rank deficient"):
        cr.nullspace(AT)
    with pytest.raises(PoseError, match="rank deficient"):
        cr.preload_forces(r, pose, w, 0.5)
    with pytest.raises(PoseError, match=r"rank deficient at batch index \(1,\)"):
        cr.preload_forces(r, np.stack([Y_COPA, pose]), np.stack([_wrench(r, Y_COPA), w]), 0.5)
    for improved in (False, True):
        with pytest.raises(PoseError, match="rank deficient"):
            cr.closed_form_forces(r, pose, w, improved=improved)
    with pytest.raises(PoseError, match="rank deficient"):
        statics.preload_exact(AT, w, np.full(r.m, 375.0), r.f_min, r.f_max)


# ---------------------------------------------------------------------------------------------
# limits so tight that the feasible set is one point
# ---------------------------------------------------------------------------------------------


def _point_limits(AT: np.ndarray, f_star: np.ndarray, eps: float, seed: int, width: float = 40.0):
    """Limits whose feasible set is exactly ``{f_star}`` (``eps = 0``) or empty with smallest largest
    violation ``eps`` (``eps > 0``).

    With ``y = A w`` for a wrench direction ``w`` (every ``y_i != 0``) and ``s = sign(y)``, no nonzero
    ``x`` in ``ker A^T`` has ``s_i x_i >= 0`` for all ``i`` (``sum_i (s_i x_i)(s_i y_i) = x . y = 0``).
    So the lower limit is tight (``f_min = f*``) on the cables with ``s_i > 0`` and the upper limit on the
    others: every other distribution ``f* + x`` violates a limit.
    """
    rng = np.random.default_rng(seed)
    y = AT.T @ rng.standard_normal(AT.shape[0])
    assert np.all(np.abs(y) > 1e-6)
    up = y > 0
    lo = np.where(up, f_star + eps, f_star - width)
    hi = np.where(up, f_star + width, f_star - eps)
    return lo, hi


@pytest.mark.parametrize("name,pose", [("copacabana", Y_COPA), ("planar4", np.array([0.1, -0.2, 0.05])),
                                       ("pointmass4", np.array([0.1, 0.0, 1.2]))])
@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("eta", [0.0, 0.5, 1.0])
def test_single_point_feasible_set(name, pose, seed, eta):
    """Limits that leave exactly one feasible distribution f*: the solver finds it for every eta."""
    r = cr.load_robot(name)
    w = _wrench(r, pose)
    f_star = cr.preload_forces(r, pose, w, 0.37).forces
    AT = cr.structure_matrix(r, pose)
    lo, hi = _point_limits(AT, f_star, 0.0, seed)
    assert abs(minimax_violation(AT, w, lo, hi)) < 1e-7  # the LP agrees: nothing has a positive margin
    res = cr.preload_forces(r, pose, w, eta, f_min=lo, f_max=hi)
    assert res.feasible, res.message
    np.testing.assert_allclose(res.forces, f_star, atol=1e-6)
    _assert_balanced(r, pose, w, res.forces)
    assert abs(res.margin) <= 1e-6


@pytest.mark.parametrize("eps", [1e-6, 1e-3, 1.0])
def test_just_past_a_point_is_infeasible_with_the_lp_violation(eps):
    r = cr.load_robot("copacabana")
    w = _wrench(r, Y_COPA)
    AT = cr.structure_matrix(r, Y_COPA)
    f_star = cr.preload_forces(r, Y_COPA, w, 0.5).forces
    lo, hi = _point_limits(AT, f_star, eps, seed=3)
    ref = minimax_violation(AT, w, lo, hi)
    np.testing.assert_allclose(ref, eps, rtol=1e-5, atol=1e-9)
    res = cr.preload_forces(r, Y_COPA, w, 0.5, f_min=lo, f_max=hi)
    if eps > res.tol:
        assert not res.feasible and res.status == "infeasible", res.message
        # the solver picks, among distributions violating by at most t* + tol, the one nearest f_ref
        assert eps - 1e-9 <= res.violation <= eps + 2 * res.tol
        assert "violation" in res.message
    else:
        assert res.feasible
    _assert_balanced(r, Y_COPA, w, res.forces)
    assert np.all(np.isfinite(res.forces)) and np.all(np.isfinite(res.lam))


# ---------------------------------------------------------------------------------------------
# eta at exactly 0 and 1
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["copacabana", "planar4", "pointmass4"])
def test_eta_zero_and_one_are_the_nearest_distributions_to_the_limits(name, interior_poses):
    r = cr.load_robot(name)
    rng = np.random.default_rng(7)
    for pose in interior_poses(r, rng, 10):
        w = _wrench(r, pose)
        res0 = cr.preload_forces(r, pose, w, 0.0)
        res1 = cr.preload_forces(r, pose, w, 1.0)
        others = [cr.preload_forces(r, pose, w, e) for e in (1e-12, 0.25, 0.5, 0.75, 1 - 1e-12)]
        if not res0.feasible:
            continue
        for res in (res0, res1, *others):
            assert res.feasible, res.message
            _assert_balanced(r, pose, w, res.forces)
            assert np.all(res.forces >= r.f_min - res.tol) and np.all(res.forces <= r.f_max + res.tol)
        d0 = np.linalg.norm(res0.forces - r.f_min)
        d1 = np.linalg.norm(res1.forces - r.f_max)
        for res in others:  # every other feasible distribution is at least as far from f_min / f_max
            assert d0 <= np.linalg.norm(res.forces - r.f_min) + 1e-7
            assert d1 <= np.linalg.norm(res.forces - r.f_max) + 1e-7
        # eta -> 0 and eta -> 1 are continuous
        np.testing.assert_allclose(others[0].forces, res0.forces, atol=1e-6)
        np.testing.assert_allclose(others[-1].forces, res1.forces, atol=1e-6)


@pytest.mark.parametrize("eta", [-1e-12, 1 + 1e-12, np.nan, np.inf, -np.inf, 2.0])
def test_eta_outside_unit_interval_is_rejected(eta):
    r = cr.load_robot("copacabana")
    with pytest.raises(ValueError, match="eta"):
        cr.preload_forces(r, Y_COPA, _wrench(r, Y_COPA), eta)


# ---------------------------------------------------------------------------------------------
# degenerate limits
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("lo,hi", [(100.0, 100.0), (200.0, 100.0), (0.0, 0.0)])
def test_equal_or_crossed_limits_are_rejected(lo, hi):
    r = cr.load_robot("copacabana")
    w = _wrench(r, Y_COPA)
    with pytest.raises(ValueError, match="f_min must be < f_max"):
        cr.preload_forces(r, Y_COPA, w, 0.5, f_min=lo, f_max=hi)
    with pytest.raises(ValueError, match="f_min must be < f_max"):
        cr.closed_form_forces(r, Y_COPA, w, f_min=lo, f_max=hi)


def test_one_cable_with_equal_limits_is_named():
    r = cr.load_robot("copacabana")
    lo = np.full(r.m, 50.0)
    hi = np.full(r.m, 700.0)
    hi[5] = 50.0
    with pytest.raises(ValueError, match=r"cable 6\b"):
        cr.preload_forces(r, Y_COPA, _wrench(r, Y_COPA), 0.5, f_min=lo, f_max=hi)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_limits_and_wrench_are_rejected(bad):
    r = cr.load_robot("copacabana")
    w = _wrench(r, Y_COPA)
    with pytest.raises(ValueError, match="f_max"):
        cr.preload_forces(r, Y_COPA, w, 0.5, f_max=bad)
    w_bad = w.copy()
    w_bad[2] = bad
    with pytest.raises(ValueError, match="w_c"):
        cr.preload_forces(r, Y_COPA, w_bad, 0.5)


# ---------------------------------------------------------------------------------------------
# huge and tiny magnitudes: f(k w, k f_min, k f_max) = k f(w, f_min, f_max)
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("k", [1e-9, 1e-6, 1e-3, 1e3, 1e6, 1e9])
@pytest.mark.parametrize("eta", [0.0, 0.3, 1.0])
def test_forces_scale_with_wrench_and_limits(k, eta):
    r = cr.load_robot("copacabana")
    w = _wrench(r, Y_COPA) + np.array([20.0, -10.0, 0.0, 1.0, 0.0, -2.0])
    base = cr.preload_forces(r, Y_COPA, w, eta)
    scaled = cr.preload_forces(r, Y_COPA, k * w, eta, f_min=k * r.f_min, f_max=k * r.f_max)
    assert scaled.feasible == base.feasible
    np.testing.assert_allclose(scaled.forces, k * base.forces, rtol=1e-8, atol=1e-9 * k * 700.0)
    _assert_balanced(r, Y_COPA, k * w, scaled.forces)


@pytest.mark.parametrize("k", [1e-9, 1e9])
def test_infeasible_violation_scales(k):
    r = cr.load_robot("copacabana")
    pose = np.array([0.0, 0.0, 2.6, 0.0, 0.0, 0.0])  # above the feasible workspace of [50, 700] N
    w = _wrench(r, pose) * 3.0
    base = cr.preload_forces(r, pose, w, 0.5)
    scaled = cr.preload_forces(r, pose, k * w, 0.5, f_min=k * r.f_min, f_max=k * r.f_max)
    assert scaled.feasible == base.feasible
    if not base.feasible:
        np.testing.assert_allclose(scaled.violation, k * base.violation, rtol=1e-6)
    _assert_balanced(r, pose, k * w, scaled.forces)


def test_zero_wrench_gives_the_projected_reference():
    """w_c = 0 (weightless platform): with no active limit the forces are f_ref projected on ker A^T."""
    r = cr.load_robot("copacabana")
    AT = cr.structure_matrix(r, Y_COPA)
    res = cr.preload_forces(r, Y_COPA, np.zeros(6), 0.5)
    f_ref = np.full(r.m, 375.0)
    N = cr.nullspace(AT)
    expected = N @ (N.T @ f_ref)
    if np.all(expected >= r.f_min) and np.all(expected <= r.f_max):
        np.testing.assert_allclose(res.forces, expected, atol=1e-8)
    np.testing.assert_allclose(AT @ res.forces, 0.0, atol=1e-9)


@pytest.mark.parametrize("method", ["exact", "slsqp", "cobyla", "cf", "icf"])
def test_empty_batch_gives_empty_results(method):
    """A batch of zero poses is a valid batch (found by fuzzing: the summary message crashed on it)."""
    r = cr.load_robot("copacabana")
    poses, w = np.zeros((0, 6)), np.zeros((0, 6))
    if method in ("cf", "icf"):
        res = cr.closed_form_forces(r, poses, w, improved=method == "icf")
    else:
        res = cr.preload_forces(r, poses, w, 0.5, method=method)
    assert res.forces.shape == (0, r.m) and res.lam.shape == (0, r.redundancy)
    assert res.feasible.shape == (0,) and "0 distributions" in res.message


@pytest.mark.parametrize("dz", [0.0, 4.7e-162, 1e-12])
def test_platform_at_an_anchor_up_to_underflow_is_a_pose_error(dz):
    """Found by the campaign: at 4.7e-162 m from an anchor the squared distance underflowed and the unit
    vector had norm 0.95. Distances below ANCHOR_TOL are reported instead."""
    r = cr.load_robot("pointmass4")  # anchor 3 at the origin
    with pytest.raises(PoseError, match=r"cable 4: platform anchor coincides with frame anchor"):
        cr.cable_lengths(r, [0.0, 0.0, dz])
    geo = cr.cable_geometry(r, [0.0, 0.0, 2 * ANCHOR_TOL])
    np.testing.assert_allclose(np.linalg.norm(geo.unit_vectors, axis=-1), 1.0, atol=1e-12)


@pytest.mark.parametrize("which", ["f_min", "f_max", "w_c"])
def test_limits_and_wrenches_beyond_max_magnitude_are_rejected(which):
    """Found by the campaign: f_min = -1.6e308 overflowed f_ref into inf and the solver raised
    RuntimeError("non-finite forces computed (internal error)") instead of a ValueError."""
    r = cr.load_robot("copacabana")
    w = _wrench(r, Y_COPA)
    kw = {"f_min": None, "f_max": None}
    if which == "w_c":
        w = w.copy()
        w[0] = 1e13
    else:
        kw[which] = -1.6e308 if which == "f_min" else 1.6e308
    with pytest.raises(ValueError, match=which):
        cr.preload_forces(r, Y_COPA, w, 0.5, **kw)
