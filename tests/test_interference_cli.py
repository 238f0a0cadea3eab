"""Interference per pose in ``cablerobot kinematics`` and ``cablerobot view`` (issue 12, item 3).

The cables the commands name are checked against brute force: points sampled densely along every
cable's free span (from the model's leaving point to the platform anchor), tested against the box
(inside), the platform plate (inside, in platform coordinates through scipy's rotation) and each
other (``scipy.spatial.distance.cdist``). Robot files with obstacles are written to ``tmp_path``.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.distance import cdist
from scipy.spatial.transform import Rotation
from tests.community_data import COMMUNITY as DATA

import cablerobot as cr
from cablerobot.analysis.interference import check_interference
from cablerobot.cli.main import main
from cablerobot.model.obstacles import BoxObstacle, MeshObstacle, TriangleMesh

ROOT = Path(__file__).resolve().parents[1]
MACARM = DATA / "wirex" / "MACARM.wcrfx"
POSE = np.array([0.1, -0.1, 1.2, 0.05, 0.0, 0.1])
#: samples per cable span: spacing below 2 mm on copacabana's spans (< 4 m)
SAMPLES = 2001


def _run(capsys, argv: list[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def _section(out: str) -> list[str]:
    """The findings of the interference section (after its heading and "checked:" line), stripped."""
    lines = out.splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("interference at this pose"))
    assert lines[k + 1].startswith("  checked: ")
    return [ln.strip() for ln in lines[k + 2 :] if ln.strip()]


def _spans(robot: cr.Robot, pose) -> tuple[np.ndarray, np.ndarray]:
    g = cr.cable_geometry(robot, pose)
    return g.leaving_points, g.platform_points


def _samples(start: np.ndarray, end: np.ndarray, k: int = SAMPLES) -> np.ndarray:
    t = np.linspace(0.0, 1.0, k)[:, None]
    return start + t * (end - start)


def _box(lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """The 8 corners and 12 outward triangles of a box, built here (not with the package's helper)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    V = np.array([[(hi if b else lo)[k] for k, b in enumerate(bits)] for bits in np.ndindex(2, 2, 2)])
    F = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1]]
    F += [[2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
    return V, np.array(F)


def _hit_lines(section: list[str]) -> list[str]:
    return [ln for ln in section if ln.startswith("INTERFERENCE: ")]


# --------------------------------------------------------------------------- kinematics


def test_box_on_a_cable_names_the_cable_and_the_obstacle(tmp_path, capsys) -> None:
    robot = cr.load_robot("copacabana")
    start, end = _spans(robot, POSE)
    k = 2  # cable 3: a 8 cm box around a point 40 % along its span
    c = start[k] + 0.4 * (end[k] - start[k])
    shelf = BoxObstacle("shelf", c - 0.04, c + 0.04)
    crate = MeshObstacle("crate", TriangleMesh(*_box([-0.3, -0.3, 0.0], [0.3, 0.3, 0.2])))  # on the floor
    path = cr.save_robot(robot.replace(obstacles=(crate, shelf)), tmp_path / "robot.toml")
    code, out, err = _run(capsys, ["kinematics", str(path), "--pose", *map(str, POSE)])
    assert code == 0 and err == ""  # a report: exit code 0
    section = _section(out)
    # brute force: which spans have a sample inside the box
    inside = [
        i
        for i in range(robot.m)
        if np.all(
            (_samples(start[i], end[i]) >= shelf.lo) & (_samples(start[i], end[i]) <= shelf.hi), axis=1
        ).any()
    ]
    assert inside == [k]
    assert _hit_lines(section) == ["INTERFERENCE: cable 3 meets obstacle 2 ('shelf')"]
    assert section[-1].startswith("INTERFERENCE at this pose") and "1 cable-obstacle" in section[-1]
    assert "2 obstacles" in out
    # with a clearance the box grows by it along each axis (check_interference's rule); the mesh
    # obstacle counts within the exact distance: brute force as the distance of the samples to the box
    clearance = 0.8
    argv = ["kinematics", str(path), "--pose", *map(str, POSE), "--clearance", f"{clearance}"]
    code, out, _ = _run(capsys, argv)
    named = {
        j: {int(m) for m in re.findall(rf"INTERFERENCE: cable (\d+) meets obstacle {j}", out)} for j in (1, 2)
    }
    pts = [_samples(start[i], end[i]) for i in range(robot.m)]
    grown = {
        i + 1
        for i in range(robot.m)
        if np.all((pts[i] >= shelf.lo - clearance) & (pts[i] <= shelf.hi + clearance), axis=1).any()
    }
    lo, hi = np.array([-0.3, -0.3, 0.0]), np.array([0.3, 0.3, 0.2])
    dist = [float(np.linalg.norm(np.maximum(np.maximum(lo - p, 0.0), p - hi), axis=1).min()) for p in pts]
    near = {i + 1 for i in range(robot.m) if dist[i] <= clearance}
    assert all(abs(d - clearance) > 5e-3 for d in dist)  # no case within the sampling error
    assert code == 0 and named[2] == grown and named[1] == near
    assert 1 < len(grown) and 1 < len(near) < robot.m
    assert f"(or comes within {clearance:g} m of it)" in out


def test_crossing_cables_are_named_by_pair(capsys) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        robot = cr.load_robot(str(MACARM))
    from cablerobot.viz import default_pose

    pose = default_pose(robot)  # the centre of the frame: cables 1/5, 2/6, 3/7, 4/8 cross
    code, out, _ = _run(capsys, ["kinematics", str(MACARM), "--pose", *map(str, pose)])
    assert code == 0
    named = {
        (int(a), int(b))
        for a, b in re.findall(r"INTERFERENCE: cable (\d+) and cable (\d+): 0 m \(they cross or touch\)", out)
    }
    # brute force: pairs whose sampled spans come within the sampling error (spans ~1.3 m, 2001 samples)
    start, end = _spans(robot, pose)
    pts = [_samples(start[i], end[i]) for i in range(robot.m)]
    near = {
        (i + 1, j + 1)
        for i in range(robot.m)
        for j in range(i + 1, robot.m)
        if cdist(pts[i], pts[j]).min() < 2e-3
    }
    assert named == near == {(1, 5), (2, 6), (3, 7), (4, 8)}
    first = _section(out)[0]
    res = check_interference(robot, pose)
    assert first == f"closest cables: {res.pair_labels[0]} and {res.pair_labels[1]}: 0 m"
    assert "INTERFERENCE at this pose: 4 cable pairs" in out


def test_no_interference_reports_the_closest_pair_and_its_distance(capsys) -> None:
    robot = cr.load_robot("copacabana")
    code, out, err = _run(capsys, ["kinematics", "copacabana", "--pose", *map(str, POSE)])
    assert code == 0 and err == ""
    section = _section(out)
    assert "INTERFERENCE" not in out and section[-1] == "no interference (clearance 0 m)"
    m = re.fullmatch(r"closest cables: cable (\d+) and cable (\d+): ([0-9.e+-]+) m", section[0])
    assert m, section[0]
    start, end = _spans(robot, POSE)
    pts = [_samples(start[i], end[i]) for i in range(robot.m)]
    d = np.full((robot.m, robot.m), np.inf)
    for i in range(robot.m):
        for j in range(i + 1, robot.m):
            d[i, j] = cdist(pts[i], pts[j]).min()
    i, j = np.unravel_index(np.argmin(d), d.shape)
    assert (int(m[1]), int(m[2])) == (i + 1, j + 1)
    # the sampled minimum is an upper bound, within the sample spacing of the exact one
    assert float(m[3]) <= d[i, j] + 1e-4 and d[i, j] - float(m[3]) < 2e-3
    # a clearance just above that distance turns that pair (and only pairs that close) into interference
    clearance = float(m[3]) + 1e-3
    code, out, _ = _run(
        capsys, ["kinematics", "copacabana", "--pose", *map(str, POSE), "--clearance", f"{clearance}"]
    )
    pairs = re.findall(r"INTERFERENCE: cable (\d+) and cable (\d+): \S+ m, within the clearance", out)
    assert code == 0 and (str(i + 1), str(j + 1)) in pairs
    assert all(d[int(a) - 1, int(b) - 1] <= clearance + 2e-3 for a, b in pairs)


def test_cables_through_a_platform_mesh(tmp_path, capsys) -> None:
    # a plate 1.2 m x 1.2 m x 0.2 m between the upper and lower platform anchors (z = +-0.5)
    lo, hi = np.array([-0.6, -0.6, -0.1]), np.array([0.6, 0.6, 0.1])
    robot = cr.load_robot("copacabana").replace(platform_mesh=TriangleMesh(*_box(lo, hi)))
    path = cr.save_robot(robot, tmp_path / "plate.toml")
    code, out, _ = _run(capsys, ["kinematics", str(path), "--pose", *map(str, POSE)])
    assert code == 0
    named = {int(c) for c in re.findall(r"INTERFERENCE: cable (\d+) passes through the platform mesh", out)}
    R = Rotation.from_euler("xyz", POSE[3:]).as_matrix()
    start, end = _spans(robot, POSE)
    brute = {
        i + 1
        for i in range(robot.m)
        if np.all(
            ((_samples(start[i], end[i]) - POSE[:3]) @ R > lo)
            & ((_samples(start[i], end[i]) - POSE[:3]) @ R < hi),
            axis=1,
        ).any()
    }
    assert named == brute and 0 < len(brute) < robot.m
    assert "platform mesh (12 triangles)" in out


@pytest.mark.parametrize(
    ("name", "pose", "expect"),
    [
        ("planar4", ["0", "0", "0"], "closest cables: cable "),
        (
            "pointmass4",
            ["0", "0.3", "1"],
            "closest cables: no pair checked (every pair shares an anchor point)",
        ),
    ],
)
def test_planar_and_point_mass_robots(capsys, name, pose, expect) -> None:
    code, out, err = _run(capsys, ["kinematics", name, "--pose", *pose])
    assert code == 0 and err == ""
    section = _section(out)
    assert section[0].startswith(expect) and section[-1] == "no interference (clearance 0 m)"


def test_planar_box_obstacle_and_clearance(tmp_path, capsys) -> None:
    robot = cr.load_robot("planar4")
    pose = np.array([0.1, 0.05, 0.2])
    start, end = _spans(robot, pose)
    c = 0.5 * (start[1] + end[1])  # a small box (2-D: spans every z) around the middle of cable 2
    box = BoxObstacle("post", c[:2] - 0.02, c[:2] + 0.02)
    path = cr.save_robot(robot.replace(obstacles=(box,)), tmp_path / "p.toml")
    code, out, _ = _run(capsys, ["kinematics", str(path), "--pose", *map(str, pose)])
    assert code == 0 and _hit_lines(_section(out)) == ["INTERFERENCE: cable 2 meets obstacle 1 ('post')"]


def test_bad_clearance_is_one_line(capsys) -> None:
    for value in ("-0.1", "nan"):
        code, out, err = _run(
            capsys, ["kinematics", "copacabana", "--pose", *map(str, POSE), "--clearance", value]
        )
        assert code == 2 and out == "" and err.count("\n") == 1 and "--clearance" in err


# --------------------------------------------------------------------------- view


def test_view_draws_obstacles_and_names_the_interference(tmp_path, capsys) -> None:
    pytest.importorskip("plotly", reason="the view extra (plotly) is not installed")
    from html.parser import HTMLParser

    robot = cr.load_robot("copacabana")
    start, end = _spans(robot, POSE)
    c = start[4] + 0.5 * (end[4] - start[4])
    path = cr.save_robot(
        robot.replace(obstacles=(BoxObstacle("lamp", c - 0.05, c + 0.05),)), tmp_path / "r.toml"
    )
    html, png = tmp_path / "v.html", tmp_path / "v.png"
    argv = ["view", str(path), "--pose", *map(str, POSE), "--out", str(html), "--png", str(png)]
    code, out, err = _run(capsys, argv)
    assert code == 0, err
    assert "note: INTERFERENCE (clearance 0 m): cable 5 meets obstacle 1 ('lamp')" in out
    text = html.read_text("utf-8")
    assert re.search(r'"kind":\s*"obstacle"', text) and re.search(r'"kind":\s*"interference"', text)

    class Tags(HTMLParser):
        external: list[str] = []

        def handle_starttag(self, tag: str, attrs: list) -> None:
            a = dict(attrs)
            if a.get("src") or (tag == "link" and a.get("href")):
                self.external.append(tag)

    parser = Tags()
    parser.feed(text)
    assert parser.external == []  # still self-contained
    assert png.stat().st_size > 10_000
    code, _, err = _run(capsys, [*argv[:-4], "--out", str(tmp_path / "w.html"), "--clearance", "-1"])
    assert code == 2 and "--clearance" in err and not (tmp_path / "w.html").exists()
