"""Robots with more cables than the compiled core takes (``m > CR_MAX_CABLES`` = 32).

The prepared APIs (planners, plant, controllers) run their numpy implementations for such a robot,
with one warning line naming the reason, and give the results of the batch functions (which run
numpy for it too) and of independent statics; ``core="c"`` is refused with a ``ModelError``.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import cablerobot as cr
from cablerobot import _ccore
from cablerobot.control import ApcController, SampledReference, StdController
from cablerobot.errors import ModelError
from cablerobot.kinematics.poses import rotation_matrix
from cablerobot.simulation import Plant, PlantOptions, static_distribution

M = 40
POSE = np.array([0.05, -0.05, 1.0, 0.03, -0.02, 0.05])

needs_core = pytest.mark.skipif(not _ccore.available(), reason="the compiled core is not built")


@pytest.fixture(scope="module")
def robot40() -> cr.Robot:
    """copacabana's eight cables five times over, frame anchors moved apart by up to 5 cm, EA / 5
    (the same total stiffness), cables named 1 ... 40."""
    base = cr.load_robot("copacabana")
    r = base.select_cables(list(range(8)) * 5, name="copacabana40")
    a = r.frame_anchors + np.random.default_rng(40).uniform(-0.05, 0.05, (M, 3))
    return r.replace(frame_anchors=a, EA=r.EA / 5, cable_names=tuple(str(i + 1) for i in range(M)))


@pytest.fixture
def fresh_warnings(monkeypatch):
    """Forget which "too many cables" warnings this process has issued (they are once per process)."""
    monkeypatch.setitem(_ccore._STATE, "warned_m", set())


def _poses(k: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xy, z, angles = rng.uniform(-0.3, 0.3, (k, 2)), rng.uniform(0.7, 1.5, k), rng.uniform(-0.1, 0.1, (k, 3))
    return np.column_stack([xy, z, angles])


def test_robot_is_beyond_the_core(robot40):
    assert robot40.m == M and robot40.n == 6 and robot40.cable_label(39) == "cable 40"
    if _ccore.available():
        assert _ccore.max_cables() == 32 < M


@needs_core
def test_planners_fall_back_with_one_warning_naming_m(robot40, fresh_warnings):
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        kin = cr.KinematicsPlanner(robot40)
        planner = cr.PreloadPlanner(robot40)
        kin.copy(), planner.copy()
    assert not kin.compiled and not planner.compiled
    assert len(rec) == 1, [str(w.message) for w in rec]
    msg = str(rec[0].message)
    assert "'copacabana40' has m = 40 cables" in msg and "CR_MAX_CABLES = 32" in msg and "\n" not in msg
    assert rec[0].filename == __file__  # points at the caller


def test_kinematics_planner_equals_the_batch_functions(robot40, fresh_warnings):
    poses = _poses(60, 1)
    lengths, AT = cr.cable_lengths(robot40, poses), cr.structure_matrix(robot40, poses)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        kin = cr.KinematicsPlanner(robot40)
    out = (np.empty(M), np.empty((6, M)))
    for k, pose in enumerate(poses):
        lk, ATk = kin.lengths_and_structure(pose)
        np.testing.assert_allclose(lk, lengths[k], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ATk, AT[k], rtol=0, atol=1e-12)
        assert kin.lengths_and_structure(pose, out=out)[1] is out[1]
    # independent of the batch functions: straight-line lengths in the standard model
    std = cr.KinematicsPlanner(robot40, model="standard")
    b = robot40.platform_anchors @ rotation_matrix(poses[0, 3:]).T
    straight = np.linalg.norm(poses[0, :3] + b - robot40.frame_anchors, axis=1)
    np.testing.assert_allclose(std.lengths_and_structure(poses[0])[0], straight, rtol=1e-12)


def test_preload_planner_equals_preload_forces(robot40, fresh_warnings):
    poses = _poses(30, 2)
    rng = np.random.default_rng(3)
    w = cr.gravity_wrench(robot40, poses, payload_mass=rng.uniform(0.0, 20.0, 30))
    eta = rng.uniform(0.0, 1.0, 30)
    ref = cr.preload_forces(robot40, poses, w, eta, method="exact")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        planner = cr.PreloadPlanner(robot40)
    for k in range(30):
        res = planner.solve(poses[k], w[k], eta[k])
        assert res.status == ref.status[k] and res.feasible == bool(ref.feasible[k])
        np.testing.assert_allclose(res.forces, ref.forces[k], rtol=0, atol=1e-9 * ref.forces[k].max())
        # independent: the forces balance the wrench within the limits
        AT = cr.structure_matrix(robot40, poses[k])
        np.testing.assert_allclose(AT @ res.forces, w[k], atol=1e-7 * (1 + np.abs(w[k]).max()))
        if res.feasible:
            assert np.all(res.forces >= robot40.f_min - 1e-6) and np.all(res.forces <= robot40.f_max + 1e-6)
    assert ref.feasible.any()
    # the entry checks of the compiled path hold on the numpy path as well
    one = r"`pose` has values beyond .* at pose \[0\.e\+000 0\.e\+000 1\.e\+300"
    with pytest.raises(cr.PoseError, match=one) as exc:
        planner.solve(np.array([0.0, 0.0, 1e300, 0.0, 0.0, 0.0]), w[0], 0.5)
    assert "batch index" not in str(exc.value)  # one pose: no empty index "()"
    batch = poses[:3].copy()
    batch[2, 1] = np.nan
    in_batch = r"`poses` has non-finite values at pose \[.*nan.*\] at batch index \(2,\)$"
    with pytest.raises(cr.PoseError, match=in_batch):
        cr.cable_lengths(robot40, batch)
    bad = w[0].copy()
    bad[1] = 1e302
    with pytest.raises(ValueError, match="`w_c` has non-finite values or values beyond"):
        planner.solve(poses[0], bad, 0.5)


def test_plant_runs_numpy_and_holds_the_static_forces(robot40, fresh_warnings):
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        plant = Plant(robot40, PlantOptions(locked_drives=True))
    assert not plant.compiled
    if _ccore.available():
        assert len(rec) == 1 and "m = 40 cables" in str(rec[0].message)
    f = static_distribution(robot40, POSE, 0.3)
    plant.set_rest(POSE, f)
    np.testing.assert_allclose(plant.f_plat, f, rtol=1e-9)
    for _ in range(5):
        plant.advance(np.zeros(M), 2e-3)
    assert np.all(np.isfinite(plant.x))
    assert np.abs(plant.pose() - POSE).max() < 1e-9
    np.testing.assert_allclose(plant.f_plat, f, rtol=1e-6)
    # independent statics: the forces hold the platform's weight
    AT = cr.structure_matrix(robot40, plant.pose())
    np.testing.assert_allclose(AT @ plant.f_plat, cr.gravity_wrench(robot40, POSE), atol=1e-5)
    # moving: a pushed platform stays finite and near its rest pose
    x = plant.x.copy()
    x[7:10] = [0.02, -0.01, 0.01]
    plant.x = x
    plant.advance(np.zeros(M), 0.01)
    assert np.all(np.isfinite(plant.x)) and 1e-5 < np.abs(plant.pose() - POSE).max() < 1e-3


def _reference(robot: cr.Robot) -> SampledReference:
    return SampledReference(0.0, 1e-3, np.tile(POSE, (3, 1)), np.full(3, 0.3))


@needs_core
def test_controllers_run_python_with_one_warning_and_refuse_core_c(robot40, fresh_warnings):
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        std = StdController(robot40, _reference(robot40))
        apc = ApcController(robot40, _reference(robot40))
    assert not std.core_active and not apc.core_active
    assert len(rec) == 1, [str(w.message) for w in rec]
    assert "StdController: robot 'copacabana40' has m = 40 cables" in str(rec[0].message)
    assert "not available" not in str(rec[0].message)  # not the text of a missing build
    phi = cr.motor_angles_from_lengths(robot40, cr.cable_lengths(robot40, POSE))
    f = static_distribution(robot40, POSE, 0.3)
    assert np.all(np.isfinite(std.step(0.0, phi, f))) and np.all(np.isfinite(apc.step(0.0, phi, f)))
    for cls in (StdController, ApcController):
        with pytest.raises(ModelError, match=r"core='c'\): robot 'copacabana40' has m = 40 cables.*= 32"):
            cls(robot40, _reference(robot40), core="c")


def test_handling_cli_runs_on_40_cables(robot40, tmp_path, capsys, fresh_warnings):
    from cablerobot.cli.main import main

    path = cr.save_robot(robot40, tmp_path / "robot40.toml")
    out = tmp_path / "out"
    code = main(["handling", str(path), "--scenario", "handling_short", "--controller", "std", "--duration",
                 "0.02", "--csv-rate", "0", "--no-progress", "--out", str(out)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 0, err
    assert "Traceback" not in err and "controller init failed" not in err
    if _ccore.available():
        lines = [ln for ln in err.splitlines() if "m = 40 cables" in ln]
        assert len(lines) == 1, err
    summary = json.loads((out / "summary.json").read_text())
    std = summary["controllers"]["std"]
    assert len(std["forces"]["share_below_f_min"]) == M
    assert 0.0 < std["forces"]["min_N"] < std["forces"]["max_N"] < robot40.f_max.max()
    # the encoder-FK pose is the forward kinematics of the encoders (numpy for m > CR_MAX_CABLES),
    # not memory the C core never wrote: its error is the true error's within the encoder resolution
    fk_err, true_err = std["pose_error_fk"], std["pose_error_true"]
    assert fk_err["position_max_m"] < 1e-3 and fk_err["rotation_max_rad"] < 1e-2, fk_err
    assert abs(fk_err["position_max_m"] - true_err["position_max_m"]) < 1e-5


def test_encoder_pose_of_40_cables_is_their_forward_kinematics(robot40, fresh_warnings):
    from cablerobot.simulation import run_handling

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        log = run_handling(robot40, "handling_short", controller="std", duration=0.02)
    enc, true = log.encoder_pose, log.true_pose
    assert enc.shape == true.shape and np.all(np.isfinite(enc))
    assert np.abs(enc[:, :3] - true[:, :3]).max() < 1e-5  # m: encoder resolution, not ~6e2 m of garbage
    assert np.abs(enc[:, 3:] - true[:, 3:]).max() < 1e-4  # rad
    # independent: the public forward kinematics of the logged (quantised) motor angles
    for k in range(enc.shape[0]):
        ref = cr.forward_kinematics_from_motor_angles(robot40, log.motor_angles[k], guess=true[k])
        assert ref.success
        np.testing.assert_allclose(enc[k], ref.pose, rtol=0, atol=1e-9)


@needs_core
def test_encoder_fk_refuses_a_failed_c_call(robot40):
    from cablerobot.simulation.runner import _EncoderFK

    robot = cr.load_robot("copacabana")
    fk = _EncoderFK(robot, POSE)
    assert fk._c is not None and _EncoderFK(robot40, POSE)._c is None  # m > 32: numpy FK
    lengths = cr.cable_lengths(robot, POSE)
    np.testing.assert_allclose(fk.solve(lengths), POSE, atol=1e-9)
    _, ptr, work = fk._c
    fk._c = (lambda *args: -2, ptr, work)  # CR_SIM_BAD_ARGUMENT: out not written
    with pytest.raises(ModelError, match=r"cr_sim_fk returned -2, m = 8 cables"):
        fk.solve(lengths)


def test_export_refuses_more_cables_than_the_core(robot40, tmp_path, monkeypatch):
    from cablerobot import deploy

    cap = 32 if not _ccore.available() else _ccore.max_cables()
    with pytest.raises(ModelError, match=rf"'copacabana40' has 40 cables; the C core handles at most {cap} "):
        deploy.export_c(robot40, tmp_path / "out")
    assert not (tmp_path / "out").exists()  # refused before writing anything
    monkeypatch.setattr(_ccore, "max_cables", lambda: 0)  # no compiled core: the cap of the shipped cr_core.h
    assert deploy.core_max_cables() == 32
