"""CLI robustness: the scenario's robot, ``--out`` checked up front, closed pipes, ``OSError``s,
robot options on every command, pose plausibility warnings, and ``info`` on robots other than copacabana.

Each test here failed on the code before issue 9 (see the issue's evidence list).
"""

from __future__ import annotations

import errno
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cablerobot import load_robot, save_robot
from cablerobot.cli._common import check_out_dir, parse_pose, robot_for_scenario
from cablerobot.cli.main import build_parser, main
from cablerobot.model.robot import PER_CABLE_FIELDS
from cablerobot.simulation import load_scenario

#: every command with a positional ROBOT, with the minimal extra arguments it needs
ROBOT_COMMANDS = {
    "info": [],
    "kinematics": ["--pose", "0", "0", "1", "0", "0", "0"],
    "study": [],
    "handling": [],
    "workspace": [],
    "faults": [],
}
#: every command with --out, and the function that does its computation (must not run on a bad --out)
OUT_COMMANDS = {
    "study": ("cablerobot.studies.path_study", "run_path_study"),
    "handling": ("cablerobot.studies.handling", "run_handling_study"),
    "workspace": ("cablerobot.analysis", "compute_workspace"),
    "faults": ("cablerobot.studies.faults", "run_fault_study"),
    "reproduce": ("cablerobot.studies.reproduce", "run_reproduce"),
}


class Computed(Exception):
    """Raised by a computation that a test forbids."""


def _run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def _errors(err: str) -> list[str]:
    return [ln for ln in err.strip().splitlines() if not ln.startswith("cablerobot: warning: ")]


def _warnings(err: str) -> list[str]:
    return [ln for ln in err.strip().splitlines() if ln.startswith("cablerobot: warning: ")]


def _one_line_error(err: str, *fragments: str) -> str:
    lines = _errors(err)
    assert len(lines) == 1 and lines[0].startswith("cablerobot: error: "), err
    assert "Traceback" not in err
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    return lines[0]


def _forbid(monkeypatch, module: str, name: str) -> None:
    import importlib

    def boom(*_a, **_k):
        raise Computed(f"{module}.{name} ran")

    monkeypatch.setattr(importlib.import_module(module), name, boom)


# --------------------------------------------------------------------------- 1. the scenario's robot


@pytest.fixture()
def box8_scenario(tmp_path, copacabana):
    """``scen/my.toml`` naming ``robot = "../robots/box8.toml"`` (a renamed copacabana), cwd elsewhere."""
    (tmp_path / "robots").mkdir()
    (tmp_path / "scen").mkdir()
    save_robot(copacabana.replace(name="box8"), tmp_path / "robots" / "box8.toml")
    scen = tmp_path / "scen" / "my.toml"
    scen.write_text('format = "cablerobot-handling/1"\nname = "mine"\nrobot = "../robots/box8.toml"\n')
    return scen


def test_handling_simulates_the_scenarios_robot_relative_to_the_scenario(box8_scenario, tmp_path, capsys,
                                                                        monkeypatch):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # the robot path is relative to the scenario file, not to the cwd
    out = tmp_path / "out"
    code, _, err = _run(capsys, ["handling", "--scenario", str(box8_scenario), "--controller", "std",
                                 "--duration", "0.02", "--csv-rate", "0", "--no-progress", "--out", str(out)])
    assert code == 0, err
    assert "on 'box8'" in err and "copacabana" not in err
    assert json.loads((out / "summary.json").read_text())["robot"] == "box8"


def test_scenario_robot_is_resolved_against_the_scenario_folder(box8_scenario):
    sc = load_scenario(box8_scenario)
    assert Path(sc.robot).resolve() == (box8_scenario.parent.parent / "robots" / "box8.toml").resolve()
    assert load_robot(sc.robot).name == "box8"


@pytest.mark.parametrize("command", ["handling", "faults"])
def test_positional_robot_conflicting_with_the_scenarios_is_an_error(box8_scenario, tmp_path, capsys,
                                                                     monkeypatch, command):
    _forbid(monkeypatch, *OUT_COMMANDS[command])
    out = tmp_path / "out"
    code, _, err = _run(capsys, [command, "planar4", "--scenario", str(box8_scenario), "--out", str(out)])
    assert code == 2
    _one_line_error(err, "'planar4'", "box8.toml", str(box8_scenario))
    assert not out.exists()


def test_faults_runs_on_the_scenarios_robot(box8_scenario, tmp_path, capsys, monkeypatch):
    import cablerobot.studies.faults as faults

    seen = []
    monkeypatch.setattr(faults, "run_fault_study", lambda robot, scenario, f: seen.append(robot.name) or [])
    monkeypatch.setattr(faults, "write_fault_report", lambda results, out, scenario: [])
    code, _, err = _run(capsys, ["faults", "--quick", "--no-progress", "--scenario", str(box8_scenario),
                                 "--out", str(tmp_path / "out")])
    assert code == 0, err
    assert seen == ["box8", "box8"]


def test_robot_choice_rules(box8_scenario, tmp_path):
    named = load_scenario(box8_scenario)
    assert robot_for_scenario(None, named) == named.robot
    # the same file given both ways is no conflict
    same = str(box8_scenario.parent.parent / "robots" / "box8.toml")
    assert robot_for_scenario(same, named) == named.robot
    # the fixture's "box8" is a renamed copacabana: by content the same robot, no conflict
    assert robot_for_scenario("copacabana", named) == named.robot
    with pytest.raises(ValueError, match="conflicts"):
        robot_for_scenario("planar4", named)
    # a scenario without a robot: the positional, else copacabana
    bare = tmp_path / "bare.toml"
    bare.write_text('format = "cablerobot-handling/1"\n')
    assert robot_for_scenario(None, load_scenario(bare)) == "copacabana"
    assert robot_for_scenario("planar4", load_scenario(bare)) == "planar4"
    # a bundled scenario's robot is a default the positional replaces
    assert robot_for_scenario("my.toml", load_scenario("handling_short")) == "my.toml"
    assert robot_for_scenario(None, load_scenario("handling_short")) == "copacabana"


# --------------------------------------------------------------------------- 2. --out


def _unwritable_locations(tmp_path: Path) -> list[Path]:
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    locations = [a_file / "out", a_file / "deeper" / "out"]
    if Path("/proc/self").is_dir():
        locations.append(Path("/proc/cablerobot-no-such-dir/out"))
    return locations


@pytest.mark.parametrize("command", sorted(OUT_COMMANDS))
def test_unwritable_out_is_one_line_before_any_computation(tmp_path, capsys, monkeypatch, command):
    _forbid(monkeypatch, *OUT_COMMANDS[command])
    for out in _unwritable_locations(tmp_path):
        code, stdout, err = _run(capsys, [command, "--no-progress", "--out", str(out)])
        assert code == 2 and stdout == ""
        _one_line_error(err, f"--out {out}")
        assert not out.exists()


def test_existing_read_only_out_is_refused_before_computing(tmp_path, capsys, monkeypatch):
    """A folder that exists but cannot be written (sysfs refuses new files even for root)."""
    ro = Path("/sys/kernel")
    try:
        check_out_dir(ro, force=True)
    except OSError:
        pass
    else:
        pytest.skip(f"{ro} is writable here")
    _forbid(monkeypatch, *OUT_COMMANDS["study"])
    code, _, err = _run(capsys, ["study", "--no-progress", "--force", "--out", str(ro)])
    assert code == 2
    _one_line_error(err, f"--out {ro}", "cannot write")


@pytest.mark.parametrize(
    "bad",
    [["--step", "0"], ["--payload", "-3"], ["--from", "0", "0", "nan", "0", "0", "0"], ["--eta", "2"]],
    ids=["step0", "payload-3", "nan-from", "eta2"],
)
def test_bad_argument_leaves_no_out_folder(tmp_path, capsys, bad):
    out = tmp_path / "new" / "deeper" / "out"
    code, _, err = _run(capsys, ["study", "--no-progress", *bad, "--out", str(out)])
    assert code == 2
    _one_line_error(err)
    assert not (tmp_path / "new").exists()  # neither the folder nor the parents it would have created


def test_failed_command_keeps_an_existing_empty_out_and_a_non_empty_one(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert _run(capsys, ["study", "--no-progress", "--step", "0", "--out", str(empty)])[0] == 2
    assert empty.is_dir()  # it existed before: not ours to remove
    full = tmp_path / "full"
    full.mkdir()
    (full / "keep.txt").write_text("x")
    code, _, err = _run(capsys, ["study", "--no-progress", "--out", str(full)])
    assert code == 2
    _one_line_error(err, "not empty", "--force")
    assert (full / "keep.txt").read_text() == "x"


def test_check_out_dir_leaves_nothing_behind(tmp_path):
    target = tmp_path / "a" / "b"
    assert check_out_dir(target, force=False) == target
    assert list(tmp_path.iterdir()) == []
    target.mkdir(parents=True)
    assert check_out_dir(target, force=False) == target and list(target.iterdir()) == []


# --------------------------------------------------------------------------- 3./4. pipes and OSError


def test_closed_stdout_ends_quietly(tmp_path):
    """``cablerobot kinematics ... | head``: the reader is gone before anything is written."""
    read_fd, write_fd = os.pipe()
    os.close(read_fd)  # the reader exits at once: every write gets EPIPE
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "cablerobot.cli.main", "kinematics", "copacabana",
             "--pose", "0", "0", "1", "0", "0", "0"],
            stdout=write_fd, stderr=subprocess.PIPE, timeout=120, cwd=tmp_path,
        )
    finally:
        os.close(write_fd)
    err = proc.stderr.decode()
    assert "Traceback" not in err and "BrokenPipe" not in err and "Exception ignored" not in err, err
    assert proc.returncode == 1


def test_any_oserror_is_one_line(capsys, monkeypatch):
    import cablerobot.cli.info as info

    def fail(_robot):
        raise OSError(errno.EIO, "Input/output error", "/some/disk/file.png")

    monkeypatch.setattr(info, "format_robot_summary", fail)
    code, _, err = _run(capsys, ["info"])
    assert code == 2
    _one_line_error(err, "/some/disk/file.png", "Input/output error")


# --------------------------------------------------------------------------- 5. robot options


@pytest.mark.parametrize("command", sorted(ROBOT_COMMANDS))
def test_robot_options_reach_load_robot_on_every_command(tmp_path, capsys, monkeypatch, command):
    import cablerobot.model.io as io
    from cablerobot.errors import ModelError

    seen = {}

    def fake(name, **kw):
        seen.update(name=name, **kw)
        raise ModelError("stop here")

    monkeypatch.setattr(io, "load_robot", fake)
    argv = [command, "robot.wcrfx", "--motion-pattern", "1R2T", "--cable-set", "set7",
            *ROBOT_COMMANDS[command]]
    if command != "info" and command != "kinematics":
        argv += ["--out", str(tmp_path / "out")]
    code, _, err = _run(capsys, argv)
    assert code == 2
    _one_line_error(err, "stop here")
    assert seen == {"name": "robot.wcrfx", "motion_pattern": "1R2T", "cable_set": "set7"}
    assert not (tmp_path / "out").exists()


def test_robot_help_lists_file_kinds_and_options(capsys):
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for command in ROBOT_COMMANDS:
        text = sub.choices[command].format_help()
        text = " ".join(text.split())
        for kind in (".toml", ".json", ".wcrfx", "_cables.xml", "CASPR", "--motion-pattern", "--cable-set",
                     "{3R3T,1R2T,2T,3T}"):
            assert kind in text, (command, kind)


def test_motion_pattern_on_a_bundled_robot_is_one_line(capsys):
    code, _, err = _run(capsys, ["info", "copacabana", "--motion-pattern", "3T"])
    assert code == 2
    _one_line_error(err, "motion_pattern")


def test_study_prints_robot_file_warnings_as_one_line_each(community_dir, tmp_path, capsys):
    path = community_dir / "wirex" / "COPacabana_Handling_2016.wcrfx"
    code, _, err = _run(capsys, ["study", str(path), "--from", "0", "0", "1", "0", "0", "0", "--to", "0", "0",
                                 "1.02", "0", "0", "0", "--step", "0.01", "--methods", "exact",
                                 "--no-progress", "--out", str(tmp_path / "o")])
    assert code == 0, err
    assert any("no <winch>" in w for w in _warnings(err)), err
    assert "UserWarning" not in err


def test_planar_wirex_file_with_motion_pattern_override(community_dir, capsys):
    path = community_dir / "wirex" / "2DIPAnema2.wcrfx"
    code, out, err = _run(capsys, ["info", str(path), "--motion-pattern", "1R2T"])
    assert code == 0, err
    assert "m=4 n=3 redundancy 1" in out and "1R2T" in out


# --------------------------------------------------------------------------- 6. pose plausibility


def test_large_angle_without_degrees_warns_once(capsys):
    code, out, err = _run(capsys, ["kinematics", "copacabana", "--pose", "0", "0", "1", "0", "0", "90"])
    assert code == 0 and out
    w = _warnings(err)
    assert len(w) == 1 and "gamma = 90" in w[0] and "did you mean --degrees?" in w[0], err
    assert not _errors(err)
    code, _, err = _run(capsys, ["kinematics", "copacabana", "--pose", "0", "0", "1", "0", "0", "90",
                                 "--degrees"])
    assert code == 0 and err == ""


def test_pose_outside_frame_box_warns(capsys, copacabana):
    lo, hi = (copacabana.frame_anchors.min(axis=0), copacabana.frame_anchors.max(axis=0))
    z = float(hi[2] + 0.5 * (hi[2] - lo[2]))  # half the frame height above the top anchors
    code, _, err = _run(capsys, ["kinematics", "copacabana", "--pose", "0", "0", f"{z:g}", "0", "0", "0"])
    assert code == 0
    w = _warnings(err)
    assert len(w) == 1 and "outside its frame box" in w[0], err


@pytest.mark.parametrize(
    ("robot", "pose", "degrees", "warnings_expected"),
    [
        ("copacabana", [0, 0, 1, 0, 0, 2 * np.pi], False, 0),  # 2 pi itself is fine
        ("copacabana", [0, 0, 1, 7.0, -7.0, 0], False, 2),  # one line per angle
        ("planar4", [0.1, 0.2, 90], False, 1),
        ("planar4", [0.1, 0.2, 90], True, 0),
        ("pointmass4", [0.1, 0.2, 1.5], False, 0),  # no angles at all
        ("pointmass4", [30.0, 0.2, 1.5], False, 1),  # 30 m: outside the frame
    ],
)
def test_parse_pose_warnings(robot, pose, degrees, warnings_expected, recwarn):
    r = load_robot(robot)
    out = parse_pose(pose, degrees, r)
    assert len([w for w in recwarn.list if issubclass(w.category, UserWarning)]) == warnings_expected
    expect = [np.radians(v) if degrees and k >= 3 else v for v, k in zip(pose, r.pose_indices, strict=True)]
    np.testing.assert_allclose(out, expect)


def test_parse_pose_rejects_non_finite():
    from cablerobot.errors import PoseError

    with pytest.raises(PoseError, match="z = nan"):
        parse_pose([0, 0, float("nan"), 0, 0, 0], False, load_robot("copacabana"))


# --------------------------------------------------------------------------- 7. info on other robots


def _info_rows(out: str) -> list[tuple[int, list[float]]]:
    rows = []
    for line in out.splitlines():
        m = re.match(r"\s*(\d+)\s+\S+ \|(.*)", line)
        if m:
            rows.append((int(m.group(1)), [float(x) for x in m.group(2).replace("|", " ").split()]))
    return rows


def _frame_box_line(out: str) -> dict[str, tuple[float, float]]:
    line = next(ln for ln in out.splitlines() if ln.startswith("frame box:"))
    return {a: (float(lo), float(hi)) for a, lo, hi in re.findall(r"([xyz]) \[([^,]+), ([^\]]+)\]", line)}


def _check_info(out: str, robot) -> None:
    assert f"m={robot.m} n={robot.n} redundancy {robot.m - robot.n}" in out
    rows = _info_rows(out)
    assert [k for k, _ in rows] == list(range(1, robot.m + 1))  # cables numbered from 1
    for k, values in rows:
        np.testing.assert_allclose(values[:3], robot.frame_anchors[k - 1], atol=6e-5)
    box = _frame_box_line(out)
    axes = "xy" if robot.motion_pattern in ("1R2T", "2T") else "xyz"
    assert "".join(box) == axes
    for j, a in enumerate(axes):
        col = robot.frame_anchors[:, j]
        assert box[a] == (pytest.approx(col.min(), rel=1e-5, abs=1e-9),
                          pytest.approx(col.max(), rel=1e-5, abs=1e-9))


@pytest.mark.parametrize("name", ["copacabana", "planar4", "pointmass4"])
def test_info_on_bundled_robots(capsys, name):
    code, out, err = _run(capsys, ["info", name])
    assert code == 0 and err == ""
    _check_info(out, load_robot(name))
    assert "internal (nullspace) force" in out


def test_info_on_a_wirex_file(community_dir, capsys):
    path = community_dir / "wirex" / "CoGiRo.wcrfx"
    code, out, err = _run(capsys, ["info", str(path)])
    assert code == 0, err
    with pytest.warns(UserWarning):
        robot = load_robot(path)
    _check_info(out, robot)


def test_info_on_a_robot_without_redundancy_and_per_cable_limits(tmp_path, capsys, pointmass4):
    kw = {f: getattr(pointmass4, f)[:3] for f in PER_CABLE_FIELDS}
    f_max = np.array([150.0, 175.0, 200.0])
    kw["f_max"] = f_max
    path = save_robot(pointmass4.replace(name="tri3", **kw), tmp_path / "tri3.toml")
    code, out, err = _run(capsys, ["info", str(path)])
    assert code == 0, err
    robot = load_robot(path)
    assert robot.m == robot.n == 3
    _check_info(out, robot)
    assert "no redundant cable" in out and "APC needs m > n" in out
    line = next(ln for ln in out.splitlines() if "force limit f_max" in ln)
    np.testing.assert_allclose([float(v) for v in line.split("[")[1].split("]")[0].split()], f_max)
