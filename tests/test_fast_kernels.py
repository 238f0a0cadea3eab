"""Fast single-pose kernels: pulley IK + A^T, QR nullspace and the fused preload chain,
the C core (backend "c") against plain Python/numpy and against the general batched code;
the backend names ("numba" a deprecated alias)."""

from __future__ import annotations

import numpy as np
import pytest

from cablerobot import (
    PoseError,
    _ccore,
    cable_lengths,
    gravity_wrench,
    load_robot,
    preload_forces,
    structure_matrix,
)
from cablerobot.kinematics import fast
from cablerobot.kinematics.fast import _PY_KERNELS, FastRobot, _ik_numpy, fast_kinematics, resolve_backend
from cablerobot.statics import _loops
from cablerobot.statics.exact import preload_exact

BOXES = {
    "copacabana": ([-0.5, -0.5, 0.2, -0.3, -0.3, -0.3], [0.5, 0.5, 2.5, 0.3, 0.3, 0.3]),
    "planar4": ([-0.6, -0.6, -0.4], [0.6, 0.6, 0.4]),
    "pointmass4": ([-0.5, -0.5, 0.5], [0.5, 0.5, 2.2]),
}
BACKENDS = ["numpy", pytest.param("c", marks=pytest.mark.skipif(not _ccore.available(),
                                                              reason="C core not built"))]  # fmt: skip


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", sorted(BOXES))
@pytest.mark.parametrize("model", ["pulley", "standard"])
def test_fast_kinematics_equals_numpy_kinematics(name, backend, model):
    robot = load_robot(name)
    fr = FastRobot.from_robot(robot, model)
    lo, hi = (np.array(v) for v in BOXES[name])
    rng = np.random.default_rng(0)
    for pose in lo + (hi - lo) * rng.random((30, robot.pose_size)):
        lengths, AT = fast_kinematics(fr, pose, backend)
        np.testing.assert_allclose(lengths, cable_lengths(robot, pose, model), atol=1e-12)
        np.testing.assert_allclose(AT, structure_matrix(robot, pose, model), atol=1e-12)


def test_plain_python_loop_kernel_equals_numpy():
    robot = load_robot("copacabana")
    fr = FastRobot.from_robot(robot)
    pose6 = np.array([0.2, -0.1, 1.3, 0.1, 0.2, -0.1])
    outs = []
    for kern in (_PY_KERNELS["_ik_loops"], _ik_numpy):
        lengths, AT = np.empty(8), np.empty((6, 8))
        assert kern(pose6, fr.frame_anchors, fr.platform_anchors, fr.pulley_radii, fr.pulley_rotations, 0,
                    1e-9, lengths, AT) == 0  # fmt: skip
        outs.append((lengths, AT))
    np.testing.assert_allclose(outs[0][0], outs[1][0], atol=1e-13)
    np.testing.assert_allclose(outs[0][1], outs[1][1], atol=1e-13)


@pytest.mark.parametrize("backend", BACKENDS)
def test_fast_kinematics_errors(backend):
    robot = load_robot("copacabana")
    fr = FastRobot.from_robot(robot)
    a0 = robot.frame_anchors[0]
    with pytest.raises(PoseError, match="cable 1:"):
        fast_kinematics(fr, [*a0, 0.0, 0.0, 0.0] - np.r_[robot.platform_anchors[0], 0, 0, 0], backend)
    with pytest.raises(PoseError, match="shape"):
        fast_kinematics(fr, [0.0, 0.0, 1.0], backend)
    with pytest.raises(ValueError, match="backend"):
        fast_kinematics(fr, [0.0, 0.0, 1.0, 0, 0, 0], "fortran")


def test_qr_nullspace_kernel():
    robot = load_robot("copacabana")
    rng = np.random.default_rng(1)
    for _ in range(20):
        pose = np.r_[rng.uniform(-0.3, 0.3, 2), rng.uniform(0.5, 1.8), rng.uniform(-0.2, 0.2, 3)]
        AT = structure_matrix(robot, pose)
        w = rng.normal(size=6) * 100
        N, fp = np.empty((8, 2)), np.empty(8)
        assert _loops.PY_KERNELS["qr_particular_nullspace"](AT, w, 1e-10, N, fp) == 0
        np.testing.assert_allclose(AT @ N, 0, atol=1e-12)
        np.testing.assert_allclose(N.T @ N, np.eye(2), atol=1e-12)
        np.testing.assert_allclose(fp, np.linalg.pinv(AT) @ w, atol=1e-9)  # minimum-norm solution
    AT[5] = 0.0
    assert _loops.PY_KERNELS["qr_particular_nullspace"](AT, w, 1e-10, N, fp) == 1
    with pytest.raises(PoseError, match="rank"):
        preload_exact(AT, w, np.full(8, 300.0), np.full(8, 50.0), np.full(8, 700.0))


@pytest.mark.parametrize("backend", BACKENDS)
def test_preload_chain_equals_robot_api(backend):
    robot = load_robot("copacabana")
    fr = FastRobot.from_robot(robot)
    rng = np.random.default_rng(2)
    poses = np.column_stack([rng.uniform(-0.5, 0.5, (200, 2)), rng.uniform(0.1, 2.9, 200),
                             rng.uniform(-0.2, 0.2, (200, 3))])  # fmt: skip
    w = gravity_wrench(robot, poses, rng.uniform(0, 10, 200))
    eta = rng.random(200)
    ref = preload_forces(robot, poses, w, eta)
    n_bad = 0
    for i in range(200):
        _, AT = fast_kinematics(fr, poses[i], backend)
        fref = eta[i] * robot.f_max + (1 - eta[i]) * robot.f_min
        sol = preload_exact(AT, w[i], fref, robot.f_min, robot.f_max, backend=backend)
        assert (int(sol.status) == 0) == bool(ref.feasible[i])
        n_bad += int(sol.status) != 0
        np.testing.assert_allclose(sol.forces, ref.forces[i], atol=1e-7)
        np.testing.assert_allclose(AT @ sol.forces, w[i], atol=1e-9)
    assert 5 < n_bad < 150


def test_backend_names(monkeypatch):
    assert resolve_backend("numpy") == "numpy"
    assert resolve_backend("auto") == ("c" if _ccore.available() else "numpy")
    with pytest.raises(ValueError, match="backend must be one of"):
        resolve_backend("fortran")
    monkeypatch.setattr(fast, "_DEPRECATED", [])
    with pytest.warns(DeprecationWarning, match="numba"):
        assert resolve_backend("numba") == resolve_backend("auto")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        resolve_backend("numba")  # one warning per process
    assert not hasattr(fast, "numba_available")
    for gone in ("jit_kernels", "notice_cold_cache", "compile_notice"):
        assert not hasattr(fast, gone)


def test_backend_c_without_core(monkeypatch):
    monkeypatch.setattr(_ccore, "_STATE", {"module": None, "reason": "disabled for the test"})
    with pytest.raises(ImportError, match="disabled for the test"):
        resolve_backend("c")
    assert resolve_backend("auto") == "numpy"


def test_numba_not_imported():
    import subprocess
    import sys

    code = ("import sys, numpy as np, cablerobot as cr; r = cr.load_robot('copacabana'); "
            "p = [0, 0, 1, 0, 0, 0]; cr.preload_forces(r, p, cr.gravity_wrench(r, p), 0.5); "
            "cr.preload_forces(r, [[0, 0, 1, 0, 0, 0]] * 3, cr.gravity_wrench(r, p), 0.5); "
            "print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
