"""Geometry of the 3-D scene (``cablerobot.viz.scene``), checked against the model by independent means.

The drawn cable must end where the model says: at the platform anchor ``r + R b_i`` (recomputed here with
scipy's rotation) and at the pulley's leaving point, which must be a tangent point of the drawn pulley
circle in the plane of the swivel axis and the platform point, reached by rolling from the frame anchor
in the direction the cable comes from the winch. Checked on every robot we have (bundled and community).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from tests.community_data import COMMUNITY as DATA

import cablerobot as cr
from cablerobot.viz import build_scene, default_pose, force_scale
from cablerobot.viz.scene import cable_states, platform_outline, scene_forces

ROOT = Path(__file__).resolve().parents[1]
COMMUNITY = [
    *sorted((DATA / "wirex").glob("*.wcrfx")),
    *sorted(p.parent for p in (DATA / "caspr").glob("*/*_cables.xml")),
]
SOURCES = [*cr.bundled_robots(), *(str(p) for p in COMMUNITY)]
IDS = [Path(s).stem if "/" in s else s for s in SOURCES]


def _load(source: str) -> cr.Robot:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return cr.load_robot(source)


def _pose_near_default(robot: cr.Robot) -> np.ndarray:
    """The default pose moved a little and turned a little (a generic pose; seeded)."""
    rng = np.random.default_rng(3)
    base = default_pose(robot)
    lo, hi = robot.frame_anchors.min(axis=0), robot.frame_anchors.max(axis=0)
    size = float(np.linalg.norm(hi - lo))
    for _ in range(50):
        full = np.zeros(6)
        full[list(robot.pose_indices)] = base
        full[:3] += rng.uniform(-0.03, 0.03, 3) * size
        full[3:] += rng.uniform(-0.1, 0.1, 3)
        pose = full[list(robot.pose_indices)]
        try:
            cr.cable_geometry(robot, pose)
        except cr.PoseError:
            continue
        return pose
    return base


@pytest.mark.parametrize("source", SOURCES, ids=IDS)
def test_drawn_cables_end_where_the_model_says(source: str) -> None:
    robot = _load(source)
    pose = _pose_near_default(robot)
    scene = build_scene(robot, pose, eta=0.5)
    full = np.zeros(6)
    full[list(robot.pose_indices)] = pose
    R = Rotation.from_euler("xyz", full[3:]).as_matrix()
    scale = max(1.0, float(np.max(np.abs(robot.frame_anchors))), float(np.max(np.abs(full[:3]))))
    tol = 1e-12 * scale * 10  # a few roundings of coordinates of size `scale`
    # platform end: r + R b_i
    np.testing.assert_allclose(scene.cable_ends, full[:3] + robot.platform_anchors @ R.T, rtol=0, atol=tol)
    pulleys = {p.cable: p for p in scene.pulleys}
    assert set(pulleys) == set(np.flatnonzero(robot.pulley_radii > 0).tolist())
    for i in range(robot.m):
        C, p_i, a = scene.cable_starts[i], scene.cable_ends[i], robot.frame_anchors[i]
        if i not in pulleys:
            np.testing.assert_allclose(C, a, rtol=0, atol=tol)
            continue
        pd = pulleys[i]
        rp = robot.pulley_radii[i]
        RA = robot.pulley_rotations[i]
        z = RA[:, 2]
        np.testing.assert_allclose(pd.swivel_axis, z, atol=1e-15)
        # files give pulley frames to a few digits: the model uses them as given, so the tolerance of
        # the circle checks grows with the frame's departure from a rotation
        defect = float(np.max(np.abs(RA.T @ RA - np.eye(3))))
        tol = 1e-12 * scale * 10 + 10 * defect * (rp + float(np.linalg.norm(p_i - a)))
        # the pulley centre: r_p from the anchor, perpendicular to the swivel axis, towards the platform point
        assert abs(np.linalg.norm(pd.centre - a) - rp) <= tol
        assert abs((pd.centre - a) @ z) <= tol
        # the plane of the swivel axis and the platform point holds the centre and the leaving point
        n = np.cross(z, p_i - a)
        n /= np.linalg.norm(n)
        assert abs((pd.centre - a) @ n) <= tol and abs((C - a) @ n) <= tol
        assert abs(pd.normal @ n) == pytest.approx(1.0, abs=1e-9 + 10 * defect)
        # the leaving point is on the drawn circle, and the free cable is tangent there
        assert abs(np.linalg.norm(C - pd.centre) - rp) <= tol
        d = p_i - C
        assert abs((C - pd.centre) @ d) <= tol * max(1.0, float(np.linalg.norm(d)))
        # it is left in the direction of travel of the wrap that starts at a_i along +z
        arc = pd.arc
        np.testing.assert_allclose(arc[0], a, rtol=0, atol=tol)
        np.testing.assert_allclose(arc[-1], C, rtol=0, atol=tol)
        assert np.all(np.abs(np.linalg.norm(arc - pd.centre, axis=1) - rp) <= tol)
        if pd.wrap_angle > 1e-6:
            start = (arc[1] - arc[0]) / np.linalg.norm(arc[1] - arc[0])
            assert start @ z > 0.0  # rolls on from the winch side
            travel = np.cross(pd.normal, C - pd.centre)
            travel *= np.sign(travel @ (arc[-1] - arc[-2]))
            assert travel @ d > 0.0
        # free length plus wrapped arc is the model's cable length
        length = np.linalg.norm(d) + rp * pd.wrap_angle
        assert length == pytest.approx(float(cr.cable_lengths(robot, pose)[i]), rel=1e-12, abs=tol)
    # the drawn hull holds every platform anchor (on or inside)
    V = scene.platform_vertices
    assert all(any(np.allclose(v, q, atol=tol) for q in scene.cable_ends) for v in V)


def test_default_pose_is_home_or_the_frame_centre() -> None:
    from cablerobot.model.plausibility import frame_box

    np.testing.assert_allclose(
        default_pose(cr.load_robot("copacabana")), [0, 0, 1.5, 0, 0, 0]
    )  # paper's home
    for name in ("planar4", "pointmass4"):  # the centre of the frame anchors' box
        robot = cr.load_robot(name)
        lo, hi = frame_box(robot)
        want = np.zeros(6)
        want[:3] = 0.5 * (lo + hi)
        np.testing.assert_allclose(default_pose(robot), want[list(robot.pose_indices)], atol=1e-3)
    # a suspended robot hangs below its anchors, above the floor
    cogiro = _load(str(DATA / "wirex" / "CoGiRo.wcrfx"))
    z = default_pose(cogiro)[2]
    assert 0.0 < z < float(cogiro.frame_anchors[:, 2].min())


def test_platform_outline_of_flat_solid_and_point_platforms() -> None:
    # a rectangle 0.2 x 0.1 in a tilted plane: 4 vertices, 2 triangles of total area 0.02
    R = Rotation.from_euler("xyz", [0.3, -0.2, 0.5]).as_matrix()
    rect = np.array([[-0.1, -0.05, 0], [0.1, -0.05, 0], [0.1, 0.05, 0], [-0.1, 0.05, 0], [0, 0, 0]]) @ R.T
    V, F, outline = platform_outline(rect, 1e-9)
    area = sum(0.5 * np.linalg.norm(np.cross(V[f[1]] - V[f[0]], V[f[2]] - V[f[0]])) for f in F)
    assert len(V) == 4 and area == pytest.approx(0.02, rel=1e-12)
    assert np.sum(np.isnan(outline[:, 0])) == 4  # four edges
    # a box: 8 vertices, 12 triangles, 12 edges (face diagonals dropped), volume by the divergence theorem
    box = np.array([[x, y, z] for x in (0, 0.3) for y in (0, 0.2) for z in (0, 0.1)])
    V, F, outline = platform_outline(box, 1e-9)
    vol = abs(sum(np.dot(V[f[0]], np.cross(V[f[1]], V[f[2]])) for f in F)) / 6.0
    assert len(V) == 8 and len(F) == 12 and vol == pytest.approx(0.006, rel=1e-12)
    assert np.sum(np.isnan(outline[:, 0])) == 12
    # coincident anchors: one point
    V, F, outline = platform_outline(np.zeros((4, 3)), 1e-9)
    assert V.shape == (1, 3) and F.size == 0 and outline.size == 0


def test_force_scale_and_states() -> None:
    robot = cr.load_robot("copacabana")
    s = force_scale(robot)
    assert (s.f_min, s.f_max) == (float(robot.f_min.min()), float(robot.f_max.max()))
    pos = [p for p, _ in s.colorscale]
    assert pos[0] == 0.0 and pos[-1] == 1.0 and all(np.diff(pos) >= 0)
    # f_min and f_max sit at the ends of the viridis part
    np.testing.assert_allclose(
        s.normalize([s.f_min, s.f_max]), [s.band / (s.cmax - s.cmin), 1 - s.band / (s.cmax - s.cmin)]
    )
    f = np.full(robot.m, 300.0)
    f[2], f[5] = robot.f_min[2] - 1.0, robot.f_max[5] + 1.0
    states = cable_states(robot, f)
    assert states[2] == "slack" and states[5] == "over" and states.count("ok") == robot.m - 2
    scene = build_scene(robot, [0, 0, 1.2, 0, 0, 0], forces=f)
    assert "below f_min: cable 3" in scene.caption and "above f_max: cable 6" in scene.caption
    assert scene.feasible is False


def test_scene_forces_are_the_exact_preload_and_bad_forces_are_named() -> None:
    robot = cr.load_robot("copacabana")
    pose = np.array([0.1, -0.2, 1.2, 0.0, 0.0, 0.1])
    f, source, feasible, _ = scene_forces(robot, pose, eta=0.8)
    ref = cr.preload_forces(robot, pose, cr.gravity_wrench(robot, pose), 0.8)
    np.testing.assert_allclose(f, ref.forces, rtol=0, atol=1e-9)
    assert feasible and "0.8" in source
    with pytest.raises(cr.ScenarioError, match="8 cables, got 3"):
        scene_forces(robot, pose, forces=[1.0, 2.0, 3.0])
    with pytest.raises(cr.ScenarioError, match="cable 2"):
        scene_forces(robot, pose, forces=[1.0, np.nan, *([1.0] * 6)])
    with pytest.raises(cr.ScenarioError, match="eta"):
        scene_forces(robot, pose, eta=1.5)
    with pytest.raises(cr.PoseError):
        build_scene(robot, [0, 0, 1.2])


@pytest.mark.parametrize("source", SOURCES, ids=IDS)
def test_figure_of_every_robot_has_its_cables_and_pulleys(source: str) -> None:
    pytest.importorskip("plotly", reason="the view extra (plotly) is not installed")
    from cablerobot.viz.plotly_scene import scene_traces

    robot = _load(source)
    traces = scene_traces(build_scene(robot, eta=0.5))
    kinds = [t["meta"]["kind"] for t in traces]
    assert kinds.count("cable") == robot.m
    assert kinds.count("pulley") == kinds.count("cable_wrap") == int(np.sum(robot.pulley_radii > 0))
    assert ("platform_axis" in kinds) == (robot.motion_pattern in ("3R3T", "1R2T"))
    for t in traces:  # never a NaN in what is drawn: gaps are None
        for key in ("x", "y", "z"):
            assert all(v is None or np.isfinite(v) for v in t.get(key, []))


# ------------------------------------------------------------- obstacles, platform mesh, interference


def _obstacle_robot() -> cr.Robot:
    """copacabana with a box on cable 3, a tetrahedron obstacle and a platform mesh (a plate)."""
    from cablerobot.model.obstacles import BoxObstacle, MeshObstacle, TriangleMesh

    robot = cr.load_robot("copacabana")
    g = cr.cable_geometry(robot, OBSTACLE_POSE)
    c = g.leaving_points[2] + 0.4 * (g.platform_points[2] - g.leaving_points[2])
    tet = TriangleMesh(
        [[1.0, -1.0, 0.0], [1.4, -1.0, 0.0], [1.0, -0.6, 0.0], [1.0, -1.0, 0.5]],
        [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    )
    plate = TriangleMesh(
        [[x, y, z] for x in (-0.3, 0.3) for y in (-0.25, 0.25) for z in (-0.05, 0.05)],
        [
            [0, 1, 3],
            [0, 3, 2],
            [4, 6, 7],
            [4, 7, 5],
            [0, 4, 5],
            [0, 5, 1],
            [2, 3, 7],
            [2, 7, 6],
            [0, 2, 6],
            [0, 6, 4],
            [1, 5, 7],
            [1, 7, 3],
        ],
    )
    return robot.replace(
        obstacles=(
            BoxObstacle("shelf", c - 0.05, c + np.array([0.05, 0.06, 0.07])),
            MeshObstacle("tent", tet),
        ),
        platform_mesh=plate,
    )


OBSTACLE_POSE = np.array([0.1, -0.1, 1.2, 0.05, -0.03, 0.1])


def test_scene_and_figure_draw_obstacles_and_the_platform_mesh_where_they_are() -> None:
    pytest.importorskip("plotly", reason="the view extra (plotly) is not installed")
    from itertools import product

    from cablerobot.viz.plotly_scene import scene_traces

    robot = _obstacle_robot()
    scene = build_scene(robot, OBSTACLE_POSE, eta=0.5, clearance=0.0)
    traces = scene_traces(scene)
    obs = [t for t in traces if t["meta"]["kind"] == "obstacle"]
    assert [t["meta"]["obstacle"] for t in obs] == [1, 2]
    assert [t["meta"]["label"] for t in obs] == ["obstacle 1 ('shelf')", "obstacle 2 ('tent')"]
    box = robot.obstacles[0]
    corners = {tuple(c) for c in product(*zip(box.lo.tolist(), box.hi.tolist(), strict=True))}
    got = np.column_stack([obs[0]["x"], obs[0]["y"], obs[0]["z"]]).astype(float)
    assert {tuple(p) for p in got.tolist()} == corners and len(got) == 8
    # the 12 triangles close the box: every triangle's corners span one face (one coordinate shared)
    tri = got[np.column_stack([obs[0]["i"], obs[0]["j"], obs[0]["k"]])]
    assert len(tri) == 12 and all(np.any(np.ptp(t, axis=0) == 0.0) for t in tri)
    vol = sum(np.dot(t[0], np.cross(t[1], t[2])) for t in tri) / 6.0  # outward: positive volume
    assert vol == pytest.approx(float(np.prod(box.hi - box.lo)), rel=1e-9)
    np.testing.assert_array_equal(
        np.column_stack([obs[1]["x"], obs[1]["y"], obs[1]["z"]]), robot.obstacles[1].mesh.vertices
    )
    assert obs[0]["meta"]["hit"] and not obs[1]["meta"]["hit"]  # cable 3 meets the shelf only
    # the platform mesh at the pose: r + R v, with scipy's rotation; no hull surface besides it
    plat = [t for t in traces if t["meta"]["kind"] == "platform"]
    assert len(plat) == 1 and plat[0]["meta"]["shape"] == "mesh"
    R = Rotation.from_euler("xyz", OBSTACLE_POSE[3:]).as_matrix()
    want = OBSTACLE_POSE[:3] + robot.platform_mesh.vertices @ R.T
    np.testing.assert_allclose(np.column_stack([plat[0]["x"], plat[0]["y"], plat[0]["z"]]), want, atol=1e-12)
    np.testing.assert_array_equal(
        np.column_stack([plat[0]["i"], plat[0]["j"], plat[0]["k"]]), robot.platform_mesh.faces
    )
    # everything drawn lies in the scene's box
    for P in (got, want, robot.obstacles[1].mesh.vertices):
        assert np.all(P >= scene.lo - 1e-12) and np.all(P <= scene.hi + 1e-12)
    assert "INTERFERENCE (clearance 0 m): cable 3 meets obstacle 1 ('shelf')" in scene.caption


def test_planar_box_is_a_slab_in_the_plane() -> None:
    from cablerobot.model.obstacles import BoxObstacle

    robot = cr.load_robot("planar4").replace(obstacles=(BoxObstacle("post", [0.4, 0.4], [0.5, 0.6]),))
    scene = build_scene(robot, [0.0, 0.0, 0.0], clearance=0.0)
    (ob,) = scene.obstacles
    np.testing.assert_array_equal(ob.vertices[:, :2].min(axis=0), [0.4, 0.4])
    np.testing.assert_array_equal(ob.vertices[:, :2].max(axis=0), [0.5, 0.6])
    z = ob.vertices[:, 2]
    assert z.min() == -z.max() and 0.0 < z.max() < 0.1 * float(np.linalg.norm(scene.hi - scene.lo))
    # the cables the slab meets: brute force on samples of the spans (in the plane)
    g = cr.cable_geometry(robot, [0.0, 0.0, 0.0])
    t = np.linspace(0.0, 1.0, 2001)[:, None]
    met = [
        i
        for i in range(robot.m)
        if np.all(
            np.abs(
                g.leaving_points[i, :2]
                + t * (g.platform_points[i, :2] - g.leaving_points[i, :2])
                - [0.45, 0.5]
            )
            <= [0.05, 0.1],
            axis=1,
        ).any()
    ]
    assert scene.interference is not None and met == [1]
    assert scene.interference.obstacle_hits == ((1, 0),) and scene.interference.cables == (1,)


def test_highlighted_pair_is_the_pair_of_check_interference() -> None:
    pytest.importorskip("plotly", reason="the view extra (plotly) is not installed")
    from cablerobot.analysis.interference import check_interference
    from cablerobot.viz.plotly_scene import scene_traces

    cases = [(cr.load_robot("copacabana"), OBSTACLE_POSE, 0.2)]  # with a clearance: several pairs
    macarm = DATA / "wirex" / "MACARM.wcrfx"
    robot = _load(str(macarm))  # at its centre its cables cross: 1/5, 2/6, 3/7, 4/8
    cases.append((robot, default_pose(robot), 0.0))
    for robot, pose, clearance in cases:
        res = check_interference(robot, pose, clearance=clearance)
        scene = build_scene(robot, pose, eta=0.5, clearance=clearance)
        traces = scene_traces(scene)
        (band,) = [t for t in traces if t["meta"]["kind"] == "interference"]
        (pts,) = [t for t in traces if t["meta"]["kind"] == "interference_points"]
        pairs = band["meta"]["pairs"]
        assert pairs[0] == [int(res.closest_pair[0]) + 1, int(res.closest_pair[1]) + 1]
        want = {
            (i + 1, j + 1) for i in range(robot.m) for j in range(i + 1, robot.m) if res.cable_cable[i, j]
        }
        assert {tuple(p) for p in pairs} == want and len(want) >= 4
        d = [res.distances[a - 1, b - 1] for a, b in pairs]
        assert d == sorted(d)  # closest first
        assert sorted(band["meta"]["cables"]) == sorted({c for p in pairs for c in p})
        # two markers per pair: on the two cables (projection onto each span), as far apart as the pair
        P = np.column_stack([pts["x"], pts["y"], pts["z"]]).astype(float).reshape(-1, 2, 3)
        g = cr.cable_geometry(robot, pose)
        for (a, b), (p, q), dist in zip(pairs, P, d, strict=True):
            for i, x in ((a - 1, p), (b - 1, q)):
                s, e = g.leaving_points[i], g.platform_points[i]
                t = np.clip((x - s) @ (e - s) / ((e - s) @ (e - s)), 0.0, 1.0)
                assert np.linalg.norm(s + t * (e - s) - x) < 1e-9
            assert np.linalg.norm(p - q) == pytest.approx(dist, abs=1e-9)
        # the cables keep their force colours
        for t in traces:
            if t["meta"]["kind"] == "cable":
                assert t["line"]["color"][0] == pytest.approx(scene.forces[t["meta"]["cable"] - 1])
        a, b = res.pair_labels
        assert f"{a} and {b} at" in scene.caption.splitlines()[-1]


def test_without_clearance_nothing_is_checked_and_a_free_pose_has_no_marks() -> None:
    pytest.importorskip("plotly", reason="the view extra (plotly) is not installed")
    from cablerobot.viz.plotly_scene import scene_traces

    robot = cr.load_robot("copacabana")
    plain = build_scene(robot, OBSTACLE_POSE, eta=0.5)
    assert plain.interference is None and "interference" not in plain.caption
    kinds = {t["meta"]["kind"] for t in scene_traces(plain)}
    assert not kinds & {"interference", "interference_points", "closest_points", "obstacle"}
    free = build_scene(robot, OBSTACLE_POSE, eta=0.5, clearance=0.0)
    kinds = [t["meta"]["kind"] for t in scene_traces(free)]
    assert "interference" not in kinds and kinds.count("closest_points") == 1
    assert free.caption.splitlines()[-1].startswith("no interference (clearance 0 m); closest cables: cable ")


def test_png_draws_obstacles_platform_mesh_and_interference(tmp_path) -> None:
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import to_rgb
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from cablerobot.viz.png import save_png, scene_axes
    from cablerobot.viz.scene import INTERFERENCE_COLOR, OBSTACLE_COLOR

    robot = _obstacle_robot()
    scene = build_scene(robot, OBSTACLE_POSE, eta=0.5, clearance=0.0)
    fig = plt.figure()
    try:
        ax = fig.add_subplot(projection="3d")
        scene_axes(ax, scene)
        faces = [c for c in ax.collections if isinstance(c, Poly3DCollection)]
        colours = [tuple(np.round(c.get_facecolor()[0][:3], 6)) for c in faces]
        # the met shelf in the interference colour, the tent in the obstacle colour
        assert colours.count(tuple(np.round(to_rgb(INTERFERENCE_COLOR), 6))) == 1
        assert colours.count(tuple(np.round(to_rgb(OBSTACLE_COLOR), 6))) == 1
        sizes = sorted(len(c.get_facecolor()) for c in faces)
        assert sizes.count(12) >= 2 and 4 in sizes  # box and plate (12 triangles each), tetrahedron (4)
    finally:
        plt.close(fig)
    out = save_png(scene, tmp_path / "obstacles.png")
    import matplotlib.image as mpimg

    img = mpimg.imread(out)[..., :3]
    assert float(np.std(img.mean(axis=2))) > 0.05
