"""Fuzzing the statics: random poses (inside, at the border of and beyond the workspace, near
singular), payloads, disturbance wrenches, eta and limits.

Property: ``preload_forces`` and ``closed_form_forces`` either raise
:class:`PoseError` (singular or invalid pose) / ``ValueError`` (bad input), or
return finite forces with ``A^T f = w_c``; a feasible result respects the limits
and an independent LP (HiGHS) confirms that a distribution exists; an
infeasible exact result is confirmed by the LP and its stated violation equals
the LP's smallest largest violation (up to the solver tolerance).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import cablerobot as cr
from cablerobot.errors import PoseError

from . import strategies as fz

if not hasattr(cr, "preload_forces"):  # pragma: no cover - while the statics layer is being built
    pytest.skip("cablerobot.preload_forces not available yet", allow_module_level=True)


@pytest.fixture(autouse=True, scope="module")
def _compiled():
    """Run each solver once before the properties: a first JIT compile must not count against the
    per-example hang deadline."""
    r = fz.robot("copacabana")
    pose = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    w = cr.gravity_wrench(r, pose)
    for method in ("exact", "slsqp"):
        cr.preload_forces(r, pose, w, 0.5, method=method)
        cr.preload_forces(r, np.stack([pose, pose]), np.stack([w, w]), 0.5, method=method)
    cr.closed_form_forces(r, pose, w, improved=True)


def _limits(r: cr.Robot, lo, hi) -> tuple[np.ndarray, np.ndarray]:
    lo = np.broadcast_to(np.asarray(r.f_min if lo is None else lo, dtype=float), (r.m,))
    hi = np.broadcast_to(np.asarray(r.f_max if hi is None else hi, dtype=float), (r.m,))
    return lo, hi


def _solve(fn, *args, **kw):
    try:
        return fn(*args, **kw)
    except PoseError as exc:  # singular pose or pulley model undefined
        fz.assert_typed_error(exc)
        return None
    except Exception as exc:  # the property: nothing else escapes
        pytest.fail(f"{fn.__name__} raised {type(exc).__name__}: {exc}")


def _check_common(r, pose, w, lo, hi, res) -> tuple[np.ndarray, float]:
    assert np.all(np.isfinite(res.forces)) and np.all(np.isfinite(res.lam)), res.message
    assert res.forces.shape == (r.m,) and res.lam.shape == (r.redundancy,)
    assert np.isfinite(res.margin) and np.isfinite(res.violation)
    assert res.status in cr.STATUS_CODES and isinstance(res.message, str) and res.message
    AT = cr.structure_matrix(r, pose)
    scale = max(1.0, float(np.max(np.abs(res.forces))), float(np.max(np.abs(w))), float(np.max(hi)))
    np.testing.assert_allclose(AT @ res.forces, w, rtol=0, atol=1e-9 * scale * r.m)
    margin = float(np.min(np.minimum(res.forces - lo, hi - res.forces)))
    np.testing.assert_allclose(res.margin, margin, rtol=1e-12, atol=1e-12 * scale)
    if res.feasible:
        assert res.violation == 0.0
        assert np.all(res.forces >= lo - res.tol) and np.all(res.forces <= hi + res.tol), res.message
    else:
        assert res.violation > 0.0 and "violation" in res.message
    return AT, scale


@fz.examples(150)
@given(name=st.sampled_from(fz.BUNDLED), data=st.data())
def test_exact_preload_agrees_with_lp(name, data):
    r = fz.robot(name)
    pose, w, eta, f_min, f_max = data.draw(fz.statics_cases(name))
    res = _solve(cr.preload_forces, r, pose, w, eta, f_min=f_min, f_max=f_max)
    if res is None:
        return
    lo, hi = _limits(r, f_min, f_max)
    AT, scale = _check_common(r, pose, w, lo, hi, res)
    t_star = fz.minimax_violation(AT, w, lo, hi)
    if t_star is None:
        return
    band = 1e-6 * scale  # HiGHS accuracy
    if res.feasible:
        assert t_star <= res.tol + band, (t_star, res.message)
    else:
        assert res.status == "infeasible"
        assert t_star >= res.tol - band, (t_star, res.message)
        assert t_star - band <= res.violation <= t_star + 2 * res.tol + band, (t_star, res.violation)


@fz.examples(60)
@given(name=st.sampled_from(fz.BUNDLED), improved=st.booleans(), data=st.data())
def test_closed_form_invariants(name, improved, data):
    r = fz.robot(name)
    pose, w, _, f_min, f_max = data.draw(fz.statics_cases(name))
    res = _solve(cr.closed_form_forces, r, pose, w, f_min=f_min, f_max=f_max, improved=improved)
    if res is None:
        return
    lo, hi = _limits(r, f_min, f_max)
    AT, scale = _check_common(r, pose, w, lo, hi, res)
    if res.feasible:  # a feasible closed form proves existence
        t_star = fz.minimax_violation(AT, w, lo, hi)
        assert t_star is None or t_star <= res.tol + 1e-6 * scale


@fz.examples(15)
@given(name=st.sampled_from(["copacabana", "planar4"]), data=st.data())
def test_slsqp_never_nan_and_honest(name, data):
    r = fz.robot(name)
    pose, w, eta, f_min, f_max = data.draw(fz.statics_cases(name))
    res = _solve(cr.preload_forces, r, pose, w, eta, f_min=f_min, f_max=f_max, method="slsqp")
    if res is None:
        return
    lo, hi = _limits(r, f_min, f_max)
    assert np.all(np.isfinite(res.forces)) and res.status in cr.STATUS_CODES
    if res.feasible:
        assert np.all(res.forces >= lo - res.tol) and np.all(res.forces <= hi + res.tol), res.message
        AT = cr.structure_matrix(r, pose)
        scale = max(1.0, float(np.max(np.abs(res.forces))), float(np.max(np.abs(w))))
        np.testing.assert_allclose(AT @ res.forces, w, rtol=0, atol=1e-6 * scale)


@fz.examples(40)
@given(name=st.sampled_from(fz.BUNDLED), k=st.integers(1, 5), data=st.data())
def test_batch_equals_loop_or_names_batch_index(name, k, data):
    r = fz.robot(name)
    cases = [data.draw(fz.statics_cases(name)) for _ in range(k)]
    poses = np.array([c[0] for c in cases])
    w = np.array([c[1] for c in cases])
    eta = np.array([c[2] for c in cases])
    try:
        res = cr.preload_forces(r, poses, w, eta)
    except PoseError as exc:
        assert "batch index" in str(exc), str(exc)
        return
    for i in range(k):
        one = cr.preload_forces(r, poses[i], w[i], eta[i])
        assert one.feasible == res.feasible[i]
        np.testing.assert_allclose(res.forces[i], one.forces, rtol=1e-7, atol=1e-7 * float(np.max(r.f_max)))


@fz.examples(60)
@given(name=st.sampled_from(["copacabana", "pointmass4"]),
       method=st.sampled_from(["exact", "slsqp", "cf", "icf"]), data=st.data())
def test_square_robot_gives_the_unique_distribution(name, method, data):
    """m = n (the first n cables): every method returns ``A^-T w_c``, feasible iff the LP finds a distribution
    (the only one), or a typed error; never NaN."""
    full = fz.robot(name)
    r = full.select_cables(range(full.n))
    pose, w, eta, f_min, f_max = data.draw(fz.statics_cases(name))
    f_min, f_max = (x[: r.m] if np.ndim(x) else x for x in (f_min, f_max))
    if method in ("cf", "icf"):
        res = _solve(cr.closed_form_forces, r, pose, w, f_min=f_min, f_max=f_max, improved=method == "icf")
    else:
        res = _solve(cr.preload_forces, r, pose, w, eta, f_min=f_min, f_max=f_max, method=method)
    if res is None:
        return
    lo, hi = _limits(r, f_min, f_max)
    AT, scale = _check_common(r, pose, w, lo, hi, res)
    assert res.status in ("optimal", "feasible", "infeasible") and "m = n" in res.message
    t_star = fz.minimax_violation(AT, w, lo, hi)
    if t_star is None:
        return
    band = 1e-6 * scale
    if res.feasible:
        assert t_star <= res.tol + band, (t_star, res.message)
    else:
        assert t_star >= res.tol - band, (t_star, res.message)
        assert abs(res.violation - t_star) <= 2 * res.tol + band, (t_star, res.violation)


_BAD = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([-1e-300, 1 + 1e-15, 1e308]),
                 st.lists(st.floats(-10, 10), min_size=0, max_size=9))


@fz.examples(80)
@given(which=st.sampled_from(["eta", "f_min", "f_max", "w_c", "method"]), bad=_BAD,
       method=st.sampled_from(["exact", "EXACT", "slsqp ", "lp", "cf"]))
def test_bad_arguments_raise_value_error_naming_them(which, bad, method):
    r = fz.robot("copacabana")
    pose = np.array([0.0, 0.1, 1.0, 0.0, 0.0, 0.0])
    args = {"w_c": cr.gravity_wrench(r, pose), "eta": 0.5, "f_min": None, "f_max": None, "method": "exact"}
    if which == "method":
        args["method"] = method
    else:
        args[which] = bad
    try:
        res = cr.preload_forces(r, pose, args.pop("w_c"), args.pop("eta"), **args)
    except ValueError as exc:
        fz.assert_typed_error(exc)
        name = {"w_c": "w_c", "eta": "eta", "f_min": "f_m", "f_max": "f_m", "method": "method"}[which]
        assert name in str(exc), str(exc)
        return
    except Exception as exc:
        pytest.fail(f"preload_forces raised {type(exc).__name__}: {exc}")
    assert np.all(np.isfinite(res.forces)), res.message
