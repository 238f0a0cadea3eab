"""The path study (paper Fig. 3) on coarse paths: identities, feasibility, continuity, tables."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from scipy.optimize import linprog

from cablerobot import load_robot, structure_matrix
from cablerobot.studies.path_study import PATH_METHODS, path_poses, run_path_study
from cablerobot.studies.path_summary import format_path_summary, path_study_table, summarize_path_study
from cablerobot.studies.report_utils import write_csv, write_json

START = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
END = [0.0, 0.0, 3.0, 0.0, 0.0, 0.0]


@pytest.fixture(scope="module")
def robot():
    return load_robot("copacabana")


@pytest.fixture(scope="module")
def coarse(robot):
    """The paper's path at 5 cm, exact/CF/ICF everywhere, SLSQP on every 4th pose."""
    return run_path_study(robot, START, END, step=0.05, methods=("exact", "slsqp", "cf", "icf"),
                          slsqp_every=4)


def _lp_margin(AT: np.ndarray, w: np.ndarray, lo: float, hi: float) -> float:
    """Independent oracle: the largest t with lo + t <= f <= hi - t and A^T f = w (HiGHS)."""
    n, m = AT.shape
    c = np.zeros(m + 1)
    c[-1] = -1.0
    A_ub = np.block([[-np.eye(m), np.ones((m, 1))], [np.eye(m), np.ones((m, 1))]])
    b_ub = np.concatenate([-np.full(m, lo), np.full(m, hi)])
    A_eq = np.hstack([AT, np.zeros((n, 1))])
    r = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=w, bounds=[(None, None)] * m + [(None, hi - lo)],
                method="highs")
    assert r.status == 0, r.message
    return float(r.x[-1])


def test_path_poses_paper_grid(robot):
    P = path_poses(robot, START, END, 0.001)
    assert P.shape == (3001, 6)
    np.testing.assert_allclose(P[:, 2], np.arange(3001) * 0.001, atol=1e-12)
    assert np.all(P[:, [0, 1, 3, 4, 5]] == 0.0)
    # a step that does not divide the span: never larger than asked, ends included
    Q = path_poses(robot, START, [0, 0, 1.0, 0, 0, 0.5], 0.3)
    assert Q.shape == (5, 6)
    assert np.max(np.abs(np.diff(Q, axis=0))) <= 0.3
    np.testing.assert_array_equal(Q[-1], [0, 0, 1.0, 0, 0, 0.5])


def test_series_layout(coarse, robot):
    assert coarse.n_poses == 61
    assert coarse.axis_name == "z"
    assert [s.label for s in coarse.series] == [
        "exact eta=0.2", "exact eta=0.5", "exact eta=0.8",
        "slsqp eta=0.2", "slsqp eta=0.5", "slsqp eta=0.8", "cf", "icf"]
    assert coarse.kinematics_ok.all()
    for s in coarse.series:
        expected = np.arange(0, 61, s.every)
        np.testing.assert_array_equal(s.indices, expected)
        assert s.forces.shape == (len(expected), robot.m)
        assert np.all(np.isfinite(s.forces))
        assert s.seconds_per_pose is not None and s.seconds_per_pose > 0.0


def test_feasible_results_balance_gravity_and_respect_limits(coarse, robot):
    from cablerobot.statics import gravity_wrench

    for s in coarse.series:
        P = coarse.poses[s.indices][s.feasible]
        f = s.forces[s.feasible]
        AT = structure_matrix(robot, P)
        w = gravity_wrench(robot, P)
        np.testing.assert_allclose(np.einsum("kij,kj->ki", AT, f), w, atol=1e-9 * np.abs(w).max(),
                                   err_msg=s.label)
        assert np.all(f >= coarse.f_min - 1e-9) and np.all(f <= coarse.f_max + 1e-9), s.label


def test_eta_half_equals_closed_form(coarse):
    ex, cf = coarse.get("exact", 0.5), coarse.get("cf")
    m = cf.feasible
    assert m.sum() >= 30  # CF is feasible on most of the path
    assert np.all(ex.feasible[m])
    np.testing.assert_allclose(ex.forces[m], cf.forces[m], rtol=0, atol=1e-9)
    summary = summarize_path_study(coarse)
    assert summary["apc_vs_cf"]["max_abs_diff_N"] <= 1e-9
    assert summary["apc_vs_cf"]["cf_feasible_poses"] == int(m.sum())
    # the improved closed form is feasible at least wherever the plain one is
    assert np.all(coarse.get("icf").feasible[m])


def test_feasibility_limit_exists_and_matches_lp_oracle(coarse, robot):
    from cablerobot.statics import gravity_wrench

    ex = [coarse.get("exact", e) for e in coarse.etas]
    # existence of a distribution does not depend on eta
    for s in ex[1:]:
        np.testing.assert_array_equal(s.feasible, ex[0].feasible)
    feas = ex[0].feasible
    assert feas.any() and not feas.all()
    AT = structure_matrix(robot, coarse.poses)
    w = gravity_wrench(robot, coarse.poses)
    margins = np.array([_lp_margin(AT[k], w[k], coarse.f_min, coarse.f_max) for k in range(coarse.n_poses)])
    band = np.abs(margins) < 1e-6  # tolerance band: decided either way within 1e-6 N
    np.testing.assert_array_equal(feas[~band], margins[~band] >= 0.0)
    # the reported limit is where the feasible range ends inside the path
    summary = summarize_path_study(coarse)
    last = int(np.flatnonzero(feas)[-1])
    assert last < coarse.n_poses - 1
    assert math.isclose(summary["feasibility_limits"][-1], coarse.axis_values[last])
    assert summary["series"][0]["first_infeasible"]["pose"] == int(np.flatnonzero(~feas)[0])


def test_exact_agrees_with_slsqp(coarse):
    summary = summarize_path_study(coarse)
    rows = {(a["method"], a["eta"]): a for a in summary["solver_agreement"]}
    assert set(rows) == {("slsqp", e) for e in coarse.etas}
    for e in coarse.etas:
        ex, sl = coarse.get("exact", e), coarse.get("slsqp", e)
        both = ex.feasible[sl.indices] & sl.feasible
        assert both.sum() >= 8
        diff = np.abs(ex.forces[sl.indices][both] - sl.forces[both]).max()
        assert diff <= 1e-5
        assert math.isclose(rows[("slsqp", e)]["max_abs_diff_N"], diff, rel_tol=0, abs_tol=1e-12)


def test_continuity_jumps_shrink_with_the_step(robot):
    """Forces are Lipschitz along the path: halving the step about halves the largest jump."""
    end = [0, 0, 2.0, 0, 0, 0]  # inside the feasible range of copacabana
    jumps = {}
    for h in (0.04, 0.02, 0.01):
        res = run_path_study(robot, START, end, step=h, methods=("exact", "cf"))
        summary = summarize_path_study(res)
        for row in summary["series"]:
            assert row["feasible_poses"] == row["poses_computed"], row["label"]
            jumps[h, row["label"]] = row["max_jump_N"]
    for label in ("exact eta=0.2", "exact eta=0.5", "exact eta=0.8", "cf"):
        assert jumps[0.02, label] <= 0.75 * jumps[0.04, label] + 1e-6, label
        assert jumps[0.01, label] <= 0.75 * jumps[0.02, label] + 1e-6, label
        assert jumps[0.01, label] < 20.0  # N per 1 cm step


def test_summary_counts_consistent(coarse):
    summary = summarize_path_study(coarse)
    assert summary["n_poses"] == 61
    assert summary["limits_N"] == [50.0, 700.0]
    for row, s in zip(summary["series"], coarse.series, strict=True):
        assert row["label"] == s.label
        assert row["poses_computed"] == len(s.indices)
        assert row["feasible_poses"] == int(s.feasible.sum())
        d = np.abs(np.diff(s.forces, axis=0)).max(axis=1)
        ok = s.feasible[1:] & s.feasible[:-1]
        assert math.isclose(row["max_jump_N"], d[ok].max())
        ranges = row["feasible_ranges"]
        covered = sum(round((b - a) / (coarse.step * s.every)) + 1 for a, b in ranges)
        assert covered == row["feasible_poses"]
    text = format_path_summary(summary)
    assert "| exact eta=0.5 |" in text and "max |APC(eta=0.5) - CF|" in text


def test_table_and_csv_round_trip(coarse, robot, tmp_path):
    header, rows = path_study_table(coarse)
    assert header[:8] == ["pose (from 0)", "x", "y", "z", "alpha", "beta", "gamma", "status"]
    assert header[-1] == "message"
    # cables are numbered from 1 in the column names: f1 .. f8, no f0
    assert "exact_eta0.5_f1" in header and "exact_eta0.5_f8" in header and "exact_eta0.5_f0" not in header
    assert len(rows) == coarse.n_poses
    path = write_csv(tmp_path / "p.csv", header, rows)
    with path.open() as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 61
    ex = coarse.get("exact", 0.5)
    sl = coarse.get("slsqp", 0.8)
    for k in (0, 13, 40, 60):
        assert float(table[k]["z"]) == pytest.approx(coarse.poses[k, 2], abs=1e-12)
        assert int(table[k]["pose (from 0)"]) == k and table[k]["status"] == "ok"
        for i in range(robot.m):
            assert float(table[k][f"exact_eta0.5_f{i + 1}"]) == pytest.approx(ex.forces[k, i], rel=1e-11)
        assert table[k]["exact_eta0.5_feasible"] == ("1" if ex.feasible[k] else "0")
        # SLSQP ran on every 4th pose only: the other cells are empty
        if k % 4:
            assert table[k]["slsqp_eta0.8_f1"] == "" and table[k]["slsqp_eta0.8_feasible"] == ""
        else:
            assert float(table[k]["slsqp_eta0.8_f4"]) == pytest.approx(sl.forces[k // 4, 3], rel=1e-11)
    write_json(tmp_path / "s.json", summarize_path_study(coarse))


@pytest.mark.filterwarnings("ignore:path of robot 'copacabana' leaves its frame box")
def test_pulley_undefined_poses_get_a_status(robot):
    # a path through the centre of cable 0's pulley: the platform anchor is inside the pulley there
    a0, b0 = robot.frame_anchors[0], robot.platform_anchors[0]
    RA = robot.pulley_rotations[0]
    v = np.array([1.0, 0.0, -1.0]) / math.sqrt(2.0)  # some direction in the pulley frame
    centre = a0 + RA @ np.array([robot.pulley_radii[0], 0.0, 0.0])
    target = centre - b0
    start = target - 0.10 * (RA @ v)
    end = target + 0.10 * (RA @ v)
    res = run_path_study(robot, [*start, 0, 0, 0], [*end, 0, 0, 0], step=0.01, methods=("exact", "cf"))
    bad = np.flatnonzero(~res.kinematics_ok)
    assert 1 <= len(bad) < res.n_poses
    assert all("cable 1:" in res.kinematics_messages[k] for k in bad)
    assert all(res.kinematics_messages[k] == "" for k in np.flatnonzero(res.kinematics_ok))
    for s in res.series:
        assert not np.isin(bad, s.indices).any()
        assert len(s.indices) == res.n_poses - len(bad)
    summary = summarize_path_study(res)
    assert summary["kinematics"]["invalid_poses"] == len(bad)
    assert summary["kinematics"]["first_invalid"]["pose"] == int(bad[0])
    assert summary["unsolved"]["kinematics"]["count"] == len(bad)
    assert summary["unsolved"]["kinematics"]["first_poses"] == bad[:10].tolist()
    header, rows = path_study_table(res)
    assert rows[bad[0]][header.index("status")] == "kinematics"
    assert "cable 1:" in rows[bad[0]][header.index("message")]
    assert rows[bad[0]][header.index("exact_eta0.5_f1")] is None
    assert "pulley kinematics undefined" in format_path_summary(summary)


@pytest.mark.parametrize("name", ["planar4", "pointmass4"])
def test_other_robots(name):
    from cablerobot.statics import gravity_wrench

    robot = load_robot(name)
    # a short path around the middle of the frame anchors' bounding box
    c = 0.5 * (robot.frame_anchors.min(axis=0) + robot.frame_anchors.max(axis=0))
    span = robot.frame_anchors.max(axis=0) - robot.frame_anchors.min(axis=0)
    if robot.pose_size == 3 and robot.motion_pattern == "1R2T":
        start, end = [c[0], c[1] - 0.1 * span[1], 0.0], [c[0], c[1] + 0.1 * span[1], 0.0]
    else:
        dz = np.array([0.0, 0.0, 0.1 * span[2]])
        start, end = (c - dz).tolist(), (c + dz).tolist()
    res = run_path_study(robot, start, end, step=0.1 * span.max() / 5, methods=("exact", "cf", "icf"),
                         etas=(0.5,))
    assert res.n_poses >= 3
    names = ["x", "y", "phi"] if robot.motion_pattern == "1R2T" else ["x", "y", "z"]
    assert res.options["pose_names"] == names
    ex, cf = res.get("exact", 0.5), res.get("cf")
    np.testing.assert_allclose(ex.forces[cf.feasible], cf.forces[cf.feasible], atol=1e-9)
    P = res.poses[ex.feasible]
    AT = structure_matrix(robot, P)
    np.testing.assert_allclose(np.einsum("kij,kj->ki", AT, ex.forces[ex.feasible]), gravity_wrench(robot, P),
                               atol=1e-8)


def test_progress_callback_sees_every_task(robot):
    seen = []

    def bar(items, total, desc):
        seen.append((total, desc))
        for x in items:
            seen.append(x)
            yield x

    res = run_path_study(robot, [0, 0, 1, 0, 0, 0], [0, 0, 1.2, 0, 0, 0], step=0.1, methods=("exact", "cf"),
                         etas=(0.5,), progress=bar)
    total, desc = seen[0]
    assert total == len(seen) - 1 == 2 and desc == "path study"
    assert [s.label for s in res.series] == ["exact eta=0.5", "cf"]


@pytest.mark.parametrize("kwargs, match", [
    ({"etas": (1.5,)}, "eta must lie in"),
    ({"etas": ()}, "at least one"),
    ({"etas": (0.5, 0.5)}, "distinct"),
    ({"f_min": 700, "f_max": 50}, "f_min < f_max"),
    ({"f_min": -1.0}, "f_min < f_max"),
    ({"payload_mass": -2.0}, "payload_mass"),
    ({"methods": ("exact", "newton")}, "unknown method 'newton'"),
    ({"methods": ()}, "at least one"),
    ({"cobyla_every": 0}, "cobyla_every"),
    ({"step": 0.0}, "step"),
    ({"step": float("nan")}, "step"),
    ({"end": [0, 0, 1]}, "6 components"),
    ({"end": START}, "equal"),
    ({"step": 1e-7}, "more than the limit"),
])
def test_bad_options(robot, kwargs, match):
    args = {"start": START, "end": END, **kwargs}
    with pytest.raises(ValueError, match=match):
        run_path_study(robot, **args)


def test_methods_constant():
    assert PATH_METHODS == ("exact", "slsqp", "cobyla", "cf", "icf")


def test_default_path_continuity_at_1mm(robot):
    """On the paper's 1 mm path the largest jump halves with the step (no jump the step does not explain)."""
    jumps = {}
    for h in (0.002, 0.001):
        res = run_path_study(robot, START, END, step=h, methods=("exact", "cf", "icf"))
        for row in summarize_path_study(res)["series"]:
            jumps[h, row["label"]] = row["max_jump_N"]
    assert res.n_poses == 3001
    for label in ("exact eta=0.2", "exact eta=0.5", "exact eta=0.8", "cf", "icf"):
        assert 0.4 * jumps[0.002, label] <= jumps[0.001, label] <= 0.6 * jumps[0.002, label], label
    assert jumps[0.001, "exact eta=0.5"] < 5.0  # N per mm, even where forces rise towards the limit


def test_feasibility_matches_statics_lp_oracle(coarse, robot):
    from cablerobot.statics import force_distribution_exists, gravity_wrench

    AT = structure_matrix(robot, coarse.poses)
    w = gravity_wrench(robot, coarse.poses)
    ok, margin = force_distribution_exists(AT, w, coarse.f_min, coarse.f_max)
    clear = np.abs(margin) > 1e-6
    for e in coarse.etas:
        ex = coarse.get("exact", e)
        np.testing.assert_array_equal(ex.feasible[clear], ok[clear])


def test_payload_enters_the_wrench(robot):
    from cablerobot.statics import gravity_wrench

    light = run_path_study(robot, START, END, step=0.1, methods=("exact",), etas=(0.5,))
    heavy = run_path_study(robot, START, END, step=0.1, methods=("exact",), etas=(0.5,), payload_mass=8.0)
    ex = heavy.get("exact", 0.5)
    P = heavy.poses[ex.feasible]
    AT = structure_matrix(robot, P)
    np.testing.assert_allclose(np.einsum("kij,kj->ki", AT, ex.forces[ex.feasible]),
                               gravity_wrench(robot, P, payload_mass=8.0), atol=1e-8)
    assert not np.allclose(ex.forces, light.get("exact", 0.5).forces)
    assert summarize_path_study(heavy)["payload_kg"] == 8.0
