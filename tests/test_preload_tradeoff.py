"""Slack reserve and the preload trade-off ("what preload buys and what it costs").

The reserve is checked against a brute force that never uses the map ``G``: the cable-length
Jacobian from central finite differences of the pulley kinematics (platform displaced by a world
translation and a small world rotation), the displacement from ``K dx = dw``, and the cable
forces ``f + k dl`` scanned over many disturbance directions.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cablerobot import (
    cable_geometry,
    cable_lengths,
    cable_stiffnesses,
    gravity_wrench,
    load_robot,
    preload_forces,
    rotation_matrix,
    slack_reserve,
    stiffness_matrix,
)


def _displaced(robot, pose: np.ndarray, dx: np.ndarray) -> np.ndarray:
    """Pose moved by ``dx = [dr; dtheta]`` (world translation, world small rotation)."""
    if robot.motion_pattern == "3R3T":
        rot = Rotation.from_euler("ZYX", pose[[5, 4, 3]])
        new = Rotation.from_rotvec(dx[3:]) * rot
        return np.concatenate([pose[:3] + dx[:3], new.as_euler("ZYX")[::-1]])
    return pose + dx  # planar [x, y, phi] and point mass: rotations about z add up


def _length_jacobian(robot, pose: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """(m, n) d l / d x by central differences of the pulley kinematics."""
    J = np.empty((robot.m, robot.n))
    for j in range(robot.n):
        e = np.zeros(robot.n)
        e[j] = h
        J[:, j] = (cable_lengths(robot, _displaced(robot, pose, e))
                   - cable_lengths(robot, _displaced(robot, pose, -e))) / (2 * h)
    return J


def _force_change(robot, pose, f) -> np.ndarray:
    """(m, n) cable-force change per unit disturbance wrench, brute force."""
    K = stiffness_matrix(robot, pose, f)
    k = cable_stiffnesses(robot, cable_lengths(robot, pose), f)
    return k[:, None] * _length_jacobian(robot, pose) @ np.linalg.inv(K)


def _sphere(count: int, dim: int) -> np.ndarray:
    if dim == 2:
        a = np.linspace(0, 2 * np.pi, count, endpoint=False)
        return np.stack([np.cos(a), np.sin(a)], axis=1)
    i = np.arange(count) + 0.5
    phi = np.arccos(1 - 2 * i / count)
    theta = np.pi * (1 + 5**0.5) * i
    return np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], axis=1)


def test_euler_convention_of_the_reference():
    angles = np.array([0.1, -0.2, 0.3])
    np.testing.assert_allclose(Rotation.from_euler("ZYX", angles[::-1]).as_matrix(), rotation_matrix(angles),
                               atol=1e-14)


@pytest.mark.parametrize("name, pose, eta", [
    ("copacabana", [0.2, -0.1, 1.1, 0.05, -0.04, 0.08], 0.3),
    ("copacabana", [0.0, 0.0, 1.6, 0.0, 0.0, 0.0], 0.7),
    ("planar4", [0.1, -0.2, 0.1], 0.5),
])
def test_force_reserve_against_brute_force(name, pose, eta):
    robot = load_robot(name)
    pose = np.asarray(pose, dtype=float)
    f = preload_forces(robot, pose, gravity_wrench(robot, pose), eta).forces
    res = slack_reserve(robot, cable_geometry(robot, pose), f)
    t = [0, 1] if robot.motion_pattern == "1R2T" else [0, 1, 2]
    Gt = _force_change(robot, pose, f)[:, t]  # per newton of disturbance force, torque 0
    dirs = _sphere(20000 if len(t) == 3 else 3600, len(t))
    df = dirs @ Gt.T  # (directions, m)

    def reserve(gap):
        ratio = np.where(df < 0, gap / np.where(df < 0, -df, 1.0), np.inf)
        return ratio.min(axis=1)

    for gap, value in ((f - robot.f_min, res.force_to_f_min), (f, res.force_to_slack),
                       (robot.f_max - f, None)):
        if value is None:  # headroom to f_max: forces grow instead
            ratio = np.where(df > 0, gap / np.where(df > 0, df, 1.0), np.inf).min(axis=1)
            s, value = ratio, res.force_to_f_max
        else:
            s = reserve(gap)
        assert value > 0
        assert s.min() >= value * (1 - 1e-6)  # no sampled direction needs less
        assert s.min() <= value * 1.01  # and the sampled minimum comes close
    # the reported worst direction reaches f_min exactly with the reported magnitude
    d = res.worst_force_direction
    np.testing.assert_allclose(np.linalg.norm(d), 1.0, rtol=1e-12)
    f_new = f + res.force_to_f_min * (Gt @ d)
    assert np.min(f_new - robot.f_min) == pytest.approx(0.0, abs=1e-4 * f.max())
    assert int(np.argmin(f_new - robot.f_min)) == int(res.force_cable)
    assert np.all(f + 0.999 * res.force_to_f_min * (Gt @ dirs.T).T >= robot.f_min - 1e-9)


@pytest.mark.parametrize("cog", [None, [0.0, 0.0, -0.55], [0.1, -0.05, -0.3]])
def test_payload_reserve_against_brute_force(copacabana, cog):
    robot = copacabana
    pose = np.array([0.3, -0.3, 0.9, 0.0, 0.05, 0.1])
    f = preload_forces(robot, pose, gravity_wrench(robot, pose), 0.4).forces
    res = slack_reserve(robot, cable_geometry(robot, pose), f, payload_cog=cog)
    pc = robot.platform_cog if cog is None else cog
    # disturbance of 1 kg payload: minus the change of the wrench the cables must exert
    w1 = -(gravity_wrench(robot, pose, payload_mass=1.0, payload_cog=pc) - gravity_wrench(robot, pose))
    df = _force_change(robot, pose, f) @ w1
    for mass, floor in ((res.payload_to_f_min, robot.f_min), (res.payload_to_slack, 0.0)):
        assert np.min(f + mass * df - floor) == pytest.approx(0.0, abs=1e-4 * f.max())
        assert np.all(f + 0.99 * mass * df > floor)
    assert np.max(f + res.payload_to_f_max * df - robot.f_max) == pytest.approx(0.0, abs=1e-4 * f.max())
    assert int(np.argmin(f + res.payload_to_f_min * df - robot.f_min)) == int(res.payload_cable)


def test_reserve_edge_cases(copacabana):
    robot = copacabana
    pose = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    geo = cable_geometry(robot, pose)
    f = np.full(8, 200.0)
    f[3] = robot.f_min[3]  # a cable on the limit: no reserve to f_min, some to slack
    r = slack_reserve(robot, geo, f)
    assert r.force_to_f_min == 0.0 and r.force_to_slack > 0 and int(r.force_cable) == 3
    # batch equals loop
    poses = np.array([[0.1, 0.0, 0.8, 0, 0, 0], [0.0, 0.2, 1.4, 0.05, 0, 0]])
    forces = np.array([np.linspace(100, 400, 8), np.linspace(300, 120, 8)])
    rb = slack_reserve(robot, cable_geometry(robot, poses), forces)
    for i in range(2):
        ri = slack_reserve(robot, cable_geometry(robot, poses[i]), forces[i])
        for name in ("force_to_f_min", "force_to_slack", "payload_to_f_min", "payload_to_f_max"):
            np.testing.assert_allclose(getattr(rb, name)[i], getattr(ri, name), rtol=1e-12)
    # copacabana has cables from below: some cable loosens under a payload, the reserve is finite
    assert np.isfinite(r.payload_to_f_min) and int(r.payload_cable) >= 0
    with pytest.raises(ValueError, match="payload_cog"):
        slack_reserve(robot, geo, f, payload_cog=[0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="forces"):
        slack_reserve(robot, geo, np.full(7, 200.0))


def test_reserve_grows_with_eta_along_the_default_path():
    from cablerobot.studies.workspace import vertical_path_tradeoff

    robot = load_robot("copacabana")
    tr = vertical_path_tradeoff(robot, etas=[0.0, 0.2, 0.4, 0.6, 0.8], count=25)
    assert tr.feasible.all()
    for name in ("force_reserve", "slack_force_reserve", "payload_reserve", "slack_payload_reserve"):
        v = getattr(tr, name)
        assert np.all(np.isfinite(v)) and np.all(np.diff(v, axis=0) > 0), name
    # eta = 0 puts a cable on f_min: nothing in reserve before f_min, but some before slack
    np.testing.assert_allclose(tr.force_reserve[0], 0.0, atol=1e-6)
    assert np.all(tr.slack_force_reserve[0] > 50.0)
    # the relative gain in reserve dwarfs the relative gain in stiffness (linear cable model)
    gain_k = tr.stiffness[-1].mean() / tr.stiffness[1].mean() - 1
    gain_r = tr.payload_reserve[-1].mean() / tr.payload_reserve[1].mean() - 1
    assert gain_k < 0.05 < 1.0 < gain_r
    # what it costs: headroom to f_max shrinks
    assert np.all(np.diff(tr.force_headroom, axis=0) <= 1e-6)


# ---- along the handling trajectory, figure and report -------------------------------------------------
def test_handling_samples_follow_the_scenario(copacabana, planar4):
    from cablerobot.simulation import load_scenario
    from cablerobot.studies.handling_tradeoff import handling_samples

    sc = load_scenario(None)
    s = handling_samples(copacabana, sc, interval=0.25)
    assert s.times[0] == 0.0 and s.times[-1] == pytest.approx(sc.total_duration())
    np.testing.assert_allclose(np.diff(s.times), 0.25)
    np.testing.assert_array_equal(s.poses, sc.build_trajectory().poses(s.times))
    o = sc.object
    t = s.times
    assert np.all(s.payload_mass[t <= o.load_time] == 0.0)
    carried = (t >= o.load_time + o.load_ramp) & (t <= o.unload_time)
    np.testing.assert_allclose(s.payload_mass[carried], o.mass)
    assert np.all(s.payload_mass[t >= o.unload_time + o.unload_ramp] == 0.0)
    ramp = (t > o.load_time) & (t < o.load_time + o.load_ramp)
    assert np.all((s.payload_mass[ramp] > 0) & (s.payload_mass[ramp] < o.mass))
    np.testing.assert_array_equal(s.payload_cog, o.hook_point)
    np.testing.assert_array_equal(s.f_min, np.full(8, sc.controller.f_min))
    with pytest.raises(ValueError, match="3R3T"):
        handling_samples(planar4)
    with pytest.raises(ValueError, match="interval"):
        handling_samples(copacabana, sc, interval=0.0)


def test_handling_tradeoff_against_independent_statics(copacabana):
    from cablerobot import copper_losses
    from cablerobot.studies.handling_tradeoff import handling_samples, handling_tradeoff

    etas = [0.2, 0.5, 0.8]
    tr = handling_tradeoff(copacabana, "handling_short", etas=etas, interval=0.5)
    s = handling_samples(copacabana, "handling_short", interval=0.5)
    assert tr.feasible.all() and tr.axis_label == "time (s)"
    np.testing.assert_array_equal(tr.payload_mass, s.payload_mass)
    i = int(np.argmax(s.payload_mass))  # a pose with the object on the hook
    pose = s.poses[i]
    w = gravity_wrench(copacabana, pose, payload_mass=s.payload_mass[i], payload_cog=s.payload_cog)
    f = preload_forces(copacabana, pose, w, 0.5, f_min=s.f_min, f_max=s.f_max).forces
    assert tr.power[1, i] == pytest.approx(float(copper_losses(copacabana, f)), rel=1e-9)
    r = slack_reserve(copacabana, cable_geometry(copacabana, pose), f, payload_cog=s.payload_cog)
    assert tr.payload_reserve[1, i] == pytest.approx(float(r.payload_to_f_min), rel=1e-9)
    assert tr.force_reserve[1, i] == pytest.approx(float(r.force_to_f_min), rel=1e-9)
    # carrying the object eats reserve: at eta 0.5 the loaded poses have less than the empty ones
    loaded = s.payload_mass == s.payload_mass.max()
    assert tr.payload_reserve[1, loaded].mean() < tr.payload_reserve[1, s.payload_mass == 0].mean()
    means = np.nanmean(tr.payload_reserve, axis=1)
    assert np.all(np.diff(means) > 0)
    assert np.all(np.diff(np.nanmean(tr.power, axis=1)) > 0)
    assert np.all(np.diff(tr.energy) > 0)


def test_tradeoff_figure_and_report_numbers(tmp_path, copacabana):
    from cablerobot.studies.handling_tradeoff import handling_tradeoff
    from cablerobot.studies.reproduce import _tradeoff_comparison, _tradeoff_rows, _tradeoff_text
    from cablerobot.studies.workspace import vertical_path_tradeoff
    from cablerobot.studies.workspace_plots import plot_preload_tradeoff

    etas = [0.0, 0.2, 0.5, 0.8]
    v = vertical_path_tradeoff(copacabana, etas=etas, count=8)
    h = handling_tradeoff(copacabana, "handling_short", etas=etas, interval=1.0)
    fig = plot_preload_tradeoff([v, h], ["vertical", "handling"])
    fig.savefig(tmp_path / "t.png", dpi=60)
    assert (tmp_path / "t.png").stat().st_size > 20_000
    assert len(fig.axes) == 12
    c = _tradeoff_comparison(v, "vertical")
    k02, k08 = v.stiffness[1].mean() / 1e3, v.stiffness[3].mean() / 1e3
    assert c["stiffness_kN_per_m"] == pytest.approx([k02, k08], rel=1e-12)
    gain = v.payload_reserve[3].mean() - v.payload_reserve[1].mean()
    assert c["payload_reserve_kg_change"] == pytest.approx(gain)
    assert c["holding_power_W_change"] == pytest.approx(v.power[3].mean() - v.power[1].mean())
    usable = np.fmin(v.payload_reserve, v.payload_headroom).mean(axis=1)
    assert c["usable_payload_best"]["eta"] == etas[int(np.argmax(usable))]
    text = _tradeoff_text([c], "TABLE")
    assert f"({100 * (k08 / k02 - 1):+.1f} %)" in text
    assert f"({v.payload_reserve[3].mean() - v.payload_reserve[1].mean():+.0f} kg)" in text
    assert "stiffness gain from preload is small" in text and text.endswith("TABLE")
    rows = _tradeoff_rows(h, "handling")
    assert len(rows) == 4 and rows[0][4] == 0.0  # eta = 0: no force reserve
    with pytest.raises(ValueError, match=r"no eta = 0\.8"):
        _tradeoff_comparison(vertical_path_tradeoff(copacabana, etas=[0.2, 0.5], count=4), "v")
