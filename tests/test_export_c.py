"""``cablerobot export-c``: the exported core builds and its host example reproduces a Python run.

The export of copacabana (APC) and box8 (APC and STD) is built with ``make`` under the strict
flags (and once with AddressSanitizer + UBSan); a CSV of synthetic readings (noise, a lag, NaN
readings and an infeasible stretch) is replayed through the host example ``main.c`` and its motor
speed commands are compared cycle by cycle with a Python ``ApcController`` / ``StdController``
(supervisor disabled, as the core has none yet) built with gains derived independently of the
exporter (``run_handling``'s own ``_force_gains``). Build tests skip without a C compiler / make.
"""

from __future__ import annotations

import functools
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import cablerobot as cr
from cablerobot.cli.main import main
from cablerobot.control.controllers import ApcController, StdController
from cablerobot.control.reference import SampledReference
from cablerobot.control.supervision import SupervisorOptions
from cablerobot.simulation import load_scenario
from cablerobot.simulation.runner import _force_gains

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
CC = shutil.which("cc") or shutil.which("gcc")
MAKE = shutil.which("make")
needs_cc = pytest.mark.skipif(CC is None or MAKE is None, reason="no C compiler (cc/gcc) or make found")

RTOL = 1e-9
CYCLES = 3000
DT = 1e-3  # handling_short's control period

ROBOTS = {
    "copacabana": lambda: cr.load_robot("copacabana"),
    "box8": lambda: cr.load_robot(ROOT / "tests" / "data" / "box8.toml"),
}


@functools.cache
def robot_named(name: str) -> cr.Robot:
    return ROBOTS[name]()


def _home(robot: cr.Robot) -> np.ndarray:
    if robot.name == "copacabana":
        return np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    a = robot.frame_anchors
    return np.concatenate([(a.min(0) + a.max(0)) / 2, np.zeros(3)])


@functools.cache
def readings(name: str) -> dict[str, np.ndarray]:
    """Target poses, eta and synthetic readings for CYCLES cycles.

    A smooth loop around the home pose; eta 0.1 -> 0.9 -> 0.3; forces = the exact preload of the
    gravity wrench (eta 0.4) + 3 N noise, cycles 1000..1299 add 0.9 f_max on cables 1 and 3 (an
    observed wrench with no distribution inside the limits); angles = targets delayed by 20
    cycles + 1 mrad noise; a few NaN readings.
    """
    robot = robot_named(name)
    rng = np.random.default_rng(11)
    t = np.arange(CYCLES) * DT
    s = 2 * np.pi * t / 2.5
    poses = np.repeat(_home(robot)[None, :], CYCLES, 0)
    poses[:, 0] += 0.15 * np.sin(s)
    poses[:, 1] += 0.1 * (1 - np.cos(s))
    poses[:, 2] += 0.05 * np.sin(2 * s)
    poses[:, 3] += 0.05 * np.sin(s)
    poses[:, 5] += 0.05 * np.sin(3 * s)
    eta = np.where(t < 0.9, 0.1, np.where(t < 1.8, 0.9, 0.3))
    phi_d = cr.motor_angles_from_lengths(robot, cr.cable_lengths(robot, poses))
    phi = np.vstack([np.repeat(phi_d[:1], 20, 0), phi_d[:-20]]) + rng.normal(0.0, 1e-3, phi_d.shape)
    w = cr.gravity_wrench(robot, poses)
    f = np.asarray(cr.preload_forces(robot, poses, w, 0.4).forces) + rng.normal(0.0, 3.0, (CYCLES, robot.m))
    f[1000:1300, [0, 2]] += 0.9 * np.asarray(robot.f_max)[[0, 2]]
    for k in (7, 444, 2100):
        f[k, k % robot.m] = np.nan
        phi[k + 1, (k + 3) % robot.m] = np.nan
    return {"t": t, "poses": poses, "eta": eta, "phi": phi, "f": f}


def _python_controller(kind: str, robot: cr.Robot, ref: SampledReference):
    """The controller ``run_handling`` builds for handling_short, supervisor off."""
    sc = load_scenario("handling_short")
    c = sc.controller
    sup = SupervisorOptions.for_robot(robot, enabled=False)
    if kind == "std":
        return StdController(
            robot, ref, kv=c.kv, velocity_feedforward=c.velocity_feedforward, supervision=sup
        )
    kp, ki = _force_gains(robot, sc, sc.trajectory.home())
    return ApcController(
        robot, ref, supervision=sup, kv=c.kv, kp=kp, ki=ki, kd=c.kd, output_limit=c.output_limit,
        f_min=c.f_min, f_max=c.f_max, velocity_feedforward=c.velocity_feedforward,
        force_margin=c.force_margin, integral_leak_time=c.integral_leak_time,
    )  # fmt: skip


def _header_value(text: str, name: str) -> float:
    m = re.search(rf"static const (?:double|int) crp_{name} = ([^;]+);", text)
    assert m, f"crp_{name} missing in cr_robot_params.h"
    return float(m.group(1))


def _export(tmp: Path, name: str, kind: str) -> Path:
    out = tmp / f"{name}_{kind}"
    robot_arg = "copacabana" if name == "copacabana" else str(ROOT / "tests" / "data" / "box8.toml")
    assert main(["export-c", robot_arg, "--controller", kind, "--out", str(out)]) == 0
    return out


def _make(out: Path, target: str = "all") -> None:
    res = subprocess.run([MAKE, "-C", str(out), target], capture_output=True, text=True)
    assert res.returncode == 0, f"make {target} failed (warnings are errors):\n{res.stdout}\n{res.stderr}"


def _replay(exe: Path, name: str, tmp: Path) -> np.ndarray:
    r = readings(name)
    robot = robot_named(name)
    rows = np.column_stack([r["t"], r["poses"], r["eta"], r["phi"], r["f"]])
    cols = ["t", *[f"y{k}" for k in range(robot.pose_size)], "eta",
            *[f"phi_{i + 1}" for i in range(robot.m)], *[f"f_{i + 1}" for i in range(robot.m)]]  # fmt: skip
    src = tmp / f"{name}_samples.csv"
    np.savetxt(src, rows, fmt="%.17g", delimiter=",", header=",".join(cols), comments="")
    dst = tmp / f"{exe.name}_{name}_omega.csv"
    res = subprocess.run([str(exe), str(src), str(dst)], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stderr == "", res.stderr  # no sanitizer report, no held cycle
    got = np.loadtxt(dst, delimiter=",", skiprows=1, ndmin=2)
    assert got.shape == (CYCLES, 1 + robot.m + 2)
    return got


def _python_run(kind: str, name: str) -> tuple[np.ndarray, np.ndarray, object]:
    r = readings(name)
    robot = robot_named(name)
    ctl = _python_controller(kind, robot, SampledReference(0.0, DT, r["poses"], r["eta"]))
    omega = np.empty((CYCLES, robot.m))
    feas = np.empty(CYCLES, bool)
    for k in range(CYCLES):
        omega[k] = ctl.step(k * DT, r["phi"][k], r["f"][k])
        feas[k] = ctl.feasible
    return omega, feas, ctl


def _relerr(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    return np.max(np.abs(got - want), axis=1) / np.maximum(1.0, np.max(np.abs(want), axis=1))


@needs_cc
@pytest.mark.parametrize(("name", "kind"), [("copacabana", "apc"), ("box8", "apc"), ("box8", "std")])
def test_export_builds_and_host_reproduces_python(tmp_path, name, kind):
    out = _export(tmp_path, name, kind)
    robot = robot_named(name)
    for f in ("cr_core.h", "cr_control.c", "cr_robot_params.h", "main.c", "Makefile", "CMakeLists.txt",
              "INTEGRATION.md"):  # fmt: skip
        assert (out / f).is_file(), f
    _make(out)
    want, feas, ctl = _python_run(kind, name)
    # the header carries the gains the Python controller uses (derived independently here)
    head = (out / "cr_robot_params.h").read_text()
    assert _header_value(head, "kv") == ctl.kv and _header_value(head, "dt") == ctl.dt
    if kind == "apc":
        for key, val in (("kp", ctl.pid.kp), ("ki", ctl.pid.ki), ("kd", ctl.pid.kd),
                         ("output_limit", ctl.pid.output_limit), ("force_margin", ctl.force_margin),
                         ("integral_leak_time", ctl.integral_leak_time)):  # fmt: skip
            assert _header_value(head, key) == val, key
    got = _replay(out / "cr_host", name, tmp_path)
    np.testing.assert_array_equal(got[:, 0], readings(name)["t"])
    omega, status, cfeas = got[:, 1 : 1 + robot.m], got[:, -2], got[:, -1]
    assert np.all(np.isin(status, [0, 1])), np.unique(status)
    err = _relerr(omega, want)
    assert err.max() <= RTOL, f"omega differs at cycle {int(err.argmax())}: {err.max():.2e}"
    assert np.all(np.abs(omega) <= np.asarray(robot.motor_speed_max))
    np.testing.assert_array_equal(cfeas.astype(bool), feas)
    if kind == "apc":
        assert feas.sum() > 100 and (~feas).sum() > 100, "the samples must have both kinds of cycles"
        assert np.any(status == 1)


@needs_cc
def test_export_sanitizers_and_cmake(tmp_path):
    out = _export(tmp_path, "copacabana", "apc")
    _make(out, "sanitize")
    got = _replay(out / "cr_host_san", "copacabana", tmp_path)
    want, _, _ = _python_run("apc", "copacabana")
    assert _relerr(got[:, 1:9], want).max() <= RTOL
    # a bad row: one line on stderr, exit 1
    bad = tmp_path / "bad.csv"
    bad.write_text("header\n0.0,1.0,2.0\n")
    res = subprocess.run([str(out / "cr_host_san"), str(bad), str(tmp_path / "o.csv")], capture_output=True,
                         text=True, timeout=30)  # fmt: skip
    assert res.returncode == 1 and len(res.stderr.strip().splitlines()) == 1 and "line 2" in res.stderr
    cmake = shutil.which("cmake")
    if cmake is None:
        pytest.skip("no cmake: CMakeLists.txt not built")
    build = tmp_path / "cmake-build"
    for cmd in ([cmake, "-S", str(out), "-B", str(build)], [cmake, "--build", str(build)]):
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stdout + res.stderr
    assert (build / "cr_host").is_file()


def test_export_writes_exact_parameters(tmp_path):
    """The generated arrays read back to the robot's doubles (no compiler needed)."""
    robot = robot_named("box8")
    out = _export(tmp_path, "box8", "apc")
    head = (out / "cr_robot_params.h").read_text()

    def arr(name: str) -> np.ndarray:
        m = re.search(rf"static const double crp_{name}\[[^\]]+\] = \{{([^}}]*)\}};", head)
        assert m, name
        return np.array(
            [float(v.replace("HUGE_VAL", "inf")) for v in m.group(1).replace("\n", " ").split(",")]
        )

    np.testing.assert_array_equal(arr("frame_anchors"), robot.frame_anchors.ravel())
    np.testing.assert_array_equal(arr("platform_anchors"), robot.platform_anchors.ravel())
    np.testing.assert_array_equal(arr("pulley_rotations"), robot.pulley_rotations.ravel())
    np.testing.assert_array_equal(arr("pulley_radii"), robot.pulley_radii)
    np.testing.assert_array_equal(arr("length_offsets"), robot.length_offsets)
    np.testing.assert_array_equal(arr("scale"), robot.gear_ratios / robot.drum_radii)
    c = load_scenario("handling_short").controller
    for key in ("f_min", "f_max"):
        want = getattr(robot, key) if getattr(c, key) is None else getattr(c, key)
        np.testing.assert_array_equal(arr(key), np.broadcast_to(want, (robot.m,)))
    assert "#define CRP_M 8" in head and "#define CRP_CONTROLLER_APC 1" in head


def _one_error_line(capsys) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    err = [ln for ln in lines if not ln.startswith("cablerobot: warning: ")]  # e.g. CASPR defaults
    assert len(err) == 1, lines
    assert err[0].startswith("cablerobot: error: ")
    return err[0]


def test_cli_refuses_non_empty_out_and_bad_input(tmp_path, capsys):
    out = tmp_path / "x"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["export-c", "copacabana", "--out", str(out)]) == 2
    assert "--force" in _one_error_line(capsys)
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    assert main(["export-c", "copacabana", "--out", str(out), "--force"]) == 0
    assert (out / "cr_robot_params.h").is_file() and (out / "keep.txt").is_file()
    capsys.readouterr()

    fresh = tmp_path / "fresh"
    assert main(["export-c", "copacabana", "--scenario", "no_such_scenario", "--out", str(fresh)]) == 2
    assert "no_such_scenario" in _one_error_line(capsys)
    assert main(["export-c", str(tmp_path / "nope.toml"), "--out", str(fresh)]) == 2
    _one_error_line(capsys)
    crane = DATA / "caspr" / "NIST_ROBOCRANE"
    if crane.is_dir():  # m = n: APC refused, STD exported
        assert main(["export-c", str(crane), "--out", str(fresh)]) == 2
        assert "APC needs redundant cables" in _one_error_line(capsys)
        assert main(["export-c", str(crane), "--controller", "std", "--out", str(fresh)]) == 0
        assert "#define CRP_CONTROLLER_APC 0" in (fresh / "cr_robot_params.h").read_text()
    else:
        assert not fresh.exists()


def test_cli_help(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["export-c", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "--controller" in text and "--scenario" in text and "--out" in text


@needs_cc
def test_names_from_the_users_file_cannot_break_out_of_comments(tmp_path):
    # a robot or cable name with "*/" ended the generated comment and pasted code into the build
    evil = cr.load_robot("copacabana").replace(
        name="evil */ #error injected /*", cable_names=("a*/b", *[str(i) for i in range(2, 9)])
    )
    path = tmp_path / "evil.toml"
    cr.save_robot(evil, path)
    out = tmp_path / "evil_export"
    assert main(["export-c", str(path), "--out", str(out)]) == 0
    header = (out / "cr_robot_params.h").read_text()
    assert "#error injected" in header  # the name is kept, as text inside the comment
    _make(out)  # would stop at the "#error" (or a syntax error) if the comment had been broken


def test_exported_files_are_the_bound_core_and_memory_bound_holds():
    """The export ships exactly the controller sources the binding compiles, and the header's
    fallback memory bound covers cr_apc_size / cr_std_size for every supported m and n."""
    import runpy

    from cablerobot import _ccore
    from cablerobot.studies import export_c as ex

    core = Path(cr.__file__).parent / "core_c"
    build = runpy.run_path(str(core / "build_cffi.py"), run_name="not_main")
    exported_c = tuple(name for name in ex.CONTROLLER_FILES if name.endswith(".c"))
    assert exported_c == tuple(build["CORE_SOURCES"])
    for name in ex.CONTROLLER_FILES:
        assert (core / name).is_file(), name
    mod = _ccore.load()
    if mod is None:
        pytest.skip(f"compiled core not available: {_ccore.reason()}")
    for n in (2, 3, 6):
        for m in range(n, 33):
            doubles = eval(ex.MEMORY_BOUND_DOUBLES.replace("CRP_M", str(m)))  # our own constant expression
            assert 8 * doubles >= mod.lib.cr_apc_size(m, n), (m, n)
            assert 8 * doubles >= mod.lib.cr_std_size(m, n), (m, n)
