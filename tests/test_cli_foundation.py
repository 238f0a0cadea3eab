"""CLI ``cablerobot info`` and ``cablerobot kinematics``: output, exit codes, one-line errors, --help."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from cablerobot.cli.main import build_parser, main


def _run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_info_copacabana(capsys):
    code, out, err = _run(capsys, ["info", "copacabana"])
    assert code == 0 and err == ""
    assert "m=8 n=6 redundancy 2" in out
    assert "motion pattern: 3R3T" in out
    assert "platform mass:  13.9 kg" in out
    assert "force limit f_min  50 N (all cables)" in out
    assert "force limit f_max  700 N (all cables)" in out
    assert "cable stiffness EA 600000 N" in out
    assert "drum radius        0.05 m" in out
    assert "gear ratio         5 " in out
    # one table row per cable with frame anchor, platform anchor and pulley radius
    rows = [l for l in out.splitlines() if re.match(r"\s+\d+\s+\S+ \|", l)]
    assert len(rows) == 8
    assert "1.9942    1.3167    2.8614" in rows[0] and "0.1431    0.2139   -0.4983" in rows[0]
    assert all("0.0350" in r for r in rows)


def test_info_defaults_to_copacabana(capsys):
    assert _run(capsys, ["info"])[1] == _run(capsys, ["info", "copacabana"])[1]


@pytest.mark.parametrize(
    ("name", "size"), [("planar4", "m=4 n=3 redundancy 1"), ("pointmass4", "m=4 n=3 redundancy 1")]
)
def test_info_other_bundled(capsys, name, size):
    code, out, _ = _run(capsys, ["info", name])
    assert code == 0 and size in out
    assert "none (standard model)" in out


def test_info_wirex_file_prints_defaults_as_one_warning_line(capsys, community_dir):
    code, out, err = _run(
        capsys, ["info", str(community_dir / "wirex" / "COPacabana_Handling_2016.wcrfx")]
    )
    assert code == 0
    assert "m=8 n=6 redundancy 2" in out
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cablerobot: warning: ") and "no <winch>" in lines[0]


def _table(out):
    """Rows of the per-cable table: 0-based row -> [length, free, wrap_deg, swivel_deg, Cx, Cy, Cz, motor]
    (the table numbers cables from 1)."""
    rows = {}
    for line in out.splitlines():
        m = re.match(r"\s*(\d+)\s+\S+ \|(.*)", line)
        if m:
            rows[int(m.group(1)) - 1] = [float(x) for x in m.group(2).replace("|", " ").split()]
    return rows


def test_kinematics_matches_wirex_reference(capsys, community_dir):
    case = json.loads((community_dir / "wirex_reference_copacabana.json").read_text())["poses"][2]
    pose = [*case["pose_xyz_m"], *case["pose_abc_deg"]]
    code, out, err = _run(capsys, ["kinematics", "copacabana", "--pose", *map(str, pose), "--degrees"])
    assert code == 0 and err == ""
    rows = _table(out)
    assert sorted(rows) == list(range(8))
    np.testing.assert_allclose([rows[i][0] for i in range(8)], case["cable_lengths_pulley_m"], atol=1e-6)
    np.testing.assert_allclose([rows[i][2] for i in range(8)], np.degrees(case["wrap_angle_rad"]), atol=1e-4)
    np.testing.assert_allclose(
        [rows[i][3] for i in range(8)], np.degrees(case["swivel_angle_rad"]), atol=1e-4
    )
    at_rows = [l.split() for l in out.splitlines() if re.match(r"(f|m)_[xyz] ", l)]
    assert [r[0] for r in at_rows] == ["f_x", "f_y", "f_z", "m_x", "m_y", "m_z"]
    AT = np.array([[float(v) for v in r[1:]] for r in at_rows])
    np.testing.assert_allclose(AT, case["structure_matrix_pulley_AT"], atol=1e-5)


def test_kinematics_standard_model_and_radians(capsys, community_dir):
    case = json.loads((community_dir / "wirex_reference_copacabana.json").read_text())["poses"][1]
    pose = [*case["pose_xyz_m"], *np.radians(case["pose_abc_deg"])]
    code, out, _ = _run(
        capsys, ["kinematics", "copacabana", "--model", "standard", "--pose", *map(str, pose)]
    )
    assert code == 0 and "standard model" in out
    rows = _table(out)
    np.testing.assert_allclose([rows[i][0] for i in range(8)], case["cable_lengths_standard_m"], atol=1e-6)
    assert all(rows[i][2] == 0.0 for i in range(8))  # no wrap in the standard model


def test_kinematics_planar_degrees_only_convert_the_angle(capsys):
    code, out, _ = _run(capsys, ["kinematics", "planar4", "--pose", "0.1", "0.2", "90", "--degrees"])
    assert code == 0
    assert "phi = 1.5708 rad (90 deg)" in out
    assert "x = 0.1 m, y = 0.2 m" in out
    assert [l.split()[0] for l in out.splitlines() if re.match(r"(f|m)_[xyz] ", l)] == ["f_x", "f_y", "m_z"]


def test_kinematics_point_mass_has_no_angles(capsys):
    code, out, _ = _run(capsys, ["kinematics", "pointmass4", "--pose", "0", "0", "1.5", "--degrees"])
    assert code == 0
    assert "z = 1.5 m" in out  # not converted from degrees
    rows = _table(out)
    assert rows[3][0] == pytest.approx(1.5)  # the floor cable from the origin


def _assert_one_line_error(err, *fragments):
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("cablerobot: warning: ")]
    assert len(lines) == 1, err
    assert lines[0].startswith("cablerobot: error: ")
    assert "Traceback" not in err
    for f in fragments:
        assert f in lines[0]


def test_bad_robot_file_exits_2_with_one_line(capsys, tmp_path):
    from cablerobot import load_robot, save_robot

    path = save_robot(load_robot("copacabana"), tmp_path / "bad.toml")
    path.write_text(path.read_text().replace("f_min = 50.0", "f_min = 900.0", 1))
    for argv in (["info", str(path)], ["kinematics", str(path), "--pose", "0", "0", "1", "0", "0", "0"]):
        code, out, err = _run(capsys, argv)
        assert code == 2 and out == ""
        _assert_one_line_error(err, str(path), "cables[0].f_min", "expected f_min < f_max")


def test_missing_file_and_unknown_robot_exit_2(capsys, tmp_path):
    code, _, err = _run(capsys, ["info", str(tmp_path / "nope.toml")])
    assert code == 2
    _assert_one_line_error(err, "cannot read file")
    code, _, err = _run(capsys, ["info", "copacabanna"])
    assert code == 2
    _assert_one_line_error(err, "unknown robot 'copacabanna'")


def test_bad_poses_exit_2(capsys, copacabana):
    code, _, err = _run(capsys, ["kinematics", "copacabana", "--pose", "0", "0", "1"])
    assert code == 2
    _assert_one_line_error(err, "--pose expects 6 numbers for robot 'copacabana' (3R3T), got 3")
    i = 4
    centre = copacabana.frame_anchors[i] + copacabana.pulley_rotations[i] @ [0.03, 0, 0]
    r = centre - copacabana.platform_anchors[i]
    code, _, err = _run(capsys, ["kinematics", "copacabana", "--pose", *map(str, r), "0", "0", "0"])
    assert code == 2
    _assert_one_line_error(err, "cable 5: platform anchor lies inside the pulley at pose")


def test_help_on_every_command(capsys):
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    commands = sorted(sub.choices)
    assert {"info", "kinematics"} <= set(commands)
    for argv in (["--help"], *([c, "--help"] for c in commands)):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 0
        assert "usage: cablerobot" in capsys.readouterr().out
