"""The safety floor of the control cycle (issue 18): whatever the input, the commands are finite and
within the drives' limits, and an input the controller cannot trust gives the safe response (hold)
plus a finding that names the sensor and cable. Both controllers, both paths (compiled C core and the
numpy reference), the same commands and events."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import cablerobot as cr
from cablerobot import _ccore
from cablerobot.control import ApcController, SampledReference, StdController, SupervisorOptions
from cablerobot.errors import ModelError, PoseError

ROBOT = cr.load_robot("copacabana")
HOME = np.array([0.0, 0.0, 1.2, 0.0, 0.0, 0.0])
DT = 1e-3
CORES = ["python", *(["c"] if _ccore.available() else [])]
CONTROLLERS = {"std": StdController, "apc": ApcController}


def _ref(poses: np.ndarray | None = None, eta: float = 0.5) -> SampledReference:
    poses = HOME[None, :] if poses is None else poses
    return SampledReference(0.0, DT, poses, np.full(len(poses), eta))


def _rest(pose: np.ndarray = HOME) -> tuple[np.ndarray, np.ndarray]:
    """Encoder angles and the forces of the robot at rest at ``pose`` (eta 0.5)."""
    phi = cr.motor_angles_from_lengths(ROBOT, cr.cable_lengths(ROBOT, pose))
    return phi, cr.static_distribution(ROBOT, pose, 0.5)


def _events(ctl) -> list[tuple[float, str, int, str]]:
    return [(e.t, e.kind, e.cable, e.reason) for e in ctl.events]


def _run(kind: str, core: str, rows, ref: SampledReference | None = None, **kw):
    """Step a fresh controller through ``rows`` of (t, phi, f); (commands (K, m), holding (K,), events)."""
    ctl = CONTROLLERS[kind](ROBOT, _ref() if ref is None else ref, core=core, **kw)
    assert ctl.core_active == (core == "c")
    om, held = [], []
    for t, phi, f in rows:
        om.append(ctl.step(t, phi, f).copy())
        held.append(ctl.holding)
    return np.array(om), np.array(held), _events(ctl), ctl


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e300, 12.0])
def test_first_cycle_untrusted_encoder_holds_on_every_path(kind, bad):
    """One bad encoder reading on the first cycle (non-finite, out of range, 12 rad = 12 cm of cable off
    the target): zero speed and a finding naming cable 3; control starts once every reading is
    plausible, with the commands of a start without the fault; C and Python alike."""
    phi, f = _rest()
    phi_bad = phi.copy()
    phi_bad[2] = phi[2] + bad if bad == 12.0 else bad
    rows = [(0.0, phi_bad, f), (DT, phi_bad, f), (2 * DT, phi + 0.01, f), (3 * DT, phi + 0.01, f)]
    got = {core: _run(kind, core, rows) for core in CORES}
    for core, (om, held, ev, _ctl) in got.items():
        np.testing.assert_array_equal(om[:2], 0.0, err_msg=core)
        assert held.tolist() == [True, True, False, False], core
        assert [(e[1], e[2]) for e in ev] == [("encoder_untrusted", 2), ("encoder_trusted", 2)], (core, ev)
        assert ev[0][0] == 0.0 and ev[1][0] == 2 * DT
        want = "off the target angle" if bad == 12.0 else "outside" if math.isfinite(bad) else "non-finite"
        assert want in ev[0][3], ev[0][3]
        # from cycle 2 on, the law as in a start without the fault (a fresh controller at cycle 0)
        ref_om, *_ = _run(kind, core, [(0.0, phi + 0.01, f), (DT, phi + 0.01, f)])
        np.testing.assert_allclose(om[2:], ref_om, rtol=1e-12, atol=1e-12, err_msg=core)
        assert np.all(np.abs(om[2:]) > 0.0)  # 0.01 rad off: the law commands a correction
    if len(got) == 2:
        np.testing.assert_allclose(got["c"][0], got["python"][0], rtol=1e-9, atol=1e-12)
        assert [e[:3] for e in got["c"][2]] == [e[:3] for e in got["python"][2]]
        assert [e[3] for e in got["c"][2]] == [e[3] for e in got["python"][2]]


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_clock_faults_hold_and_same_time_is_a_dwell(kind):
    """t = nan, inf, or before the last cycle: the safe response, ``clock_fault`` once per stretch; the
    same t again is a dwell (the law runs). With hold_deceleration the hold ramps down."""
    phi, f = _rest()
    a = 2000.0  # rad/s^2: 2 rad/s per cycle
    sup = replace(SupervisorOptions.for_robot(ROBOT), hold_deceleration=a)
    ts = [0.0, DT, DT, math.nan, 0.5 * DT, math.inf, 2 * DT, 3 * DT, 1.0 * DT]
    rows = [(t, phi + 0.5, f) for t in ts]  # 0.5 rad off: ~8 rad/s commands
    got = {core: _run(kind, core, rows, supervision=sup) for core in CORES}
    for core, (om, held, ev, _ctl) in got.items():
        assert held.tolist() == [False, False, False, True, True, True, False, False, True], core
        clock = [e for e in ev if e[1] == "clock_fault"]
        assert math.isnan(clock[0][0]) and clock[1][0] == DT
        assert len(clock) == 2, ev  # nan .. inf is one stretch; t = 1 ms after 3 ms another
        assert "not finite" in clock[0][3] and "before the last cycle's 0.003 s" in clock[1][3]
        for k in np.flatnonzero(held):  # bounded deceleration towards 0
            prev = om[k - 1]
            np.testing.assert_allclose(om[k], prev - np.clip(prev, -a * DT, a * DT), atol=1e-12)
        assert np.all(np.abs(om[0]) > 4.0)
    if len(got) == 2:
        np.testing.assert_allclose(got["c"][0], got["python"][0], rtol=1e-9, atol=1e-12)
        assert [e[1:] for e in got["c"][2]] == [e[1:] for e in got["python"][2]]


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
@pytest.mark.parametrize("core", CORES)
def test_reset_validates_the_encoders_again(kind, core):
    phi, f = _rest()
    ctl = CONTROLLERS[kind](ROBOT, _ref(), core=core)
    ctl.step(0.0, phi, f)
    assert not ctl.holding
    ctl.reset()
    far = phi.copy()
    far[5] += 50.0  # 50 cm of cable off the target: implausible for a controller just reset
    assert np.all(ctl.step(DT, far, f) == 0.0) and ctl.holding
    assert [(e.kind, e.cable) for e in ctl.events] == [("encoder_untrusted", 5)]
    ctl.step(2 * DT, phi, f)
    assert not ctl.holding and ctl.events[-1].kind == "encoder_trusted"


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_glitch_that_outlasts_its_timeout_implausibly_holds(kind):
    """An encoder that jumps by an encoder wrap (2^16 counts of 2 pi / 2^16 ... here 100 rad) and stays
    there: the prediction stands in for encoder_timeout, then the reading is not accepted (it is 100 rad
    off the target): every drive holds until the encoder reads plausibly again."""
    phi, f = _rest()
    o = SupervisorOptions.for_robot(ROBOT)
    n_to = round(o.encoder_timeout / DT)
    wrapped = phi.copy()
    wrapped[4] += 100.0
    k_back = 3 + n_to + 5
    noise = np.random.default_rng(5).normal(0.0, 0.5, (k_back + 3, ROBOT.m))  # live force sensors
    rows = [(k * DT, wrapped if 3 <= k < k_back else phi, f + noise[k]) for k in range(k_back + 3)]
    got = {core: _run(kind, core, rows) for core in CORES}
    for core, (om, held, ev, _ctl) in got.items():
        kinds = [(e[1], e[2]) for e in ev]
        want = [("encoder_glitch", 4), ("encoder_untrusted", 4), ("encoder_trusted", 4)]
        assert kinds == want, (core, kinds)
        k_hold = round(ev[1][0] / DT)
        assert k_hold == 3 + n_to, ev  # the timeout counted from the glitch
        assert not held[:k_hold].any() and held[k_hold:k_back].all() and not held[k_back:].any()
        np.testing.assert_array_equal(om[k_hold:k_back], 0.0)
        assert np.all(np.abs(om) <= ROBOT.motor_speed_max)
        assert "100.0000 rad off the target" in ev[1][3].replace("+", "")
    if len(got) == 2:
        np.testing.assert_allclose(got["c"][0], got["python"][0], rtol=1e-9, atol=1e-12)
        assert [e[1:] for e in got["c"][2]] == [e[1:] for e in got["python"][2]]


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
@pytest.mark.parametrize("core", CORES)
def test_invalid_target_pose_commands_the_hold(kind, core):
    """A target pose where cable 2's platform anchor meets its frame anchor: PoseError naming cable 2,
    and the controller's command is the safe response (not the previous command)."""
    phi, f = _rest()
    bad = np.zeros(6)
    bad[:3] = ROBOT.frame_anchors[1] - ROBOT.platform_anchors[1]
    ctl = CONTROLLERS[kind](ROBOT, _ref(np.array([HOME, bad])), core=core)
    om = ctl.step(0.0, phi + 0.3, f)
    assert np.all(np.abs(om) > 1.0)
    with pytest.raises(PoseError, match="cable 2"):
        ctl.step(DT, phi + 0.3, f)
    assert ctl.holding and np.all(ctl.omega == 0.0)


@pytest.mark.parametrize("core", CORES)
def test_reference_reassignment_is_checked_before_c_sees_it(core):
    """A reference of another width, or not a SampledReference: a ModelError, the old reference kept,
    and the next cycle runs (on the C path: still in C)."""
    phi, f = _rest()
    ctl = ApcController(ROBOT, _ref(), core=core)
    ctl.step(0.0, phi, f)
    narrow = SampledReference(0.0, DT, np.zeros((4, 3)), np.full(4, 0.5))
    with pytest.raises(ModelError, match="3 entries, robot 'copacabana' \\(3R3T\\) needs 6"):
        ctl.reference = narrow

    class Duck:  # the attributes of a reference, but nothing checked them
        t0, dt, poses, etas = 0.0, DT, np.zeros((2, 3)), np.zeros(2)

    with pytest.raises(ModelError, match="SampledReference"):
        ctl.reference = Duck()
    assert ctl.reference.poses.shape == (1, 6)
    # a strided view of a wider array: SampledReference copies it into a contiguous float64 buffer
    wide = np.zeros((3, 12), dtype=np.float32)  # float32: 1.2 becomes 1.2000000476837158
    wide[:, :12:2] = HOME
    ctl.reference = SampledReference(0.0, DT, wide[:, ::2], np.full(3, 0.4))
    om = ctl.step(DT, phi, f)
    assert np.all(np.isfinite(om)) and ctl.core_active == (core == "c") and ctl.eta == 0.4
    np.testing.assert_array_equal(ctl.target_pose, HOME.astype(np.float32))
    for what, x in (("encoder_angles", (phi[:7], f)), ("measured_forces", (phi, np.zeros((2, 8))))):
        with pytest.raises(ModelError, match=what):
            ctl.step(2 * DT, *x)
    with pytest.raises(ModelError, match="encoder_angles"):
        ctl.step(2 * DT, ["a"] * 8, f)
    assert ctl.core_active == (core == "c")


def test_control_period_checked():
    for dt in (0.0, -1e-3, math.nan, math.inf):
        with pytest.raises(ModelError, match="dt"):
            StdController(ROBOT, _ref(), dt=dt)


def _closed_loop(core: str, kind: str, bad_cycles: int, seconds: float = 2.0):
    """copacabana holding its home pose for ``seconds`` with encoder 3 reading NaN for the first
    ``bad_cycles`` cycles: (true pose error (K, 6), true forces (K, m), controller)."""
    ref = _ref(np.array([HOME]))
    ctl = CONTROLLERS[kind](ROBOT, ref, core=core)
    plant = cr.Plant(ROBOT)
    phi0, f0 = _rest()
    plant.set_rest(HOME, f0, motor_angles=phi0)
    rng = np.random.default_rng(3)
    err, forces = [], []
    for k in range(round(seconds / DT)):
        enc = plant.motor_angles.copy()
        if k < bad_cycles:
            enc[2] = np.nan
        f_meas = plant.f_winch + rng.normal(0.0, 1.0, ROBOT.m)
        om = ctl.step(k * DT, enc, f_meas)
        assert np.all(np.isfinite(om)) and np.all(np.abs(om) <= ROBOT.motor_speed_max)
        plant.advance(om, DT)
        err.append(plant.pose() - HOME)
        forces.append(plant.f_plat.copy())
    return np.array(err), np.array(forces), ctl


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
@pytest.mark.parametrize("core", CORES)
def test_first_cycle_nan_in_closed_loop_keeps_the_platform_and_the_limits(kind, core):
    """The issue's case: NaN on encoder 3 at the first cycle (here for the first 200 cycles). Before the
    fix the platform ended 929 mm off with forces of 0..3466 N; now it holds still, then holds its pose."""
    err, forces, ctl = _closed_loop(core, kind, bad_cycles=200)
    assert [(e.kind, e.cable) for e in ctl.events][:2] == [("encoder_untrusted", 2), ("encoder_trusted", 2)]
    assert np.abs(err[:, :3]).max() < 1e-3 and np.abs(err[:, 3:]).max() < 1e-3  # m, rad
    assert forces.min() >= ROBOT.f_min.min() - 1.0 and forces.max() <= ROBOT.f_max.max()
    # the same as a run without the fault once control has started
    err0, _, _ = _closed_loop(core, kind, bad_cycles=0)
    assert np.abs(err[-1] - err0[-1]).max() < 1e-4
