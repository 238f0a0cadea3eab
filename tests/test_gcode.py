"""G-code import (cablerobot.motion.gcode): every supported word against hand-checked values."""

from __future__ import annotations

import numpy as np
import pytest

from cablerobot.motion import GcodeError, PathLimits, parse_gcode, plan_timing, read_gcode, time_path

LIM = PathLimits(v_max=0.5, a_max=2.0, j_max=40.0)
START = [0.1, 0.2, 0.3, 0.0, 0.0, 0.0]


def _timed(text, pattern="3R3T", start=START, rate=2000.0, limits=LIM, **kw):
    prog = parse_gcode(text, pattern, start=start, name="prog.nc", **kw)
    return prog, time_path(prog.path(), limits, rate)


def _one_line_error(text, pattern="3R3T", start=START, **kw) -> str:
    with pytest.raises(GcodeError) as exc:
        parse_gcode(text, pattern, start=start, name="prog.nc", **kw)
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


# -- G0 / G1, units, distance mode ------------------------------------------------------------------

def test_g0_g1_end_points_in_mm():
    prog, tr = _timed("G0 X900 Y250 Z350\nG1 X200 F6000\nG1 Y300 Z400")
    ends = np.array([m.pose[:3] for m in prog.moves])
    assert ends == pytest.approx(np.array([[0.9, 0.25, 0.35], [0.2, 0.25, 0.35], [0.2, 0.3, 0.4]]), abs=1e-15)
    assert prog.moves[0].speed is None  # rapid: the planner's v_max
    assert prog.moves[1].speed == pytest.approx(0.1)  # 6000 mm/min
    assert tr.poses[-1] == pytest.approx([0.2, 0.3, 0.4, 0, 0, 0], abs=1e-12)
    # the rapid reaches v_max, the feed moves do not exceed 0.1 m/s
    assert np.linalg.norm(tr.velocities[:, :3], axis=1).max() == pytest.approx(0.5, rel=1e-9)


def test_rapid_speed_option():
    _, tr = _timed("G0 X900", rapid_speed=0.2)
    assert np.abs(tr.velocities[:, 0]).max() == pytest.approx(0.2, rel=1e-9)


def test_first_block_sets_the_start_without_start():
    prog = parse_gcode("G0 X100 Y0 Z500\nG1 X200 F600", "3T")
    assert prog.start.tolist() == pytest.approx([0.1, 0.0, 0.5])
    assert len(prog.moves) == 1 and prog.moves[0].pose == pytest.approx([0.2, 0.0, 0.5])


def test_feed_sets_the_speed_reached_on_a_long_line():
    _, tr = _timed("G1 X1100 F3000")  # 1 m at 50 mm/s
    speed = np.abs(tr.velocities[:, 0])
    assert speed.max() == pytest.approx(0.05, rel=1e-9)
    cruise = np.mean(np.isclose(speed, 0.05, rtol=1e-9))
    assert cruise > 0.9  # most of the 20 s at the feed
    # rest to rest without reaching a_max (a_max^2 / j_max > v): T = L / v + 2 sqrt(v / j_max)
    assert tr.duration == pytest.approx(1.0 / 0.05 + 2.0 * np.sqrt(0.05 / 40.0), abs=1e-3)


def test_g20_inch_and_g21_mm():
    prog = parse_gcode("G20 G1 X1 F100\nG21 G1 X100 F600", "3T", start=[0, 0, 0])
    assert prog.moves[0].pose == pytest.approx([0.0254, 0, 0])
    assert prog.moves[0].speed == pytest.approx(100 * 0.0254 / 60)
    assert prog.moves[1].pose == pytest.approx([0.1, 0, 0])
    assert prog.moves[1].speed == pytest.approx(0.01)


def test_g90_absolute_and_g91_incremental():
    prog = parse_gcode("G91 G1 X10 Y-5 F600\nX10\nG90 X0 Y0\nG91 Z7", "3T", start=[0.1, 0.2, 0.3])
    poses = np.array([m.pose for m in prog.moves])
    want = [[0.11, 0.195, 0.3], [0.12, 0.195, 0.3], [0.0, 0.0, 0.3], [0.0, 0.0, 0.307]]
    assert poses == pytest.approx(np.array(want), abs=1e-15)


def test_abc_orientation_words_in_degrees():
    prog, tr = _timed("G1 A10 B-5 C30 F600\nG91 G1 C-10")
    assert prog.moves[0].pose[3:] == pytest.approx(np.radians([10, -5, 30]))
    assert prog.moves[1].pose[3:] == pytest.approx(np.radians([10, -5, 20]))
    assert tr.poses[-1, 3:] == pytest.approx(np.radians([10, -5, 20]), abs=1e-12)
    assert tr.poses[-1, :3] == pytest.approx(START[:3], abs=1e-15)


def test_c_is_phi_of_a_planar_robot():
    prog = parse_gcode("G1 X100 C90 F600", "1R2T", start=[0.0, 0.0, 0.0])
    assert prog.moves[0].pose == pytest.approx([0.1, 0.0, np.pi / 2])


# -- arcs ------------------------------------------------------------------------------------------

# plane -> (u axis, v axis, normal axis, offset letter for the u axis): positive rotation about the
# normal (right-handed, counter-clockwise seen from its tip) turns u into v
PLANES = {17: (0, 1, 2, "I"), 18: (2, 0, 1, "K"), 19: (1, 2, 0, "J")}
CENTRE_MM = np.array([100.0, 200.0, 300.0])
R_MM = 50.0


def _arc_block(plane, g, form):
    u, v, _, off = PLANES[plane]
    start = CENTRE_MM.copy()
    start[u] += R_MM
    end = CENTRE_MM.copy()
    end[v] += R_MM
    letters = "XYZ"
    target = f"{letters[u]}{end[u]:g} {letters[v]}{end[v]:g}"
    if form == "IJK":
        centre = f"{off}{-R_MM:g}"
    else:  # G3 quarter: minor arc (R > 0); G2 three quarters: major arc (R < 0)
        centre = f"R{R_MM if g == 3 else -R_MM:g}"
    return start * 1e-3, f"G{plane} G{g} {target} {centre} F3000"


@pytest.mark.parametrize("form", ["IJK", "R"])
@pytest.mark.parametrize("g", [2, 3])
@pytest.mark.parametrize("plane", [17, 18, 19])
def test_arcs_radius_end_point_and_direction(plane, g, form):
    start, block = _arc_block(plane, g, form)
    u, v, n, _ = PLANES[plane]
    prog, tr = _timed(block, start=[*start, 0, 0, 0])
    c, r = CENTRE_MM * 1e-3, R_MM * 1e-3
    assert np.asarray(prog.moves[0].centre) == pytest.approx(c, abs=1e-12)
    p = tr.poses[:, :3]
    rel = p - c
    radius_err = np.abs(np.hypot(rel[:, u], rel[:, v]) - r)
    assert radius_err.max() < 1e-9
    assert np.abs(rel[:, n]).max() < 1e-12  # stays in the plane
    end = c.copy()
    end[v] += r
    assert np.linalg.norm(p[-1] - end) < 1e-9
    # direction: the swept angle about the plane's normal, u -> v positive
    phi = np.unwrap(np.arctan2(rel[:, v], rel[:, u]))
    swept = phi[-1] - phi[0]
    assert swept == pytest.approx(np.pi / 2 if g == 3 else -1.5 * np.pi, abs=1e-9)
    turn = np.diff(phi)
    assert np.all(turn >= -1e-12) if g == 3 else np.all(turn <= 1e-12)
    # the speed along the arc reaches the feed and stays below it
    assert np.linalg.norm(tr.velocities[:, :3], axis=1).max() == pytest.approx(0.05, rel=1e-6)


def test_full_circle_and_helix():
    start = [0.15, 0.2, 0.3, 0, 0, 0]
    _, tr = _timed("G17 G3 X150 Y200 Z310 I-50 J0 F3000", start=start)
    rel = tr.poses[:, :3] - np.array([0.1, 0.2, 0.3])
    assert np.abs(np.hypot(rel[:, 0], rel[:, 1]) - 0.05).max() < 1e-9
    phi = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))
    assert phi[-1] - phi[0] == pytest.approx(2 * np.pi, abs=1e-9)
    # z rises linearly with the angle (helix)
    assert rel[:, 2] == pytest.approx((phi - phi[0]) / (2 * np.pi) * 0.01, abs=1e-12)


def test_arc_radius_mismatch_is_one_line():
    msg = _one_line_error("G1 X100 Y200 Z300 F600\nG2 X50.1 Y250 I0 J50", start=[0.1, 0.25, 0.3, 0, 0, 0])
    assert msg.startswith("prog.nc:2: arc start radius 50 and end radius")


def test_arc_radius_too_small_and_full_circle_with_r():
    msg = _one_line_error("G2 X200 Y200 R10 F600")
    assert msg.startswith("prog.nc:1: word 'R10'") and "smaller than half the chord" in msg
    msg = _one_line_error("G2 X100 Y200 R10 F600")
    assert msg == "prog.nc:1: word 'R10': a full circle needs I J K, not R"


def test_arc_offsets_of_the_wrong_plane():
    msg = _one_line_error("G18 G2 X150 Z300 J10 F600")
    assert msg.startswith("prog.nc:1: word 'J10' not allowed in the G18 plane")


# -- dwell, eta ------------------------------------------------------------------------------------

@pytest.mark.parametrize(("word", "seconds"), [("P500", 0.5), ("S1.5", 1.5)])
def test_g4_dwell_time(word, seconds):
    body = "G1 X200 F6000\nG1 Y300\n"
    base = plan_timing(parse_gcode(body, "3R3T", start=START).path(), LIM)
    prog = parse_gcode(body.replace("\n", f"\nG4 {word}\n", 1), "3R3T", start=START)
    assert prog.moves[1].duration == seconds
    dwelt = plan_timing(prog.path(), LIM)
    assert dwelt.duration - base.duration == pytest.approx(seconds, abs=1e-12)
    tr = time_path(prog.path(), LIM, 1000.0)
    t_rest = tr.t[np.all(np.abs(tr.poses[:, :3] - [0.2, 0.2, 0.3]) < 1e-15, axis=1)]
    assert t_rest.max() - t_rest.min() == pytest.approx(seconds, abs=1.5e-3)


def test_eta_by_comment_and_m100():
    _, tr = _timed("(ETA 0.3)\nG1 X200 F6000\nM100 P0.8\nG1 Y300\nG1 Y400 (eta=0.55)")
    on_first = tr.poses[:, 1] < 0.2 + 1e-12
    assert set(tr.eta[on_first & (tr.poses[:, 0] < 0.2 - 1e-6)]) == {0.3}
    second = (tr.poses[:, 1] > 0.2 + 1e-6) & (tr.poses[:, 1] < 0.3 - 1e-6)
    assert set(tr.eta[second]) == {0.8}
    assert tr.eta[-1] == 0.55


def test_comments_line_numbers_and_percent_are_ignored():
    prog = parse_gcode("%\nN10 G1 X200 (go) F6000 ; right\n(only a comment)\n;\n%", "3R3T", start=START)
    assert len(prog.moves) == 1 and prog.moves[0].pose[0] == pytest.approx(0.2)


def test_m2_ends_the_program():
    prog = parse_gcode("G1 X200 F6000\nM2\nG5 X1", "3R3T", start=START)
    assert len(prog.moves) == 1


# -- errors ----------------------------------------------------------------------------------------

@pytest.mark.parametrize(("line", "word"), [
    ("G5 X1", "G5"), ("T1", "T1"), ("M6", "M6"), ("G1 X1 H3", "H3"), ("G64", "G64"), ("M3 S1000", "M3"),
    ("G1 X1e3", "E3"),
])  # fmt: skip
def test_unsupported_word_is_one_line_naming_the_line(line, word):
    msg = _one_line_error(f"G1 X100 F600\n\n{line}")
    assert msg == f"prog.nc:3: unsupported word {word!r}"


@pytest.mark.parametrize("line", ["G1 X1.2.3", "G1 X", "G1 X--1", "G1 X1 #2", "1 G1 X2"])
def test_malformed_line_is_one_line(line):
    msg = _one_line_error(f"F600\n{line}")
    assert msg.startswith("prog.nc:2: malformed")


@pytest.mark.parametrize(("text", "start"), [
    ("G1 X10", "prog.nc:1: 'G1' without a feed rate F"),
    ("X10", "prog.nc:1: word 'X10' without a motion mode"),
    ("G1 X10 X20 F600", "prog.nc:1: word 'X' given twice"),
    ("G1 G2 X10 F600", "prog.nc:1: two motion/dwell words on one line"),
    ("G4", "prog.nc:1: 'G4' needs exactly one of P (ms) and S (s)"),
    ("G4 P10 X5", "prog.nc:1: word 'X5' on a G4 dwell line"),
    ("M100 P1.5", "prog.nc:1: eta in 'P1.5' must lie in [0, 1]"),
    ("(ETA x)", "prog.nc:1: malformed number in '(ETA x)'"),
    ("G1 X10 F0", "prog.nc:1: feed 'F0' must be > 0"),
    ("G1 X10 F600 (open", "prog.nc:1: unclosed comment"),
    ("G1 X10 I5 F600", "prog.nc:1: word 'I5' on a G1 line"),
])  # fmt: skip
def test_other_errors_are_one_line(text, start):
    assert _one_line_error(text).startswith(start)


def test_axes_a_robot_lacks():
    msg = _one_line_error("G1 X1 Z5 F600", "2T", start=[0.0, 0.0])
    assert msg.startswith("prog.nc:1: word 'Z5' moves an axis a 2T robot does not have")
    msg = _one_line_error("G1 X1 A5 F600", "1R2T", start=[0.0, 0.0, 0.0])
    assert msg.startswith("prog.nc:1: word 'A5'")


def test_read_gcode_names_the_file(tmp_path):
    f = tmp_path / "job.nc"
    f.write_text("G1 X100 F600\nT2\n", encoding="utf-8")
    with pytest.raises(GcodeError, match=r"job\.nc:2: unsupported word 'T2'$"):
        read_gcode(f, "3R3T", start=START)
    f.write_text("G1 X200 F6000\n", encoding="utf-8")
    assert read_gcode(f, "3R3T", start=START).moves[0].pose[0] == pytest.approx(0.2)
