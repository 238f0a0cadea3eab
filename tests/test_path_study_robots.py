"""The path study on robots other than copacabana (issue 9): singular poses, default paths from the frame
box for every motion pattern, the frame-box warning, robots without redundancy, 1-based cable numbering."""

from __future__ import annotations

import csv
import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from tests.community_data import CASPR_DIR, WIREX_DIR

from cablerobot import load_robot, structure_matrix
from cablerobot.cli.main import main
from cablerobot.studies import path_study as ps
from cablerobot.studies.path_study import default_path, run_path_study
from cablerobot.studies.path_summary import format_path_summary, path_study_table, summarize_path_study

ROOT = Path(__file__).resolve().parents[1]
SING_POSE = 1250  # pose (from 0) of the singular pose on FLAT_PATH
FLAT_PATH = ([0.1, 0.2, 0.75], [0.1, 0.2, 2.75])  # z = 0.75 + k mm: pose 1250 at z = 2.0, the anchor plane


def _flat4():
    """Point mass on 4 cables whose anchors lie in the plane z = 2: A^T (3 x 4) has rank 2 at z = 2."""
    anchors = np.array([[2.0, 2.0, 2.0], [-2.0, 2.0, 2.0], [-2.0, -2.0, 2.0], [2.0, -2.0, 2.0]])
    return load_robot("pointmass4").replace(frame_anchors=anchors, name="flat4")


def _box(robot):
    """Frame anchors' bounding box, computed here (independent of model.plausibility)."""
    a = np.asarray(robot.frame_anchors)
    return a.min(axis=0), a.max(axis=0)


def _quiet(fn, *args, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn(*args, **kw)
    return out, [str(w.message) for w in caught if issubclass(w.category, UserWarning)]


# --------------------------------------------------------------------------- singular poses


def test_singular_pose_is_marked_and_the_study_goes_on():
    robot = _flat4()
    res = run_path_study(robot, *FLAT_PATH, step=0.001, methods=("exact", "cf", "icf"), etas=(0.5,))
    assert res.n_poses == 2001
    # independent check of the geometry: at z = 2 every cable is horizontal, so A^T loses the z row
    AT = structure_matrix(robot, res.poses[SING_POSE])
    assert res.poses[SING_POSE, 2] == 2.0 and np.allclose(AT[2], 0.0)
    assert np.linalg.matrix_rank(structure_matrix(robot, res.poses[SING_POSE - 1])) == 3
    np.testing.assert_array_equal(np.flatnonzero(res.pose_status != "ok"), [SING_POSE])
    assert res.pose_status[SING_POSE] == "singular"
    assert "rank deficient" in res.pose_messages[SING_POSE]
    for s in res.series:  # every other pose is solved, and balances gravity where feasible
        assert len(s.indices) == 2000 and SING_POSE not in s.indices
        f, P = s.forces[s.feasible], res.poses[s.indices[s.feasible]]
        from cablerobot.statics import gravity_wrench

        np.testing.assert_allclose(np.einsum("kij,kj->ki", structure_matrix(robot, P), f),
                                   gravity_wrench(robot, P), atol=1e-8)
    summary = summarize_path_study(res)
    assert summary["unsolved"]["count"] == 1
    assert summary["unsolved"]["singular"]["first_poses"] == [SING_POSE]
    assert summary["unsolved"]["singular"]["first"]["pose"] == SING_POSE
    assert "numbered from 0" in summary["pose_numbering"]
    text = format_path_summary(summary)
    assert f"pose {SING_POSE};" in text and "singular pose" in text and "batch index" not in text
    header, rows = path_study_table(res)
    assert header[0] == "pose (from 0)"
    row = rows[SING_POSE]
    assert row[0] == SING_POSE and row[header.index("status")] == "singular"
    assert row[header.index("exact_eta0.5_f1")] is None and "rank deficient" in row[header.index("message")]
    json.dumps(summary, default=lambda o: o.tolist())  # JSON-ready (numpy arrays aside)


def test_singular_pose_a_solver_finds_gets_the_path_index_not_the_chunk_index(monkeypatch):
    """The safety net: if the up-front rank test missed a singular pose, the statics' PoseError (which
    names an index into a chunk of 1000) is caught, the pose is marked with its path index and no
    chunk-relative "batch index" reaches the user."""
    monkeypatch.setattr(ps, "_rank_ratio", lambda AT: np.ones(AT.shape[:-2]))
    res = run_path_study(_flat4(), *FLAT_PATH, step=0.001, methods=("exact", "cf"), etas=(0.5,))
    np.testing.assert_array_equal(np.flatnonzero(res.pose_status == "singular"), [SING_POSE])
    assert "batch index" not in res.pose_messages[SING_POSE]
    assert "rank deficient" in res.pose_messages[SING_POSE]
    for s in res.series:
        assert len(s.indices) == 2000 and SING_POSE not in s.indices
        assert np.all(np.diff(s.indices) > 0)


def test_all_poses_singular_still_gives_summary_table_and_figure(tmp_path):
    """Planar robot whose cables all meet in one platform point: no moment row, singular everywhere."""
    from cablerobot.studies.path_plots import plot_path_study

    robot = load_robot("planar4").replace(platform_anchors=np.zeros((4, 3)), name="pin4")
    res = run_path_study(robot, [-0.5, 0.0, 0.0], [0.5, 0.0, 0.0], step=0.1, methods=("exact", "cf"))
    assert np.all(res.pose_status == "singular")
    assert all(len(s.indices) == 0 for s in res.series)
    summary = summarize_path_study(res)
    assert summary["unsolved"]["singular"]["count"] == res.n_poses
    assert "singular pose (A^T rank deficient) at 11 poses" in format_path_summary(summary)
    fig = plot_path_study(res, tmp_path / "p.png")
    assert "11 poses, first pose 0" in fig._suptitle.get_text()
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_cli_study_goes_on_past_a_singular_pose(tmp_path, capsys):
    from cablerobot.model.io import save_robot

    path = save_robot(_flat4(), tmp_path / "flat4.toml")
    out = tmp_path / "o"
    code = main(["study", str(path), "--from", *map(str, FLAT_PATH[0]), "--to", *map(str, FLAT_PATH[1]),
                 "--methods", "exact,cf", "--eta", "0.5", "--no-progress", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "batch index" not in captured.out + captured.err
    assert f"pose {SING_POSE}" in captured.out
    with (out / "path_study.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    bad = [r for r in rows if r["status"] != "ok"]
    assert len(bad) == 1 and int(bad[0]["pose (from 0)"]) == SING_POSE and bad[0]["status"] == "singular"
    assert bad[0]["exact_eta0.5_f1"] == "" and rows[SING_POSE - 1]["exact_eta0.5_f1"] != ""
    summary = json.loads((out / "summary.json").read_text())
    assert summary["unsolved"]["singular"]["first_poses"] == [SING_POSE]


# --------------------------------------------------------------------------- default paths


def _robot_2t():
    return load_robot("planar4").replace(motion_pattern="2T", platform_anchors=np.zeros((4, 3)), name="pm2")


def _wirex(name):
    f = WIREX_DIR / f"{name}.wcrfx"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return load_robot(f)
    except Exception as exc:  # the importer is another helper's work in progress
        pytest.skip(f"{f.name} does not load yet: {exc}")


ROBOTS = {
    "planar4": lambda: load_robot("planar4"),
    "pointmass4": lambda: load_robot("pointmass4"),
    "2T": _robot_2t,
    "copacabana_6": lambda: load_robot("copacabana").select_cables([0, 1, 2, 3, 4, 5]).replace(name="c6"),
    "MACARM": lambda: _wirex("MACARM"),
    "COPacabana_Handling_2016": lambda: _wirex("COPacabana_Handling_2016"),
    "2DIPAnema2": lambda: _wirex("2DIPAnema2"),
}


def test_copacabana_keeps_the_paper_path():
    robot = load_robot("copacabana")
    dp = default_path(robot)
    np.testing.assert_array_equal(dp.start, np.zeros(6))
    np.testing.assert_array_equal(dp.end, [0, 0, 3.0, 0, 0, 0])
    res = run_path_study(robot, methods=("cf",))
    assert res.n_poses == 3001 and res.step == 0.001 and res.axis_name == "z"
    np.testing.assert_allclose(res.axis_values, np.arange(3001) * 0.001, atol=1e-12)
    # a changed copacabana is another robot: its path comes from its frame box
    other = robot.replace(platform_mass=20.0)
    assert not np.array_equal(default_path(other).end, dp.end)


@pytest.mark.parametrize("name", list(ROBOTS))
def test_default_path_from_the_frame_box(name):
    robot = ROBOTS[name]()
    lo, hi = _box(robot)
    dp = default_path(robot)
    full = np.zeros((2, 6))
    full[:, list(robot.pose_indices)] = [dp.start, dp.end]
    moving = np.flatnonzero(full[0] != full[1])
    assert len(moving) == 1, "a straight line along one axis"
    axis = int(moving[0])
    if 2 in robot.pose_indices:
        assert axis == 2  # vertical for spatial robots
    else:
        g = np.asarray(robot.gravity)
        assert abs(g[axis]) <= abs(g[1 - axis])  # across the box, perpendicular to gravity
    np.testing.assert_array_equal(full[:, 3:], 0.0)  # no rotation
    for k in range(3):  # through the box centre (to 1 mm) in the other axes
        if k != axis and k in robot.pose_indices:
            np.testing.assert_allclose(full[:, k], 0.5 * (lo[k] + hi[k]), atol=5e-4)
    a, b = sorted(full[:, axis])
    ext = hi[axis] - lo[axis]
    # inside the box, "near" both ends: covers 80 % of it (10 % inset, positions to 1 mm)
    assert lo[axis] < a < b < hi[axis]
    assert (b - a) == pytest.approx(0.8 * ext, abs=2e-3)
    res, msgs = _quiet(run_path_study, robot, methods=("exact", "cf"), etas=(0.5,))
    assert not any("frame box" in m for m in msgs), msgs
    assert 2 <= res.n_poses <= ps.DEFAULT_MAX_POSES and res.step <= max(0.001, (b - a) / 3000) + 1e-12
    assert not res.outside_frame_box.any()
    assert summarize_path_study(res)["path"] == dp.description


def test_default_path_of_a_suspended_robot_runs_below_its_anchors():
    robot = load_robot("pointmass4").select_cables([0, 1, 2]).replace(name="hang3")  # all anchors at z = 2.5
    lo, hi = _box(robot)
    assert lo[2] == hi[2] == 2.5
    dp = default_path(robot)
    assert dp.suspended and "suspended" in dp.description
    z0, z1 = dp.start[2], dp.end[2]
    assert 0.0 <= z0 < z1 < 2.5 and z1 - z0 > 1.0  # a real path below the anchors, not the flat box
    np.testing.assert_allclose(dp.start[:2], 0.5 * (lo[:2] + hi[:2]), atol=5e-4)


@pytest.mark.parametrize("model", ["NIST_ROBOCRANE", "FAST"])
def test_suspended_caspr_robots_without_redundancy_run_their_default_path(model):
    folder = CASPR_DIR / model
    try:
        robot, _ = _quiet(load_robot, folder)
    except Exception as exc:  # the CASPR importer is another helper's work in progress
        pytest.skip(f"{model} does not load yet: {exc}")
    assert robot.m == robot.n == 6
    lo, hi = _box(robot)
    dp = default_path(robot)
    assert dp.suspended and dp.end[2] < hi[2] and dp.start[2] >= min(0.0, lo[2])
    res, msgs = _quiet(run_path_study, robot, step=(dp.end[2] - dp.start[2]) / 20, methods=("exact", "cf"))
    assert sum("cannot change the forces" in m for m in msgs) == 1
    assert res.n_poses == 21 and res.solved.all()
    ex, cf = res.get("exact", 0.2), res.get("cf")
    np.testing.assert_allclose(ex.forces, cf.forces, atol=1e-9 * res.f_max)
    np.testing.assert_array_equal(ex.feasible, cf.feasible)


def test_cli_planar_robot_gets_a_default_path(tmp_path):
    out = tmp_path / "p"
    code = main(["study", "planar4", "--methods", "exact,cf", "--eta", "0.5", "--step", "0.05",
                 "--no-progress", "--out", str(out)])
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["axis"] == "x" and "across the frame box" in summary["path"]
    assert summary["n_poses"] == 33  # x = -0.8..0.8 m in 5 cm steps


def test_cli_help_states_the_default_paths(capsys):
    with pytest.raises(SystemExit):
        main(["study", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "copacabana the paper's vertical path x = y = 0, z = 0..3 m" in text
    assert "frame box" in text and "planar robot (1R2T, 2T)" in text and "%%" not in text


def test_cli_from_without_to_is_an_error(tmp_path, capsys):
    code = main(["study", "--from", "0", "0", "1", "0", "0", "0", "--out", str(tmp_path / "o")])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--from needs --to" in err


# --------------------------------------------------------------------------- frame box warning


def test_warning_when_the_path_leaves_the_frame_box():
    robot = load_robot("copacabana")
    kw = {"step": 1.0, "methods": ("cf",)}
    _, msgs = _quiet(run_path_study, robot, [0, 0, 0, 0, 0, 0], [0, 0, 30.0, 0, 0, 0], **kw)
    box = [m for m in msgs if "frame box" in m]
    assert len(box) == 1 and "\n" not in box[0]
    # z = 0, 1, ..., 30; the box ends at z = 2.86 m (+ 5 % of its diagonal): poses 4..30 are outside
    assert "27 of 31 poses outside, pose 4 to pose 30" in box[0]
    _, msgs = _quiet(run_path_study, robot, [0, 0, 0, 0, 0, 0], [0, 0, 30.0, 0, 0, 0], check_frame_box=False,
                     **kw)
    assert not any("frame box" in m for m in msgs)
    _, msgs = _quiet(run_path_study, robot, [0, 0, 0, 0, 0, 0], [0, 0, 2.0, 0, 0, 0], **kw)
    assert not any("frame box" in m for m in msgs)


def test_cli_warns_in_one_line_when_the_path_leaves_the_frame_box(tmp_path, capsys):
    code = main(["study", "--from", "0", "0", "0", "0", "0", "0", "--to", "0", "0", "30", "0", "0", "0",
                 "--step", "1", "--methods", "cf", "--no-progress", "--out", str(tmp_path / "o")])
    assert code == 0
    captured = capsys.readouterr()
    lines = [ln for ln in captured.err.splitlines() if "frame box" in ln]
    assert len(lines) == 1 and lines[0].startswith("cablerobot: warning:")
    assert "outside the frame box (pose 4 to pose 30)" in captured.out


# --------------------------------------------------------------------------- m = n


def _statics_take_square_robots() -> bool:
    from cablerobot.statics import gravity_wrench, preload_forces

    robot = load_robot("copacabana").select_cables([0, 1, 2, 3, 4, 5])
    pose = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    try:
        preload_forces(robot, pose, gravity_wrench(robot, pose), 0.5)
    except ValueError:
        return False
    return True


square = pytest.mark.xfail(not _statics_take_square_robots(), strict=False,
                           reason="the statics refuse m = n (rho = 0) until the statics change lands")


@square
@pytest.mark.parametrize("name, cables, start, end, f_min", [
    # 4 upper and 2 lower cables of copacabana: positive forces, but below its 50 N f_min
    ("copacabana", [0, 1, 2, 3, 6, 7], [0, 0, 0.5, 0, 0, 0], [0, 0, 1.5, 0, 0, 0], 0.0),
    ("pointmass4", [0, 1, 2], [0, 0.375, 1.0], [0, 0.375, 2.2], None),
])
def test_robot_without_redundancy(name, cables, start, end, f_min, tmp_path):
    from cablerobot.statics import gravity_wrench
    from cablerobot.studies.path_plots import plot_path_study

    robot = load_robot(name).select_cables(cables)
    assert robot.m == robot.n
    res, msgs = _quiet(run_path_study, robot, start, end, step=0.1, methods=("exact", "slsqp", "cf", "icf"),
                       slsqp_every=3, f_min=f_min)
    eta_msgs = [m for m in msgs if "an eta that cannot change the forces" in m or
                "an eta cannot change the forces" in m]
    assert len(eta_msgs) == 1 and "\n" not in eta_msgs[0]
    assert not res.eta_has_effect
    # the unique solution, computed here: f = A^-T w_c
    AT = structure_matrix(robot, res.poses)
    f_unique = np.linalg.solve(AT, gravity_wrench(robot, res.poses)[..., None])[..., 0]
    inside = np.all((f_unique >= res.f_min - 1e-9) & (f_unique <= res.f_max + 1e-9), axis=1)
    assert inside.any()
    for s in res.series:
        np.testing.assert_allclose(s.forces, f_unique[s.indices], atol=1e-8, err_msg=s.label)
        np.testing.assert_array_equal(s.feasible, inside[s.indices], err_msg=s.label)
    summary = summarize_path_study(res)
    assert summary["eta_has_effect"] is False and summary["redundancy"] == 0
    assert "eta has no effect" in format_path_summary(summary)
    fig = plot_path_study(res, tmp_path / "p.png")
    assert "eta has no effect" in fig._suptitle.get_text()
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_redundant_robot_gets_no_eta_warning():
    _, msgs = _quiet(run_path_study, load_robot("planar4"), [-0.5, 0, 0], [0.5, 0, 0], step=0.25,
                     methods=("exact",))
    assert not any("eta" in m for m in msgs)


# --------------------------------------------------------------------------- cable numbering


def test_figure_and_table_number_cables_from_1(tmp_path):
    from cablerobot.studies.path_plots import plot_path_study

    robot = load_robot("planar4")
    named = robot.replace(cable_names=("A", "B", "C", "D"))
    res = run_path_study(named, [-0.5, 0, 0], [0.5, 0, 0], step=0.25, methods=("exact", "cf"), etas=(0.5,))
    fig = plot_path_study(res, tmp_path / "p.png")
    texts = {t.get_text() for leg in fig.legends + [a.get_legend() for a in fig.axes if a.get_legend()]
             for t in leg.get_texts()}
    assert {"cable 1 ('A')", "cable 4 ('D')"} <= texts
    assert not any(t.startswith("cable 0") for t in texts)
    import matplotlib.pyplot as plt

    plt.close(fig)
    header, _ = path_study_table(res)
    forces = [h for h in header if h.startswith("cf_f") and h != "cf_feasible"]
    assert forces == ["cf_f1", "cf_f2", "cf_f3", "cf_f4"]
    assert summarize_path_study(res)["cables"] == [named.cable_label(i) for i in range(4)]
