"""Design checks: a robot that cannot work says why, in one line, before a command computes nothing.

The rank of ``A^T`` over a sample of the frame box (a platform whose anchors are on one line, or one point,
cannot take a moment about that line at any pose), drives that cannot pull ``f_max``, and an inertia no
solid of the platform's mass and size has. Each made-up robot is a bundled robot changed in one field.
Every bundled and community robot has a feasible workspace, so none may get the rank finding.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from tests.community_data import CASPR_DIR, WIREX_DIR

from cablerobot import load_robot, save_robot
from cablerobot.analysis.design_checks import check_design, rank_deficiency, sample_poses
from cablerobot.cli.main import main
from cablerobot.kinematics import structure_matrix
from cablerobot.model.plausibility import design_warnings

ROOT = Path(__file__).resolve().parents[1]
COMMUNITY = sorted(WIREX_DIR.glob("*.wcrfx")) + sorted(p for p in CASPR_DIR.iterdir() if p.is_dir())


def _quiet_load(spec):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the importers' notes on defaulted data
        return load_robot(spec)


def _on_one_line(robot):
    """``robot`` with every platform anchor on the platform's z axis (x = y = 0): one plane, one line."""
    b = robot.platform_anchors.copy()
    b[:, :2] = 0.0
    return robot.replace(platform_anchors=b, name="on-a-line")


@pytest.fixture(scope="module")
def copa():
    return load_robot("copacabana")


@pytest.fixture
def line_file(copa, tmp_path) -> Path:
    return save_robot(_on_one_line(copa), tmp_path / "line.toml")


def _one_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    return err


# --------------------------------------------------------------------------- rank


def test_anchors_on_one_line_name_the_missing_moment(copa):
    robot = _on_one_line(copa)
    # independently: at every sampled pose A^T has rank 5, and the moment about z is zero for any forces
    AT = structure_matrix(robot, sample_poses(robot)[:120])  # the unrotated ones
    assert np.all(np.linalg.matrix_rank(AT, tol=1e-9) == 5)
    np.testing.assert_allclose(AT[:, 5, :], 0.0, atol=1e-12)
    msg, rank, count = rank_deficiency(robot)
    assert (rank, count) == (5, 180)
    assert "A^T has rank 5 of 6 at every sampled pose" in msg
    assert "no platform moment about z can be produced" in msg
    assert "all platform anchors lie on one line" in msg and "\n" not in msg
    # the anchors on the x axis instead: the moment about x is missing
    b = copa.platform_anchors.copy()
    b[:, 1:] = 0.0
    msg, _, _ = rank_deficiency(copa.replace(platform_anchors=b))
    assert "no platform moment about x can be produced" in msg


@pytest.mark.parametrize("block_entries", [8, 8 * 7, 8 * 179])
def test_poses_in_blocks_give_the_same_finding(copa, monkeypatch, block_entries):
    import cablerobot.analysis.design_checks as dc

    deficient = [_on_one_line(copa), copa.replace(platform_anchors=np.zeros((8, 3)))]
    whole = [rank_deficiency(r) for r in deficient]
    monkeypatch.setattr(dc, "BLOCK_ENTRIES", block_entries)  # 1, 7 or 179 poses per block
    assert [rank_deficiency(r) for r in deficient] == whole
    msg, rank, count = rank_deficiency(copa)
    assert msg is None and rank == 6 and count == block_entries // 8  # the first block has full rank


def test_anchors_in_one_point_miss_every_moment(copa):
    msg, rank, _ = rank_deficiency(copa.replace(platform_anchors=np.zeros((8, 3))))
    assert rank == 3 and "no platform moment about x, y or z can be produced" in msg
    planar = load_robot("planar4")
    msg, rank, _ = rank_deficiency(planar.replace(platform_anchors=np.zeros((4, 3))))
    assert rank == 2 and "rank 2 of 3" in msg and "no platform moment about z can be produced" in msg


def test_a_direction_that_is_no_axis_is_given_as_a_vector(copa):
    # the line of anchors tilted in the x-z plane by 45 degrees: no moment about that line
    b = np.zeros((8, 3))
    b[:, 0] = b[:, 2] = copa.platform_anchors[:, 2] / np.sqrt(2.0)
    msg, rank, _ = rank_deficiency(copa.replace(platform_anchors=b))
    assert rank == 5 and "no wrench along [fx, fy, fz, mx, my, mz] = [0, 0, 0, 0.707, 0, 0.707]" in msg, msg


def test_point_mass_with_frame_anchors_on_one_line():
    pm = load_robot("pointmass4")
    a = pm.frame_anchors.copy()
    a[:, 1:] = 0.0
    a[:, 0] = [-1.0, 0.0, 1.0, 2.0]
    msg, rank, _ = rank_deficiency(pm.replace(frame_anchors=a))
    # every cable lies in the plane through the line and the point: the normal direction is missing
    assert rank == 2 and "changes with the pose" in msg and "[fx, fy, fz] = [" in msg


def test_bundled_robots_pass_every_design_check():
    for name in ("copacabana", "planar4", "pointmass4"):
        report = check_design(load_robot(name))
        assert report.messages == [] and report.max_rank == load_robot(name).n, name
        assert 50 <= report.poses <= 200
    assert check_design(load_robot(ROOT / "tests" / "data" / "box8.toml")).messages == []


@pytest.mark.parametrize("path", COMMUNITY, ids=lambda p: p.name)
def test_no_community_robot_gets_the_rank_finding(path):
    robot = _quiet_load(path)
    report = check_design(robot)
    assert report.rank_message is None and report.max_rank == robot.n
    assert 50 <= report.poses <= 250


def test_the_checks_are_cheap(copa):
    check_design(copa)  # imports
    assert min(check_design(copa).seconds for _ in range(3)) < 0.5


# --------------------------------------------------------------------------- the command line


def test_workspace_and_view_exit_2_with_the_rank_line(line_file, tmp_path, capsys):
    out = tmp_path / "ws"
    assert main(["workspace", str(line_file), "--out", str(out)]) == 2
    err = _one_line(capsys)
    assert err.startswith("cablerobot: error: ") and "no platform moment about z" in err
    assert str(line_file) in err and not out.exists()
    pytest.importorskip("plotly", reason="view needs the view extra")
    html = tmp_path / "v.html"
    assert main(["view", str(line_file), "--out", str(html)]) == 2
    err = _one_line(capsys)
    assert err.startswith("cablerobot: error: ") and "A^T has rank 5 of 6" in err and not html.exists()


def test_info_warns_with_the_rank_line_and_goes_on(line_file, capsys):
    assert main(["info", str(line_file)]) == 0
    out, err = capsys.readouterr()
    assert "motion pattern: 3R3T" in out
    assert err.count("\n") == 1 and err.startswith("cablerobot: warning: ") and "rank 5 of 6" in err


def test_info_prints_each_design_warning_as_one_line(copa, tmp_path, capsys):
    tau = copa.motor_torque_max.copy()
    tau[2] = 0.5
    weak = copa.replace(motor_torque_max=tau, platform_mass=10.0,
                        platform_inertia=np.diag([0.5, 0.5, 0.003]))
    path = save_robot(weak, tmp_path / "weak.toml")
    assert main(["info", str(path)]) == 0
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 2 and all(ln.startswith("cablerobot: warning: ") for ln in lines), lines
    assert "motor_torque_max: cable 3:" in lines[0] and "platform.inertia" in lines[1]


# --------------------------------------------------------------------------- drives and inertia


def test_a_weak_drive_names_the_cable_and_the_forces(copa):
    tau = copa.motor_torque_max.copy()
    tau[4] = 3.0  # cable 5
    reach = 3.0 * copa.gear_ratios[4] / copa.drum_radii[4]
    assert reach < copa.f_max[4]
    report = check_design(copa.replace(motor_torque_max=tau))
    assert report.rank_message is None and len(report.warnings) == 1
    msg = report.warnings[0]
    assert "motor_torque_max: cable 5: the drive pulls at most" in msg
    assert f"{reach:.4g} N" in msg and f"f_max = {copa.f_max[4]:.4g} N" in msg


def test_a_tiny_inertia_on_a_ten_kilo_platform_warns(copa):
    robot = copa.replace(platform_mass=10.0, platform_inertia=np.diag([0.5, 0.5, 0.003]))
    msgs = design_warnings(robot)
    assert len(msgs) == 1 and "platform.inertia: smallest principal moment 0.003 kg m^2" in msgs[0]
    assert "mass 10 kg" in msgs[0]
    # the same platform with a plausible inertia is silent
    assert design_warnings(copa.replace(platform_mass=10.0, platform_inertia=np.diag([0.5, 0.5, 0.3]))) == []


def test_a_huge_inertia_on_short_lever_arms_warns(copa):
    """CASPR's IPAnema_1 gives its 25 kg platform with anchors 0.085 m from the centre 14 kg m^2: a radius of
    gyration of 0.75 m. In closed loop that is a slow, lightly damped tilt (see test_robot_scenario)."""
    robot = _quiet_load(CASPR_DIR / "IPAnema_1")
    msgs = design_warnings(robot)
    assert len(msgs) == 1
    assert "platform.inertia: largest principal moment 14 kg m^2 is above 10 x m r^2" in msgs[0]
    assert "radius of gyration 0.7483 m" in msgs[0] and "mass 25 kg" in msgs[0]
    # copacabana's 1.38 kg m^2 on 13.9 kg and 0.57 m (0.31 x m r^2) is plausible; 10.5 x m r^2 is not
    r = float(np.max(np.linalg.norm(copa.platform_anchors - copa.platform_anchors.mean(axis=0), axis=1)))
    top = 10.0 * copa.platform_mass * r**2
    assert design_warnings(copa.replace(platform_inertia=np.diag([0.6, 0.6, 0.99]) * top)) == []
    big = design_warnings(copa.replace(platform_inertia=np.diag([0.6, 0.6, 1.05]) * top))
    assert len(big) == 1 and "largest principal moment" in big[0]
