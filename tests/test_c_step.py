"""The opt-in compiled cycle ``core="c"`` of StdController / ApcController against the Python path.

Software in the loop: the bundled handling scenario and the fault scenarios of
:mod:`cablerobot.studies.faults` run in closed loop (``run_handling``) once with ``core="c"`` and
once with ``core="python"``; every cycle's speed commands, force targets and measured forces agree
within 1e-9 relative and the event logs are identical. APC reacts in C (``cr_apc_react``), so its fault
runs stay in C past the findings (the events logged from the C state); STD and the cycles C cannot
follow hand over to Python, so these runs also check that the state handed over is exact.
Skipped without the compiled core.
"""

from __future__ import annotations

import numpy as np
import pytest

from cablerobot import _ccore, load_robot
from cablerobot.control import ApcController, SampledReference, StdController, SupervisorOptions
from cablerobot.simulation import load_scenario, runner
from cablerobot.studies.faults import DEFAULT_FAULTS

pytestmark = pytest.mark.skipif(not _ccore.available(), reason=f"C core not built: {_ccore.reason()}")

RTOL = 1e-9

#: t (s) at which the recorded C controllers hand over to Python on purpose (None: never)
FORCE_HANDOVER_AT: float | None = None


def _recording(cls, core: str, made: list):
    class Recording(cls):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, core=core, **kwargs)
            self.rec: list[tuple[float, np.ndarray, np.ndarray, np.ndarray, bool]] = []
            self.handover_t: float | None = None
            self.in_c = 0  # cycles run in C
            made.append(self)

        def step(self, t, encoder_angles, measured_forces):
            was = self.core_active
            if FORCE_HANDOVER_AT is not None and t >= FORCE_HANDOVER_AT and was:
                self._cstep.hand_over(self)  # a handover after C's reactions (test of the masks)
                self._cstep = None
            om = super().step(t, encoder_angles, measured_forces)
            if was and not self.core_active:
                self.handover_t = t
            self.in_c += int(self.core_active)
            f = np.array(measured_forces, dtype=float)
            phi = np.array(encoder_angles, dtype=float)
            self.rec.append((t, om.copy(), self.forces_target.copy(), f, self.feasible, phi))
            return om

    return Recording


def _run(monkeypatch, sc, controller: str, core: str, duration: float):
    made: list = []
    monkeypatch.setattr(runner, "StdController", _recording(StdController, core, made))
    monkeypatch.setattr(runner, "ApcController", _recording(ApcController, core, made))
    log = runner.run_handling(None, sc, controller, duration=duration)
    ctl = max(made, key=lambda c: len(c.rec))  # the other one is the runner's warm-up probe
    assert ctl.rec, "no cycles recorded"
    return log, ctl


def _compare(monkeypatch, sc, controller: str, duration: float):
    _, py = _run(monkeypatch, sc, controller, "python", duration)
    _, cc = _run(monkeypatch, sc, controller, "c", duration)
    assert len(py.rec) == len(cc.rec)
    for name, k in (("command", 1), ("force target", 2), ("measured force", 3)):
        a = np.array([r[k] for r in py.rec])
        b = np.array([r[k] for r in cc.rec])
        if controller == "std" and k == 2:
            assert np.isnan(a).all() and np.isnan(b).all()
            continue
        same_nan = np.isnan(a) & np.isnan(b)  # a sensor dropout's NaN readings (the plant's side)
        a, b = np.where(same_nan, 0.0, a), np.where(same_nan, 0.0, b)
        assert np.isfinite(a).all() == np.isfinite(b).all()
        scale = max(1.0, float(np.nanmax(np.abs(a))))
        err = np.abs(a - b) / np.maximum(np.abs(a), scale)
        worst = int(np.argmax(err.max(axis=1)))
        assert err.max() <= RTOL, (
            f"{name}: relative difference {err.max():.3g} at t = {py.rec[worst][0]:.3f} s"
        )
    assert [r[4] for r in py.rec] == [r[4] for r in cc.rec]
    assert py.events == cc.events
    if controller == "std":  # STD hands over exactly at the first supervisor finding (and only then)
        first = next((e.t for e in py.events if e.kind not in QUIET_KINDS), None)
        if first is None:
            assert cc.core_active and cc.handover_t is None
        else:
            assert cc.handover_t == pytest.approx(first, abs=1e-12)
    return py, cc


#: events that STD's C path logs itself (no reaction needed)
QUIET_KINDS = {"infeasible", "feasible"}


@pytest.mark.parametrize("controller", ["std", "apc"])
def test_handling_short_c_equals_python(monkeypatch, controller):
    py, cc = _compare(monkeypatch, load_scenario("handling_short"), controller, duration=None)
    assert len(cc.rec) >= 14000
    if controller == "apc":  # the jam's findings and reactions run in C as well
        assert any(e.kind not in QUIET_KINDS for e in py.events)
        assert cc.in_c / len(cc.rec) >= 0.95


#: the fault study's faults at 3 s, started at 1.0 s here to keep the runs short; the jam (11.9 s in the
#: study) at 5.0 s (it must lie while the object hangs)
FAULTS = {
    name: dict(spec, t_start=5.0 if spec["kind"] == "jam" else 1.0) for name, spec in DEFAULT_FAULTS.items()
}


@pytest.mark.parametrize("controller", ["std", "apc"])
@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_faults_c_equals_python(monkeypatch, fault, controller):
    sc = load_scenario("handling_short").with_changes(faults=[FAULTS[fault]])
    t0 = FAULTS[fault]["t_start"]
    long = FAULTS[fault]["kind"] == "torque_saturation"  # detected about 1.5 s after its start
    py, cc = _compare(monkeypatch, sc, controller, duration=t0 + (2.5 if long else 1.0))
    assert cc.handover_t is None or cc.handover_t >= t0 - 1e-9  # nothing to react to before the fault
    kinds = {e.kind for e in py.events if e.t >= t0 - 1e-9}
    if controller == "std":
        if not long:  # STD's drive follows well enough not to be flagged
            assert cc.handover_t is not None, "the fault handed the run over to Python"
        return
    # APC: the fault is detected and reacted to in C, past the first finding
    assert kinds - QUIET_KINDS, "the fault raised no finding"
    first = next(e.t for e in py.events if e.kind not in QUIET_KINDS)
    assert cc.handover_t is None or cc.handover_t > first, "handed over at the first finding"
    share = cc.in_c / len(cc.rec)
    if FAULTS[fault]["kind"] in ("sensor_dropout", "sensor_bias", "cable_loss"):
        assert share >= 0.9, f"only {share:.1%} of the cycles ran in C (events {sorted(kinds)})"
    if fault == "cable_loss":  # a handover after the re-plan on 7 cables carries the k-cable plan over
        replan = next(e.t for e in py.events if e.kind == "replan")
        global FORCE_HANDOVER_AT
        FORCE_HANDOVER_AT = replan + 0.2
        try:
            _, late = _compare(monkeypatch, sc, controller, duration=t0 + 1.0)
        finally:
            FORCE_HANDOVER_AT = None
        assert not late.core_active and late.handover_t == pytest.approx(replan + 0.2, abs=2e-3)


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["std", "apc"])
def test_handling_default_replayed_in_c(monkeypatch, controller):
    """handling_default (80 s): the Python closed-loop run's readings replayed into ``core="c"``.

    Closed loop, C and Python agree within 1e-12 until, after some 40 s, a plant difference of
    1e-12 flips one quantised encoder count (2 pi / 65536 rad): from there the two loops see
    different readings. Replaying the recorded readings compares the controllers themselves over
    the whole run (commands, force targets, events, the handover at the first finding).
    """
    sc = load_scenario("handling_default")
    made: list = []
    monkeypatch.setattr(runner, "StdController", _recording(StdController, "python", made))
    monkeypatch.setattr(runner, "ApcController", _recording(ApcController, "python", made))
    runner.run_handling(None, sc, controller, duration=None)
    py = max(made, key=lambda c: len(c.rec))
    made.clear()
    monkeypatch.setattr(runner, "StdController", _recording(StdController, "c", made))
    monkeypatch.setattr(runner, "ApcController", _recording(ApcController, "c", made))
    # a C controller built exactly as the runner builds it (same gains and limits)
    cc = runner._controller(controller, py.robot, py.reference, sc)
    assert cc.core_active
    cmd = np.empty((len(py.rec), py.m))
    ftar = np.empty_like(cmd)
    for j, (t, _om, _ft, f, _feas, phi) in enumerate(py.rec):
        cmd[j] = cc.step(t, phi, f)
        ftar[j] = cc.forces_target
    a = np.array([r[1] for r in py.rec])
    assert np.max(np.abs(cmd - a)) <= RTOL * max(1.0, float(np.max(np.abs(a))))
    if controller == "apc":
        b = np.array([r[2] for r in py.rec])
        assert np.max(np.abs(ftar - b)) <= RTOL * float(np.max(np.abs(b)))
    assert cc.events == py.events
    assert len(py.rec) >= 79000


def test_handover_mid_run_is_exact():
    """Synthetic readings that trigger findings late: C before, Python after, same as Python throughout."""
    robot = load_robot("copacabana")
    k = 1500
    t = np.arange(k) * 1e-3
    poses = np.zeros((k, 6))
    poses[:, 0] = 0.1 * np.sin(t)
    poses[:, 2] = 1.0 + 0.05 * np.cos(2 * t)
    poses[:, 5] = 0.05 * np.sin(3 * t)
    ref = SampledReference(0.0, 1e-3, poses, np.where(t < 0.5, 0.2, 0.8))
    from cablerobot import cable_lengths, motor_angles_from_lengths

    for cls in (StdController, ApcController):
        opts = SupervisorOptions(drive_speed_error=1e3)  # the synthetic encoders do not follow the commands
        a, b = cls(robot, ref, core="python", supervision=opts), cls(robot, ref, core="c", supervision=opts)
        assert b.core_active
        switched = None
        for j in range(k):
            lengths = cable_lengths(robot, poses[j])
            phi = motor_angles_from_lengths(robot, lengths) + 1e-3 * np.sin(j * 1e-3 + np.arange(8))
            f = 200.0 + 5.0 * np.sin(0.01 * j + np.arange(8))
            if j >= 1000:
                f[3] = np.nan  # a sensor fault
            oa, ob = a.step(t[j], phi, f), b.step(t[j], phi, f)
            np.testing.assert_allclose(ob, oa, rtol=RTOL, atol=RTOL * 10.0)
            if cls is ApcController:
                np.testing.assert_allclose(b.forces_target, a.forces_target, rtol=RTOL, atol=RTOL * 700)
                assert a.feasible == b.feasible
                assert a.violation == pytest.approx(b.violation, rel=1e-9, abs=1e-9)
            np.testing.assert_allclose(b.observed_wrench, a.observed_wrench, rtol=RTOL, atol=1e-9)
            np.testing.assert_allclose(b.structure_matrix, a.structure_matrix, rtol=RTOL, atol=1e-12)
            np.testing.assert_allclose(b.phi_d, a.phi_d, rtol=RTOL, atol=1e-9)
            if switched is None and not b.core_active:
                switched = j
            if cls is ApcController and j == 1200:
                # a handover after C's reactions: the masks and the k-cable plan move to Python
                assert b.core_active and not b._c_memory.c.loop[3]
                b._cstep.hand_over(b)
                b._cstep = None
                assert b.force_loop[3] == 0 and b.force_loop.sum() == 7 and not b.std_mode
        # STD hands over at the sensor fault; APC reacts in C (the forced handover at 1200 aside)
        assert switched == (1000 if cls is StdController else 1201)
        assert a.events == b.events and any(e.kind == "sensor_fault" for e in a.events)


def test_core_c_without_compiled_core_warns(monkeypatch):
    robot = load_robot("copacabana")
    ref = SampledReference(0.0, 1e-3, np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]), np.array([0.3]))
    monkeypatch.setattr(_ccore, "_STATE", {"module": None, "reason": "test", "warned": False})
    with pytest.warns(UserWarning, match="core='c'"):
        ctl = ApcController(robot, ref, core="c")
    assert not ctl.core_active


def test_core_name_checked():
    from cablerobot.errors import ModelError

    robot = load_robot("copacabana")
    ref = SampledReference(0.0, 1e-3, np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]), np.array([0.3]))
    with pytest.raises(ModelError, match="core"):
        StdController(robot, ref, core="numba")
