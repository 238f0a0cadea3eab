"""The plant and the encoder forward kinematics in the compiled core (``core_c/cr_sim.c``).

Checked against the numpy reference (:mod:`cablerobot.simulation._plant_kernel`,
:func:`cablerobot.control._kernels.fk_gauss_newton`):

- ``cr_sim_evaluate`` / ``cr_sim_rk4_advance`` on random states and parameters in every mode of
  the plant (no object, rigid object, pendulum, locked drives, jam force, guidance friction,
  standard-model cables, a cut cable, torque saturation), to 1e-12 relative per block of the state;
  the same invalid cable and the same "diverged" code;
- ``cr_sim_fk`` against the Python FK, and the round trip FK(IK(y)) = y;
- a closed-loop handling run with the compiled plant equals the run with the numpy plant (1e-9
  relative on every logged trace; the whole ``handling_short`` scenario in the slow case);
- the C plant under AddressSanitizer + UBSan (``tests/c/cr_sim_driver.c``): same outputs, no report.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cablerobot import _ccore, load_robot
from cablerobot.control._kernels import fk_gauss_newton
from cablerobot.errors import ModelError
from cablerobot.kinematics.inverse import cable_lengths
from cablerobot.simulation import _plant_kernel as pk
from cablerobot.simulation import plant as plant_mod
from cablerobot.simulation.plant import Payload, Plant, PlantOptions, static_distribution
from cablerobot.simulation.runner import run_handling

sys.path.insert(0, str(Path(__file__).resolve().parent / "c"))
import cr_ctypes as cc

pytestmark = pytest.mark.skipif(not _ccore.available(), reason="compiled core not built")

POSE = np.array([0.1, -0.2, 1.2, 0.03, -0.02, 0.08])
RTOL = 1e-12

MODES = {
    "free": (PlantOptions(), None),
    "rigid": (
        PlantOptions(),
        Payload(
            mass=6.0,
            hook_length=0.0,
            hook_point=(0.05, 0.03, -0.2),
            inertia=((0.1, 0.0, 0.01), (0.0, 0.12, 0.0), (0.01, 0.0, 0.05)),
        ),
    ),
    "rigid_point": (PlantOptions(), Payload(hook_length=0.0)),
    "pendulum": (PlantOptions(), Payload()),
    "locked": (PlantOptions(locked_drives=True), Payload()),
    "friction": (PlantOptions(friction=0.03, friction_speed=0.02), None),
    "friction_pendulum": (PlantOptions(friction=0.01, cable_damping=50.0), Payload(hook_length=0.5)),
}


def _plant(mode: str, robot=None, compiled: bool = True) -> Plant:
    opts, pay = MODES[mode]
    rob = load_robot("copacabana") if robot is None else robot
    pl = Plant(rob, opts, pay)
    pl.set_rest(POSE, static_distribution(rob, POSE, 0.4))
    if pay is not None:
        pl.attach_payload()
    assert pl.compiled == compiled
    return pl


def _random_state(pl: Plant, rng: np.random.Generator) -> np.ndarray:
    m = pl.m
    x = pl.x.copy()
    x[0:3] += rng.normal(0.0, 0.02, 3)
    q = x[3:7] + rng.normal(0.0, 0.02, 4)
    x[3:7] = q / np.linalg.norm(q)
    x[7:10] = rng.normal(0.0, 0.1, 3)
    x[10:13] = rng.normal(0.0, 0.2, 3)
    x[13 : 13 + m] += rng.normal(0.0, 0.02, m)  # some cables slack, some stretched
    x[13 + m : 13 + 2 * m] = rng.normal(0.0, 2.0, m)
    x[13 + 2 * m : 13 + 3 * m] += rng.normal(0.0, 0.05, m)
    if pl.sp[pk.SP["mode"]] == 2:
        x[13 + 3 * m : 16 + 3 * m] += rng.normal(0.0, 0.02, 3)
        x[16 + 3 * m :] = rng.normal(0.0, 0.1, 3)
    return x


def _blocks(m: int) -> list[slice]:
    k = 13 + 3 * m
    return [
        slice(0, 3),
        slice(3, 7),
        slice(7, 10),
        slice(10, 13),
        slice(13, 13 + m),
        slice(13 + m, 13 + 2 * m),
        slice(13 + 2 * m, k),
        slice(k, k + 3),
        slice(k + 3, k + 6),
    ]


def _close(c: np.ndarray, p: np.ndarray, rtol: float = RTOL, what: str = "") -> None:
    """``c`` equals ``p`` to ``rtol`` relative to the largest entry of ``p`` (exactly if ``p`` is 0)."""
    scale = float(np.max(np.abs(p))) if p.size else 0.0
    err = float(np.max(np.abs(c - p))) if p.size else 0.0
    assert np.all(np.isfinite(c)) == np.all(np.isfinite(p)), what
    assert err <= rtol * scale, f"{what}: |C - Python| = {err:.3g}, scale {scale:.3g}"


def _both_evaluate(pl: Plant, x, omc, s, jam):
    m = pl.m
    res = []
    for ev in (pl._pk["evaluate"], pk.evaluate):
        dx = np.full_like(x, np.nan)
        outs = [np.full(m, np.nan) for _ in range(4)]
        bad = ev(x.copy(), omc.copy(), s, jam, pl.cp, pl.RA, pl.sp, dx, *outs, pl._ws)
        res.append((bad, dx, outs))
    return res


@pytest.mark.parametrize("mode", list(MODES))
def test_evaluate_matches_reference(mode):
    pl = _plant(mode)
    rng = np.random.default_rng(abs(hash(mode)) % 2**32)
    m = pl.m
    slack = 0
    for _ in range(40):
        x = _random_state(pl, rng)
        omc = rng.normal(0.0, 3.0, m)
        s = float(rng.uniform(0.0, 1.0))
        jam = rng.normal(0.0, 40.0, 3)
        (bc, dc, oc), (bp, dp, op) = _both_evaluate(pl, x, omc, s, jam)
        assert bc == bp == -1
        for sl in _blocks(m):
            _close(dc[sl], dp[sl], what=f"{mode} dx[{sl.start}:{sl.stop}]")
        for name, c, p in zip(("f_plat", "f_winch", "tau", "ldot"), oc, op, strict=True):
            _close(c, p, what=f"{mode} {name}")
        slack += int(np.sum(op[0] == 0.0))
    assert slack > 0  # the random states include slack cables


def test_evaluate_every_cable_model_and_fault():
    """Standard-model cables (no pulley), a cut cable, a weakened drive (torque saturation)."""
    rob = load_robot("copacabana")
    rp = rob.pulley_radii.copy()
    rp[[1, 4, 6]] = 0.0
    pl = Plant(rob.replace(pulley_radii=rp), PlantOptions(friction=0.02), Payload(hook_length=0.0))
    pl.set_rest(POSE, static_distribution(pl.robot, POSE, 0.4))
    pl.attach_payload()
    pl.cut_cable(3)
    pl.set_torque_limit(5, 0.05)
    rng = np.random.default_rng(7)
    saturated = 0
    for _ in range(40):
        x = _random_state(pl, rng)
        omc = rng.normal(0.0, 3.0, pl.m)
        (bc, dc, oc), (bp, dp, op) = _both_evaluate(pl, x, omc, 0.5, np.array([0.0, 0.0, -20.0]))
        assert bc == bp == -1
        for sl in _blocks(pl.m):
            _close(dc[sl], dp[sl], what=f"dx[{sl.start}:{sl.stop}]")
        for c, p in zip(oc, op, strict=True):
            _close(c, p)
        assert op[0][3] == 0.0
        saturated += int(abs(op[2][5]) == 0.05)
    assert saturated > 0


@pytest.mark.parametrize("n_sub", [1, 2, 3])
@pytest.mark.parametrize("mode", ["free", "rigid", "pendulum", "locked", "friction_pendulum"])
def test_rk4_advance_matches_reference(mode, n_sub):
    pl = _plant(mode)
    rng = np.random.default_rng(n_sub)
    m = pl.m
    for case in range(6):
        x0 = _random_state(pl, rng)
        omc0 = rng.normal(0.0, 3.0, m)
        if case == 0:
            omc0[2] = np.nan  # counts as 0
            omc0[4] = 1e6  # clipped to the speed limit
        s0, s1 = sorted(rng.uniform(0.0, 1.0, 2))
        j0, j1 = rng.normal(0.0, 30.0, 3), rng.normal(0.0, 30.0, 3)
        res = []
        for adv in (pl._pk["rk4_advance"], pk.rk4_advance):
            x, omc = x0.copy(), omc0.copy()
            outs = [np.full(m, np.nan) for _ in range(4)]
            bad = adv(x, omc, s0, s1, j0, j1, pl.cp, pl.RA, pl.sp, 1e-3 / n_sub, n_sub, *outs, pl._ws, pl._rk)
            res.append((bad, x, omc, outs))
        (bc, xc, oc, outc), (bp, xp, op, outp) = res
        assert bc == bp == -1
        np.testing.assert_array_equal(oc, op)
        if case == 0:
            assert oc[2] == 0.0 and oc[4] == pl.cp[4, 14]
        for sl in _blocks(m):
            _close(
                xc[sl] - x0[sl], xp[sl] - x0[sl], rtol=1e-11, what=f"{mode} increment [{sl.start}:{sl.stop}]"
            )
            _close(xc[sl], xp[sl], what=f"{mode} x[{sl.start}:{sl.stop}]")
        for c, p in zip(outc, outp, strict=True):
            _close(c, p)



def _advance_both(pl, x, n_sub):
    """``rk4_advance`` of the plant's kernels (C or reference) and of the reference on copies of ``x``."""
    m = pl.m
    res = []
    for adv in (pl._pk["rk4_advance"], pk.rk4_advance):
        outs = [np.empty(m) for _ in range(4)]
        res.append(
            adv(
                x.copy(), np.zeros(m), 0.0, 0.0, np.zeros(3), np.zeros(3), pl.cp, pl.RA, pl.sp, 5e-4, n_sub,
                *outs, pl._ws, pl._rk,
            )
        )
    return res

def test_invalid_geometry_and_divergence_codes():
    pl = _plant("free")
    m = pl.m
    # platform anchor of cable 3 (row 2) at its frame anchor's pulley centre: inside the pulley
    x = pl.x.copy()
    R = pl.rotation()
    a2 = pl.cp[2, 0:3]
    ra = pl.RA[2]
    centre = a2 + ra @ np.array([pl.cp[2, 6], 0.0, 0.0])
    x[0:3] = centre + 0.2 * pl.cp[2, 6] * ra[:, 2] - R @ pl.cp[2, 3:6]
    (bc, *_), (bp, *_) = _both_evaluate(pl, x, np.zeros(m), 0.0, np.zeros(3))
    assert bc == bp == 2
    res = _advance_both(pl, x, 2)
    assert res == [2, 2]
    # a huge angular velocity makes the state non-finite: "diverged" = m
    x = pl.x.copy()
    x[7:10] = 1e300
    with np.errstate(all="ignore"):
        res = _advance_both(pl, x, 1)
    assert res[0] == res[1] and res[0] in (m, *range(m))


def test_plant_refuses_other_motion_patterns():
    for name in ("planar4", "pointmass4"):
        with pytest.raises(ModelError, match="3R3T"):
            Plant(load_robot(name))


def test_c_and_python_plant_same_public_behaviour(monkeypatch):
    """Plant.advance / attach / detach / cut / torque limit on both implementations."""

    def run(compiled):
        pl = _plant("pendulum", compiled=compiled)
        rng = np.random.default_rng(3)
        log = []
        for k in range(40):
            if k == 10:
                pl.cut_cable(6)
            if k == 20:
                pl.set_torque_limit(1, 0.1)
            if k == 30:
                pl.detach_payload()
            jam = (np.array([0.0, 0.0, -k]), np.array([0.0, 0.0, -k - 1.0])) if k % 2 else None
            pl.advance(rng.normal(0.0, 2.0, pl.m), 1e-3, (0.5, 0.6), jam)
            log.append(np.concatenate([pl.x, pl.f_plat, pl.f_winch, pl.tau, pl.ldot, pl.pose()]))
        return np.array(log), pl.energy()

    lc, ec = run(True)
    monkeypatch.setattr(plant_mod, "use_compiled", lambda: False)
    assert not Plant(load_robot("copacabana")).compiled
    lp, ep = run(False)
    _close(lc, lp, rtol=1e-10)
    assert ec == pytest.approx(ep, rel=1e-10)


# ---- forward kinematics ---------------------------------------------------------------------
def _fk_c(rob, lengths, guess, iterations=8, tol=1e-10):
    mod = _ccore.load()
    ffi, lib = mod.ffi, mod.lib
    arrs = [
        np.ascontiguousarray(v, dtype=float)
        for v in (
            lengths,
            guess,
            rob.frame_anchors,
            rob.platform_anchors,
            rob.pulley_rotations,
            rob.pulley_radii,
        )
    ]
    out = np.full(6, np.nan)
    resid = ffi.new("double *")
    work = np.zeros(int(lib.cr_sim_fk_work_size(rob.m)) // 8)
    p = [ffi.cast("double *", ffi.from_buffer(a)) for a in arrs]
    st = lib.cr_sim_fk(
        rob.m, *p, iterations, tol, ffi.cast("double *", ffi.from_buffer(out)), resid, ffi.from_buffer(work)
    )
    assert st == 0
    return out, resid[0]


def _fk_py(rob, lengths, guess, iterations=8, tol=1e-10):
    out = np.full(6, np.nan)
    r = fk_gauss_newton(
        np.asarray(lengths, float),
        np.asarray(guess, float),
        rob.frame_anchors,
        rob.platform_anchors,
        rob.pulley_rotations,
        rob.pulley_radii,
        iterations,
        tol,
        out,
    )
    return out, r


@pytest.mark.parametrize("pulleys", ["pulleys", "some_standard"])
def test_fk_matches_reference_and_round_trip(pulleys):
    rob = load_robot("copacabana")
    if pulleys == "some_standard":
        rp = rob.pulley_radii.copy()
        rp[[0, 5]] = 0.0
        rob = rob.replace(pulley_radii=rp)
    rng = np.random.default_rng(11)
    home = POSE
    for _ in range(30):
        y = home + np.concatenate([rng.uniform(-0.2, 0.2, 3), rng.uniform(-0.1, 0.1, 3)])
        lengths = cable_lengths(rob, y)
        guess = y + np.concatenate([rng.normal(0.0, 0.01, 3), rng.normal(0.0, 0.01, 3)])
        yc, rc = _fk_c(rob, lengths, guess)
        yp, rp = _fk_py(rob, lengths, guess)
        np.testing.assert_allclose(yc, yp, rtol=0, atol=1e-12)
        assert rc == pytest.approx(rp, abs=1e-13)
        np.testing.assert_allclose(yc, y, rtol=0, atol=1e-9)  # FK(IK(y)) = y
        assert rc < 1e-10
        # one step from far away: same iterate
        yc, rc = _fk_c(rob, lengths, home, iterations=1)
        yp, rp = _fk_py(rob, lengths, home, iterations=1)
        np.testing.assert_allclose(yc, yp, rtol=0, atol=1e-12)
        assert rc == pytest.approx(rp, rel=1e-10)


def test_fk_invalid_start_reports_inf():
    rob = load_robot("copacabana")
    lengths = cable_lengths(rob, POSE)
    guess = np.concatenate([rob.frame_anchors[0] - rob.platform_anchors[0], np.zeros(3)])  # at an anchor
    yc, rc = _fk_c(rob, lengths, guess)
    yp, rp = _fk_py(rob, lengths, guess)
    assert rc == rp == np.inf
    np.testing.assert_array_equal(yc, yp)


# ---- closed loop ----------------------------------------------------------------------------
TRACES = (
    "target_pose",
    "true_pose",
    "encoder_pose",
    "forces_true",
    "forces_measured",
    "forces_target",
    "eta",
    "observed_wrench",
    "motor_angles",
    "omega_cmd",
    "motor_torques",
    "load_share",
    "jam_force",
)


def _same_runs(monkeypatch, duration, controller="apc", scenario="handling_short"):
    lc = run_handling(None, scenario, controller, duration=duration)
    with monkeypatch.context() as mp:
        mp.setattr(plant_mod, "use_compiled", lambda: False)
        lp = run_handling(None, scenario, controller, duration=duration)
    assert lc.t.shape == lp.t.shape and lc.t.size > 0
    np.testing.assert_array_equal(lc.t, lp.t)
    np.testing.assert_array_equal(lc.feasible, lp.feasible)
    for name in TRACES:
        c, p = getattr(lc, name), getattr(lp, name)
        if name == "forces_target" and controller == "std":
            assert np.all(np.isnan(c)) and np.all(np.isnan(p))
            continue
        scale = np.maximum(np.abs(p).max(axis=0), 1e-12)
        err = np.abs(c - p).max(axis=0)
        assert np.all(err <= 1e-9 * scale), f"{name}: {err / scale}"
    assert [(e.t, e.kind, e.cable) for e in lc.events] == [(e.t, e.kind, e.cable) for e in lp.events]
    return lc, lp


@pytest.mark.parametrize("controller", ["std", "apc"])
def test_short_run_same_with_c_and_python_plant(monkeypatch, controller):
    _same_runs(monkeypatch, 1.5, controller)


@pytest.mark.slow
def test_whole_handling_short_same_with_c_and_python_plant(monkeypatch):
    lc, _ = _same_runs(monkeypatch, None, "apc")
    assert lc.duration == pytest.approx(14.5, abs=0.01)
    assert lc.load_share.max() > 0.99 and lc.jam_force.max() > 0.0  # loaded, jammed, unloaded


# ---- sanitizers -----------------------------------------------------------------------------
def _driver_input(pl: Plant, rng, ncase: int, fk_cases) -> tuple[bytes, list]:
    m = pl.m
    parts = [np.array([m, ncase], np.int32).tobytes(), pl.cp.tobytes(), pl.RA.tobytes(), pl.sp.tobytes()]
    cases = []
    for _ in range(ncase):
        x = _random_state(pl, rng)
        omc = rng.normal(0.0, 3.0, m)
        s0, s1 = rng.uniform(0.0, 1.0, 2)
        j0, j1 = rng.normal(0.0, 30.0, 3), rng.normal(0.0, 30.0, 3)
        n_sub = int(rng.integers(1, 4))
        cases.append((x, omc, s0, s1, j0, j1, 1e-3 / n_sub, n_sub))
        parts += [
            x.tobytes(),
            omc.tobytes(),
            np.array([s0, s1], float).tobytes(),
            j0.tobytes(),
            j1.tobytes(),
            np.array([1e-3 / n_sub]).tobytes(),
            np.array([n_sub], np.int32).tobytes(),
        ]
    rob = pl.robot
    parts += [
        np.array([len(fk_cases)], np.int32).tobytes(),
        np.ascontiguousarray(rob.frame_anchors).tobytes(),
        np.ascontiguousarray(rob.platform_anchors).tobytes(),
        np.ascontiguousarray(rob.pulley_radii).tobytes(),
    ]
    for lengths, guess in fk_cases:
        parts += [lengths.tobytes(), guess.tobytes()]
    return b"".join(parts), cases


@pytest.fixture(scope="module")
def sanitized_driver(tmp_path_factory):
    """``tests/c/cr_sim_driver.c`` with the core, built once under ASan + UBSan."""
    tmp = tmp_path_factory.mktemp("crsim")
    if cc.compiler() is None or not cc.sanitizer_available(tmp):
        pytest.skip("no compiler with ASan/UBSan")
    return cc.build_harness(tmp, (), "cr_sim_driver.c", "crsim", shared=False, sanitize=True, opt="-O1")


def _euler_of_state(x: np.ndarray) -> np.ndarray:
    """Independent reference of the state's pose: scipy's quaternion -> xyz (extrinsic) angles."""
    from scipy.spatial.transform import Rotation

    w, qx, qy, qz = x[3:7]
    return np.concatenate([x[0:3], Rotation.from_quat([qx, qy, qz, w]).as_euler("xyz")])


@pytest.mark.parametrize("mode", ["pendulum", "rigid", "friction"])
def test_sanitizers(sanitized_driver, tmp_path, mode):
    exe = sanitized_driver
    pl = _plant(mode)
    rng = np.random.default_rng(5)
    rob = pl.robot
    m, nx = pl.m, pl.x.size
    fk_cases = []
    for _ in range(5):
        y = POSE + rng.uniform(-0.1, 0.1, 6)
        fk_cases.append((cable_lengths(rob, y), POSE.copy()))
    raw, cases = _driver_input(pl, rng, 12, fk_cases)
    l0, c_len = rob.length_offsets, rob.drum_radii / rob.gear_ratios
    enc = (cable_lengths(rob, POSE + rng.uniform(-0.05, 0.05, 6)) - l0) / c_len  # encoders near POSE
    fmeas = rng.normal(500.0, 10.0, m)
    raw += b"".join(np.ascontiguousarray(v, dtype=float).tobytes() for v in (enc, fmeas, l0, c_len))
    (tmp_path / "in.bin").write_bytes(raw)
    res = subprocess.run(
        [str(exe), str(tmp_path / "in.bin"), str(tmp_path / "out.bin")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    report = res.stderr
    assert res.returncode == 0 and "runtime error" not in report and "Sanitizer" not in report, report
    take = cc.BinaryReader((tmp_path / "out.bin").read_bytes())
    for x, omc, s0, s1, j0, j1, dt, n_sub in cases:
        dx = np.empty(nx)
        outs = [np.empty(m) for _ in range(4)]
        bad = pk.evaluate(x, omc, s0, j0, pl.cp, pl.RA, pl.sp, dx, *outs)
        dc = take((nx,), np.float64)
        oc = take((4, m), np.float64)
        assert take((1,), np.int32)[0] == bad == -1
        for sl in _blocks(m):
            _close(dc[sl], dx[sl])
        for c, p in zip(oc, outs, strict=True):
            _close(c, p)
        xp, op = x.copy(), omc.copy()
        bad = pk.rk4_advance(xp, op, s0, s1, j0, j1, pl.cp, pl.RA, pl.sp, dt, n_sub, *outs)
        xc, omc_c, oc = take((nx,), np.float64), take((m,), np.float64), take((4, m), np.float64)
        assert take((1,), np.int32)[0] == bad == -1
        np.testing.assert_array_equal(omc_c, op)
        for sl in _blocks(m):
            _close(xc[sl], xp[sl])
        for c, p in zip(oc, outs, strict=True):
            _close(c, p)
    for lengths, guess in fk_cases:
        yc, rc = take((6,), np.float64), take((1,), np.float64)[0]
        yp, rp = _fk_py(rob, lengths, guess)
        np.testing.assert_allclose(yc, yp, rtol=0, atol=1e-12)
        assert rc == pytest.approx(rp, abs=1e-13)
    # the log row of the last state: pose, encoder FK (from the last FK case's guess), copies
    row = take((12 + 5 * m,), np.float64)
    np.testing.assert_allclose(row[0:6], _euler_of_state(xp), rtol=0, atol=1e-12)
    ye, _ = _fk_py(rob, l0 + c_len * enc, fk_cases[-1][1])
    np.testing.assert_allclose(row[6:12], ye, rtol=0, atol=1e-12)
    copies = row[12:].reshape(5, m)
    _close(copies[0], outs[0])
    np.testing.assert_array_equal(copies[1], fmeas)
    np.testing.assert_array_equal(copies[2], enc)
    np.testing.assert_array_equal(copies[3], op)
    _close(copies[4], outs[2])
    # one cr_plant_cycle from that state: command = enc, jam z -5 -> -7 N, share 0.25 -> 0.5
    xq, oq = take((nx,), np.float64), take((4, m), np.float64)
    outs = [np.empty(m) for _ in range(4)]
    cmd = enc.copy()
    bad = pk.rk4_advance(
        xp,
        cmd,
        0.25,
        0.5,
        np.array([0, 0, -5.0]),
        np.array([0, 0, -7.0]),
        pl.cp,
        pl.RA,
        pl.sp,
        5e-4,
        2,
        *outs,
    )
    assert bad == -1
    for sl in _blocks(m):
        _close(xq[sl], xp[sl])
    for c, p in zip(oq, outs, strict=True):
        _close(c, p)
    codes = take((12,), np.int32)
    take.check_end()
    assert list(codes[:7]) == [-2] * 7 and codes[7] == 0 and codes[8] == -2 and codes[9] == -2
    assert codes[10] == -1 and codes[11] == 8  # the loop's cycle ran; sensing row 1 of 1 refused


@pytest.mark.parametrize("compiled", [True, False])
def test_advance_refuses_a_bad_duration(monkeypatch, compiled):
    if not compiled:
        monkeypatch.setattr(plant_mod, "use_compiled", lambda: False)
    pl = _plant("free", compiled=compiled)
    x0 = pl.x.copy()
    for bad in (0.0, -1e-3, np.nan, np.inf):
        with pytest.raises(ModelError, match="duration"):
            pl.advance(np.zeros(pl.m), bad)
    np.testing.assert_array_equal(pl.x, x0)  # nothing integrated
