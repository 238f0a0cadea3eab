"""The C99 real-time core (``src/cablerobot/core_c``) against the Python reference.

The core is built into a shared library (``-std=c99 -Wall -Wextra -Werror -pedantic``) and called
through ctypes (``tests/c/cr_ctypes.py``, batch loops in ``tests/c/cr_harness.c``). References are
the package's public functions: ``cable_geometry`` / ``structure_matrix`` for the kinematics,
``preload_forces(..., method="exact", backend="numpy")`` for the forces (numpy QR and the
vectorised projections: a different implementation from the loops the C code ports), and
``preload_exact`` for given structure matrices. Over 10^4 random cases on seven robots (every
motion pattern, rho = 0, 1, 2, 3, pulleys and none): same status, same iteration counts, forces
within 1e-9 relative; invalid poses name the same cable as the Python ``PoseError``; a
sanitizer build (ASan + UBSan) of a C driver runs the same cases with no report and the same
outputs. Skipped without a C compiler.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.util
import re
import shutil
import subprocess
import sys
import warnings
import zlib
from pathlib import Path

import numpy as np
import pytest
from tests.community_data import COMMUNITY as DATA

import cablerobot as cr
from cablerobot.errors import PoseError
from cablerobot.kinematics.inverse import cable_geometry, structure_matrix_from_geometry
from cablerobot.statics.exact import FEAS_RTOL, preload_exact

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("cr_ctypes", ROOT / "tests" / "c" / "cr_ctypes.py")
cc = importlib.util.module_from_spec(_spec)
sys.modules["cr_ctypes"] = cc
_spec.loader.exec_module(cc)

pytestmark = pytest.mark.skipif(cc.compiler() is None, reason="no C compiler (cc/gcc) found")

#: random cases per robot (7 robots: 10,010 in all)
CASES = 1430
#: relative force tolerance C vs Python (times max(1, |f|_inf))
F_RTOL = 1e-9
#: kinematics tolerance (m, and 1 for A^T)
K_TOL = 1e-12
#: status codes of cr_core.h
OK, INFEASIBLE, ITER_CAP, SINGULAR, SWIVEL, INSIDE, AT_ANCHOR, INVALID = 0, 1, 2, 3, 11, 12, 13, 20
WHY = {
    SWIVEL: "platform anchor lies on the pulley's swivel axis",
    INSIDE: "platform anchor lies inside the pulley",
    AT_ANCHOR: "platform anchor coincides with frame anchor",
}
PY_STATUS = {"optimal": OK, "infeasible": INFEASIBLE, "violated": ITER_CAP, "feasible": ITER_CAP}


def _load(path: Path) -> cr.Robot:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return cr.load_robot(path)


ROBOTS = {
    "copacabana": lambda: cr.load_robot("copacabana"),  # 3R3T, pulleys, rho = 2
    "planar4": lambda: cr.load_robot("planar4"),  # 1R2T, rho = 1
    "pointmass4": lambda: cr.load_robot("pointmass4"),  # 3T, rho = 1
    "vsd_2t": lambda: _load(DATA / "caspr" / "2_DoF_VSD"),  # 2T (CASPR), rho = 2
    "square6": lambda: cr.load_robot("copacabana").select_cables(range(6)),  # m = n, pulleys
    "endlessz": lambda: _load(DATA / "wirex" / "EndlessZ-PaperIAK2013.wcrfx"),  # rho = 3, pulleys
    "copacabana9": lambda: cr.load_robot("copacabana").select_cables([*range(8), 3]),  # rho = 3
}


@contextlib.contextmanager
def _reference_overflow_ignored():
    """Known issue of the Python reference, not of the core: ``_loops.project_dual`` overflows
    (``u -= t2 * rr``) on a nearly dependent active set of an infeasible EndlessZ case (case 577)
    and still returns the right status; the core's arithmetic stays finite there."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "overflow encountered", RuntimeWarning)
        yield


@functools.cache
def robot_named(name: str) -> cr.Robot:
    return ROBOTS[name]()


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    out = tmp_path_factory.mktemp("crcore")
    try:
        path = cc.build(out)
    except subprocess.CalledProcessError as exc:  # a warning is an error: show it
        pytest.fail(f"core does not compile cleanly:\n{exc.stderr}")
    return cc.load(path)


def _box(robot: cr.Robot) -> tuple[np.ndarray, np.ndarray]:
    """Central 70 % of the frame anchors' box in the pose's position entries."""
    a = robot.frame_anchors
    lo, hi = a.min(0), a.max(0)
    c, h = (lo + hi) / 2, (hi - lo) / 2 * 0.7
    return c - h, c + h


def sample_poses(robot: cr.Robot, rng: np.random.Generator, k: int) -> np.ndarray:
    lo, hi = _box(robot)
    pos = rng.uniform(lo, hi, (k, 3))
    if robot.motion_pattern == "3R3T":
        return np.column_stack([pos, rng.uniform(-0.2, 0.2, (k, 3))])
    if robot.motion_pattern == "1R2T":
        return np.column_stack([pos[:, :2], rng.uniform(-0.3, 0.3, k)])
    return pos[:, : robot.pose_size]


@functools.cache
def cases(name: str) -> dict[str, np.ndarray]:
    """Random valid poses, wrenches, eta and limits for one robot, with the Python reference.

    A third of the wrenches are ``A^T f_true`` for ``f_true`` inside the limits (feasible by
    construction), a third ``A^T f`` for ``f`` up to ``max f_max`` outside the limits, a third
    gravity with a random payload times 0.3 ... 4 plus noise (often infeasible). Limits vary per
    case; one cable of every case has the robot's largest ``f_max``, so the batch reference's
    feasibility tolerance (relative to the batch's largest limit) equals the per-case tolerance of
    the core.
    """
    robot = robot_named(name)
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    m, n = robot.m, robot.n
    poses = sample_poses(robot, rng, CASES)
    geo = cable_geometry(robot, poses)
    AT = structure_matrix_from_geometry(robot, geo)
    F = float(np.max(robot.f_max))
    fmin = robot.f_min * rng.uniform(0.5, 1.5, (CASES, m))
    fmax = robot.f_max * rng.uniform(0.6, 1.0, (CASES, m))
    fmax[np.arange(CASES), rng.integers(0, m, CASES)] = F
    t1, t2 = CASES // 3, 2 * CASES // 3
    w = np.empty((CASES, n))
    f_true = rng.uniform(fmin[:t1], fmax[:t1])
    w[:t1] = np.einsum("bnm,bm->bn", AT[:t1], f_true)
    f_wide = rng.uniform(fmin[t1:t2] - F, fmax[t1:t2] + F)
    w[t1:t2] = np.einsum("bnm,bm->bn", AT[t1:t2], f_wide)
    grav = cr.gravity_wrench(
        robot, poses[t2:], payload_mass=rng.uniform(0, 3, CASES - t2) * robot.platform_mass
    )
    scale = np.abs(grav).max(-1, keepdims=True) + 1.0
    w[t2:] = grav * rng.uniform(0.3, 4.0, (CASES - t2, 1)) + rng.normal(0, 0.05, (CASES - t2, n)) * scale
    eta = rng.uniform(0, 1, CASES)
    eta[rng.random(CASES) < 0.05] = 0.0
    eta[rng.random(CASES) < 0.05] = 1.0
    with _reference_overflow_ignored():
        ref = cr.preload_forces(robot, poses, w, eta, fmin, fmax, method="exact", backend="numpy")
    return {
        "poses": poses,
        "w": w,
        "eta": eta,
        "fmin": fmin,
        "fmax": fmax,
        "lengths": geo.lengths,
        "AT": AT,
        "forces": np.asarray(ref.forces),
        "status": np.vectorize(PY_STATUS.get)(np.asarray(ref.status)),
        "iterations": np.asarray(ref.iterations),
        "violation": np.asarray(ref.violation),
        "F": np.float64(F),
    }


def _check_against_reference(robot: cr.Robot, c: dict, out: dict) -> None:
    rho = robot.redundancy
    np.testing.assert_array_equal(out["status"], c["status"])
    np.testing.assert_allclose(out["lengths"], c["lengths"], rtol=K_TOL, atol=K_TOL)
    np.testing.assert_allclose(out["AT"], c["AT"], rtol=0, atol=K_TOL)
    comparable = (c["status"] == OK) | ((c["status"] == INFEASIBLE) & (rho <= 2))
    assert comparable.any()
    scale = np.maximum(1.0, np.abs(c["forces"]).max(-1, keepdims=True))
    err = np.abs(out["f"] - c["forces"]) / scale
    assert err[comparable].max() <= F_RTOL, f"forces differ by {err[comparable].max():.3g} relative"
    np.testing.assert_array_equal(out["iterations"][comparable], c["iterations"][comparable])
    # identities of the core alone: balance everywhere, limits where optimal
    resid = np.abs(np.einsum("bnm,bm->bn", c["AT"], out["f"]) - c["w"]).max(-1)
    bound = 1e-9 * (1.0 + np.abs(c["w"]).max(-1) + c["F"])
    assert np.all(resid <= bound)
    assert np.all(out["residual"] <= bound) and np.all(np.abs(out["residual"] - resid) <= bound)
    tol = FEAS_RTOL * max(1.0, c["F"])
    assert np.all(out["violation"][c["status"] == OK] <= tol)
    if rho >= 3:
        # documented best effort: balanced, but never less violating than Python's minimax LP
        bad = c["status"] == INFEASIBLE
        assert np.all(out["violation"][bad] >= c["violation"][bad] - tol)


@pytest.mark.parametrize("name", list(ROBOTS))
def test_cycle_matches_python(lib, name):
    """cr_preload_cycle (IK + A^T + QR nullspace + exact preload) equals the Python chain."""
    robot = robot_named(name)
    c = cases(name)
    geo = cc.geometry(robot)
    out = cc.run_cycles(lib, geo, c["poses"], c["w"], c["eta"], c["fmin"], c["fmax"])
    _check_against_reference(robot, c, out)
    counts = np.bincount(out["status"], minlength=3)
    assert counts[OK] > 0 and counts[INFEASIBLE] > 0, (
        f"{name}: want feasible and infeasible cases, got {counts}"
    )


@pytest.mark.parametrize("name", ["copacabana", "square6", "endlessz"])
def test_preload_on_given_matrix_matches_preload_exact(lib, name):
    """cr_preload with a given A^T and f_ref equals preload_exact (single-pose numpy path)."""
    robot = robot_named(name)
    c = cases(name)
    k = slice(0, 150)
    fref = c["eta"][k, None] * c["fmax"][k] + (1 - c["eta"][k, None]) * c["fmin"][k]
    out = cc.run_preload(lib, cc.geometry(robot), c["AT"][k], c["w"][k], fref, c["fmin"][k], c["fmax"][k])
    for j in range(150):
        with _reference_overflow_ignored():
            ref = preload_exact(c["AT"][j], c["w"][j], fref[j], c["fmin"][j], c["fmax"][j], backend="numpy")
        st = int(np.asarray(ref.status))
        assert out["status"][j] == st
        if st == OK or (st == INFEASIBLE and robot.redundancy <= 2):
            scale = max(1.0, np.abs(ref.forces).max())
            assert np.abs(out["f"][j] - ref.forces).max() <= F_RTOL * scale


def _bad_poses(robot: cr.Robot) -> list[tuple[np.ndarray, int, int]]:
    """(pose, status, cable): one pose per cable with only that cable's kinematics undefined."""
    out = []
    full_idx = list(robot.pose_indices)
    for j in range(robot.m):
        a, b, rp, RA = (
            robot.frame_anchors[j],
            robot.platform_anchors[j],
            robot.pulley_radii[j],
            robot.pulley_rotations[j],
        )
        pts = []
        if rp > 0.0:
            pts.append((a + RA @ np.array([0.0, 0.0, -0.4]), SWIVEL))  # on the swivel axis
            g, swivel = 0.7, 1.1  # inside the pulley: 0.4 r_p from its centre, swivelled by 1.1 rad
            loc = np.array([rp + 0.4 * rp * np.cos(g), 0.0, 0.4 * rp * np.sin(g)])
            Rz = np.array(
                [[np.cos(swivel), -np.sin(swivel), 0], [np.sin(swivel), np.cos(swivel), 0], [0, 0, 1]]
            )
            pts.append((a + RA @ Rz @ loc, INSIDE))
        else:
            pts.append((a.copy(), AT_ANCHOR))
        for p, kind in pts:
            pose6 = np.zeros(6)
            pose6[:3] = p - b  # zero rotation: platform anchor j at p
            if robot.motion_pattern in ("1R2T", "2T") and abs(pose6[2]) > 1e-12:
                continue  # the point is not reachable in the plane
            out.append((pose6[full_idx], kind, j))
    return out


@pytest.mark.parametrize("name", list(ROBOTS))
def test_invalid_poses_name_the_same_cable(lib, name):
    robot = robot_named(name)
    bad = _bad_poses(robot)
    if not bad:
        pytest.skip("no single-cable invalid pose in this robot's plane")
    poses = np.array([p for p, _, _ in bad])
    k = len(bad)
    out = cc.run_cycles(
        lib, cc.geometry(robot), poses, np.zeros((k, robot.n)), np.full(k, 0.5),
        np.tile(robot.f_min, (k, 1)), np.tile(robot.f_max, (k, 1)),
    )  # fmt: skip
    checked = 0
    for i, (pose, kind, j) in enumerate(bad):
        try:
            cr.cable_lengths(robot, pose)
        except PoseError as exc:
            msg = str(exc)
        else:
            msg = ""
        hit = re.match(r"(cable \d+(?: \('[^']*'\))?): (.*) at pose", msg)
        if hit is None:
            continue  # another cable is undefined too (or none): not a single-cable case
        checked += 1
        assert out["status"][i] in WHY, msg
        if out["cable"][i] == j:  # (another cable may share the anchor or the axis: then Python names it too)
            assert out["status"][i] == kind
        assert hit.group(1) == robot.cable_label(int(out["cable"][i]))
        assert hit.group(2) == WHY[int(out["status"][i])]
        assert np.all(np.isnan(out["f"][i]))  # f_out left untouched
    assert checked >= robot.m // 2


@pytest.mark.parametrize("name", ["copacabana", "planar4", "pointmass4", "square6", "copacabana9"])
def test_rank_deficient_structure_matrix_is_singular(lib, name):
    """A^T with one row a combination of the others: CR_SINGULAR, as preload_exact's PoseError."""
    robot = robot_named(name)
    c = cases(name)
    rng = np.random.default_rng(7)
    k = 40
    AT = c["AT"][:k].copy()
    coef = rng.normal(size=(k, robot.n - 1))
    AT[:, -1] = np.einsum("bk,bkm->bm", coef, AT[:, :-1])
    AT[: k // 4, :, 0] = 0.0  # and some with a zero column on top
    fref = 0.5 * (c["fmin"][:k] + c["fmax"][:k])
    out = cc.run_preload(lib, cc.geometry(robot), AT, c["w"][:k], fref, c["fmin"][:k], c["fmax"][:k])
    assert np.all(out["status"] == SINGULAR)
    assert np.all(np.isnan(out["f"]))
    for j in range(0, k, 5):
        with pytest.raises(PoseError, match="rank deficient"):
            preload_exact(AT[j], c["w"][j], fref[j], c["fmin"][j], c["fmax"][j], backend="numpy")


def test_invalid_arguments_are_refused(lib):
    robot = robot_named("copacabana")
    c = cases("copacabana")
    k = slice(0, 5)
    poses, w, eta = c["poses"][k].copy(), c["w"][k].copy(), c["eta"][k].copy()
    fmin, fmax = c["fmin"][k].copy(), c["fmax"][k].copy()
    poses[0, 4] = np.nan
    eta[1] = 1.5
    fmin[2, 3] = fmax[2, 3]  # cable 4: f_min >= f_max
    w[3, 5] = np.inf
    out = cc.run_cycles(lib, cc.geometry(robot), poses, w, eta, fmin, fmax)
    np.testing.assert_array_equal(out["status"], [INVALID, INVALID, INVALID, INVALID, c["status"][4]])
    assert out["cable"][2] == 3 and robot.cable_label(3) == "cable 4"
    assert np.all(np.isnan(out["f"][:4]))
    assert lib.cr_status_text(SINGULAR).decode().startswith("singular pose")


#: external symbols the core may use: libm, and the mem* functions a compiler emits for loops
#: (which even a freestanding C implementation must provide)
ALLOWED_IMPORTS = {"acos", "atan2", "cos", "sin", "sincos", "hypot", "sqrt", "fmod", "fabs", "exp"}
ALLOWED_IMPORTS |= {"nearbyint"}
ALLOWED_IMPORTS |= {"memcpy", "memmove", "memset", "__stack_chk_fail"}


@pytest.mark.skipif(shutil.which("nm") is None, reason="nm (binutils) not found")
def test_core_needs_no_heap_io_or_globals(tmp_path):
    """The compiled core imports only libm (no malloc, printf, exit) and defines no writable data."""
    imported, writable, defined = set(), [], set()
    for src in cc.CORE_SOURCES:
        obj = tmp_path / (src.stem + ".o")
        subprocess.run([cc.compiler(), *cc.STRICT, "-O2", "-c", str(src), "-o", str(obj)], check=True)
        for line in subprocess.run(
            ["nm", str(obj)], capture_output=True, text=True, check=True
        ).stdout.splitlines():
            parts = line.split()
            if len(parts) >= 2 and parts[-2] == "U":
                imported.add(parts[-1])
            elif len(parts) == 3 and parts[1] in "BbDdCGgSs":
                writable.append(parts[2])
            elif len(parts) == 3 and parts[1] == "T":
                defined.add(parts[2])
    # calls between the core's own translation units (cr_control.c -> cr_preload, ...) are fine
    own = {name for name in defined if name.startswith("cr_")}
    assert {"cr_ik", "cr_preload", "cr_workspace_init"} <= own
    assert imported - own <= ALLOWED_IMPORTS, sorted(imported - own - ALLOWED_IMPORTS)
    assert writable == []


def _sanitizer_available(tmp: Path) -> bool:
    src = tmp / "probe.c"
    src.write_text("int main(void) { return 0; }\n")
    res = subprocess.run(
        [cc.compiler(), *cc.SANITIZE, str(src), "-o", str(tmp / "probe")], capture_output=True, text=True
    )
    return res.returncode == 0 and subprocess.run([str(tmp / "probe")], capture_output=True).returncode == 0


def _extend(x: np.ndarray, k: int) -> np.ndarray:
    """``x`` with its first row repeated ``k`` times at the end."""
    return np.vstack([x, np.repeat(x[:1], k, 0)])


def test_sanitizer_driver_runs_clean_and_agrees(lib, tmp_path):
    if not _sanitizer_available(tmp_path):
        pytest.skip("AddressSanitizer/UBSan runtime not available")
    try:
        exe = cc.build(tmp_path, shared=False, sanitize=True, opt="-O1")
    except subprocess.CalledProcessError as exc:
        pytest.fail(f"driver does not compile cleanly:\n{exc.stderr}")
    for name in ("copacabana", "square6", "copacabana9", "vsd_2t", "planar4"):
        robot = robot_named(name)
        c = cases(name)
        geo = cc.geometry(robot)
        bad = _bad_poses(robot)
        poses = np.vstack([c["poses"], *([np.array([p for p, _, _ in bad])] if bad else [])])
        k, nb = len(poses), len(bad)
        cyc = (
            poses,
            _extend(c["w"], nb),
            np.concatenate([c["eta"], np.full(nb, 0.5)]),
            _extend(c["fmin"], nb),
            _extend(c["fmax"], nb),
        )
        AT = c["AT"][:50].copy()
        AT[:10, -1] = AT[:10, 0]  # singular ones too
        fref = 0.5 * (c["fmin"][:50] + c["fmax"][:50])
        pre = (AT, c["w"][:50], fref, c["fmin"][:50], c["fmax"][:50])
        cc.write_input(tmp_path / f"{name}.in", geo, cyc, pre)
        res = subprocess.run(
            [str(exe), str(tmp_path / f"{name}.in"), str(tmp_path / f"{name}.out")],
            capture_output=True,
            text=True,
            timeout=120,
            env={"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0", "UBSAN_OPTIONS": "print_stacktrace=1"},
        )
        report = res.stderr + res.stdout
        assert res.returncode == 0, f"{name}: driver exit {res.returncode}\n{report[-3000:]}"
        assert "runtime error" not in report and "Sanitizer" not in report, report[-3000:]
        got_c, got_p = cc.read_output(tmp_path / f"{name}.out", robot.m, robot.n, k, 50)
        want_c = cc.run_cycles(lib, geo, *cyc)
        want_p = cc.run_preload(lib, geo, *pre)
        for got, want in ((got_c, want_c), (got_p, want_p)):
            for key in want:
                np.testing.assert_allclose(
                    got[key], want[key], rtol=1e-13, atol=1e-10, equal_nan=True, err_msg=key
                )
        assert np.any(got_p["status"] == SINGULAR) and (nb == 0 or np.any(got_c["status"] >= SWIVEL))


def _edge_report(res) -> str:
    return (res.stdout + res.stderr)[-3000:]


def test_every_size_and_pose_error_contract_under_sanitizers(tmp_path):
    """Every pattern and size m = n .. CR_MAX_CABLES (rho 0 .. 30) in exact-size blocks at odd
    addresses (tests/c/cr_edge_driver.c): finite balanced forces, f_out untouched on errors, and a
    pose error or a finite pose whose lengths overflow (1e200 m: CR_INVALID_ARGUMENT naming the
    cable, once CR_OK with inf/NaN in A^T) leaves ws->lengths, ws->AT and the caller's outputs as
    they were (they were half-overwritten, cable by cable)."""
    sanitized, res = cc.run_edge_driver(tmp_path, "core")
    assert res.returncode == 0, _edge_report(res)
    assert "fails 0" in res.stdout and "runtime error" not in res.stderr, _edge_report(res)
    if sanitized:
        assert "Sanitizer" not in res.stderr, _edge_report(res)


def _random_structure(rng: np.random.Generator, n: int, m: int, kind: int) -> np.ndarray:
    AT = rng.normal(size=(n, m))
    if kind == 1 and m > n:  # cables parallel to others (duplicate columns)
        k = int(rng.integers(1, m - n + 1))
        AT[:, n : n + k] = AT[:, rng.integers(0, n, k)]
    elif kind == 2 and m > n:  # nearly slack directions
        AT[:, rng.integers(0, m, max(1, (m - n) // 2))] *= 1e-13
    elif kind == 3:  # entries -1, 0, 1 (ties, exact zeros, rank loss)
        AT = rng.integers(-1, 2, (n, m)).astype(float)
    return AT


def test_every_size_matches_preload_exact(lib):
    """cr_preload for n = 2, 3, 6 and every m = n .. 32 (rho up to 30; the bundled robots stop at
    rho = 3) against preload_exact: same status (rank-deficient = CR_SINGULAR), same forces where
    the two must agree."""
    rng = np.random.default_rng(4)
    pattern = {6: 0, 3: 2, 2: 3}
    seen = set()
    for n in (2, 3, 6):
        for m in range(n, 33):
            B = 16
            zeros = np.zeros((m, 3))
            geo = (m, pattern[n], zeros, zeros, np.zeros(m), np.tile(np.eye(3), (m, 1, 1)))
            AT = np.array([_random_structure(rng, n, m, b % 4) for b in range(B)])
            fmin = rng.uniform(1, 50, (B, m))
            fmax = fmin + rng.uniform(0.1, 500, (B, m))
            f_true = rng.uniform(fmin - 30 * (np.arange(B)[:, None] % 3), fmax)
            w = np.einsum("bnm,bm->bn", AT, f_true)
            eta = rng.uniform(0, 1, B)
            fref = eta[:, None] * fmax + (1 - eta[:, None]) * fmin
            out = cc.run_preload(lib, geo, AT, w, fref, fmin, fmax)
            for j in range(B):
                try:
                    with _reference_overflow_ignored():
                        ref = preload_exact(AT[j], w[j], fref[j], fmin[j], fmax[j], backend="numpy")
                    st, F = int(np.asarray(ref.status)), np.asarray(ref.forces)
                except PoseError:
                    st, F = SINGULAR, None
                assert out["status"][j] == st, (n, m, j)
                seen.add(st)
                if st != SINGULAR:
                    assert np.all(np.isfinite(out["f"][j]))
                if st == OK or (st == INFEASIBLE and m - n <= 2):
                    scale = max(1.0, np.abs(F).max())
                    assert np.abs(out["f"][j] - F).max() <= F_RTOL * scale, (n, m, j)
    assert {OK, INFEASIBLE, SINGULAR} <= seen
