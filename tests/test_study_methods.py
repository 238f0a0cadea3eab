"""Energy-efficient closed forms (cfee, acfee) and the path study over every force-distribution method."""

from __future__ import annotations

import csv
import json
from functools import cache

import numpy as np
import pytest
from scipy.linalg import null_space
from scipy.optimize import linprog
from tests.fuzz.strategies import inner_poses, named_robot

import cablerobot as cr
from cablerobot.cli.main import main
from cablerobot.statics.closed_form import closed_form_forces
from cablerobot.statics.distributions import METHODS, force_distribution
from cablerobot.statics.feasibility import force_distribution_exists
from cablerobot.studies.path_study import ETA_METHODS, PATH_METHODS, STUDY_METHODS, run_path_study
from cablerobot.studies.path_summary import format_path_summary, summarize_path_study
from cablerobot.studies.report_utils import write_json

ROBOTS = ("copacabana", "planar4", "pointmass4", "wirex:CoGiRo.wcrfx", "caspr:CAROCA")
#: robots whose frame is not suspended: the uniform preload direction d is far from zero
UNSUSPENDED = ("copacabana", "planar4", "pointmass4")


_robot = named_robot


@cache
def _case(name: str, k: int = 60, seed: int = 3):
    """``k`` random poses in the inner frame box (suspended: 1-2 m below the anchors), 0-150 kg payload."""
    robot = _robot(name)
    rng = np.random.default_rng(seed)
    poses = inner_poses(robot, k, rng)
    payload = rng.uniform(0.0, 150.0, k)
    w = np.stack([cr.gravity_wrench(robot, p, payload_mass=float(q)) for p, q in zip(poses, payload,
                                                                                      strict=True)])
    return robot, poses, w, cr.structure_matrix(robot, poses)


def _reference_family(AT, w, lo, hi):
    """Independent of the package: CF (lstsq) and d = N N^T 1 from scipy's SVD nullspace."""
    fm = 0.5 * (lo + hi)
    f_cf = fm - np.linalg.lstsq(AT, AT @ fm - w, rcond=None)[0]
    N = null_space(AT)
    d = N @ (N.T @ np.ones(AT.shape[1]))
    return f_cf, d


# --------------------------------------------------------------------------- cfee / acfee


def test_energy_efficient_methods_are_registered():
    assert {"cfee", "acfee"} <= set(METHODS)
    assert STUDY_METHODS[: len(PATH_METHODS)] == PATH_METHODS
    assert set(STUDY_METHODS) == set(METHODS) and len(STUDY_METHODS) == len(METHODS)


@pytest.mark.parametrize("name", ROBOTS)
def test_cfee_balances_is_honest_and_lowers_the_one_norm(name):
    robot, poses, w, AT = _case(name)
    cf = force_distribution(robot, poses, w, "cf")
    exists, _ = force_distribution_exists(AT, w, robot.f_min, robot.f_max)
    for method in ("cfee", "acfee"):
        res = force_distribution(robot, poses, w, method)
        f = res.forces
        resid = np.abs(np.einsum("bnm,bm->bn", AT, f) - w).max(-1)
        assert np.all(resid <= 1e-9 * np.maximum(1.0, np.abs(AT).max((-1, -2)) * np.abs(f).max(-1))), method
        viol = np.maximum(f - robot.f_max, robot.f_min - f).max(-1)
        feas = np.asarray(res.feasible)
        assert np.all(viol[feas] <= res.tol) and np.all(viol[~feas] > res.tol), method
        assert not np.any(feas & ~np.asarray(exists, dtype=bool)), method  # never where the LP says no
        # CF feasible -> s = 0 is in the interval: cfee is feasible too, with a 1-norm at most CF's
        cff = np.asarray(cf.feasible)
        assert np.all(feas[cff]), method
        tol1 = 1e-9 * robot.m * float(np.max(robot.f_max))
        assert np.all(np.abs(f[cff]).sum(-1) <= np.abs(cf.forces[cff]).sum(-1) + tol1), method


@pytest.mark.parametrize("name", ROBOTS)
def test_cfee_stops_where_a_cable_blocks(name):
    """Where cfee is feasible, lowering the reference further would break a limit: a cable whose force
    falls with the reference (d_i > 0) is at f_min, or one whose force rises (d_i < 0) is at f_max."""
    robot, poses, w, AT = _case(name)
    res = force_distribution(robot, poses, w, "cfee")
    f, feas = res.forces, np.asarray(res.feasible)
    lo, hi = np.broadcast_to(robot.f_min, f.shape), np.broadcast_to(robot.f_max, f.shape)
    tol = 1e-6 * float(np.max(robot.f_max))
    at_min = np.zeros(len(f), dtype=bool)
    for b in np.flatnonzero(feas):
        _, d = _reference_family(AT[b], w[b], lo[b], hi[b])
        if np.abs(d).max() <= 1e-12:
            continue  # 1 orthogonal to the nullspace: the family is CF alone
        blocks_lo = (d > 1e-12) & (np.abs(f[b] - lo[b]) <= tol)
        blocks_hi = (d < -1e-12) & (np.abs(f[b] - hi[b]) <= tol)
        assert blocks_lo.any() or blocks_hi.any(), (b, f[b], d)
        at_min[b] = blocks_lo.any()
    assert feas.any()
    if name in UNSUSPENDED:  # there 1 is far from A's row space: the lowest cable reaches f_min
        assert np.all(at_min[feas])


@pytest.mark.parametrize("name", ("copacabana", "planar4", "pointmass4"))
def test_cfee_brute_force_scan_on_random_small_cases(name):
    """Random A^T, wrenches and per-cable limits: scan the uniform shift s on a fine grid; cfee is the
    feasible point of the family with the smallest s (= smallest force sum), feasible iff a grid point is."""
    robot = _robot(name)
    n, m = robot.n, robot.m
    rng = np.random.default_rng(11)
    s_grid = np.linspace(-20000.0, 20000.0, 400001)  # 0.1 N steps
    checked = 0
    for _ in range(40):
        AT = rng.normal(size=(n, m))
        lo = rng.uniform(5.0, 40.0, m)
        hi = lo + rng.uniform(200.0, 500.0, m)
        w = AT @ rng.uniform(lo - 60.0, hi, m)  # sometimes infeasible
        res = closed_form_forces(robot, None, w, lo, hi, energy_efficient=True, AT=AT)
        assert res.method == "cfee"
        f_cf, d = _reference_family(AT, w, lo, hi)
        fam = f_cf[None, :] + s_grid[:, None] * d[None, :]
        ok = np.all((fam >= lo - 1e-9) & (fam <= hi + 1e-9), axis=1)
        if ok.any():
            checked += 1
            assert res.feasible
            s_star = float(d @ (res.forces - f_cf) / (d @ d))
            np.testing.assert_allclose(res.forces, f_cf + s_star * d, atol=1e-6)  # in the family
            assert s_grid[ok][0] - 0.1 <= s_star <= s_grid[ok][0] + 1e-9
            assert res.forces.sum() <= fam[ok].sum(axis=1).min() + 1e-6
        else:
            # an empty grid may still hide an interval thinner than the grid step; otherwise CF, violated
            if not res.feasible:
                np.testing.assert_allclose(res.forces, f_cf, atol=1e-6)
                assert res.status == "violated"
    assert checked >= 10


def _wirex_cfee(AT, w, f_min, f_max):
    """WireX's getDistributionClosedFormEnergyEfficient, transcribed (uniform limits; eps 1e-7)."""
    m = AT.shape[1]
    f_ref = np.full(m, 0.5 * (f_min + f_max))
    Ai = AT.T @ np.linalg.inv(AT @ AT.T)
    f = f_ref - Ai @ (AT @ f_ref - w)
    g = Ai @ AT @ np.ones(m)
    if f.min() > f_min:
        ratio = (f - f_min) / (1.0 - g)
        i = int(np.argmin(ratio))
        if ratio[i] > 0:
            f_ref = np.full(m, f_ref[0] - (f[i] - f_min) / (1.0 - g[i] + 1e-7))
    return f_ref - Ai @ (AT @ f_ref - w)


def test_cfee_agrees_with_wirex_where_wirex_lowers():
    robot, poses, w, AT = _case("copacabana")
    res = force_distribution(robot, poses, w, "cfee")
    cf = np.asarray(force_distribution(robot, poses, w, "cf").feasible)
    compared = 0
    for b in np.flatnonzero(cf):
        ref = _wirex_cfee(AT[b], w[b], float(robot.f_min[0]), float(robot.f_max[0]))
        if np.all((ref >= robot.f_min - 1e-6) & (ref <= robot.f_max + 1e-6)):
            compared += 1
            np.testing.assert_allclose(res.forces[b], ref, atol=1e-3)  # WireX's eps: ~1e-5 N apart
    assert compared >= 10


@pytest.mark.parametrize("name", ROBOTS)
def test_acfee_is_cfee_where_feasible_else_icf(name):
    robot, poses, w, _ = _case(name)
    ee, aee = force_distribution(robot, poses, w, "cfee"), force_distribution(robot, poses, w, "acfee")
    icf = force_distribution(robot, poses, w, "icf")
    fe = np.asarray(ee.feasible)
    np.testing.assert_allclose(aee.forces[fe], ee.forces[fe], atol=1e-9)
    np.testing.assert_allclose(aee.forces[~fe], icf.forces[~fe], atol=1e-9)
    np.testing.assert_array_equal(np.asarray(aee.feasible)[~fe], np.asarray(icf.feasible)[~fe])
    # the energy-efficient first step never loses a distribution ICF finds
    assert np.all(np.asarray(aee.feasible) >= np.asarray(icf.feasible))


# --------------------------------------------------------------------------- the study over every method

START, END = [0.0, 0.0, 0.2, 0.0, 0.0, 0.0], [0.0, 0.0, 2.98, 0.0, 0.0, 0.0]


@pytest.fixture(scope="module")
def study():
    robot = _robot("copacabana")
    meths = tuple(m for m in STUDY_METHODS if m != "cobyla")
    res = run_path_study(robot, START, END, step=0.1, etas=(0.3, 0.5), methods=meths, slsqp_every=3,
                         every={"dykstra": 4}, method_options={"p_norm": {"p": 1.0}})
    return robot, res


def test_study_runs_every_method_once_or_per_eta(study):
    _, res = study
    labels = [s.label for s in res.series]
    for m in STUDY_METHODS:
        if m == "cobyla":
            continue
        got = [s for s in res.series if s.method == m]
        assert len(got) == (2 if m in ETA_METHODS else 1), m
    assert len(labels) == len(set(labels))
    dy = res.get("dykstra")
    assert dy.every == 4 and np.all(dy.indices % 4 == 0)
    assert res.get("slsqp", 0.5).every == 3 and res.get("minimax").every == 1
    assert res.options["every"] == {"dykstra": 4} and res.options["method_options"] == {"p_norm": {"p": 1.0}}


def test_study_series_balance_and_are_honest(study):
    robot, res = study
    AT = cr.structure_matrix(robot, res.poses)
    w = cr.gravity_wrench(robot, res.poses)
    exists = np.asarray(force_distribution_exists(AT, w, res.f_min, res.f_max)[0], dtype=bool)
    for s in res.series:
        f = s.forces
        resid = np.abs(np.einsum("knm,km->kn", AT[s.indices], f) - w[s.indices]).max(-1)
        np.testing.assert_allclose(s.residual, resid, atol=1e-9)
        assert resid.max() <= 1e-8, s.label
        np.testing.assert_allclose(s.margin, np.minimum(f - res.f_min, res.f_max - f).min(-1))
        assert np.all(s.margin[s.feasible] >= -1e-6 * res.f_max), s.label
        assert not np.any(s.feasible & ~exists[s.indices]), s.label
        if s.method in ("exact", "minimax", "min_2norm", "puncture", "icf", "acfee", "weighted_sum",
                        "barycentre"):
            # these find a distribution whenever one exists (on this path; margins are not tiny here)
            np.testing.assert_array_equal(s.feasible, exists[s.indices], err_msg=s.label)


def test_study_p_norm_option_reaches_force_distribution(study):
    """p = 1: the minimum force sum, against an independent LP (HiGHS)."""
    robot, res = study
    s = res.get("p_norm")
    AT = cr.structure_matrix(robot, res.poses)
    w = cr.gravity_wrench(robot, res.poses)
    for k, i in enumerate(s.indices[s.feasible][::5]):
        lp = linprog(np.ones(robot.m), A_eq=AT[i], b_eq=w[i], bounds=[(res.f_min, res.f_max)] * robot.m,
                     method="highs")
        assert lp.status == 0
        j = int(np.flatnonzero(s.indices == i)[0])
        assert abs(s.forces[j].sum() - lp.fun) <= 1e-4 * lp.fun, (k, i)


def test_study_comparison_summary_and_figures(study, tmp_path):
    from cablerobot.studies.path_plots import plot_method_comparison, plot_path_study

    _, res = study
    plain = summarize_path_study(res)
    assert "methods" not in plain  # the default summary (and the reproduce report) keeps its keys
    summary = summarize_path_study(res, compare=True)
    rows = summary["methods"]
    assert [r["label"] for r in rows] == [s.label for s in res.series]
    for r, s in zip(rows, res.series, strict=True):
        assert r["feasible_poses"] == int(s.feasible.sum()) and r["poses_computed"] == len(s.indices)
        assert r["feasible_share"] == pytest.approx(s.feasible.mean())
        assert r["max_residual_N"] == pytest.approx(float(s.residual.max()))
        assert r["min_margin_N"] == pytest.approx(float(s.margin[s.feasible].min()))
        assert r["seconds_per_pose"] == pytest.approx(s.seconds / len(s.indices))
    by = {r["label"]: r for r in rows}
    assert by["cfee"]["mean_force_sum_N"] <= by["cf"]["mean_force_sum_N"]
    assert abs(by["cfee"]["min_margin_N"]) <= 1e-6  # a cable at f_min
    text = format_path_summary(summary)
    assert "### Methods side by side" in text and "| cfee |" in text and "| dykstra |" in text
    write_json(tmp_path / "s.json", summary)
    assert json.loads((tmp_path / "s.json").read_text())["methods"][0]["label"] == rows[0]["label"]
    import matplotlib.pyplot as plt

    fig = plot_path_study(res, tmp_path / "p.png")
    titles = [a.get_title() for a in fig.axes if a.get_title()]
    plt.close(fig)
    # 2 eta panels, CF, ICF, and one per other method
    assert len(titles) == 2 + 2 + len([m for m in STUDY_METHODS if m not in PATH_METHODS])
    assert any("every 4th pose" in t and "Dykstra" in t for t in titles) and any("p = 1" in t for t in titles)
    fig = plot_method_comparison(summary, tmp_path / "m.png")
    assert fig.axes[0].get_yticklabels()[0].get_text() == rows[0]["label"]
    plt.close(fig)
    assert (tmp_path / "m.png").stat().st_size > 10_000
    with pytest.raises(ValueError, match="compare=True"):
        plot_method_comparison(plain)


def test_study_rejects_bad_methods():
    robot = _robot("planar4")
    with pytest.raises(ValueError, match=r"barycentre.*redundancy 1"):
        run_path_study(robot, [-0.2, 0, 0], [0.2, 0, 0], step=0.1, methods=("cf", "barycentre"))
    with pytest.raises(ValueError, match=r"choose from.*cfee"):
        run_path_study(robot, [-0.2, 0, 0], [0.2, 0, 0], step=0.1, methods=("nope",))
    with pytest.raises(ValueError, match="every"):
        run_path_study(robot, [-0.2, 0, 0], [0.2, 0, 0], step=0.1, methods=("cf",), every={"dykstra": 0})
    with pytest.raises(ValueError, match="method_options"):
        run_path_study(robot, [-0.2, 0, 0], [0.2, 0, 0], step=0.1, methods=("cf",),
                       method_options={"exact": {"eta": 0.3}})


def test_cli_methods_csv_and_summary_agree(tmp_path, capsys):
    out = tmp_path / "cmp"
    code = main(["study", "--from", "0", "0", "0.5", "0", "0", "0", "--to", "0", "0", "2.95", "0", "0", "0",
                 "--step", "0.1", "--methods", "exact,cf,cfee,acfee,minimax,dykstra,p_norm", "--eta", "0.5",
                 "--every", "dykstra=2", "--p", "3", "--no-progress", "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "| acfee |" in printed and "methods.png" in printed
    summary = json.loads((out / "summary.json").read_text())
    with (out / "path_study.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["label"] for r in summary["methods"]] == ["exact eta=0.5", "cf", "cfee", "acfee", "minimax",
                                                        "dykstra", "p_norm"]
    for r in summary["methods"]:
        key = r["label"].replace(" eta=", "_eta")
        flags = [row[f"{key}_feasible"] for row in rows if row[f"{key}_feasible"] != ""]
        assert len(flags) == r["poses_computed"] and flags.count("1") == r["feasible_poses"]
    assert summary["options"]["every"] == {"dykstra": 2}
    assert summary["options"]["method_options"] == {"p_norm": {"p": 3.0}}
