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
    if robot.redundancy == 1:
        np.testing.assert_array_equal(icf_ok, cf_ok)  # no cable can be fixed with rho = 1
    else:
        assert icf_ok.sum() > cf_ok.sum()  # ICF rescues some poses
        fixed = icf.iterations > 0
        assert np.any(fixed & icf_ok)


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
    """Pott's improved closed form written out per pose with plain pinv (independent of the batch code)."""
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
        if active.sum() - 1 <= n:  # fixing one more would leave only n columns
            return f, fixes, False
        j = int(np.argmax(v))
        fixed[j] = hi[j] if f[j] > hi[j] else lo[j]
        active[j] = False
        fixes += 1
        f = cf()


@pytest.mark.parametrize("name", ["copacabana", "spatial9", "planar10", "pointmass8"])
def test_improved_closed_form_equals_a_per_pose_reference(name):
    """Verdict, forces and number of fixed cables against the loop above, with several fixes (rho >= 3)."""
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
