"""The C supervisor (``core_c/cr_supervise.c``) against the Python :class:`Supervisor`, cycle by cycle.

Both run on the same random readings (NaN, out of range, single and simultaneous jumps, frozen
values, low readings while armed and unarmed, snapped and sinking cables, encoder jumps that come
back or stay off, drives that stop following, the wrench stepping off its low-pass) over
thousands of cycles; every cycle the checked angles and forces, the per-cable flags, the
findings (Python: the kinds of the events logged in that call), the counters (``same``, ``low``),
the low-passes and the latched states must be identical (same float operations: exact equality).
A sanitizer build (ASan + UBSan) of a C driver runs one case with no report and the same outputs.
Skipped without a C compiler.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cablerobot.control.supervision import Supervisor, SupervisorOptions
from cablerobot.errors import ModelError

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location(
    "cr_supervise_ctypes", ROOT / "tests" / "c" / "cr_supervise_ctypes.py"
)
cs = importlib.util.module_from_spec(_spec)
sys.modules["cr_supervise_ctypes"] = cs
_spec.loader.exec_module(cs)

pytestmark = pytest.mark.skipif(cs.cc.compiler() is None, reason="no C compiler (cc/gcc) found")

DT = 1e-3
CYCLES = 2500


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    out = tmp_path_factory.mktemp("crsup")
    try:
        path = cs.build(out)
    except subprocess.CalledProcessError as exc:  # a warning is an error: show it
        pytest.fail(f"supervisor does not compile cleanly:\n{exc.stderr}")
    return cs.load(path)


def readings(seed: int, m: int, k: int, nw: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Random measurement streams with faults injected (see the module docstring)."""
    rng = np.random.default_rng(seed)
    speed_max = rng.uniform(40.0, 80.0, m)
    t = np.arange(k) * DT
    omega = np.cumsum(rng.normal(0.0, 0.5, (k, m)), axis=0)
    omega = np.clip(omega, -speed_max, speed_max)
    # the drive follows the previous command, except where it stalls
    follow = np.ones((k, m))
    for _ in range(m // 3):
        i, s = rng.integers(m), rng.integers(k)
        follow[s : s + rng.integers(30, 200), i] = 0.0
        omega[s : s + 200, i] += 40.0 * np.sign(rng.normal())
    dphi = np.vstack([np.zeros((1, m)), omega[:-1] * DT * follow[1:]])
    phi = np.cumsum(dphi, axis=0) + rng.normal(0.0, 1e-5, (k, m)) + rng.uniform(-5, 5, m)
    for _ in range(2 * m):  # encoder glitches: a spike, an offset that stays, a NaN
        i, s = rng.integers(m), rng.integers(1, k)
        kind = rng.integers(3)
        if kind == 0:
            phi[s : s + rng.integers(1, 5), i] += rng.choice([-1, 1]) * rng.uniform(0.3, 3.0)
        elif kind == 1:
            phi[s:, i] += rng.uniform(0.3, 2.0)
        else:
            phi[s, i] = np.nan
    # forces: a smooth base plus noise
    base = rng.uniform(60.0, 400.0, m) + np.cumsum(rng.normal(0.0, 0.3, (k, m)), axis=0)
    f = base + rng.normal(0.0, 0.5, (k, m))
    for _ in range(2 * m):
        i, s = rng.integers(m), rng.integers(1, k)
        kind = rng.integers(9)
        if kind == 0:
            f[s, i] = np.nan
        elif kind == 1:
            f[s, i] = rng.choice([-60.0, 2600.0, np.inf])
        elif kind == 2:  # a single jump
            f[s:, i] += rng.choice([-1, 1]) * rng.uniform(35.0, 80.0)
        elif kind == 3:  # several at once (physical)
            j = rng.choice(m, size=3, replace=False)
            f[s:, j] += rng.uniform(35.0, 80.0, 3)
        elif kind == 4:  # frozen
            f[s : s + rng.integers(5, 80), i] = f[s, i]
        elif kind == 5:  # snapped: low at once, for a short or a long stretch
            f[s : s + rng.integers(3, 60), i] = rng.uniform(0.0, 10.0)
        elif kind == 6:  # sinking slowly to a low value
            n = min(k - s, 150)
            f[s : s + n, i] = np.linspace(f[s, i], rng.uniform(0.0, 10.0), n)
        elif kind == 7:  # a jump while another reading moves by about half the jump threshold
            j = (i + 1 + rng.integers(m - 1)) % m
            f[s:, i] += 50.0
            f[s:, j] += rng.uniform(8.0, 18.0)
        else:  # low but noisy
            n = min(k - s, int(rng.integers(10, 60)))
            f[s : s + n, i] = rng.uniform(1.0, 14.0, n)
    w = np.cumsum(rng.normal(0.0, 1.0, (k, nw)), axis=0)
    for _ in range(4):
        s = rng.integers(k)
        w[s : s + rng.integers(50, 600)] += rng.uniform(-400.0, 400.0, nw)
    armed = np.ones(k, dtype=int)
    for _ in range(6):
        s = rng.integers(k)
        armed[s : s + rng.integers(20, 300)] = 0
    return speed_max, {"t": t, "phi": phi, "omega": omega, "f": f, "w": w, "armed": armed}


def reference(speed_max, opts, detect_loss: bool, inp) -> dict[str, np.ndarray]:
    """The Python Supervisor over the same stream, called as StdController/ApcController do."""
    k, m = inp["phi"].shape
    sup = Supervisor(m, DT, speed_max, opts, detect_loss=detect_loss)
    out = {
        n: []
        for n in (
            "phi_out",
            "f_out",
            "flags",
            "find_m",
            "find_w",
            "same",
            "low",
            "speed_err",
            "w_ref",
            "state",
            "glob",
        )
    }
    phi_prev = None
    for c in range(k):
        t = float(inp["t"][c])
        sup.loss_armed = bool(inp["armed"][c])
        n0 = len(sup.events)
        phi = sup.encoders(t, inp["phi"][c], inp["omega"][c]).copy()
        if phi_prev is not None:
            sup.drives(t, phi, phi_prev, inp["omega"][c])
        phi_prev = phi
        f = sup.forces(t, inp["f"][c]).copy()
        n1 = len(sup.events)
        sup.wrench(t, inp["w"][c])
        flags = np.zeros(m, dtype=int)
        if opts.enabled:
            flags |= sup._fflags.astype(int) | np.where(sup._eflags != 0, cs.E_JUMP, 0)
        fm = 0
        for ev in sup.events[n0:n1]:
            fm |= cs.EVENT_BITS[ev.kind]
            flags[ev.cable] |= cs.EVENT_BITS[ev.kind]
        fw = 0
        for ev in sup.events[n1:]:
            fw |= cs.EVENT_BITS[ev.kind]
        state = np.column_stack(
            [sup.sensor_ok, sup.cable_ok, sup.encoder_ok, sup.drive_saturated, sup._suspect]
        )
        glob = [int(sup.wrench_anomaly), int(sup.changed), sup.n_excluded, sup._n_glitch]
        sup.changed = False
        for name, v in (
            ("phi_out", phi),
            ("f_out", f),
            ("flags", flags),
            ("find_m", fm),
            ("find_w", fw),
            ("same", sup._same.copy()),
            ("low", sup._low.copy()),
            ("speed_err", sup._speed_err.copy()),
            ("w_ref", sup._w_ref.copy()),
            ("state", state.astype(int)),
            ("glob", glob),
        ):
            out[name].append(v)
    return {n: np.asarray(v) for n, v in out.items()}


def compare(c: dict, py: dict, where: str) -> None:
    for name, ref in py.items():
        got = np.asarray(c[name]).reshape(ref.shape)
        bad = np.flatnonzero(np.any((got != ref).reshape(ref.shape[0], -1), axis=1))
        assert bad.size == 0, (
            f"{where}: {name} differs first at cycle {bad[0]}: C {got[bad[0]]} vs Python {ref[bad[0]]}"
        )


CASES = {  # name: (seed, m, nw, detect_loss, options)
    "apc8": (1, 8, 6, True, SupervisorOptions()),
    "apc8_fast_freeze": (
        2,
        8,
        6,
        True,
        SupervisorOptions(freeze_cycles=5, loss_time=0.0105, encoder_timeout=0.05),
    ),
    "std8": (3, 8, 6, False, SupervisorOptions()),
    "planar4": (4, 4, 3, True, SupervisorOptions(max_force_step=20.0, wrench_threshold=60.0)),
    "big_robot": (5, 12, 6, True, None),  # for_robot scaling below
    "disabled": (6, 8, 6, True, SupervisorOptions(enabled=False)),
}


class _Drives:
    """What for_robot reads: force limits, and the drives and frame for the encoder checks."""

    def __init__(self, f_max: np.ndarray, f_min: np.ndarray) -> None:
        m = f_max.size
        self.f_max, self.f_min = f_max, f_min
        self.gear_ratios, self.drum_radii = np.full(m, 5.0), np.linspace(0.04, 0.06, m)
        self.length_offsets = np.linspace(0.0, 0.5, m)
        self.frame_anchors = np.array([[2.0, 1.5, 3.0], [-2.0, -1.5, 0.0]] * m)[:m]


def _opts(case):
    seed, m, nw, loss, opts = CASES[case]
    if opts is None:

        opts = SupervisorOptions.for_robot(_Drives(np.full(m, 3000.0), np.full(m, 20.0)))
    return seed, m, nw, loss, opts


@pytest.mark.parametrize("case", list(CASES))
def test_same_as_python_every_cycle(lib, case):
    seed, m, nw, loss, opts = _opts(case)
    speed_max, inp = readings(seed, m, CYCLES, nw)
    if case == "big_robot":
        inp["f"] = inp["f"] * 4.0
        inp["w"] = inp["w"] * 4.0
    c = cs.run(lib, DT, speed_max, opts, loss, inp)
    assert int(c["status"]) == 0
    compare(c, reference(speed_max, opts, loss, inp), case)
    assert np.isfinite(c["phi_out"]).all() and np.isfinite(c["f_out"]).all()


def test_the_streams_exercise_every_check(lib):
    """The comparison above is only as good as its coverage: every finding and flag occurs."""
    seen_flags, seen_find = 0, 0
    for case in CASES:
        seed, m, nw, loss, opts = _opts(case)
        speed_max, inp = readings(seed, m, CYCLES, nw)
        c = cs.run(lib, DT, speed_max, opts, loss, inp)
        seen_flags |= int(np.bitwise_or.reduce(c["flags"].ravel()))
        seen_find |= int(np.bitwise_or.reduce(c["find_m"])) | int(np.bitwise_or.reduce(c["find_w"]))
    for bit in (cs.F_NONFINITE, cs.F_RANGE, cs.F_JUMP, cs.F_FROZEN, cs.E_JUMP):
        assert seen_flags & bit, lib.cr_finding_text(bit).decode()
    for kind, bit in cs.EVENT_BITS.items():
        assert seen_find & bit, kind


def test_options_and_derived_values(lib):
    """Defaults, for_robot scaling, the derived coefficients (round half to even) and the validation."""
    got = np.zeros(len(cs.OPTION_FIELDS))
    lib.crs_options(0, 0.0, 0.0, got.ctypes.data_as(cs._D))
    np.testing.assert_array_equal(got, cs.options_vector(SupervisorOptions()))
    rng = np.random.default_rng(7)
    for fmax, fmin in [
        (700.0, 50.0),
        (7000.0, 5.0),
        (300.0, 0.0),
        (1400.0, -3.0),
        *rng.uniform(0, 5000, (20, 2)),
    ]:

        lib.crs_options(1, fmax, fmin, got.ctypes.data_as(cs._D))
        want = cs.options_vector(SupervisorOptions.for_robot(_Drives(np.array([fmax * 0.5, fmax]),
                                                                        np.array([fmin, fmin + 1.0]))))
        # C's for_robot scales the force thresholds; the drive and encoder checks come from the drives
        drives = {"drive_speed_error", "encoder_low", "encoder_high", "encoder_trust_tolerance"}
        keep = [k for k, name in enumerate(cs.OPTION_FIELDS) if name not in drives]
        np.testing.assert_array_equal(got[keep], want[keep], err_msg=f"{fmax}")
    d = np.zeros(4)
    sp = np.array([50.0, 80.0, 20.0])
    for dt, lt in [
        (1e-3, 0.03),
        (1e-3, 0.0025),
        (2e-3, 0.005),
        (1e-3, 0.0035),
        (4e-3, 0.001),
        *rng.uniform(1e-4, 0.01, (30, 2)),
    ]:
        o = SupervisorOptions(loss_time=float(lt))
        assert (
            lib.crs_derived(
                3,
                float(dt),
                sp.ctypes.data_as(cs._D),
                cs.options_vector(o).ctypes.data_as(cs._D),
                1,
                d.ctypes.data_as(cs._D),
            )
            == 0
        )
        s = Supervisor(3, float(dt), sp, o)
        np.testing.assert_array_equal(
            d, [s._max_step, s._a_drive, s._a_wrench, s._loss_need], err_msg=f"{dt} {lt}"
        )
    base = cs.options_vector(SupervisorOptions())
    bad = {
        "max_force_step": 0.0,
        "loss_time": np.nan,
        "force_low": 3000.0,
        "loss_force": -1.0,
        "freeze_cycles": 1,
        "drive_force_margin": 1.5,
        "wrench_threshold": np.inf,
    }
    for name, v in bad.items():
        with pytest.raises(ModelError):
            SupervisorOptions(**{name: v})
        ov = base.copy()
        ov[cs.OPTION_FIELDS.index(name)] = v
        st = lib.crs_derived(
            3, 1e-3, sp.ctypes.data_as(cs._D), ov.ctypes.data_as(cs._D), 1, d.ctypes.data_as(cs._D)
        )
        assert st == 20, name  # CR_INVALID_ARGUMENT
    for bad_sp in (np.array([50.0, 0.0, 1.0]), np.array([50.0, np.nan, 1.0])):
        assert (
            lib.crs_derived(
                3, 1e-3, bad_sp.ctypes.data_as(cs._D), base.ctypes.data_as(cs._D), 1, d.ctypes.data_as(cs._D)
            )
            == 20
        )


def test_finding_texts(lib):
    bits = [cs.F_NONFINITE, cs.F_RANGE, cs.F_JUMP, cs.F_FROZEN, cs.E_JUMP, *cs.EVENT_BITS.values()]
    texts = [lib.cr_finding_text(b).decode() for b in bits]
    assert len(set(texts)) == len(bits) and "unknown finding" not in texts
    assert lib.cr_finding_text(3).decode() == "unknown finding"


def _sanitizer_available(tmp: Path) -> bool:
    src = tmp / "probe.c"
    src.write_text("int main(void) { return 0; }\n")
    res = subprocess.run(
        [cs.cc.compiler(), *cs.cc.SANITIZE, str(src), "-o", str(tmp / "probe")],
        capture_output=True,
        text=True,
    )
    return res.returncode == 0


def test_sanitizers(lib, tmp_path):
    """ASan + UBSan build of the driver: no report, and the same outputs as the shared library."""
    if not _sanitizer_available(tmp_path):
        pytest.skip("the compiler has no AddressSanitizer/UBSan runtime")
    exe = cs.build(tmp_path, shared=False, sanitize=True)
    seed, m, nw, loss, opts = _opts("apc8_fast_freeze")
    speed_max, inp = readings(seed, m, CYCLES, nw)
    cs.driver_input(DT, speed_max, opts, loss, inp).tofile(tmp_path / "in.bin")
    res = subprocess.run(
        [str(exe), str(tmp_path / "in.bin"), str(tmp_path / "out.bin")],
        capture_output=True,
        text=True,
        env={"ASAN_OPTIONS": "detect_leaks=1", "UBSAN_OPTIONS": "print_stacktrace=1"},
    )
    assert res.returncode == 0 and "runtime error" not in res.stderr, res.stderr[-3000:]
    got = cs.driver_output(np.fromfile(tmp_path / "out.bin"), CYCLES, m)
    ref = cs.run(lib, DT, speed_max, opts, loss, inp)
    for name, v in got.items():
        np.testing.assert_array_equal(v, np.asarray(ref[name], dtype=np.float64).ravel(), err_msg=name)


def test_every_size_and_non_finite_inputs_refused(tmp_path):
    """m = 1 .. CR_MAX_CABLES in exact-size misaligned blocks (tests/c/cr_edge_driver.c): checked
    readings always finite; a non-finite omega_prev or wrench returns -1 and changes nothing (it
    used to turn the encoder prediction, the drive low-pass or the wrench low-pass into NaN for
    good, silently disabling those checks)."""
    sanitized, res = cs.cc.run_edge_driver(tmp_path, "supervise")
    report = (res.stdout + res.stderr)[-3000:]
    assert res.returncode == 0 and "fails 0" in res.stdout, report
    assert "runtime error" not in res.stderr and (not sanitized or "Sanitizer" not in res.stderr), report
