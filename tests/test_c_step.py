"""The compiled cycle (``core="auto"``, the default) of StdController / ApcController against the Python path.

Software in the loop: the bundled handling scenarios and the fault scenarios of
:mod:`cablerobot.studies.faults` run in closed loop (``run_handling``) once with the compiled core
and once with ``core="python"`` (the numpy reference); every cycle's speed commands, force targets
and measured forces agree within 1e-9 relative, the feasibility flags and the event logs
(texts included) are identical, and 100 % of the cycles run in C, STD and APC alike: the
supervisor's findings, APC's reactions, encoder re-references and every preload status
(infeasible, iteration cap, singular, rho >= 3 infeasible) stay in C. Synthetic runs cover what
the scenarios do not reach. Skipped without the compiled core.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from tests.community_data import COMMUNITY as DATA

from cablerobot import _ccore, cable_lengths, load_robot, motor_angles_from_lengths
from cablerobot.control import ApcController, SampledReference, StdController, SupervisorOptions, controllers
from cablerobot.errors import ModelError, PoseError
from cablerobot.simulation import load_scenario, runner
from cablerobot.studies.faults import DEFAULT_FAULTS

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(not _ccore.available(), reason=f"C core not built: {_ccore.reason()}")

RTOL = 1e-9
ENDLESSZ = DATA / "wirex" / "EndlessZ-PaperIAK2013.wcrfx"  # 9 cables, n = 6: redundancy 3

#: t (s) at which the recorded C controllers hand over to Python on purpose (None: never)
FORCE_HANDOVER_AT: float | None = None


def _recording(cls, core: str, made: list):
    class Recording(cls):
        def __init__(self, *args, **kwargs):
            kwargs.pop("core", None)  # the runner may ask for one: the test decides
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
            self.in_c += int(was and self.core_active)
            f = np.array(measured_forces, dtype=float)
            phi = np.array(encoder_angles, dtype=float)
            self.rec.append((t, om.copy(), self.forces_target.copy(), f, self.feasible, phi))
            return om

    return Recording


def _run(monkeypatch, sc, controller: str, core: str, duration: float | None):
    made: list = []
    monkeypatch.setattr(controllers, "StdController", _recording(StdController, core, made))
    monkeypatch.setattr(controllers, "ApcController", _recording(ApcController, core, made))
    log = runner.run_handling(None, sc, controller, duration=duration)
    ctl = max(made, key=lambda c: len(c.rec))  # the other one is the runner's warm-up probe
    assert ctl.rec, "no cycles recorded"
    return log, ctl


def _compare(monkeypatch, sc, controller: str, duration: float | None, *, all_in_c: bool = True):
    _, py = _run(monkeypatch, sc, controller, "python", duration)
    _, cc = _run(monkeypatch, sc, controller, "auto", duration)
    assert not py.core_active and py.in_c == 0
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
    if all_in_c:  # no handover: every cycle in C, findings, reactions and statuses included
        assert cc.handover_t is None and cc.core_active
        assert cc.in_c == len(cc.rec)
    return py, cc


#: events the controller logs itself (not the supervisor's findings)
QUIET_KINDS = {"infeasible", "feasible"}


@pytest.mark.parametrize("controller", ["std", "apc"])
def test_handling_short_c_equals_python(monkeypatch, controller):
    py, cc = _compare(monkeypatch, load_scenario("handling_short"), controller, duration=None)
    assert len(cc.rec) >= 14000
    if controller == "apc":  # the jam's findings and reactions run in C as well
        assert any(e.kind not in QUIET_KINDS for e in py.events)


def test_box8_handling_c_equals_python(monkeypatch):
    """The test robot's own scenario (another geometry, drives and limits), APC, first 3 s."""
    sc = load_scenario(ROOT / "tests" / "data" / "box8_handling.toml")
    _compare(monkeypatch, sc, "apc", duration=3.0)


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
    py, _ = _compare(monkeypatch, sc, controller, duration=t0 + (2.5 if long else 1.0))
    kinds = {e.kind for e in py.events if e.t >= t0 - 1e-9}
    if controller == "apc" or not long:  # STD's drive follows well enough not to be flagged
        assert kinds - QUIET_KINDS, "the fault raised no finding"
    if fault == "cable_loss" and controller == "apc":
        # a handover after the re-plan on 7 cables carries the k-cable plan over to Python exactly
        replan = next(e.t for e in py.events if e.kind == "replan")
        global FORCE_HANDOVER_AT
        FORCE_HANDOVER_AT = replan + 0.2
        try:
            _, late = _compare(monkeypatch, sc, controller, duration=t0 + 1.0, all_in_c=False)
        finally:
            FORCE_HANDOVER_AT = None
        assert not late.core_active and late.handover_t == pytest.approx(replan + 0.2, abs=2e-3)


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["std", "apc"])
def test_handling_default_replayed_in_c(monkeypatch, controller):
    """handling_default (80 s): the Python closed-loop run's readings replayed into the compiled core.

    Closed loop, C and Python agree within 1e-12 until, after some 40 s, a plant difference of
    1e-12 flips one quantised encoder count (2 pi / 65536 rad): from there the two loops see
    different readings. Replaying the recorded readings compares the controllers themselves over
    the whole run (commands, force targets, events; every cycle in C).
    """
    sc = load_scenario("handling_default")
    made: list = []
    monkeypatch.setattr(controllers, "StdController", _recording(StdController, "python", made))
    monkeypatch.setattr(controllers, "ApcController", _recording(ApcController, "python", made))
    runner.run_handling(None, sc, controller, duration=None)
    py = max(made, key=lambda c: len(c.rec))
    monkeypatch.undo()
    cc = runner._controller(controller, py.robot, py.reference, sc)  # as the runner builds it
    assert cc.core_active
    cmd = np.empty((len(py.rec), py.m))
    ftar = np.empty_like(cmd)
    for j, (t, _om, _ft, f, _feas, phi) in enumerate(py.rec):
        cmd[j] = cc.step(t, phi, f)
        ftar[j] = cc.forces_target
    assert cc.core_active
    a = np.array([r[1] for r in py.rec])
    assert np.max(np.abs(cmd - a)) <= RTOL * max(1.0, float(np.max(np.abs(a))))
    if controller == "apc":
        b = np.array([r[2] for r in py.rec])
        assert np.max(np.abs(ftar - b)) <= RTOL * float(np.max(np.abs(b)))
    assert cc.events == py.events
    assert len(py.rec) >= 79000


# ---- synthetic runs: the same readings into core="python" and the compiled core --------------------


def _loop_poses(robot, k: int, *, amp: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(k) * 1e-3
    poses = np.zeros((k, 6))
    lo, hi = np.min(robot.frame_anchors, axis=0), np.max(robot.frame_anchors, axis=0)
    centre = 0.5 * (lo + hi)
    poses[:, :3] = centre
    poses[:, 2] = lo[2] + 0.45 * (hi[2] - lo[2])
    poses[:, 0] += amp * 0.1 * np.sin(t)
    poses[:, 2] += amp * 0.05 * np.cos(2 * t)
    poses[:, 5] = amp * 0.05 * np.sin(3 * t)
    return t, poses


def _synthetic(cls, robot, ref, readings, *, supervision=None, cycles=None, setup=None, **kw):
    """Step ``cls(core="python")`` and ``cls(core="auto")`` on ``readings(j, ctl) -> (phi, f)``; compare."""
    opts = supervision or SupervisorOptions.for_robot(
        robot, planned_f_min=robot.f_min if cls is ApcController else None, drive_speed_error=1e3
    )
    a = cls(robot, ref, core="python", supervision=opts, **kw)
    b = cls(robot, ref, supervision=opts, **kw)
    assert b.core_active and not a.core_active
    if setup is not None:
        setup(a, b)
    k = cycles or ref.poses.shape[0]
    statuses = []
    for j in range(k):
        t = j * ref.dt
        phi, f = readings(j, t)
        oa, ob = a.step(t, phi, f), b.step(t, phi, f)
        assert b.core_active, f"cycle {j} left the compiled core"
        scale = max(1.0, float(np.abs(oa).max()))
        assert np.abs(ob - oa).max() <= RTOL * scale, f"cycle {j}: command"
        if cls is ApcController:
            fs = max(1.0, float(np.abs(a.forces_target).max()))
            assert np.abs(b.forces_target - a.forces_target).max() <= RTOL * fs, f"cycle {j}: f_tar"
            assert a.feasible == b.feasible, f"cycle {j}: feasible"
            assert a.violation == pytest.approx(b.violation, rel=1e-9, abs=1e-9), f"cycle {j}: violation"
            np.testing.assert_array_equal(a.force_loop, b.force_loop)
            np.testing.assert_array_equal(a.active, b.active)
            statuses.append(int(b._c_memory.info.preload))
        np.testing.assert_allclose(b.observed_wrench, a.observed_wrench, rtol=RTOL, atol=1e-9)
        np.testing.assert_allclose(b.phi_d, a.phi_d, rtol=RTOL, atol=1e-9)
    assert a.events == b.events
    return a, b, statuses


def _exact_readings(robot, poses, f_fn, phi_fn=None):
    phi0 = motor_angles_from_lengths(robot, cable_lengths(robot, poses))

    def readings(j, t):
        phi = phi0[j] + 1e-3 * np.sin(j * 1e-3 + np.arange(robot.m))
        if phi_fn is not None:
            phi = phi_fn(j, phi)
        return phi, f_fn(j)

    return readings


@pytest.mark.parametrize("cls", [StdController, ApcController])
def test_sensor_fault_stays_in_c(cls):
    """A sensor fault (NaN readings from cycle 1000): STD logs it, APC takes the sensor out; all in C."""
    robot = load_robot("copacabana")
    t, poses = _loop_poses(robot, 1500)
    ref = SampledReference(0.0, 1e-3, poses, np.where(t < 0.5, 0.2, 0.8))

    def f_fn(j):
        f = 200.0 + 5.0 * np.sin(0.01 * j + np.arange(8))
        if j >= 1000:
            f[3] = np.nan
        return f

    a, b, _ = _synthetic(cls, robot, ref, _exact_readings(robot, poses, f_fn))
    assert any(e.kind == "sensor_fault" for e in a.events)
    if cls is ApcController:
        assert b.force_loop[3] == 0 and b.force_loop.sum() == 7


@pytest.mark.parametrize("cls", [StdController, ApcController])
def test_encoder_glitch_and_rereference_stay_in_c(cls):
    """An encoder that jumps by 2 rad for good: glitch, prediction, re-referenced after the timeout."""
    robot = load_robot("copacabana")
    t, poses = _loop_poses(robot, 1400)
    ref = SampledReference(0.0, 1e-3, poses, np.full(len(t), 0.4))

    def phi_fn(j, phi):
        if j >= 300:
            phi = phi.copy()
            phi[2] += 2.0
        if 500 <= j < 510:
            phi = phi.copy()
            phi[5] += 3.0  # a short glitch that recovers
        return phi

    a, _b, _ = _synthetic(
        cls,
        robot,
        ref,
        _exact_readings(robot, poses, lambda j: 200.0 + np.sin(0.01 * j + np.arange(8)), phi_fn),
    )
    kinds = [e.kind for e in a.events]
    assert "encoder_glitch" in kinds and "encoder_rereferenced" in kinds
    if cls is StdController:  # (APC's force loop drives the prediction away from the reading)
        assert "encoder_recovered" in kinds
    assert next(e for e in a.events if e.kind == "encoder_rereferenced").reason.endswith("accepted")


def test_singular_structure_matrix_stays_in_c():
    """A platform whose anchors coincide: A^T has no moment rows, every preload is singular (kept target)."""
    robot = load_robot("copacabana")
    point = robot.replace(platform_anchors=np.zeros((8, 3)))
    t, poses = _loop_poses(point, 300)
    ref = SampledReference(0.0, 1e-3, poses, np.full(len(t), 0.5))
    readings = _exact_readings(point, poses, lambda j: 200.0 + 3.0 * np.sin(0.02 * j + np.arange(8)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a physically odd robot
        _, b, statuses = _synthetic(ApcController, point, ref, readings)
    assert set(statuses) == {3}  # CR_SINGULAR every cycle
    assert not b.feasible and b.violation == np.inf and b.infeasible_steps == 300
    assert [e.kind for e in b.events] == ["infeasible"] and "inf N" in b.events[0].reason


def _endlessz():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_robot(ENDLESSZ)


def _copa10():
    """copacabana with two more cables (rows 2 and 6 again, frame anchors moved): redundancy 4."""
    c = load_robot("copacabana")
    r = c.select_cables([*range(8), 1, 5], name="copa10")
    fa = np.array(r.frame_anchors)
    fa[8:] += [0.3, -0.2, -0.1]
    return r.replace(frame_anchors=fa)


def _gravity_forces(robot, poses, eta):
    from cablerobot import gravity_wrench, preload_forces

    return np.asarray(preload_forces(robot, poses, gravity_wrench(robot, poses), eta).forces)


def test_rho4_infeasible_stretch_stays_in_c():
    """Redundancy 4: a stretch whose observed wrench has no distribution within the limits (the
    reference's least-violation LP + projection, the core's simplex + projection), then feasible
    again; same commands, forces, flags and events, all in C."""
    robot = _copa10()
    t, poses = _loop_poses(robot, 900)
    ref = SampledReference(0.0, 1e-3, poses, np.where(t < 0.45, 0.3, 0.7))
    base = _gravity_forces(robot, poses, 0.4)

    def f_fn(j):
        f = base[j] + 2.0 * np.sin(0.03 * j + np.arange(robot.m))
        # cables 1 and 2 pull far beyond the others for cycles 200..599 (ramped, no jump)
        ramp = float(np.clip((j - 200) / 50.0, 0.0, 1.0) * np.clip((600 - j) / 50.0, 0.0, 1.0))
        f[:2] += 1500.0 * ramp
        return f

    opts = SupervisorOptions.for_robot(robot, planned_f_min=robot.f_min, enabled=False)
    _, b, statuses = _synthetic(
        ApcController, robot, ref, _exact_readings(robot, poses, f_fn), supervision=opts, force_margin=10.0
    )
    assert statuses.count(1) >= 100 and statuses.count(0) >= 100
    assert {"infeasible", "feasible"} <= {e.kind for e in b.events}


def test_iteration_cap_stays_in_c():
    """Redundancy 4 with the dual active set capped at 2 steps (both paths): ITERATION_CAP cycles get
    the least-violation best effort in C as in the reference (``project_preload``); same flags and
    violations. (Where the capped relaxed projection leaves a non-unique minimax solution the
    forces may differ: compared only in the cycles without a cap.)"""
    robot = _copa10()
    t, poses = _loop_poses(robot, 300)
    ref = SampledReference(0.0, 1e-3, poses, np.full(len(t), 0.95))
    base = _gravity_forces(robot, poses, 0.2)
    opts = SupervisorOptions.for_robot(robot, planned_f_min=robot.f_min, enabled=False)
    a = ApcController(robot, ref, core="python", supervision=opts)
    b = ApcController(robot, ref, supervision=opts)
    a._max_iter = 2
    b._c_memory.s.ws.settings.max_dual_iter = 2
    readings = _exact_readings(robot, poses, lambda j: base[j])
    caps = 0
    for j in range(len(t)):
        phi, f = readings(j, t[j])
        a.step(t[j], phi, f)
        b.step(t[j], phi, f)
        assert b.core_active
        st = int(b._c_memory.info.preload)
        caps += st == 2
        assert a.feasible == b.feasible
        assert a.violation == pytest.approx(b.violation, rel=1e-9, abs=1e-9)
        w = b.observed_wrench
        assert np.abs(robot_balance(b) - w).max() <= 1e-6 * (1 + np.abs(w).max())
    assert caps >= 50
    assert [e.kind for e in a.events] == [e.kind for e in b.events]


def robot_balance(ctl) -> np.ndarray:
    """``A^T f_tar`` of the last step (f_tar balances w_obs where it is not clamped)."""
    return ctl.structure_matrix @ ctl.forces_target


def test_rho3_infeasible_preload_equals_reference():
    """``cr_preload`` (rho = 3, infeasible) against ``statics.exact.preload_exact`` (HiGHS LP, projection)."""
    from cablerobot.kinematics.fast import FastRobot, fast_kinematics
    from cablerobot.statics.exact import preload_exact

    robot = _endlessz()
    mod = _ccore.load()
    ffi, lib = mod.ffi, mod.lib
    m, n = robot.m, robot.n
    keep = []

    def ptr(x):
        a = np.ascontiguousarray(x, dtype=float)
        keep.append(a)
        return ffi.cast("double *", ffi.from_buffer(a))

    rb = ffi.new("cr_robot *")
    rb.m, rb.pattern = m, 0
    rb.frame_anchors, rb.platform_anchors = ptr(robot.frame_anchors), ptr(robot.platform_anchors)
    rb.pulley_radii, rb.pulley_rotations = ptr(robot.pulley_radii), ptr(robot.pulley_rotations)
    size = lib.cr_workspace_size(m, n)
    mem = ffi.new("unsigned char[]", size)
    ws = ffi.new("cr_workspace *")
    assert lib.cr_workspace_init(ws, mem, size, rb) == 0
    fr = FastRobot.from_robot(robot)
    rng = np.random.default_rng(3)
    lo, hi = np.min(robot.frame_anchors, axis=0), np.max(robot.frame_anchors, axis=0)
    fmin, fmax = np.broadcast_to(robot.f_min, (m,)).copy(), np.broadcast_to(robot.f_max, (m,)).copy()
    errs = []
    for _ in range(400):
        pose = np.zeros(6)
        pose[:3] = lo + (hi - lo) * (0.3 + 0.4 * rng.random(3))
        pose[3:] = rng.normal(0.0, 0.1, 3)
        AT = np.ascontiguousarray(fast_kinematics(fr, pose)[1])
        w = rng.normal(0.0, 1.0, n) * rng.choice([300.0, 1000.0, 5000.0])
        eta = rng.random()
        fref = eta * fmax + (1 - eta) * fmin
        ref = preload_exact(AT, w, fref, fmin, fmax)
        out = np.zeros(m)
        info = ffi.new("cr_info *")
        st = lib.cr_preload(ws, ptr(AT), ptr(w), ptr(fref), ptr(fmin), ptr(fmax), ptr(out), info)
        assert st == int(ref.status)
        if st == 1:
            scale = max(1.0, float(np.abs(ref.forces).max()))
            errs.append(np.abs(out - ref.forces).max() / scale)
            tol = 1e-9 * max(1.0, float(np.abs(fmax).max()))  # the feasibility tolerance
            assert abs(info.violation - float(ref.violation)) <= 0.01 * tol
            assert np.abs(AT @ out - w).max() <= 1e-9 * (1 + np.abs(w).max() + fmax.max())
    errs = np.array(errs)
    assert errs.size >= 300
    # the same least violation t* everywhere; the same forces within 1e-9 relative except where the
    # relaxed polytope (width ~ tol) is a degenerate sliver: there the projection itself is
    # ill-conditioned (the reference's own answer moves by ~1e-6 relative under a change of basis N)
    assert np.mean(errs <= RTOL) >= 0.97, np.sort(errs)[-10:]
    assert errs.max() <= 1e-5


def test_pose_error_raises_as_python():
    """A target pose at a frame anchor: both paths raise the same PoseError naming the cable."""
    robot = load_robot("pointmass4")
    a0 = np.asarray(robot.frame_anchors)[0]
    poses = np.array([a0 + np.array([0.0, -0.5, -0.5]), a0])
    ref = SampledReference(0.0, 1e-3, poses, np.array([0.5, 0.5]))
    msgs = []
    for core in ("python", "auto"):
        ctl = ApcController(robot, ref, core=core)
        phi = motor_angles_from_lengths(robot, cable_lengths(robot, poses[0]))
        ctl.step(0.0, phi, np.full(robot.m, 100.0))
        with pytest.raises(PoseError, match="cable 1") as exc:
            ctl.step(1e-3, phi, np.full(robot.m, 100.0))
        msgs.append(str(exc.value))
    assert msgs[0] == msgs[1]


def test_default_picks_the_compiled_core():
    robot = load_robot("copacabana")
    ref = SampledReference(0.0, 1e-3, np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]), np.array([0.3]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert ApcController(robot, ref).core_active and StdController(robot, ref).core_active
        assert ApcController(robot, ref, core="c").core_active
    assert not ApcController(robot, ref, core="python").core_active


def test_disabled_core_falls_back_with_one_warning(monkeypatch):
    robot = load_robot("copacabana")
    ref = SampledReference(0.0, 1e-3, np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]), np.array([0.3]))
    monkeypatch.setenv(_ccore.ENV_DISABLE, "1")
    monkeypatch.setattr(_ccore, "_STATE", {})
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        ctls = [ApcController(robot, ref), StdController(robot, ref), ApcController(robot, ref)]
    assert not any(c.core_active for c in ctls)
    msgs = [str(w.message) for w in seen if issubclass(w.category, UserWarning)]
    assert len(msgs) == 1 and _ccore.ENV_DISABLE in msgs[0]
    phi = motor_angles_from_lengths(robot, cable_lengths(robot, ref.poses[0]))
    assert np.isfinite(ctls[0].step(0.0, phi, np.full(8, 200.0))).all()
    with pytest.raises(ModelError, match="core='c'"):
        ApcController(robot, ref, core="c")


def test_core_name_checked():
    robot = load_robot("copacabana")
    ref = SampledReference(0.0, 1e-3, np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]), np.array([0.3]))
    with pytest.raises(ModelError, match="core"):
        StdController(robot, ref, core="numba")


@pytest.mark.parametrize("cls", [StdController, ApcController])
def test_reused_input_buffers_equal_fresh_arrays(cls):
    """The C path keeps the cffi pointers of the caller's last input arrays: a loop that refills the
    same two buffers in place gets the same commands as one passing new arrays every cycle."""
    robot = load_robot("copacabana")
    t, poses = _loop_poses(robot, 200)
    ref = SampledReference(0.0, 1e-3, poses, np.full(len(t), 0.5))
    readings = _exact_readings(robot, poses, lambda j: 300.0 + 5.0 * np.sin(j + np.arange(robot.m)))
    fresh, pinned = cls(robot, ref), cls(robot, ref)
    phi_buf, f_buf = np.empty(robot.m), np.empty(robot.m)
    for j in range(len(t)):
        phi, f = readings(j, t[j])
        want = fresh.step(t[j], phi.copy(), f.copy()).copy()
        phi_buf[:] = phi
        f_buf[:] = f
        got = pinned.step(t[j], phi_buf, f_buf)
        np.testing.assert_array_equal(got, want)
    assert pinned.core_active and fresh.core_active
