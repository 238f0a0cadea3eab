"""Robot identity by content: the same robot from another path, name or file format; another robot when a
value that moves, holds or drives the platform changes; and the places that compare robots (``view --log``,
a scenario's robot on the command line and in the C export).
"""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
from tests.community_data import CASPR_DIR, WIREX_DIR

import cablerobot as cr
from cablerobot import load_robot, save_robot
from cablerobot.cli.main import main
from cablerobot.model.identity import robot_differences, robot_fingerprint, same_robot, short_fingerprint
from cablerobot.studies.handling import HandlingTrace
from cablerobot.studies.handling_io import load_trace_npz, save_trace_npz, trace_robot

ROOT = Path(__file__).resolve().parents[1]
BOX8 = ROOT / "tests" / "data" / "box8.toml"


def _quiet_load(spec):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return load_robot(spec)


def _same(a, b) -> bool:
    """Same robot by the function and by the fingerprint (the two must agree on these cases)."""
    by_content = same_robot(a, b)
    assert by_content == (robot_fingerprint(a) == robot_fingerprint(b))
    return by_content


@pytest.fixture(scope="module")
def copa():
    return load_robot("copacabana")


# --------------------------------------------------------------------------- the rule


def test_a_copied_file_at_another_path_is_the_same_robot(tmp_path):
    other = tmp_path / "elsewhere" / "renamed.toml"
    other.parent.mkdir()
    shutil.copy(BOX8, other)
    a, b = load_robot(BOX8), load_robot(other)
    assert a.source != b.source and _same(a, b)
    wirex = tmp_path / "copy.wcrfx"
    shutil.copy(WIREX_DIR / "IPAnema2.wcrfx", wirex)
    assert _same(_quiet_load(WIREX_DIR / "IPAnema2.wcrfx"), _quiet_load(wirex))
    caspr = tmp_path / "CAROCA"
    shutil.copytree(CASPR_DIR / "CAROCA", caspr)
    assert _same(_quiet_load(CASPR_DIR / "CAROCA"), _quiet_load(caspr))


@pytest.mark.parametrize("name", ["copacabana", "planar4", "pointmass4"])
def test_a_bundled_robot_and_its_saved_file_are_the_same(name, tmp_path):
    robot = load_robot(name)
    for suffix in (".toml", ".json"):
        back = load_robot(save_robot(robot, tmp_path / f"{name}{suffix}"))
        assert _same(robot, back)
    assert robot_fingerprint(robot) == robot_fingerprint(load_robot(name))  # stable


def test_a_community_robot_survives_a_toml_round_trip(tmp_path):
    robot = _quiet_load(WIREX_DIR / "CoGiRo.wcrfx")
    back = _quiet_load(save_robot(robot, tmp_path / "cogiro.toml"))
    assert _same(robot, back)


def test_float_noise_and_labels_do_not_make_another_robot(copa):
    rng = np.random.default_rng(3)
    noisy = copa.replace(
        frame_anchors=copa.frame_anchors * (1.0 + 1e-13 * rng.standard_normal(copa.frame_anchors.shape)),
        pulley_rotations=copa.pulley_rotations + 1e-17 * rng.standard_normal(copa.pulley_rotations.shape),
        platform_mass=copa.platform_mass * (1.0 + 2e-16),
    )
    assert not np.array_equal(noisy.frame_anchors, copa.frame_anchors)
    assert _same(copa, noisy)
    relabelled = copa.replace(name="another name", description="text", source="x.toml",
                              cable_names=tuple(f"c{i}" for i in range(copa.m)))
    assert _same(copa, relabelled)


def test_a_moved_anchor_or_another_drum_is_another_robot(copa):
    moved = copa.frame_anchors.copy()
    moved[3, 2] += 1e-3  # 1 mm on a 9 m frame
    other = copa.replace(frame_anchors=moved)
    assert not _same(copa, other) and robot_differences(copa, other) == ["frame anchors"]
    plat = copa.platform_anchors.copy()
    plat[0, 0] += 1e-3
    assert robot_differences(copa, copa.replace(platform_anchors=plat)) == ["platform anchors"]
    drum = copa.drum_radii.copy()
    drum[5] = 0.06
    other = copa.replace(drum_radii=drum)
    assert not _same(copa, other) and robot_differences(copa, other) == ["drum radii"]
    assert robot_differences(copa, copa.replace(f_max=copa.f_max * 1.01)) == ["force limits f_max"]
    assert robot_differences(copa, copa.select_cables(range(7))) == ["8 vs 7 cables"]
    planar = load_robot("planar4")
    assert robot_differences(planar, planar.replace(motion_pattern="3T")) == ["motion pattern 1R2T vs 3T"]


def test_the_fingerprint_is_hex_and_short_for_messages(copa):
    fp = robot_fingerprint(copa)
    assert len(fp) == 64 and int(fp, 16) >= 0
    assert short_fingerprint(fp) == fp[:12]


# --------------------------------------------------------------------------- view --log


def _trace(robot, controller: str = "apc", k: int = 12) -> HandlingTrace:
    """A short made-up run: the platform moves on a line, forces are the exact preload at eta = 0.5."""
    t = np.linspace(0.0, 2.0, k)
    s = t / t[-1]
    poses = np.column_stack([0.2 * s, -0.1 * s, 1.2 + 0.2 * s, 0 * s, 0 * s, 0.1 * s])
    w = cr.gravity_wrench(robot, poses)
    f = np.asarray(cr.preload_forces(robot, poses, w, 0.5).forces)
    return HandlingTrace(
        controller=controller, t=t, pose_target=poses, pose_fk=poses, pose_true=poses, forces_true=f,
        forces_measured=f, forces_target=f, eta=np.full(k, 0.5), wrench_observed=w,
        feasible=np.ones(k, bool), events={"load": 0.5, "unload": 1.5}, exclude=(),
    )


def test_the_log_records_the_robot(copa, tmp_path):
    tr = _trace(copa)
    rec = trace_robot(save_trace_npz(tmp_path / "a.npz", tr, robot=copa))
    assert rec is not None and rec.name == "copacabana" and rec.fingerprint == robot_fingerprint(copa)
    old = save_trace_npz(tmp_path / "old.npz", tr)
    assert trace_robot(old) is None
    np.testing.assert_array_equal(load_trace_npz(tmp_path / "a.npz").forces_true, tr.forces_true)


def test_view_refuses_another_robots_log(copa, tmp_path, capsys):
    pytest.importorskip("plotly", reason="view needs the view extra")
    heavy = copa.replace(name="copacabana-heavy", platform_mass=20.0)
    log = save_trace_npz(tmp_path / "handling_apc.npz", _trace(heavy), robot=heavy)
    html = tmp_path / "v.html"
    assert main(["view", "copacabana", "--log", str(log), "--out", str(html)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("cablerobot: error: --log "), err
    assert "'copacabana-heavy'" in err and "'copacabana'" in err and str(log) in err
    assert short_fingerprint(robot_fingerprint(heavy)) in err and not html.exists()


def test_view_draws_a_log_of_the_same_robot_from_another_file(copa, tmp_path, capsys):
    pytest.importorskip("plotly", reason="view needs the view extra")
    saved = save_robot(copa.replace(name="my copy"), tmp_path / "mine.toml")
    log = save_trace_npz(tmp_path / "handling_apc.npz", _trace(copa), robot=copa)
    html = tmp_path / "v.html"
    assert main(["view", str(saved), "--log", str(log), "--frames", "4", "--out", str(html)]) == 0
    err = capsys.readouterr().err
    assert err == "" and html.is_file()


def test_view_warns_once_on_old_logs_and_draws(copa, tmp_path, capsys):
    pytest.importorskip("plotly", reason="view needs the view extra")
    logs = [str(save_trace_npz(tmp_path / f"handling_{c}.npz", _trace(copa, c))) for c in ("std", "apc")]
    html = tmp_path / "v.html"
    assert main(["view", "copacabana", "--log", *logs, "--frames", "4", "--out", str(html)]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("cablerobot: warning: --log "), err
    assert "records no robot" in err and all(p in err for p in logs) and html.is_file()


# --------------------------------------------------------------------------- scenarios


def test_a_scenarios_robot_copied_elsewhere_is_no_conflict(tmp_path):
    from cablerobot.cli._common import robot_for_scenario
    from cablerobot.simulation import load_scenario

    (tmp_path / "robots").mkdir()
    shutil.copy(BOX8, tmp_path / "robots" / "box8.toml")
    sc = tmp_path / "box8_scenario.toml"
    sc.write_text('robot = "robots/box8.toml"\n')
    scenario = load_scenario(sc)
    copy = tmp_path / "elsewhere.toml"
    shutil.copy(BOX8, copy)
    assert robot_for_scenario(str(copy), scenario) == scenario.robot
    saved = save_robot(load_robot("copacabana"), tmp_path / "copa.toml")
    sc2 = tmp_path / "copa_scenario.toml"
    sc2.write_text(f'robot = "{saved.name}"\n')
    assert robot_for_scenario("copacabana", load_scenario(sc2)) == str(saved)
    with pytest.raises(ValueError, match=r"conflicts .*another robot: other frame anchors"):
        robot_for_scenario("copacabana", scenario)


def test_the_export_accepts_the_same_robot_by_content_only(copa, tmp_path):
    from cablerobot.deploy import controller_parameters
    from cablerobot.errors import ScenarioError

    save_robot(copa.replace(name="renamed"), tmp_path / "renamed.toml")
    (tmp_path / "same.toml").write_text('robot = "renamed.toml"\n[controller]\nkp = 0.01\n')
    assert controller_parameters(copa, tmp_path / "same.toml").kp == 0.01
    drum = copa.drum_radii.copy()
    drum[0] = 0.06
    save_robot(copa.replace(drum_radii=drum), tmp_path / "other.toml")
    (tmp_path / "other_sc.toml").write_text('robot = "other.toml"\n[controller]\nkp = 0.01\n')
    with pytest.raises(ScenarioError, match=r"is not the exported robot 'copacabana' .*differs: drum radii"):
        controller_parameters(copa, tmp_path / "other_sc.toml")
