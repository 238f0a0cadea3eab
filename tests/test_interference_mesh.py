"""Obstacles and platform meshes in the robot file; interference against triangle meshes (issue 12 item 3).

References are independent of the module: the slab test of axis-aligned boxes, scipy's convex
hull, trimesh's closest points (``trimesh.triangles.closest_point``) on densely sampled cable
points, and constructed geometry.
"""

from __future__ import annotations

import copy
import json
import re
import sys

import numpy as np
import pytest
import tomli_w

from cablerobot import ModelError, load_robot, save_robot
from cablerobot.analysis.interference import (
    cable_segments,
    check_interference,
    segment_triangle_distance,
    segment_triangle_intersection,
)
from cablerobot.model.obstacles import BoxObstacle, MeshObstacle, TriangleMesh
from cablerobot.model.schema import robot_to_dict

trimesh = pytest.importorskip("trimesh")

HOME = np.array([0.0, 0.0, 1.2, 0.0, 0.0, 0.0])
LO, HI = np.array([0.3, -0.4, 0.6]), np.array([1.2, 0.4, 1.6])
#: regular tetrahedron's corners (unit edge scale) and outward faces
TET_V = np.array([[1.0, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / np.sqrt(8)
TET_F = np.array([[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]])


@pytest.fixture(scope="module")
def copa():
    return load_robot("copacabana")


def _box_mesh(lo, hi) -> TriangleMesh:
    box = trimesh.creation.box(bounds=[lo, hi])
    return TriangleMesh(box.vertices, box.faces)


def _random_poses(rng, k, angle=0.2):
    return np.column_stack(
        [rng.uniform(-0.5, 0.5, (k, 2)), rng.uniform(0.5, 1.8, k), rng.uniform(-angle, angle, (k, 3))]
    )


def _sampled_distance(start, end, mesh: TriangleMesh, k=801):
    """Distance of each segment (N, 3) to the mesh from ``k`` points along it (trimesh closest points)."""
    s = np.linspace(0.0, 1.0, k)[:, None]
    out = []
    for a, b in zip(start.reshape(-1, 3), end.reshape(-1, 3), strict=True):
        pts = a + s * (b - a)
        tri = np.broadcast_to(mesh.triangles[None], (k, *mesh.triangles.shape)).reshape(-1, 3, 3)
        cp = trimesh.triangles.closest_point(tri, np.repeat(pts, len(mesh.triangles), axis=0))
        d = np.linalg.norm(cp - np.repeat(pts, len(mesh.triangles), axis=0), axis=-1)
        out.append(d.min())
    return np.array(out).reshape(start.shape[:-1])


# ---- segment-triangle primitives --------------------------------------------------------------
def test_segment_triangle_intersection_constructed():
    tri = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    hit, t, par = segment_triangle_intersection([0.25, 0.25, -1], [0.25, 0.25, 3], tri)
    assert hit and t == pytest.approx(0.25) and not par
    # misses beside the hypotenuse, stops short, lies in the plane (parallel: never a hit here)
    assert not segment_triangle_intersection([0.6, 0.6, -1], [0.6, 0.6, 1], tri)[0]
    assert not segment_triangle_intersection([0.2, 0.2, -1], [0.2, 0.2, -0.01], tri)[0]
    hit, _, par = segment_triangle_intersection([-1, 0.2, 0], [2, 0.2, 0], tri)
    assert not hit and par
    # closed triangle: through a corner and along an edge's normal through the edge
    assert segment_triangle_intersection([0, 0, 1], [0, 0, -1], tri)[0]
    assert segment_triangle_intersection([0.5, 0.5, 1], [0.5, 0.5, -1], tri)[0]
    # batched and broadcast: (5, 1) segments x (2,) triangles
    tris = np.stack([tri, tri + np.array([0.0, 0, 1])])
    z0 = np.linspace(-0.5, 1.5, 5)[:, None, None] * [0, 0, 1] + [0.1, 0.1, 0]
    hit, t, _ = segment_triangle_intersection(z0, z0 + np.array([0.0, 0, 0.2]), tris)
    assert hit.shape == (5, 2)
    assert hit.tolist() == [[False, False], [True, False], [False, False], [False, True], [False, False]]


def test_segment_triangle_distance_against_sampling():
    """Random segments and triangles: exact distance <= sampled minimum <= exact + half a sampling step.

    Reference: trimesh's point-triangle closest points at 2001 points along the segment (the
    point-triangle distance is 1-Lipschitz along the segment, so sampling overestimates by at
    most half a step).
    """
    rng = np.random.default_rng(21)
    n = 150
    p0, p1 = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    tri = rng.normal(size=(n, 3, 3)) + rng.normal(scale=0.7, size=(n, 1, 3))
    d = segment_triangle_distance(p0, p1, tri)
    s = np.linspace(0, 1, 2001)[:, None]
    n_zero = 0
    for k in range(n):
        pts = p0[k] + s * (p1[k] - p0[k])
        cp = trimesh.triangles.closest_point(np.repeat(tri[k][None], len(pts), axis=0), pts)
        ref = np.linalg.norm(cp - pts, axis=-1).min()
        step = np.linalg.norm(p1[k] - p0[k]) / 2000
        assert d[k] <= ref + 1e-9
        assert ref <= d[k] + step / 2 + 1e-9
        n_zero += d[k] == 0.0
    assert 5 < n_zero < n - 5  # both intersecting and separate pairs were tested


# ---- mesh obstacles --------------------------------------------------------------------------------
def test_mesh_box_gives_the_box_hits(copa):
    """A box as a 12-triangle mesh: the same hits as the axis-aligned box on random poses.

    With a clearance ``c`` the box test inflates each axis by ``c`` (conservative) while the mesh
    uses the exact distance: box(c / sqrt 3) <= mesh(c) <= box(c), hit for hit.
    """
    rng = np.random.default_rng(4)
    poses = _random_poses(rng, 400)
    mesh = MeshObstacle("crate", _box_mesh(LO, HI))
    box = check_interference(copa, poses, platform=False, obstacles=[(LO, HI)]).obstacle_hits[..., 0]
    msh = check_interference(copa, poses, platform=False, obstacles=[mesh]).obstacle_hits[..., 0]
    assert 0.05 < box.mean() < 0.95
    np.testing.assert_array_equal(msh, box)
    c = 0.08
    outer = check_interference(copa, poses, platform=False, obstacles=[(LO, HI)], clearance=c)
    inner = check_interference(copa, poses, platform=False, obstacles=[(LO, HI)], clearance=c / np.sqrt(3))
    mc = check_interference(copa, poses, platform=False, obstacles=[mesh], clearance=c).obstacle_hits[..., 0]
    assert np.all(inner.obstacle_hits[..., 0] <= mc) and np.all(mc <= outer.obstacle_hits[..., 0])
    assert mc.sum() > box.sum()


def test_mesh_clearance_against_sampled_distance(copa):
    """Clearance hits = (trimesh-sampled distance <= c) where that distance is not within its error of c."""
    rng = np.random.default_rng(8)
    poses = _random_poses(rng, 12)
    mesh = _box_mesh(LO, HI)
    start, end = cable_segments(copa, poses)
    ref = _sampled_distance(start, end, mesh)
    err = np.linalg.norm(end - start, axis=-1) / 800 / 2  # half a sampling step
    for c in (0.02, 0.1, 0.3):
        hits = check_interference(copa, poses, platform=False, obstacles=[mesh], clearance=c).obstacle_hits[
            ..., 0
        ]
        sure = np.abs(ref - c) > err + 1e-9
        assert sure.mean() > 0.9
        np.testing.assert_array_equal(hits[sure], (ref <= c)[sure])
        assert ((ref <= c) & sure).any() and ((ref > c) & sure).any()


def test_cable_through_a_tetrahedron(copa):
    """A 2 cm tetrahedron on the middle of cable 3: only cable 3 meets it; 5 cm aside it is free."""
    start, end = cable_segments(copa, HOME)
    mid = 0.5 * (start[2] + end[2])
    tet = MeshObstacle("tet", TriangleMesh(mid + 0.02 * TET_V, TET_F))
    res = check_interference(copa, HOME, obstacles=[tet], platform=False)
    assert res.obstacle_hits[:, 0].tolist() == [i == 2 for i in range(8)]
    assert not res.free and "cable 3 meets obstacle 1 ('tet')" in res.messages()[0]
    assert res.obstacle_labels == ("obstacle 1 ('tet')",)
    # moved 5 cm along the cable's normal: free; a clearance beyond the true distance flags it again
    n = np.cross(end[2] - start[2], [0, 0, 1.0])
    n /= np.linalg.norm(n)
    aside = TriangleMesh(mid + 0.05 * n + 0.02 * TET_V, TET_F)
    assert bool(check_interference(copa, HOME, obstacles=[aside], platform=False).free)
    dist = _sampled_distance(start[2], end[2], aside)
    assert 0.03 < dist < 0.05
    assert check_interference(copa, HOME, obstacles=[aside], clearance=dist + 1e-3).obstacle_hits[2, 0]
    assert not check_interference(copa, HOME, obstacles=[aside], clearance=dist - 1e-3).obstacle_hits[2, 0]
    # a cable wholly inside a closed mesh crosses no triangle, yet meets it
    hull = np.vstack([start[2], end[2]])
    big = TriangleMesh(hull.mean(axis=0) + 10 * TET_V * np.ptp(hull, axis=0).max(), TET_F)
    assert check_interference(copa, HOME, obstacles=[big], platform=False).obstacle_hits[2, 0]


def test_robot_obstacles_are_the_default(copa):
    start, end = cable_segments(copa, HOME)
    mid = 0.5 * (start[2] + end[2])
    robot = copa.replace(
        obstacles=(BoxObstacle("b", mid - 0.01, mid + 0.01), MeshObstacle("m", _box_mesh(LO, HI)))
    )
    own = check_interference(robot, HOME)
    assert own.obstacle_hits.shape == (8, 2) and own.obstacle_hits[2, 0]
    assert own.obstacle_labels == ("obstacle 1 ('b')", "obstacle 2 ('m')")
    np.testing.assert_array_equal(
        own.obstacle_hits[:, 1], check_interference(copa, HOME, obstacles=[(LO, HI)]).obstacle_hits[:, 0]
    )
    assert check_interference(robot, HOME, obstacles=()).obstacle_hits.shape == (8, 0)
    assert robot.select_cables([0, 1, 2, 3, 4, 5]).obstacles == robot.obstacles


def test_mesh_obstacle_speed_for_a_workspace_chunk(copa):
    """4096 poses x 8 cables x a 12-triangle box, with and without clearance, well under a second."""
    import time

    poses = _random_poses(np.random.default_rng(0), 4096)
    mesh = MeshObstacle("crate", _box_mesh(LO, HI))
    for c in (0.0, 0.05):
        t0 = time.perf_counter()
        check_interference(copa, poses, obstacles=[mesh], platform=False, clearance=c)
        assert time.perf_counter() - t0 < 1.5  # measured ~0.1 s; loose for loaded CI machines


# ---- platform mesh -------------------------------------------------------------------------------
def test_platform_mesh_hull_equals_hull_test(copa):
    """platform_mesh = convex hull of the anchors: the same platform hits as the hull test."""
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng(1)
    poses = _random_poses(rng, 1500, angle=1.2)
    hull = ConvexHull(copa.platform_anchors)
    robot = copa.replace(platform_mesh=TriangleMesh(copa.platform_anchors, hull.simplices))
    ref = check_interference(copa, poses, obstacles=()).platform_hits
    got = check_interference(robot, poses, obstacles=()).platform_hits
    assert 0.01 < ref.mean() < 0.5
    np.testing.assert_array_equal(got, ref)
    # the constructed crossing of test_interference: cable 5's anchor on top at -x
    pa = copa.platform_anchors.copy()
    pa[4] = [-0.1, -0.1, 0.55]
    moved = copa.replace(platform_anchors=pa)
    moved = moved.replace(platform_mesh=TriangleMesh(pa, ConvexHull(pa).simplices))
    res = check_interference(moved, HOME)
    assert res.platform_hits.tolist() == [i == 4 for i in range(8)]
    assert "cable 5 passes through the platform" in res.messages()[0]


def test_platform_mesh_anchor_inside(copa):
    """Cable 1's anchor inside a small cube: leaving it is no hit; a second cube on its way is."""
    b = copa.platform_anchors[0]
    start, end = cable_segments(copa, HOME)
    u = (start[0] - end[0]) / np.linalg.norm(start[0] - end[0])  # world = platform axes at HOME
    cube = trimesh.creation.box(bounds=[b - 0.02, b + 0.02])
    ahead = trimesh.creation.box(bounds=[b + 0.2 * u - 0.02, b + 0.2 * u + 0.02])
    one = copa.replace(platform_mesh=TriangleMesh(cube.vertices, cube.faces))
    assert not check_interference(one, HOME).platform_hits.any()
    both = trimesh.util.concatenate([cube, ahead])
    two = copa.replace(platform_mesh=TriangleMesh(both.vertices, both.faces))
    hits = check_interference(two, HOME).platform_hits
    # independent: sampled points of each cable inside the cube ahead (axis-aligned at HOME)
    s = np.linspace(0, 1, 2001)[:, None]
    lo, hi = b + 0.2 * u - 0.02 + HOME[:3], b + 0.2 * u + 0.02 + HOME[:3]
    ref = [
        bool(np.any(np.all((p >= lo) & (p <= hi), axis=-1)))
        for p in start[:, None] + s * (end - start)[:, None]
    ]
    assert ref[0] and hits.tolist() == ref


# ---- robot files -----------------------------------------------------------------------------------
@pytest.fixture
def robot_dir(tmp_path):
    """A folder with two STL files (generated with trimesh) and a copacabana file using them."""
    (tmp_path / "meshes").mkdir()
    trimesh.creation.box(bounds=[LO, HI]).export(tmp_path / "meshes" / "crate.stl")
    trimesh.creation.box(extents=[0.3, 0.45, 1.0]).export(tmp_path / "meshes" / "platform.stl")
    d = robot_to_dict(load_robot("copacabana"))
    d["obstacles"] = [
        {"name": "table", "box": {"lo": [-1.0, -1.0, 0.0], "hi": [1.0, 1.0, 0.3]}},
        {"name": "crate", "mesh": "meshes/crate.stl", "scale": 1.0, "offset": [0.0, 0.0, 0.01]},
        {"name": "tet", "vertices": (0.1 * TET_V + [0, 0, 2]).tolist(), "faces": TET_F.tolist()},
    ]
    d["platform"]["mesh"] = "meshes/platform.stl"
    (tmp_path / "robot.toml").write_text(tomli_w.dumps(d), "utf-8")
    return tmp_path


def test_file_obstacles_and_platform_mesh(robot_dir, monkeypatch):
    monkeypatch.chdir(robot_dir.parent)  # relative mesh paths are relative to the file, not the cwd
    robot = load_robot(robot_dir / "robot.toml")
    table, crate, tet = robot.obstacles
    assert isinstance(table, BoxObstacle) and table.hi.tolist() == [1.0, 1.0, 0.3]
    assert isinstance(crate, MeshObstacle) and crate.mesh.path == str(robot_dir / "meshes" / "crate.stl")
    np.testing.assert_allclose(crate.mesh.vertices.min(axis=0), LO + np.array([0.0, 0, 0.01]), atol=1e-12)
    assert isinstance(tet, MeshObstacle) and tet.mesh.path is None and tet.mesh.faces.shape == (4, 3)
    assert robot.platform_mesh is not None and len(robot.platform_mesh.faces) == 12
    np.testing.assert_allclose(np.ptp(robot.platform_mesh.vertices, axis=0), [0.3, 0.45, 1.0])
    res = check_interference(robot, HOME)
    assert res.obstacle_hits.shape == (8, 3)
    assert res.obstacle_labels == ("obstacle 1 ('table')", "obstacle 2 ('crate')", "obstacle 3 ('tet')")


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_round_trip_with_meshes(robot_dir, tmp_path_factory, suffix):
    robot = load_robot(robot_dir / "robot.toml")
    out = tmp_path_factory.mktemp("elsewhere") / "sub"
    out.mkdir()
    path = save_robot(robot, out / f"r{suffix}")
    again = load_robot(path)
    assert (
        again == robot and again.obstacles == robot.obstacles and again.platform_mesh == robot.platform_mesh
    )
    data = json.loads(path.read_text()) if suffix == ".json" else robot_to_dict(again, base_dir=out)
    crate = data["obstacles"][1]
    assert not crate["mesh"].startswith("/") and crate["mesh"].endswith("meshes/crate.stl")  # relative
    assert "vertices" in data["obstacles"][2]  # no file: inline
    # a mesh built in code (no file) is written inline, vertices and faces
    inline = robot.replace(
        platform_mesh=TriangleMesh(robot.platform_mesh.vertices, robot.platform_mesh.faces)
    )
    p2 = save_robot(inline, out / f"inline{suffix}")
    back = load_robot(p2)
    assert back == inline and back.platform_mesh.path is None
    np.testing.assert_array_equal(back.platform_mesh.vertices, robot.platform_mesh.vertices)
    # a different obstacle or mesh makes a different robot
    assert robot != robot.replace(obstacles=robot.obstacles[:2])
    assert robot != robot.replace(platform_mesh=None)


def test_planar_boxes_are_2d_and_span_z(tmp_path):
    planar = load_robot("planar4")
    s0, e0 = cable_segments(planar, [0.0, 0.0, 0.0])
    mid = 0.5 * (s0[0, :2] + e0[0, :2])  # on cable 1
    lo, hi = (mid - 0.02).tolist(), (mid + 0.02).tolist()
    d = robot_to_dict(planar)
    d["obstacles"] = [{"box": {"lo": lo, "hi": hi}}]
    path = tmp_path / "p.json"
    path.write_text(json.dumps(d), "utf-8")
    robot = load_robot(path)
    (box,) = robot.obstacles
    assert box.name == "1" and box.lo.shape == (2,)
    assert load_robot(save_robot(robot, tmp_path / "p2.toml")) == robot
    start, end = cable_segments(robot, [0.0, 0.0, 0.0])
    res = check_interference(robot, [0.0, 0.0, 0.0])
    samples = start[:, None] + np.linspace(0, 1, 2001)[:, None] * (end - start)[:, None]
    ref = [bool(np.any(np.all((p[:, :2] >= lo) & (p[:, :2] <= hi), axis=-1))) for p in samples]
    assert res.obstacle_hits[:, 0].tolist() == ref and ref[0]
    assert "meets obstacle 1" in res.messages()[0]


# ---- bad input names file and field -------------------------------------------------------------
def _expect(tmp_path, data, pattern, suffix=".toml"):
    path = tmp_path / f"bad{suffix}"
    path.write_text(tomli_w.dumps(data) if suffix == ".toml" else json.dumps(data), "utf-8")
    with pytest.raises(ModelError, match=re.escape(str(path)) + ": " + pattern):
        load_robot(path)


@pytest.mark.parametrize(
    ("obstacle", "expect"),
    [
        (
            {"box": {"lo": [0.0, 0.0], "hi": [1.0, 1.0, 1.0]}},
            r"obstacles\[1\]\.box\.lo: expected a vector of 3 numbers, got 2",
        ),
        (
            {"box": {"lo": [0.0, 0.0, 0.0], "hi": [1.0, 1.0, float("inf")]}},
            r"obstacles\[1\]\.box\.hi\[2\]: Input should be a finite number",
        ),
        (
            {"box": {"lo": [0.0, 2.0, 0.0], "hi": [1.0, 1.0, 1.0]}},
            r"obstacles\[1\]\.box: expected lo <= hi in every axis",
        ),
        ({"box": {"lo": [0.0, 0.0, 0.0]}}, r"obstacles\[1\]\.box\.hi: Field required"),
        (
            {"name": "x"},
            r"obstacles\[1\]: expected exactly one of box, mesh, or vertices and faces, got none",
        ),
        (
            {"box": {"lo": [0.0] * 3, "hi": [1.0] * 3}, "mesh": "a.stl"},
            r"obstacles\[1\]: expected exactly one of .* got box and mesh",
        ),
        (
            {"box": {"lo": [0.0] * 3, "hi": [1.0] * 3}, "scale": 2.0},
            r"obstacles\[1\]\.scale: applies to mesh obstacles only",
        ),
        (
            {"vertices": [[0.0, 0, 0], [1.0, 0, 0], [0.0, 1, 0]]},
            r"obstacles\[1\]\.faces: field required with vertices",
        ),
        (
            {"vertices": [[0.0, 0, 0], [1.0, 0, 0], [0.0, 1, 0]], "faces": [[0, 1, 3]]},
            r"obstacles\[1\]\.faces\[0\]: expected vertex indices in \[0, 3\), got 3",
        ),
        (
            {"vertices": [[0.0, 0, 0], [1.0, 0], [0.0, 1, 0]], "faces": [[0, 1, 2]]},
            r"obstacles\[1\]\.vertices\[1\]: expected a vector of 3 numbers, got 2",
        ),
        ({"vertices": [], "faces": []}, r"obstacles\[1\]\.faces: expected at least one triangle, got none"),
        (
            {"mesh": "a.stl", "offset": [0.0, 0.0]},
            r"obstacles\[1\]\.offset: expected a vector of 3 numbers, got 2",
        ),
        ({"mesh": "a.stl", "scale": -1.0}, r"obstacles\[1\]\.scale: Input should be greater than 0"),
        (
            {"box": {"lo": [0.0] * 3, "hi": [1.0] * 3}, "colour": "red"},
            r"obstacles\[1\]\.colour: Extra inputs are not permitted",
        ),
    ],
)
def test_bad_obstacle_fields(tmp_path, obstacle, expect):
    d = robot_to_dict(load_robot("copacabana"))
    d["obstacles"] = [{"name": "ok", "box": {"lo": [0.0] * 3, "hi": [1.0] * 3}}, obstacle]
    _expect(tmp_path, d, expect)


def test_duplicate_obstacle_names(tmp_path):
    d = robot_to_dict(load_robot("copacabana"))
    d["obstacles"] = [{"name": "a", "box": {"lo": [0.0] * 3, "hi": [1.0] * 3}}] * 2
    _expect(tmp_path, d, r"obstacles: obstacle names must be unique, 'a' appears twice")


def test_mesh_file_errors(tmp_path, monkeypatch):
    base = robot_to_dict(load_robot("copacabana"))
    # missing file: names the robot file, the field and the mesh path (resolved next to the robot file)
    d = copy.deepcopy(base)
    d["obstacles"] = [{"name": "m", "mesh": "nowhere/crate.stl"}]
    missing = re.escape(str(tmp_path / "nowhere" / "crate.stl"))
    _expect(tmp_path, d, rf"obstacles\[0\]\.mesh: mesh file '{missing}' not found")
    d = copy.deepcopy(base)
    d["platform"]["mesh"] = "plate.stl"
    _expect(tmp_path, d, r"platform\.mesh: mesh file '.*plate\.stl' not found")
    # unreadable and empty files (a binary STL of 0 triangles; garbage bytes read as no triangle too)
    (tmp_path / "bad.ply").write_bytes(
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n"
    )
    d = copy.deepcopy(base)
    d["obstacles"] = [{"name": "m", "mesh": "bad.ply"}]
    _expect(tmp_path, d, r"obstacles\[0\]\.mesh: cannot read mesh file '.*bad\.ply': ")
    (tmp_path / "empty.stl").write_bytes(b"\0" * 80 + (0).to_bytes(4, "little"))
    (tmp_path / "garbage.stl").write_bytes(b"\x00\x01 this is no mesh")
    for name in ("empty.stl", "garbage.stl"):
        d["obstacles"] = [{"name": "m", "mesh": name}]
        _expect(tmp_path, d, rf"obstacles\[0\]\.mesh: mesh file '.*{name}' holds no triangle \(empty mesh\)")
    # trimesh missing: the extra is named
    trimesh.creation.box().export(tmp_path / "ok.stl")
    d["obstacles"] = [{"name": "m", "mesh": "ok.stl"}]
    monkeypatch.setitem(sys.modules, "trimesh", None)
    _expect(
        tmp_path,
        d,
        r"obstacles\[0\]\.mesh: reading mesh file '.*ok\.stl' needs trimesh: .*cablerobot\[mesh\]",
    )


def test_mesh_in_millimetres_warns(tmp_path):
    trimesh.creation.box(extents=[300.0, 450.0, 1000.0]).export(tmp_path / "plate_mm.stl")
    d = robot_to_dict(load_robot("copacabana"))
    d["platform"]["mesh"] = "plate_mm.stl"
    path = tmp_path / "mm.toml"
    path.write_text(tomli_w.dumps(d), "utf-8")
    with pytest.warns(
        UserWarning, match=r"platform\.mesh: the mesh spans .* mm instead of m\? \(scale = 0\.001\)"
    ):
        load_robot(path)
    d["platform"]["mesh_scale"] = 0.001
    path.write_text(tomli_w.dumps(d), "utf-8")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robot = load_robot(path)
    np.testing.assert_allclose(np.ptp(robot.platform_mesh.vertices, axis=0), [0.3, 0.45, 1.0])
