"""Closed form (Pott 2009) and improved closed form (Pott 2014) against the exact solver."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from cablerobot import (
    closed_form_forces,
    force_distribution_exists,
    gravity_wrench,
    load_robot,
    preload_forces,
    structure_matrix,
)


def _robot(name):
    if name == "copacabana7":
        return load_robot("copacabana").select_cables(range(7))
    return load_robot(name)


def _case(name, rng, k, wscale):
    robot = _robot(name)
    if robot.motion_pattern == "3R3T":
        lo, hi = [-0.4, -0.4, 0.5, -0.15, -0.15, -0.15], [0.4, 0.4, 2.6, 0.15, 0.15, 0.15]
    elif robot.motion_pattern == "1R2T":
        lo, hi = [-0.6, -0.6, -0.4], [0.6, 0.6, 0.4]
    else:
        lo, hi = [-0.5, -0.5, 0.8], [0.5, 0.5, 2.2]
    lo, hi = np.array(lo), np.array(hi)
    if name == "copacabana7":
        lo, hi = lo * 0.5 + [0, 0, 0.6, 0, 0, 0], hi * 0.5 + [0, 0, 0.5, 0, 0, 0]
    poses = lo + (hi - lo) * rng.random((k, robot.pose_size))
    ext = rng.normal(0, wscale * robot.f_max.mean(), (k, robot.n))
    if robot.motion_pattern != "3T":
        ext[:, 3 if robot.n == 6 else 2 :] *= 0.05
    return robot, poses, gravity_wrench(robot, poses, external_wrench=ext)


@pytest.mark.parametrize("name", ["copacabana", "copacabana7", "planar4", "pointmass4"])
def test_eta_half_equals_closed_form_where_feasible(name):
    robot, poses, w = _case(name, np.random.default_rng(0), 400, 0.2)
    cf = closed_form_forces(robot, poses, w)
    ex = preload_forces(robot, poses, w, 0.5)
    ok = np.asarray(cf.feasible)
    assert 20 <= ok.sum() < len(ok) or name == "copacabana7"
    np.testing.assert_allclose(cf.forces[ok], ex.forces[ok], atol=1e-9, rtol=0)
    assert np.all(ex.feasible[ok])
    # the identity of DESIGN.md 3.3: f = f_ref - A^{T+}(A^T f_ref - w_c) with f_ref = (f_min + f_max) / 2
    AT = structure_matrix(robot, poses)
    fm = 0.5 * (robot.f_min + robot.f_max)
    ident = fm - np.einsum("kmn,kn->km", np.linalg.pinv(AT), AT @ fm - w)
    np.testing.assert_allclose(cf.forces, ident, atol=1e-9)


@pytest.mark.parametrize("name", ["copacabana", "copacabana7", "planar4"])
def test_closed_forms_equilibrium_and_honest_flags(name):
    robot, poses, w = _case(name, np.random.default_rng(1), 300, 0.4)
    AT = structure_matrix(robot, poses)
    exists, _ = force_distribution_exists(AT, w, robot.f_min, robot.f_max)
    cf = closed_form_forces(robot, poses, w)
    icf = closed_form_forces(robot, poses, w, improved=True)
    for res in (cf, icf):
        np.testing.assert_allclose(np.einsum("knm,km->kn", AT, res.forces), w, atol=1e-8)
        feas = np.asarray(res.feasible)
        assert np.all(res.forces[feas] >= robot.f_min - res.tol)
        assert np.all(res.forces[feas] <= robot.f_max + res.tol)
        assert np.all(res.violation[~feas] > 0)
        assert not np.any(feas & ~exists)  # a closed form never claims an impossible distribution
        assert set(np.unique(res.status)) <= {"feasible", "violated"}
    cf_ok = np.asarray(cf.feasible)
    icf_ok = np.asarray(icf.feasible)
    assert np.all(icf_ok[cf_ok])  # ICF keeps every CF success unchanged
    np.testing.assert_allclose(icf.forces[cf_ok], cf.forces[cf_ok], atol=1e-12)
    # ICF rescues some poses, also with rho = 1 (the last fix leaves the square system, DESIGN.md 3.4)
    assert icf_ok.sum() > cf_ok.sum()
    fixed = icf.iterations > 0
    assert np.any(fixed & icf_ok)
    assert np.all(icf.iterations <= robot.redundancy)


def test_single_pose_and_errors():
    robot = load_robot("copacabana")
    pose = [0, 0, 1.0, 0, 0, 0]
    res = closed_form_forces(robot, pose, gravity_wrench(robot, pose))
    assert res.forces.shape == (8,) and res.status == "feasible" and res.method == "cf"
    res = closed_form_forces(robot, [0, 0, 2.99, 0, 0, 0], gravity_wrench(robot, pose), improved=True)
    assert res.status == "violated" and res.method == "icf" and "violation" in res.message
    with pytest.raises(ValueError, match="f_min"):
        closed_form_forces(robot, pose, gravity_wrench(robot, pose), f_min=800.0)
    with pytest.raises(ValueError, match="w_c"):
        closed_form_forces(robot, pose, [0.0, 0.0, 1.0])


def _icf_reference(AT, w, lo, hi, atol):
    """Pott's improved closed form written out per pose with plain pinv (independent of the batch code):
    fix while more than n columns remain, then test the square system (DESIGN.md 3.4, WireX, CASPR)."""
    n, m = AT.shape
    active, fixed, fm = np.ones(m, dtype=bool), np.zeros(m), 0.5 * (lo + hi)

    def cf():
        A, wr = AT[:, active], w - AT[:, ~active] @ fixed[~active]
        f = fixed.copy()
        f[active] = fm[active] - np.linalg.pinv(A) @ (A @ fm[active] - wr)
        return f

    f, fixes = cf(), 0
    while True:
        v = np.where(active, np.maximum(f - hi, lo - f), -np.inf)
        if v.max() <= atol:
            return f, fixes, True
        if active.sum() <= n:  # the square system is violated: nothing left to fix
            return f, fixes, False
        j = int(np.argmax(v))
        fixed[j] = hi[j] if f[j] > hi[j] else lo[j]
        active[j] = False
        fixes += 1
        f = cf()


@pytest.mark.parametrize(
    "name", ["copacabana", "spatial9", "planar10", "pointmass8", "copacabana7", "planar4", "pointmass4"]
)
def test_improved_closed_form_equals_a_per_pose_reference(name):
    """Verdict, forces and number of fixed cables against the loop above, with several fixes (rho >= 3)
    and with the single fix that leaves the square system (rho = 1)."""
    path = Path(__file__).with_name("test_preload.py")
    spec = importlib.util.spec_from_file_location("_preload_cases", path)
    cases = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cases)  # the robot zoo with rho up to 7 and its random cases
    random_case = cases.random_case
    robot, poses, w, _ = random_case(name, np.random.default_rng(2), 150, 0.6)
    res = closed_form_forces(robot, poses, w, improved=True)
    AT = structure_matrix(robot, poses)
    ref_ok = np.zeros(len(poses), dtype=bool)
    for i in range(len(poses)):
        f, fixes, ok = _icf_reference(AT[i], w[i], robot.f_min, robot.f_max, float(res.tol))
        ref_ok[i] = ok
        assert bool(res.feasible[i]) == ok, i
        if ok:
            np.testing.assert_allclose(res.forces[i], f, atol=1e-7)
            assert res.iterations[i] == fixes
    assert 10 <= ref_ok.sum() < len(poses)
    if robot.redundancy >= 3:
        assert np.any(res.iterations[np.asarray(res.feasible)] >= 2)  # the multi-fix path is exercised
    if robot.redundancy == 1:
        assert np.any(res.iterations[np.asarray(res.feasible)] == 1)  # the square-system path is exercised


# ---------------------------------------------------------------------------------------------
# ICF down to the square system (DESIGN.md 3.4): redundancy 1 and an independent WireX port
# ---------------------------------------------------------------------------------------------


def _wirex_icf(AT, w_c, lo, hi):
    """A literal port of WireX's recursive ``getDistributionAdvancedClosedForm`` (StructureMatrix.cpp):
    WireX's sign ``A^T f = -w``, explicit pseudo-inverse ``A (A^T A)^-1``, LU solve when square, column
    deletion and recursion. Returns ``(f, success, fixes)``."""
    w = -np.asarray(w_c, float)
    n, m = AT.shape
    fref = 0.5 * (lo + hi)
    if m == n:
        f = np.linalg.solve(AT, -w)
    else:
        A = AT.T
        f = fref - A @ np.linalg.inv(AT @ A) @ (w + AT @ fref)
    index, violation = -1, 0.0
    for i in range(m):
        if f[i] < lo[i]:
            if violation < lo[i] - f[i]:
                violation, index = lo[i] - f[i], i
        elif f[i] > hi[i]:
            if violation < f[i] - hi[i]:
                violation, index = f[i] - hi[i], i + m
    if index == -1:
        return f, True, 0
    if m == n:
        return f, False, 0
    j, at_max = (index, False) if index < m else (index - m, True)
    keep = [i for i in range(m) if i != j]
    bound = hi[j] if at_max else lo[j]
    wred = w + AT[:, j] * bound
    fred, ok, fixes = _wirex_icf(AT[:, keep], -wred, lo[keep], hi[keep])
    out = np.empty(m)
    out[keep] = fred
    out[j] = bound
    return out, ok, fixes + 1


def _random_problems(rng, k, n, m):
    """Random full-rank A^T, limits and wrenches of forces drawn a little beyond the limits."""
    AT = rng.normal(size=(k, n, m))
    lo = rng.uniform(0.0, 50.0, (k, m))
    hi = lo + rng.uniform(100.0, 700.0, (k, m))
    f = rng.uniform(lo - 0.3 * (hi - lo), hi + 0.3 * (hi - lo))
    return AT, np.einsum("knm,km->kn", AT, f), lo, hi


@pytest.mark.parametrize(("base", "m"), [("planar4", 4), ("planar4", 5), ("pointmass4", 6), ("copacabana", 7),
                                         ("copacabana", 8)])  # fmt: skip
def test_icf_equals_a_wirex_port_and_never_beats_the_lp(base, m):
    """Random small problems (rho = 1..3): verdict, forces and fixes equal the recursive WireX port;
    ICF success implies the LP finds a distribution; CF success implies ICF success with the same forces."""
    robot = load_robot(base)
    robot = robot.select_cables([i % robot.m for i in range(m)])
    n = robot.n
    rng = np.random.default_rng(100 + m)
    AT, w, lo, hi = _random_problems(rng, 200, n, m)
    res = closed_form_forces(robot, None, w, lo, hi, improved=True, AT=AT)
    cf = closed_form_forces(robot, None, w, lo, hi, AT=AT)
    exists, _ = force_distribution_exists(AT, w, lo, hi)
    ref_ok = np.zeros(200, dtype=bool)
    for i in range(200):
        f, ok, fixes = _wirex_icf(AT[i], w[i], lo[i], hi[i])
        ref_ok[i] = ok
        margin = np.minimum(f - lo[i], hi[i] - f).min()
        if abs(margin) < 1e-6:  # on a limit the exact comparison of WireX and the tolerance may differ
            continue
        assert bool(res.feasible[i]) == ok, i
        np.testing.assert_allclose(res.forces[i], f, atol=1e-7, err_msg=str(i))
        assert res.iterations[i] == fixes, i
    feas = np.asarray(res.feasible)
    np.testing.assert_allclose(np.einsum("knm,km->kn", AT, res.forces), w, atol=1e-8)
    assert np.all(res.forces[feas] >= lo[feas] - res.tol) and np.all(res.forces[feas] <= hi[feas] + res.tol)
    assert not np.any(feas & ~exists)
    assert np.all(feas[np.asarray(cf.feasible)])
    assert np.any(feas & ~np.asarray(cf.feasible))  # ICF rescues some problems, also with rho = 1
    assert np.any(res.iterations[feas] == m - n)  # some succeed only on the square system
    assert 20 <= ref_ok.sum() < 200


def test_icf_succeeds_where_cf_fails_with_redundancy_one():
    """copacabana without cable 8 (rho = 1): search a pose and wrench (seeded) where CF violates a limit
    and ICF, after its single fix, finds a distribution within the limits."""
    robot = load_robot("copacabana").select_cables(range(7))
    assert robot.redundancy == 1
    rng = np.random.default_rng(7)
    lo, hi = np.array([-0.2, -0.2, 0.8, -0.05, -0.05, -0.05]), np.array([0.2, 0.2, 1.5, 0.05, 0.05, 0.05])
    for _ in range(50):
        pose = lo + (hi - lo) * rng.random(6)
        ext = rng.normal(0.0, 0.2 * robot.f_max.mean(), 6) * np.array([1, 1, 1, 0.05, 0.05, 0.05])
        w = gravity_wrench(robot, pose, external_wrench=ext)
        cf = closed_form_forces(robot, pose, w)
        icf = closed_form_forces(robot, pose, w, improved=True)
        if icf.feasible and not cf.feasible:
            break
    else:  # pragma: no cover - the seeded search finds one in the first few draws
        pytest.fail("no pose where ICF succeeds and CF fails")
    AT = structure_matrix(robot, pose)
    f = icf.forces
    np.testing.assert_allclose(AT @ f, w, atol=1e-8)
    assert np.all(f >= robot.f_min - icf.tol) and np.all(f <= robot.f_max + icf.tol)
    assert cf.status == "violated" and icf.status == "feasible" and icf.iterations == 1
    # the fixed cable is the one CF violated most, at the bound it violated
    v = np.maximum(cf.forces - robot.f_max, robot.f_min - cf.forces)
    j = int(np.argmax(v))
    bound = robot.f_max[j] if cf.forces[j] > robot.f_max[j] else robot.f_min[j]
    assert f[j] == bound
    # the other six are the unique solution of the square system
    keep = [i for i in range(7) if i != j]
    np.testing.assert_allclose(f[keep], np.linalg.solve(AT[:, keep], w - AT[:, j] * bound), atol=1e-8)
    assert force_distribution_exists(AT, w, robot.f_min, robot.f_max)[0]


def test_icf_fails_honestly_when_the_square_system_violates():
    """rho = 1, a problem whose square system after the fix still violates: status "violated", the
    returned forces balance w_c, one fix, and the LP decides the truth independently."""
    robot = load_robot("planar4")
    rng = np.random.default_rng(11)
    AT, w, lo, hi = _random_problems(rng, 300, 3, 4)
    res = closed_form_forces(robot, None, w, lo, hi, improved=True, AT=AT)
    bad = np.flatnonzero(~np.asarray(res.feasible))
    assert bad.size
    assert set(np.unique(res.status[bad])) == {"violated"}
    assert np.all(res.iterations[bad] == 1)
    np.testing.assert_allclose(np.einsum("knm,km->kn", AT[bad], res.forces[bad]), w[bad], atol=1e-8)
    exists, _ = force_distribution_exists(AT, w, lo, hi)
    assert np.any(~exists[bad])  # some are truly infeasible


def test_icf_square_step_on_a_nearly_singular_subset_keeps_the_balance():
    """Fuzzing found it: a pose 1e9 m away, rho = 1. The square system left after the fix is nearly
    singular and its solution (1e10 N) did not balance w_c; ICF must keep the last balanced forces."""
    robot = load_robot("pointmass4")
    pose, w = np.array([0.0, 1e9, 0.0]), np.array([30.0, 0.0, 49.62])
    res = closed_form_forces(robot, pose, w, f_min=5.0, f_max=200.0, improved=True)
    AT = structure_matrix(robot, pose)
    scale = max(1.0, float(np.abs(res.forces).max()))
    np.testing.assert_allclose(AT @ res.forces, w, rtol=0, atol=1e-9 * scale * robot.m)
    assert not res.feasible and res.status == "violated" and np.all(np.isfinite(res.forces))
