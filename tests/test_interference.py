"""Tests of cablerobot.analysis.interference (cable-cable, cable-platform, cable-obstacle)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.spatial.distance import cdist

from cablerobot import load_robot
from cablerobot.analysis.interference import cable_segments, check_interference, segment_distance
from cablerobot.errors import PoseError, ScenarioError
from cablerobot.kinematics.inverse import cable_geometry

HOME = np.array([0.0, 0.0, 1.2, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def copa():
    return load_robot("copacabana")


def _brute(p0, p1, q0, q1, k=2001):
    s = np.linspace(0.0, 1.0, k)[:, None]
    return cdist(p0 + s * (p1 - p0), q0 + s * (q1 - q0)).min()


# ---- segment_distance ------------------------------------------------------
def test_segment_distance_random_against_sampling():
    """Random pairs: closed form <= sampled minimum <= closed form + sampling error.

    Sampling 2001 points per segment misses the true minimum by at most half a step
    on each segment: ``(|d1| + |d2|) / (2 * 2000)``.
    """
    rng = np.random.default_rng(12)
    P = rng.normal(size=(200, 4, 3))
    d, cp, cq = segment_distance(P[:, 0], P[:, 1], P[:, 2], P[:, 3])
    assert d.shape == (200,) and cp.shape == cq.shape == (200, 3)
    np.testing.assert_allclose(d, np.linalg.norm(cp - cq, axis=-1), atol=1e-12)
    for k in range(200):
        p0, p1, q0, q1 = P[k]
        ref = _brute(p0, p1, q0, q1)
        err = (np.linalg.norm(p1 - p0) + np.linalg.norm(q1 - q0)) / 4000
        assert d[k] <= ref + 1e-12
        assert ref <= d[k] + err
        # closest points lie on their segments
        s = np.dot(cp[k] - p0, p1 - p0) / np.dot(p1 - p0, p1 - p0)
        assert -1e-12 <= s <= 1 + 1e-12
        np.testing.assert_allclose(cp[k], p0 + s * (p1 - p0), atol=1e-12)


def test_segment_distance_constructed_cases():
    # crossing (skew lines meeting)
    d, cp, cq = segment_distance([-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0])
    assert d == pytest.approx(0.0, abs=1e-15) and np.allclose(cp, 0) and np.allclose(cq, 0)
    # skew, 0.3 apart
    assert segment_distance([-1, 0, 0], [1, 0, 0], [0, -1, 0.3], [0, 1, 0.3])[0] == pytest.approx(0.3)
    # touching at an end point
    assert segment_distance([0, 0, 0], [1, 0, 0], [1, 0, 0], [1, 2, 5])[0] == pytest.approx(0.0, abs=1e-15)
    # parallel, overlapping: distance between the lines
    assert segment_distance([0, 0, 0], [2, 0, 0], [1, 0.5, 0], [3, 0.5, 0])[0] == pytest.approx(0.5)
    # parallel, anti-parallel, disjoint along the axis: end point to end point
    assert segment_distance([0, 0, 0], [1, 0, 0], [4, 1, 0], [2, 1, 0])[0] == pytest.approx(np.hypot(1, 1))
    # collinear, overlapping
    assert segment_distance([0, 0, 0], [2, 0, 0], [1, 0, 0], [3, 0, 0])[0] == pytest.approx(0.0, abs=1e-15)
    # nearly parallel (1e-9 rad): against the sampled reference
    p0, p1 = np.zeros(3), np.array([1.0, 0, 0])
    q0, q1 = np.array([0.5, 0.2, 0]), np.array([1.5, 0.2 + 1e-9, 0])
    assert segment_distance(p0, p1, q0, q1)[0] == pytest.approx(_brute(p0, p1, q0, q1), abs=1e-9)
    # degenerate: point-segment, point-point, segment-point
    assert segment_distance([0.5, 1, 0], [0.5, 1, 0], [0, 0, 0], [1, 0, 0])[0] == pytest.approx(1.0)
    assert segment_distance([0, 0, 0], [1, 0, 0], [2, 1, 0], [2, 1, 0])[0] == pytest.approx(np.hypot(1, 1))
    assert segment_distance([0, 0, 0], [0, 0, 0], [3, 4, 0], [3, 4, 0])[0] == pytest.approx(5.0)
    # 2-D input works the same
    assert segment_distance([0, 0], [1, 1], [0, 1], [1, 0])[0] == pytest.approx(0.0, abs=1e-15)


def test_segment_distance_broadcasts():
    rng = np.random.default_rng(3)
    P = rng.normal(size=(5, 7, 4, 3))
    d, _, _ = segment_distance(P[..., 0, :], P[..., 1, :], P[..., 2, :], P[..., 3, :])
    loop = [[segment_distance(*P[i, j])[0] for j in range(7)] for i in range(5)]
    assert d.shape == (5, 7)
    np.testing.assert_array_equal(d, np.array(loop))


# ---- cable_segments ------------------------------------------------------------
def test_cable_segments_span_free_length(copa):
    poses = np.array([HOME, [0.2, -0.1, 1.0, 0.05, -0.03, 0.1]])
    start, end = cable_segments(copa, poses)
    geo = cable_geometry(copa, poses)
    assert start.shape == end.shape == (2, 8, 3)
    np.testing.assert_allclose(np.linalg.norm(start - end, axis=-1), geo.free_lengths, rtol=1e-12)
    np.testing.assert_allclose((start - end) / geo.free_lengths[..., None], geo.unit_vectors, atol=1e-12)


# ---- check_interference on robots ---------------------------------------------------
def test_copacabana_home_is_free(copa):
    res = check_interference(copa, HOME)
    assert res.free.shape == () and bool(res.free)
    assert not res.platform_hits.any() and not res.cable_cable.any()
    assert 0.0 < res.min_distance < np.inf
    assert res.pair_labels.tolist()[0].startswith("cable ") and res.messages() == []
    # the smallest distance is the smallest of the pairwise ones, independently recomputed
    start, end = cable_segments(copa, HOME)
    ref = min(_brute(start[i], end[i], start[j], end[j]) for i in range(8) for j in range(i + 1, 8))
    assert res.min_distance == pytest.approx(ref, abs=5e-4)


def test_swapped_anchors_cross_with_the_right_pair(copa):
    """Swap platform anchors 1 and 4; tilt about y until cables 1 and 4 cross.

    The crossing pose is the root of the signed distance of the two cables' lines
    (triple product), found with brentq independently of the module.
    """
    pa = copa.platform_anchors.copy()
    pa[[0, 3]] = pa[[3, 0]]
    swapped = copa.replace(platform_anchors=pa)

    def signed(beta):
        s, e = cable_segments(swapped, [0, 0, 1.2, 0, beta, 0])
        n = np.cross(e[0] - s[0], e[3] - s[3])
        return n @ (s[0] - s[3]) / np.linalg.norm(n)

    beta = brentq(signed, np.radians(-5), 0.0, xtol=1e-14)
    pose = np.array([0, 0, 1.2, 0, beta, 0])
    res = check_interference(swapped, pose)
    assert not res.free
    assert res.closest_pair.tolist() == [0, 3]
    assert res.pair_labels.tolist() == ["cable 1", "cable 4"]
    assert res.min_distance < 1e-9 and res.cable_cable[0, 3] and res.cable_cable[3, 0]
    assert "cable 1 and cable 4" in res.messages()[0]
    # the unmodified robot at that pose is free, and the swapped one off the crossing too
    assert bool(check_interference(copa, pose).free)
    assert bool(check_interference(swapped, [0, 0, 1.2, 0, beta + 0.02, 0]).free)
    # a clearance larger than the distance off the crossing flags it again
    off = check_interference(swapped, [0, 0, 1.2, 0, beta + 0.02, 0])
    again = check_interference(swapped, [0, 0, 1.2, 0, beta + 0.02, 0], clearance=1.01 * off.min_distance)
    assert not again.free and again.pair_labels.tolist() == off.pair_labels.tolist()


def test_box_obstacle_on_a_cable_path(copa):
    start, end = cable_segments(copa, HOME)
    mid = 0.5 * (start[2] + end[2])  # middle of cable 3
    box = (mid - 0.01, mid + 0.01)
    res = check_interference(copa, HOME, obstacles=[box])
    assert not res.free and res.obstacle_hits.shape == (8, 1)
    assert res.obstacle_hits[2, 0] and res.obstacle_hits.sum() == 1
    assert "cable 3 meets obstacle 1" in res.messages()[0]
    # moved 5 cm off the cable along its normal: free, unless the clearance reaches it
    n = np.cross(end[2] - start[2], [0, 0, 1.0])
    n /= np.linalg.norm(n)
    far = (mid + 0.05 * n - 0.01, mid + 0.05 * n + 0.01)
    assert bool(check_interference(copa, HOME, obstacles=[far]).free)
    assert not check_interference(copa, HOME, obstacles=[far], clearance=0.06).free


def test_batch_equals_loop(copa):
    rng = np.random.default_rng(5)
    poses = np.column_stack(
        [rng.uniform(-0.4, 0.4, (6, 2)), rng.uniform(0.8, 1.6, 6), rng.uniform(-0.1, 0.1, (6, 3))]
    )
    poses = poses.reshape(2, 3, 6)
    box = ([0.5, -0.2, 0.5], [0.9, 0.2, 1.0])
    res = check_interference(copa, poses, obstacles=[box], clearance=0.01)
    assert res.free.shape == (2, 3) and res.distances.shape == (2, 3, 8, 8)
    for i in range(2):
        for j in range(3):
            one = check_interference(copa, poses[i, j], obstacles=[box], clearance=0.01)
            assert one.free == res.free[i, j]
            np.testing.assert_array_equal(one.distances, res.distances[i, j])
            np.testing.assert_array_equal(one.closest_pair, res.closest_pair[i, j])
            np.testing.assert_array_equal(one.platform_hits, res.platform_hits[i, j])
            np.testing.assert_array_equal(one.obstacle_hits, res.obstacle_hits[i, j])


def test_platform_hull_crossing_planar():
    """planar4 (1R2T, segments in z = 0): turned by pi every cable crosses the platform."""
    robot = load_robot("planar4")
    home = check_interference(robot, [0.0, 0.0, 0.0])
    assert bool(home.free) and not home.platform_hits.any()
    turned = check_interference(robot, [0.0, 0.0, np.pi])
    assert not turned.free and turned.platform_hits.all()
    assert not check_interference(robot, [0.0, 0.0, np.pi], platform=False).platform_hits.any()
    # independent check: the platform rectangle's interior holds sampled points of cable 1
    start, end = cable_segments(robot, [0.0, 0.0, np.pi])
    s = np.linspace(0, 0.999, 1000)[:, None]
    pts = start[0] + s * (end[0] - start[0])
    assert np.any((np.abs(pts[:, 0]) < 0.1 - 1e-6) & (np.abs(pts[:, 1]) < 0.05 - 1e-6))
    # a 2-D obstacle box for a planar robot spans every z
    mid = 0.5 * (start[0] + end[0])
    box2 = (mid[:2] - 0.01, mid[:2] + 0.01)
    assert check_interference(robot, [0.0, 0.0, np.pi], obstacles=[box2]).obstacle_hits[0, 0]


def test_spatial_platform_hull_crossing(copa):
    """A cable pulled through a box-shaped platform is a platform hit, the others are not."""
    # cable 5 comes from a lower frame anchor at +x; its anchor moves to a vertex on top, at -x
    pa = copa.platform_anchors.copy()
    pa[4] = [-0.1, -0.1, 0.55]
    robot = copa.replace(platform_anchors=pa)
    res = check_interference(robot, HOME)
    # cable 5 runs from a lower frame anchor to the top face: through the hull
    assert res.platform_hits[4] and res.platform_hits.sum() == 1 and not res.free
    assert "cable 5 passes through the platform" in res.messages()[0]
    # independent check by sampling: points of cable 5 inside the hull (Delaunay)
    from scipy.spatial import Delaunay

    start, end = cable_segments(robot, HOME)
    tri = Delaunay(pa + HOME[:3])
    s = np.linspace(0, 0.99, 500)[:, None]
    inside = [bool(np.any(tri.find_simplex(start[i] + s * (end[i] - start[i])) >= 0)) for i in range(8)]
    assert inside == res.platform_hits.tolist()


def test_point_mass_robots():
    robot = load_robot("pointmass4")  # 3T: all cables share the platform point
    res = check_interference(robot, [0.1, 0.0, 1.0])
    assert bool(res.free) and len(res.skipped_pairs) == 6
    assert res.min_distance == np.inf and res.closest_pair.tolist() == [-1, -1]
    assert res.pair_labels.tolist() == ["", ""]
    start, end = cable_segments(robot, [0.1, 0.0, 1.0])
    mid = 0.5 * (start[1] + end[1])
    hit = check_interference(robot, [0.1, 0.0, 1.0], obstacles=[(mid - 0.01, mid + 0.01)])
    assert hit.obstacle_hits[1, 0] and hit.obstacle_hits.sum() == 1
    # 2T: the planar robot as a point mass in the x-y plane (segments at z = 0)
    flat = load_robot("planar4").replace(motion_pattern="2T", platform_anchors=np.zeros((4, 3)))
    res2 = check_interference(flat, np.array([[0.2, 0.1], [-0.3, 0.0]]))
    assert res2.free.all() and res2.free.shape == (2,)
    s2, e2 = cable_segments(flat, [0.2, 0.1])
    assert np.all(s2[..., 2] == 0) and np.all(e2[..., 2] == 0)


def test_bad_input(copa):
    with pytest.raises(ScenarioError, match="clearance"):
        check_interference(copa, HOME, clearance=-1.0)
    with pytest.raises(ScenarioError, match="clearance"):
        check_interference(copa, HOME, clearance=float("nan"))
    with pytest.raises(ScenarioError, match=r"obstacles\[0\].*lo <= hi"):
        check_interference(copa, HOME, obstacles=[([1, 1, 1], [0, 0, 0])])
    with pytest.raises(ScenarioError, match=r"obstacles\[1\]"):
        check_interference(copa, HOME, obstacles=[([0, 0, 0], [1, 1, 1]), ([0, 0], [1, 1, 1])])
    with pytest.raises(ScenarioError, match=r"obstacles\[0\].*NaN"):
        check_interference(copa, HOME, obstacles=[([np.nan, 0, 0], [1, 1, 1])])
    with pytest.raises(PoseError):
        check_interference(copa, [0, 0, np.nan, 0, 0, 0])


def _point_segment(x, q0, q1):
    d = q1 - q0
    t = np.clip((x - q0) @ d / (d @ d), 0.0, 1.0)
    return np.linalg.norm(x - q0 - t * d)


def test_segment_distance_nearly_parallel():
    """Nearly parallel pairs (angle 1e-16..1e-4 rad, offsets 1..1e3 m).

    Reference: the segment distance as a convex 1-D minimum over ``s`` of the
    point-segment distance (scipy bounded minimisation, xatol 1e-14, plus both ends);
    stated tolerance 1e-11 times the coordinate scale.
    """
    from scipy.optimize import minimize_scalar

    rng = np.random.default_rng(7)
    for _ in range(150):
        scale = rng.choice([1.0, 1e3])
        p0 = rng.normal(size=3) * scale
        d = rng.normal(size=3)
        q0 = p0 + rng.normal(size=3) * rng.choice([1.0, 1e-3, 1e-6])
        p1 = p0 + d * rng.uniform(0.1, 2)
        q1 = q0 + (d + 10 ** rng.uniform(-16, -4) * rng.normal(size=3)) * rng.uniform(-2, 2)
        opt = minimize_scalar(
            lambda s, p0=p0, p1=p1, q0=q0, q1=q1: _point_segment(p0 + s * (p1 - p0), q0, q1),
            bounds=(0, 1),
            method="bounded",
            options={"xatol": 1e-14},
        )
        ref = min(opt.fun, _point_segment(p0, q0, q1), _point_segment(p1, q0, q1))
        assert segment_distance(p0, p1, q0, q1)[0] == pytest.approx(ref, abs=1e-11 * scale)
