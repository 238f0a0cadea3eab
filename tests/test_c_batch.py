"""The C core's batch kernels (``core_c/cr_batch.c``) against the Python reference.

Seven robots (every motion pattern, rho = 0 ... 3, pulleys and none), 10^4 random cases per
redundancy: poses (with invalid ones on a pulley's swivel axis, inside a pulley, at a frame anchor),
wrenches built to be feasible, far outside the limits or from gravity, random limits and eta, and
rank-deficient structure matrices. The batch functions with ``backend="c"`` (one C call per batch)
against ``backend="numpy"`` (the vectorised numpy kernels, and the plain-Python loops of
``statics/_loops.py`` for rho >= 3) and against the plain-Python IK loop ``_ik_loops``: the same
statuses, iteration counts and error cables, forces within 1e-9 relative; every batch equals the
loop of its one-pose C calls bit for bit; and a C driver runs every batch function under
AddressSanitizer/UBSan (``tests/c/cr_batch_driver.c``).

Infeasible problems get the least-violation distribution nearest ``f_ref`` on every path: rho <= 2
by vertex enumeration, rho >= 3 by the core's simplex (``cr_preload``'s branch, through
``cr_batch_minimax``) against the reference's LP (HiGHS), compared on the first ``LP_CASES``
infeasible cases per robot (each costs an LP).
"""

from __future__ import annotations

import functools
import importlib.util
import subprocess
import sys
import threading
import warnings
import zlib
from pathlib import Path

import numpy as np
import pytest
from tests.community_data import COMMUNITY as DATA

import cablerobot as cr
from cablerobot import _ccore
from cablerobot.errors import PoseError
from cablerobot.kinematics.fast import _PY_KERNELS, FastRobot, fast_kinematics, fast_kinematics_batch
from cablerobot.kinematics.inverse import SWIVEL_TOL, cable_geometry, structure_matrix_from_geometry
from cablerobot.statics import _cbatch
from cablerobot.statics.exact import FEAS_RTOL, minimax_forces, preload_exact, project_preload
from cablerobot.statics.nullspace import RANK_TOL, pseudo_inverse_and_nullspace_qr

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(not _ccore.available(), reason="C core not built")

#: cases per robot: 10^4 per redundancy (rho 0: square6; 1: planar4, pointmass4; 2: copacabana,
#: vsd_2t; 3: endlessz, copacabana9)
CASES_OF = {"square6": 10_000}
CASES_DEFAULT = 5000
#: rho >= 3 infeasible cases whose least-violation LP (HiGHS, ~3 ms each) is solved on both paths
LP_CASES = 150
F_RTOL = 1e-9
K_TOL = 1e-12


def _load(path: Path) -> cr.Robot:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return cr.load_robot(path)


ROBOTS = {
    "copacabana": lambda: cr.load_robot("copacabana"),  # 3R3T, pulleys, rho = 2
    "planar4": lambda: cr.load_robot("planar4"),  # 1R2T, rho = 1
    "pointmass4": lambda: cr.load_robot("pointmass4"),  # 3T, rho = 1
    "vsd_2t": lambda: _load(DATA / "caspr" / "2_DoF_VSD"),  # 2T, rho = 2
    "square6": lambda: cr.load_robot("copacabana").select_cables(range(6)),  # m = n
    "endlessz": lambda: _load(DATA / "wirex" / "EndlessZ-PaperIAK2013.wcrfx"),  # rho = 3, pulleys
    "copacabana9": lambda: cr.load_robot("copacabana").select_cables([*range(8), 3]),  # rho = 3
}


@functools.cache
def robot_named(name: str) -> cr.Robot:
    return ROBOTS[name]()


def _poses(robot: cr.Robot, rng: np.random.Generator, k: int) -> np.ndarray:
    a = robot.frame_anchors
    c, h = (a.min(0) + a.max(0)) / 2, (a.max(0) - a.min(0)) / 2 * 0.7
    pos = rng.uniform(c - h, c + h, (k, 3))
    if robot.motion_pattern == "3R3T":
        return np.column_stack([pos, rng.uniform(-0.2, 0.2, (k, 3))])
    if robot.motion_pattern == "1R2T":
        return np.column_stack([pos[:, :2], rng.uniform(-0.3, 0.3, k)])
    return pos[:, : robot.pose_size]


def _invalid_poses(robot: cr.Robot, rng: np.random.Generator) -> list[tuple[np.ndarray, int, int]]:
    """Poses (zero rotation) putting the platform anchor of one cable on its pulley's swivel axis
    (kind 1), at the pulley's centre (kind 2) or at its frame anchor (kind 3), where the pattern's
    pose can reach that point: ``(pose, kind, cable)``."""
    out = []
    idx = list(robot.pose_indices)
    for i in range(robot.m):
        a, b, RA, rp = robot.frame_anchors[i], robot.platform_anchors[i], robot.pulley_rotations[i], \
            robot.pulley_radii[i]  # fmt: skip
        targets = [(a, 3)] if rp == 0 else [(a + RA[:, 2] * rng.uniform(0.05, 0.5), 1),
                                            (a + RA @ np.array([rp, 0.0, 0.0]), 2)]  # fmt: skip
        for p, kind in targets:
            full = np.zeros(6)
            full[:3] = p - b
            if np.allclose(np.delete(full, idx), 0.0):  # reachable by this pattern
                out.append((full[idx], kind, i))
    return out


@functools.cache
def cases(name: str) -> dict[str, np.ndarray]:
    """Random poses, wrenches, eta and limits (the scheme of tests/test_c_core.py: feasible, far
    outside, gravity), the structure matrices and their QR bases."""
    robot = robot_named(name)
    rng = np.random.default_rng(zlib.crc32(name.encode()) + 7)
    m, n = robot.m, robot.n
    CASES = CASES_OF.get(name, CASES_DEFAULT)
    poses = _poses(robot, rng, CASES)
    AT = structure_matrix_from_geometry(robot, cable_geometry(robot, poses))
    F = float(np.max(robot.f_max))
    fmin = robot.f_min * rng.uniform(0.5, 1.5, (CASES, m))
    fmax = robot.f_max * rng.uniform(0.6, 1.0, (CASES, m))
    fmax[np.arange(CASES), rng.integers(0, m, CASES)] = F
    t1, t2 = CASES // 3, 2 * CASES // 3
    w = np.empty((CASES, n))
    w[:t1] = np.einsum("bnm,bm->bn", AT[:t1], rng.uniform(fmin[:t1], fmax[:t1]))
    w[t1:t2] = np.einsum("bnm,bm->bn", AT[t1:t2], rng.uniform(fmin[t1:t2] - F, fmax[t1:t2] + F))
    payload = rng.uniform(0, 3, CASES - t2) * robot.platform_mass
    grav = cr.gravity_wrench(robot, poses[t2:], payload_mass=payload)
    scale = np.abs(grav).max(-1, keepdims=True) + 1.0
    w[t2:] = grav * rng.uniform(0.3, 4.0, (CASES - t2, 1)) + rng.normal(0, 0.05, (CASES - t2, n)) * scale
    eta = rng.uniform(0, 1, CASES)
    eta[rng.random(CASES) < 0.05] = 0.0
    eta[rng.random(CASES) < 0.05] = 1.0
    fref = eta[:, None] * fmax + (1 - eta[:, None]) * fmin
    P, N = pseudo_inverse_and_nullspace_qr(AT, backend="numpy")
    fp = np.einsum("bmn,bn->bm", P, w)
    return {"poses": poses, "AT": AT, "w": w, "fref": fref, "fmin": fmin, "fmax": fmax, "P": P, "N": N,
            "fp": fp, "F": np.float64(F)}


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    scale = np.maximum(1.0, np.abs(b).max(-1, keepdims=True))
    return float((np.abs(a - b) / scale).max(initial=0.0))


# --------------------------------------------------------------------------- kinematics
@pytest.mark.parametrize("model", ["pulley", "standard"])
@pytest.mark.parametrize("name", list(ROBOTS))
def test_batch_ik_equals_reference_loop(name, model):
    robot = robot_named(name)
    fr = FastRobot.from_robot(robot, model)
    rng = np.random.default_rng(3)
    bad = _invalid_poses(robot, rng) if model == "pulley" else []
    poses = np.vstack([cases(name)["poses"][:700], *(p[None] for p, _, _ in bad)])
    lengths, AT, code = fast_kinematics_batch(fr, poses, "c", errors="mark")
    ik = _PY_KERNELS["_ik_loops"]
    for j, pose in enumerate(poses):
        full = np.zeros(6)
        full[list(robot.pose_indices)] = pose
        lr, ar = np.empty(robot.m), np.empty((robot.n, robot.m))
        ref = ik(full, fr.frame_anchors, fr.platform_anchors, fr.pulley_radii, fr.pulley_rotations,
                 fr.pattern, SWIVEL_TOL, lr, ar)
        if j < 700:
            assert ref == 0 and code[j] == 0
            np.testing.assert_allclose(lengths[j], lr, rtol=K_TOL, atol=K_TOL)
            np.testing.assert_allclose(AT[j], ar, rtol=0, atol=K_TOL)
        else:
            _, kind, cable = bad[j - 700]
            assert code[j] != 0 and not lengths[j].any() and not AT[j].any()
            if ref != 0:  # the first invalid cable in row order (another may share the anchor's geometry)
                assert code[j] == ref, (j, code[j], ref)
            else:  # at the anchor the loop sees only lf = 0 exactly; the core has cable_geometry's ANCHOR_TOL
                assert kind == 3 and code[j] == 3000 + cable
                with pytest.raises(PoseError, match=robot.cable_label(cable)):
                    cable_geometry(robot, pose, model)
    # every case against the vectorised numpy geometry
    allp = cases(name)["poses"]
    geo = cable_geometry(robot, allp, model)
    lb, ab, cb = fast_kinematics_batch(fr, allp, "c")
    assert not cb.any()
    np.testing.assert_allclose(lb, geo.lengths, rtol=K_TOL, atol=K_TOL)
    np.testing.assert_allclose(ab, structure_matrix_from_geometry(robot, geo), rtol=0, atol=K_TOL)
    # the batch is the loop of one-pose calls, bit for bit
    for j in range(0, 700, 7):
        lj, aj = fast_kinematics(fr, poses[j], "c")
        assert np.array_equal(lj, lengths[j]) and np.array_equal(aj, AT[j])
    if bad:
        with pytest.raises(PoseError, match=rf"{robot.cable_label(bad[0][2])}: .* at batch index \(700,\)"):
            fast_kinematics_batch(fr, poses, "c")
        assert np.array_equal(fast_kinematics_batch(fr, poses, "numpy", errors="mark")[2][:700], code[:700])
    nan = poses[:3].copy()
    nan[1, 0] = np.nan
    with pytest.raises(PoseError, match="non-finite"):
        fast_kinematics_batch(fr, nan, "c")


def test_batch_ik_shapes():
    robot = robot_named("copacabana")
    fr = FastRobot.from_robot(robot)
    poses = cases("copacabana")["poses"][:12].reshape(3, 4, 6)
    lengths, AT, code = fast_kinematics_batch(fr, poses)
    assert lengths.shape == (3, 4, 8) and AT.shape == (3, 4, 6, 8) and code.shape == (3, 4)
    np.testing.assert_allclose(AT, cr.structure_matrix(robot, poses), atol=K_TOL)
    assert fast_kinematics_batch(fr, np.empty((0, 6)))[1].shape == (0, 6, 8)
    with pytest.raises(PoseError, match="shape"):
        fast_kinematics_batch(fr, np.zeros((4, 5)))


# --------------------------------------------------------------------------- statics
@pytest.mark.parametrize("name", list(ROBOTS))
def test_batch_pinv_nullspace_equals_numpy_qr(name):
    c = cases(name)
    robot = robot_named(name)
    AT = c["AT"].copy()
    AT[5] = 0.0
    AT[9, :, 2] = AT[9, :, 1]  # two equal columns: rank deficient only for m = n
    P, N, bad = _cbatch.pinv_nullspace(AT, RANK_TOL)
    assert bad[5] and (bad[9] == (robot.redundancy == 0)) and bad.sum() == 1 + (robot.redundancy == 0)
    ok = ~bad
    Pn, Nn = pseudo_inverse_and_nullspace_qr(AT[ok], backend="numpy")
    assert _rel(P[ok].reshape(ok.sum(), -1), Pn.reshape(ok.sum(), -1)) <= 1e-9
    if robot.redundancy:
        assert np.abs(N[ok] - Nn).max() <= 1e-9  # the same basis: LAPACK's reflector signs
        assert np.abs(np.einsum("bnm,bmr->bnr", AT[ok], N[ok])).max() <= 1e-12
    assert not P[5].any() and not N[5].any()
    with pytest.raises(PoseError, match=r"rank deficient at batch index \(5,\)"):
        pseudo_inverse_and_nullspace_qr(AT, backend="c")


def _reference_projection(c: dict) -> tuple[np.ndarray, ...]:
    """The reference projection kernel (numpy vectorised for rho <= 2, Python loops for rho >= 3)."""
    from cablerobot.statics._loops import PY_KERNELS
    from cablerobot.statics._numpy_kernels import project_batch_numpy

    N, fp, fref, fmin, fmax = (c[k] for k in ("N", "fp", "fref", "fmin", "fmax"))
    B, m, r = N.shape
    tol = FEAS_RTOL * c["F"]
    if r <= 2:
        return project_batch_numpy(N, fp, fref, fmin, fmax, tol)
    lam, f = np.empty((B, r)), np.empty((B, m))
    st, it = np.empty(B, dtype=np.int64), np.empty(B, dtype=np.int64)
    with warnings.catch_warnings():  # the Python loops' known overflow on a nearly dependent active set
        warnings.filterwarnings("ignore", "overflow encountered", RuntimeWarning)
        PY_KERNELS["project_batch"](N, fp, fref, fmin, fmax, tol, 20 * m, lam, f, st, it)
    return lam, f, st, it


@pytest.mark.parametrize("name", [k for k in ROBOTS if k != "square6"])
def test_batch_projection_equals_reference(name):
    """On the same bases: the C projection kernel against the reference kernel on every case, and
    project_preload (projection, least violation, relaxed projection) C vs numpy on the infeasible
    ones (rho >= 3: the first LP_CASES, each solves an LP)."""
    c = cases(name)
    m, r = c["N"].shape[-2:]
    tol = FEAS_RTOL * c["F"]
    lam_r, f_r, st_r, it_r = _reference_projection(c)
    lam, f, st, it = _cbatch.project(c["N"], c["fp"], c["fref"], c["fmin"], c["fmax"], tol, 20 * m)
    np.testing.assert_array_equal(st, st_r)
    ok = st == 0
    np.testing.assert_array_equal(it[ok | (r <= 2)], it_r[ok | (r <= 2)])
    assert _rel(f[ok], f_r[ok]) <= F_RTOL and _rel(lam[ok], lam_r[ok]) <= F_RTOL
    n_inf = int(np.sum(st == 1))
    assert 0.05 * len(st) < n_inf < 0.8 * len(st), n_inf  # both kinds well represented
    # the public function on the infeasible cases (and some feasible ones)
    pick = np.r_[np.flatnonzero(st == 1)[: LP_CASES if r >= 3 else 1000], np.flatnonzero(ok)[:200]]
    args = [c[k][pick] for k in ("N", "fp", "fref", "fmin", "fmax")]
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "overflow encountered", RuntimeWarning)
        ref = project_preload(*args, backend="numpy")
    sol = project_preload(*args, backend="c")
    np.testing.assert_array_equal(sol.status, ref.status)
    np.testing.assert_array_equal(sol.iterations, ref.iterations)
    assert _rel(sol.forces, ref.forces) <= F_RTOL
    np.testing.assert_allclose(sol.violation, ref.violation, rtol=0, atol=F_RTOL * c["F"])
    # identities of the C answer alone: balance, limits where optimal
    resid = np.abs(np.einsum("bnm,bm->bn", c["AT"][pick], sol.forces) - c["w"][pick]).max(-1)
    assert resid.max() <= 1e-9 * (1 + np.abs(c["w"]).max() + c["F"])
    assert np.all(sol.violation[sol.status == 0] <= tol)
    # least violation on its own (rho <= 2: C vertex enumeration vs numpy)
    if r <= 2:
        mm = [c[k][:1000] for k in ("N", "fp", "fmin", "fmax")]
        _, f_c, t_c = minimax_forces(*mm, backend="c")
        _, _, t_n = minimax_forces(*mm, backend="numpy")
        np.testing.assert_allclose(t_c, t_n, rtol=0, atol=F_RTOL * c["F"])
        # the minimiser need not be unique (ties between vertices): its value is what must agree
        v_c = np.maximum(f_c - mm[3], mm[2] - f_c).max(-1)
        np.testing.assert_allclose(v_c, t_c, rtol=0, atol=F_RTOL * c["F"])


@pytest.mark.parametrize("name", [k for k in ROBOTS if k != "square6"])
def test_batch_projection_equals_loop_of_one_pose_calls(name):
    c = cases(name)
    sl = slice(0, len(c["w"]), 37)
    args = [c[k][sl] for k in ("N", "fp", "fref", "fmin", "fmax")]
    tol = FEAS_RTOL * c["F"]
    m = c["N"].shape[-2]
    lam, f, st, it = _cbatch.project(*args, tol, 20 * m)
    for j in range(len(st)):
        lj, fj, sj, ij = _cbatch.project(*(a[j:j + 1] for a in args), tol, 20 * m)
        assert np.array_equal(fj[0], f[j]) and np.array_equal(lj[0], lam[j])
        assert sj[0] == st[j] and ij[0] == it[j]


@pytest.mark.parametrize("name", list(ROBOTS))
def test_fused_batch_preload(name):
    """cr_batch_preload: the loop of cr_preload bit for bit; against the reference: same statuses
    everywhere, same forces and iterations (optimal, and infeasible: least violation nearest f_ref)."""
    c = cases(name)
    robot = robot_named(name)
    m, n = robot.m, robot.n
    CASES = len(c["w"])
    core = _ccore.load()
    ffi, lib = core.ffi, core.lib
    ws = _cbatch._ws(m, n)
    ws.settings.feas_rtol, ws.settings.rank_tol, ws.settings.max_dual_iter = FEAS_RTOL, RANK_TOL, 20 * m
    AT = c["AT"].copy()
    AT[5] = 0.0  # singular
    arrs = [np.ascontiguousarray(a) for a in (AT, c["w"], c["fref"], c["fmin"], c["fmax"])]
    f = np.empty((CASES, m))
    st, it = np.empty(CASES, dtype=np.intc), np.empty(CASES, dtype=np.intc)
    viol = np.empty(CASES)
    d = functools.partial(ffi.from_buffer, "double[]")
    nbad = lib.cr_batch_preload(ws, CASES, *map(d, arrs), d(f), ffi.from_buffer("int[]", st),
                                ffi.from_buffer("int[]", it), d(viol))
    assert nbad == int(np.sum(st != 0)) and st[5] == 3 and not f[5].any()
    info = ffi.new("cr_info *")
    for j in range(0, CASES, 13):
        fj = np.empty(m)
        s = lib.cr_preload(ws, *(d(a[j]) for a in arrs), d(fj), info)
        assert s == st[j] and info.iterations == it[j] and (s == 3 or np.array_equal(fj, f[j]))
    ok = np.arange(CASES) != 5
    if robot.redundancy == 0:
        ref = preload_exact(c["AT"][ok], c["w"][ok], c["fref"][ok], c["fmin"][ok], c["fmax"][ok],
                            backend="numpy")
        st_r, f_r, it_r = ref.status, ref.forces, ref.iterations
    else:  # the reference projection (no LP: rho >= 3 infeasible compares statuses only)
        _, f_r, st_r, it_r = (x[ok] for x in _reference_projection(c))
    np.testing.assert_array_equal(st[ok], st_r)
    comparable = st_r == 0
    if robot.redundancy:  # infeasible: the least-violation distribution nearest f_ref (rho >= 3: an LP each)
        f_r = f_r.copy()
        inf = np.flatnonzero(st_r == 1)[: LP_CASES if robot.redundancy >= 3 else None]
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", "overflow encountered", RuntimeWarning)
            sub = (c[k][ok][inf] for k in ("N", "fp", "fref", "fmin", "fmax"))
            ref = project_preload(*sub, backend="numpy")
        f_r[inf] = ref.forces
        comparable[inf] = True
        assert inf.size > 20
    assert _rel(f[ok][comparable], f_r[comparable]) <= F_RTOL
    np.testing.assert_array_equal(it[ok][comparable], it_r[comparable])


@pytest.mark.parametrize("name", list(ROBOTS))
def test_preload_exact_one_pose_c_equals_reference(name):
    """The one-pose C path of preload_exact (cr_preload; the LP for rho >= 3 infeasible) against the
    batch reference: same status, iterations and forces (1e-9), also on infeasible cases."""
    c = cases(name)
    sl = slice(0, len(c["w"]), 25)
    args = [c[k][sl] for k in ("AT", "w", "fref", "fmin", "fmax")]
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "overflow encountered", RuntimeWarning)
        ref = preload_exact(*args, backend="numpy")
    seen = set()
    for j in range(len(ref.status)):
        one = preload_exact(*(a[j] for a in args), backend="c")
        assert int(one.status) == int(ref.status[j]), j
        assert _rel(one.forces, ref.forces[j]) <= F_RTOL, j
        if robot_named(name).redundancy:
            assert int(one.iterations) == int(ref.iterations[j])
        seen.add(int(one.status))
    assert {0, 1} <= seen


def test_preload_forces_c_equals_numpy_with_singular_pose():
    robot = robot_named("copacabana")
    c = cases("copacabana")
    eta = np.array([0.0, 0.5, 1.0])[:, None]
    w, lo, hi, AT = (c[k][:1500] for k in ("w", "fmin", "fmax", "AT"))
    a = cr.preload_forces(robot, None, w, eta, lo, hi, AT=AT, backend="c")
    b = cr.preload_forces(robot, None, w, eta, lo, hi, AT=AT, backend="numpy")
    np.testing.assert_array_equal(a.status, b.status)
    assert _rel(a.forces, b.forces) <= F_RTOL
    AT = c["AT"][:10].copy()
    AT[4] = 0.0
    with pytest.raises(PoseError, match=r"rank deficient at batch index \(4,\)"):
        cr.preload_forces(robot, None, c["w"][:10], 0.5, AT=AT, backend="c")


def test_batch_calls_run_in_threads():
    """Two threads, each with its own workspace, give the single-thread answers (no shared scratch)."""
    c = cases("copacabana9")
    args = tuple(c[k][:400] for k in ("N", "fp", "fref", "fmin", "fmax"))
    want = project_preload(*args, backend="c")
    got: list = [None, None]

    def work(k: int) -> None:
        got[k] = project_preload(*args, backend="c")

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for g in got:
        assert np.array_equal(g.forces, want.forces) and np.array_equal(g.status, want.status)


# --------------------------------------------------------------------------- sanitizers
@pytest.mark.slow
def test_batch_kernels_under_sanitizers(tmp_path):
    spec = importlib.util.spec_from_file_location("cr_ctypes", ROOT / "tests" / "c" / "cr_ctypes.py")
    cc = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("cr_ctypes", cc)
    spec.loader.exec_module(cc)
    if cc.compiler() is None:
        pytest.skip("no C compiler")
    sanitize = cc.sanitizer_available(tmp_path)
    # only the translation units the batch kernels use (the whole core compiles in test_c_core.py)
    sources = [cc.CORE_DIR / f for f in ("cr_core.c", "cr_kinematics.c", "cr_preload.c", "cr_batch.c")]
    exe = tmp_path / "cr_batch_driver"
    cmd = [cc.compiler(), *cc.STRICT, "-O2", f"-I{cc.CORE_DIR}", *(["-g", *cc.SANITIZE] if sanitize else []),
           *map(str, sources), str(cc.HARNESS_DIR / "cr_batch_driver.c"), "-o", str(exe), "-lm"]
    try:
        subprocess.run(cmd, check=True, capture_output=True, text=True)
    except subprocess.CalledProcessError as exc:
        pytest.fail(f"batch driver does not compile cleanly:\n{exc.stderr}")
    env = {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0", "UBSAN_OPTIONS": "print_stacktrace=1"}
    res = subprocess.run([str(exe)], capture_output=True, text=True, env=env, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    assert res.stdout.startswith("ok ") and int(res.stdout.split()[1]) >= 5000
    assert "runtime error" not in res.stderr and "AddressSanitizer" not in res.stderr
    if not sanitize:
        pytest.skip("compiler has no ASan/UBSan: the driver ran unsanitized")
