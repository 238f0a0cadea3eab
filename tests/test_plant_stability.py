"""The plant's highest natural frequency and the RK4 sub-step derived from it (issue 19 item 4).

- :func:`plant_stability` against independent checks: a point mass on a regular tetrahedron of
  cables (``omega = sqrt(k_sum / m)`` and the damped root by hand), a drive against a platform made
  immovable (``sqrt((k c^2 + ki) / J_m)``), and the largest ``|eigenvalue|`` of a central-difference
  Jacobian of the plant's own right-hand side (the numpy kernel) at rest on copacabana (agreement to
  1e-3 relative; measured ~5e-5);
- the bound is sharp where it matters: at 0.95 of RK4's limit for the estimated fastest mode the plant
  keeps its energy, at 1.3 of it it does not;
- a stiff, light platform (copacabana with mass and inertia / 100, the bundled scenarios' 1000 N s/m
  cable damping: fastest mode ~1.1e5 1/s) diverges at the former fixed 0.5 ms sub-step with one line
  naming the bound, and runs the closed loop with bounded energy on the derived sub-step;
- the runner keeps 0.5 ms on copacabana, derives the sub-step where the scenario leaves it out, warns
  once where a scenario file sets one above the bound; ``cablerobot faults`` fails with exit 2 and one
  line instead of a table of inf.
"""

from __future__ import annotations

import dataclasses
import re
import warnings

import numpy as np
import pytest

import cablerobot.simulation.plant as plant_mod
from cablerobot import (
    cable_lengths,
    load_robot,
    motor_angles_from_lengths,
    quintic,
    rotation_matrix,
    save_robot,
)
from cablerobot.cli.main import main
from cablerobot.control import SampledReference, StdController
from cablerobot.errors import ModelError, PlantDivergedError, PoseError, ScenarioError
from cablerobot.simulation import (
    Payload,
    Plant,
    PlantOptions,
    load_scenario,
    run_handling,
    scenario_from_dict,
)
from cablerobot.simulation import _plant_kernel as pk
from cablerobot.simulation.plant import static_distribution
from cablerobot.simulation.runner import _plant_options
from cablerobot.simulation.stability import (
    _OPTION_DEFAULTS,
    RK4_IMAGINARY_LIMIT,
    RK4_REAL_LIMIT,
    SAFETY,
    choose_substep,
    plant_stability,
)

COPA = load_robot("copacabana")
LIGHT = COPA.replace(
    name="copacabana_light",
    platform_mass=COPA.platform_mass / 100,
    platform_inertia=COPA.platform_inertia / 100,
)
POSE = np.array([0.1, -0.1, 1.0, 0.05, 0.0, 0.05])
HOME = np.array([0.0, 0.0, 1.2, 0.0, 0.0, 0.0])
#: the bundled scenarios' cable damping (N s/m)
SCENARIO_DAMPING = 1000.0


def test_option_defaults_are_the_plants():
    opts = PlantOptions()
    assert {k: getattr(opts, k) for k in _OPTION_DEFAULTS} == _OPTION_DEFAULTS


# --------------------------------------------------------------------------- by hand


def _tetrahedron(L: float = 1.5):
    """pointmass4 with its anchors on a regular tetrahedron of radius L around the origin, no gravity."""
    v = np.array([[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]]) / np.sqrt(3.0)
    return load_robot("pointmass4").replace(frame_anchors=L * v, gravity=np.zeros(3))


@pytest.mark.parametrize("f", [0.0, 100.0])
def test_point_mass_frequency_by_hand(f):
    # sum u u^T = 4/3 I, sum (I - u u^T) = 8/3 I: K = (4/3 EA / l_u + 8/3 f / L) I, all modes alike
    L = 1.5
    rob = _tetrahedron(L)
    EA, m = float(rob.EA[0]), rob.platform_mass
    lu = L / (1.0 + f / EA)
    w_hand = np.sqrt((4.0 / 3.0 * EA / lu + 8.0 / 3.0 * f / L) / m)
    st = plant_stability(rob, [0.0, 0.0, 0.0], options=PlantOptions(locked_drives=True, cable_damping=0.0),
                         forces=np.full(4, f))  # fmt: skip
    assert st.omega_max == pytest.approx(w_hand, rel=1e-9)
    assert st.omega_platform == pytest.approx(w_hand, rel=1e-9)
    assert st.rate == pytest.approx(w_hand, rel=1e-9) and st.oscillatory and st.part == "platform"
    assert st.omega_drive == 0.0 and st.substep_max == pytest.approx(SAFETY / w_hand)


@pytest.mark.parametrize("d", [20.0, 1000.0])
def test_point_mass_damped_root_by_hand(d):
    # m s^2 + (4/3 d) s + k = 0: |s| = omega underdamped (d = 20), the fast real root overdamped (1000)
    rob = _tetrahedron()
    k = 4.0 / 3.0 * float(rob.EA[0]) / 1.5
    c, m = 4.0 / 3.0 * d, rob.platform_mass
    roots = np.roots([m, c, k])
    st = plant_stability(rob, [0.0, 0.0, 0.0], options=PlantOptions(locked_drives=True, cable_damping=d),
                         forces=np.zeros(4))  # fmt: skip
    assert st.rate == pytest.approx(max(np.abs(roots).max(), np.sqrt(k / m)), rel=1e-9)
    assert st.damping_rate == pytest.approx(c / m, rel=1e-9)
    assert st.oscillatory == bool(c * c < 4.0 * k * m)


def test_drive_against_an_immovable_platform_by_hand():
    heavy = COPA.replace(platform_mass=COPA.platform_mass * 1e6, platform_inertia=COPA.platform_inertia * 1e6)
    f = static_distribution(COPA, POSE, 0.4)  # (the cables could not hold the heavy one: any forces do)
    opts = PlantOptions(cable_damping=0.0, kp_velocity=0.0)
    st = plant_stability(heavy, POSE, options=opts, forces=f)
    k = COPA.EA / (cable_lengths(COPA, POSE) / (1.0 + f / COPA.EA))
    c = COPA.drum_radii / COPA.gear_ratios
    w_hand = np.sqrt(np.max((k * c * c + opts.ki_velocity) / COPA.motor_inertias))
    assert st.omega_drive == pytest.approx(w_hand, rel=1e-9)
    assert st.omega_max == pytest.approx(w_hand, rel=1e-4) and st.part == "drives"


# --------------------------------------------------------------------------- the plant's own Jacobian


def _rest_plant(robot, opts, payload=None):
    """A plant at rest at POSE (eta 0.4); with a payload: attached, hanging with its full weight."""
    pl = Plant(robot, opts, payload)
    wc = None
    if payload is not None:  # the cables hold the platform and the payload hanging at the hook
        g, R = robot.gravity, rotation_matrix(POSE[3:])
        loads = [
            (robot.platform_mass * g, R @ robot.platform_cog),
            (payload.mass * g, R @ np.array(payload.hook_point)),
        ]
        wc = -np.concatenate([sum(F for F, _ in loads), sum(np.cross(r, F) for F, r in loads)])
    f = static_distribution(robot, POSE, 0.4, wc)
    pl.set_rest(POSE, f)
    if payload is not None:
        pl.attach_payload()
        pl.x[13 + 3 * pl.m + 2] -= payload.mass * np.linalg.norm(robot.gravity) / payload.hook_stiffness
    return pl, f


def _jacobian(pl: Plant, s_load: float) -> np.ndarray:
    """Central differences of the numpy reference right-hand side around the plant's state."""
    x0, m = pl.x.copy(), pl.m
    outs = [np.zeros(m) for _ in range(4)]

    def rhs(x):
        dx = np.zeros_like(x)
        assert pk.evaluate(x, np.zeros(m), s_load, np.zeros(3), pl.cp, pl.RA, pl.sp, dx, *outs) < 0
        return dx

    J = np.empty((x0.size, x0.size))
    for j in range(x0.size):
        e = np.zeros_like(x0)
        e[j] = 1e-7 * max(1.0, abs(x0[j]))
        J[:, j] = (rhs(x0 + e) - rhs(x0 - e)) / (2.0 * e[j])
    return J


JACOBIAN_CASES = {
    "robot_damping": (PlantOptions(), None, COPA),
    "undamped": (PlantOptions(cable_damping=0.0, kp_velocity=0.0), None, COPA),
    "locked": (PlantOptions(locked_drives=True, cable_damping=0.0), None, COPA),
    "scenario_damping_cog_offset": (
        PlantOptions(cable_damping=SCENARIO_DAMPING),
        None,
        COPA.replace(platform_cog=np.array([0.01, 0.02, -0.05])),
    ),
    "friction": (PlantOptions(friction=0.02), None, COPA),
    # a stiff hook rope: the hanging payload's axial mode (~5.7e3 rad/s) is the fastest
    "stiff_hook": (PlantOptions(cable_damping=0.0), Payload(hook_stiffness=5e8, hook_damping=0.0), COPA),
    "light": (PlantOptions(cable_damping=SCENARIO_DAMPING), None, LIGHT),
}


@pytest.mark.parametrize("case", list(JACOBIAN_CASES))
def test_estimate_matches_the_plants_jacobian(case):
    opts, payload, robot = JACOBIAN_CASES[case]
    pl, f = _rest_plant(robot, opts, payload)
    lam = np.linalg.eigvals(_jacobian(pl, 1.0 if payload is not None else 0.0))
    assert lam.real.max() < 1e-6 * np.abs(lam).max()  # at rest the plant has no unstable mode
    st = plant_stability(robot, POSE, options=opts, payload=payload, forces=f)
    assert st.rate == pytest.approx(np.abs(lam).max(), rel=1e-3)
    if payload is not None:
        assert st.part == "payload" and st.payload_attached and st.oscillatory
    if case in ("undamped", "locked"):  # no damping: purely imaginary eigenvalues, omega_max is theirs
        assert st.omega_max == pytest.approx(np.abs(lam.imag).max(), rel=1e-3) and st.oscillatory


@pytest.mark.parametrize(("cable_damping", "locked"), [(SCENARIO_DAMPING, False), (0.0, True), (None, False)])
def test_bound_is_sharp_on_the_light_platform(cable_damping, locked):
    """0.95 of RK4's limit for the estimated fastest mode keeps the energy; 1.3 of it breaks it."""
    opts = PlantOptions(cable_damping=cable_damping, locked_drives=locked)
    st = plant_stability(LIGHT, HOME, options=opts)
    limit = (RK4_IMAGINARY_LIMIT if st.oscillatory else RK4_REAL_LIMIT) / st.rate
    assert st.substep_max == pytest.approx(SAFETY / st.rate) and st.substep_max < 0.8 * limit
    change = {}
    for factor in (0.95, 1.3):
        h = factor * limit
        pl = Plant(LIGHT, dataclasses.replace(opts, substep=h))
        pl.set_rest(HOME, static_distribution(LIGHT, HOME, 0.3))
        pl.x[7:10] = [0.01, 0.0, 0.0]
        e0 = pl.energy()
        for _ in range(100):
            pl.advance(np.zeros(LIGHT.m), 10 * h)
        change[factor] = abs(pl.energy() - e0)
    assert change[0.95] < 1e-4 and change[1.3] > 1e-2, change


# --------------------------------------------------------------------------- the stiff, light platform


def _closed_loop(substep: float | None, duration: float = 0.3):
    """STD on LIGHT: 5 cm up in ``duration`` s; returns the energies (J) per cycle and the plant."""
    dt = 1e-3
    n = round(duration / dt)
    t = np.arange(n + 1) * dt
    s, _ = quintic(t / duration)
    poses = np.tile(HOME, (n + 1, 1))
    poses[:, 2] += 0.05 * s
    opts = PlantOptions(cable_damping=SCENARIO_DAMPING)
    if substep is None:
        substep = choose_substep(plant_stability(LIGHT, poses[[0, -1]], options=opts).substep_max, dt)
    pl = Plant(LIGHT, dataclasses.replace(opts, substep=substep))
    pl.set_rest(HOME, static_distribution(LIGHT, HOME, 0.3),
                motor_angles=motor_angles_from_lengths(LIGHT, cable_lengths(LIGHT, HOME)))  # fmt: skip
    ctl = StdController(LIGHT, SampledReference(0.0, dt, poses, np.full(n + 1, 0.3)))
    energies = [pl.energy()]
    for k in range(n):
        pl.advance(ctl.step(k * dt, pl.motor_angles.copy(), pl.f_winch.copy()), dt)
        energies.append(pl.energy())
    return np.array(energies), pl, poses[-1]


@pytest.mark.parametrize("compiled", [True, False])
def test_light_platform_diverged_at_the_former_fixed_substep(monkeypatch, compiled):
    if not compiled:
        monkeypatch.setattr(plant_mod, "use_compiled", lambda: False)
    with pytest.raises(PlantDivergedError) as info:
        _closed_loop(5e-4, duration=0.02)
    msg = str(info.value)
    assert isinstance(info.value, PoseError) and "\n" not in msg
    pattern = (
        r"plant: state diverged at t = ([0-9.e-]+) s: sub-step 0\.5 ms, but the robot needs "
        r"<= ([0-9.e-]+) ms \(highest natural frequency ([0-9.e+]+) rad/s, fastest mode ([0-9.e+]+) 1/s: "
        r"platform on its cables, damped by the cable damping\); set \[plant\] substep .*"
    )
    m = re.fullmatch(pattern, msg)
    assert m, msg
    assert 0.0 < float(m[1]) <= 0.02 and 0.01 < float(m[2]) < 0.03
    assert 4e3 < float(m[3]) < 6e3 and 9e4 < float(m[4]) < 1.3e5


def test_light_platform_runs_with_the_derived_substep():
    energies, pl, target = _closed_loop(None)
    n_sub = 1e-3 / pl.options.substep  # sub-steps per control cycle: a whole number
    assert pl.options.substep < 2.6e-5 and n_sub == pytest.approx(round(n_sub))
    assert np.all(np.isfinite(energies))
    # the drives do work (lift 1.4 N by 5 cm, the preload changes): a bounded fraction of the ~2.8 J
    assert np.ptp(energies) < 1.0
    assert np.abs(pl.pose()[:3] - target[:3]).max() < 0.01
    assert 50.0 < pl.f_plat.min() and pl.f_plat.max() < 700.0


def test_run_handling_on_the_light_platform():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the derived sub-step: no warning
        log = run_handling(LIGHT, "handling_short", "apc", duration=0.3)
    assert np.all(np.isfinite(log.forces_true)) and np.all(np.isfinite(log.true_pose))
    assert np.abs(log.true_pose[:, :3] - log.target_pose[:, :3]).max() < 0.01


# --------------------------------------------------------------------------- runner and options


def test_runner_keeps_half_a_millisecond_on_copacabana():
    short = load_scenario("handling_short")
    assert _plant_options(short, COPA, short.total_duration()).substep == 5e-4
    unset = scenario_from_dict({"robot": "copacabana", "duration": 2.0}, "unset.toml")
    assert unset.plant.substep is None and _plant_options(unset, COPA, 2.0).substep == 5e-4
    st = plant_stability(COPA, HOME, options=short.plant_options(), payload=short.payload())
    assert 1.0e-3 < st.substep_max < 1.5e-3 and st.rate == pytest.approx(1645.0, rel=0.01)


def test_runner_derives_the_substep_and_warns_about_a_set_one():
    short = load_scenario("handling_short")
    h = _plant_options(short, LIGHT, 1.0).substep  # bundled: its 0.5 ms is only a default
    st = plant_stability(LIGHT, HOME, options=short.plant_options(), payload=short.payload())
    assert h <= st.substep_max and h > 0.9 * st.substep_max and float(1e-3 / h).is_integer()
    data = short.model_dump(exclude={"source"})
    data["plant"]["substep"] = 5e-4
    mine = scenario_from_dict(data, "mine.toml")
    with pytest.warns(UserWarning) as rec:
        assert _plant_options(mine, LIGHT, 1.0).substep == 5e-4  # used as given
    assert len(rec) == 1
    msg = str(rec[0].message)
    assert "\n" not in msg
    assert msg.startswith("mine.toml: plant.substep = 0.5 ms is above the stable bound 0.0")
    assert "rad/s" in msg and "leave substep out" in msg
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        data["plant"]["substep"] = 1e-5
        assert _plant_options(scenario_from_dict(data, "mine.toml"), LIGHT, 1.0).substep == 1e-5


def test_substep_limits():
    assert PlantOptions(substep=1e-6).substep == 1e-6
    for bad in (9e-7, 0.0, 1.1e-3, float("nan")):
        with pytest.raises(ModelError, match=r"PlantOptions.substep must be in \[1e-06, 0.001\] s"):
            PlantOptions(substep=bad)
    assert scenario_from_dict({"plant": {"substep": 1e-6}}).plant.substep == 1e-6
    with pytest.raises(ScenarioError, match=r"plant\.substep"):
        scenario_from_dict({"plant": {"substep": 1e-7}})
    assert choose_substep(3e-3, 1e-3) == 5e-4 and choose_substep(3.2e-4, 1e-3) == 2.5e-4
    assert choose_substep(1e-3, 1e-3, cap=1e-3) == 1e-3
    with pytest.raises(ModelError, match="below the smallest allowed"):
        choose_substep(5e-7, 1e-3)


# --------------------------------------------------------------------------- cablerobot faults


def test_cli_faults_fails_with_one_line_on_a_diverging_plant(tmp_path, capsys):
    save_robot(LIGHT, tmp_path / "light.toml")
    (tmp_path / "forced.toml").write_text(
        'format = "cablerobot-handling/1"\nname = "forced"\nrobot = "light.toml"\nduration = 5.0\n\n'
        "[plant]\nsubstep = 0.0005\ncable_damping = 1000.0\n",
        encoding="utf-8",
    )
    out = tmp_path / "out"
    scenario = str(tmp_path / "forced.toml")
    code = main(["faults", "--quick", "--no-progress", "--scenario", scenario, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    errors = [e for e in err if e.startswith("cablerobot: error:")]
    assert len(errors) == 1 and len(err) == 2, err  # the warning about the sub-step, then the error
    assert "fault run sensor_dropout_nan (std): plant: state diverged at t = " in errors[0]
    assert "sub-step 0.5 ms, but the robot needs <= 0.0" in errors[0] and "set [plant] substep" in errors[0]
    assert "stable bound" in err[0] and err[0].startswith("cablerobot: warning:")
    assert not out.exists()
