"""Benchmark of the C99 real-time core: the per-cycle chain timed inside C, beside today's Python chain.

Run::

    .venv/bin/python benchmarks/c_core.py [--poses 2000] [--repeats 5] [--eta 0.2] [--realtime]

``--realtime`` times as a controller task runs: SCHED_FIFO priority and one CPU (root or CAP_SYS_NICE).
Without it, the p99.9 of back-to-back cycles on a shared machine is mostly the machine's interruptions.

Builds ``src/cablerobot/core_c`` with ``-O3`` as the binding does (plus ``tests/c/cr_harness.c``) into a
temporary folder, then times ``cr_preload_cycle`` (pulley IK + ``A^T`` + QR nullspace + particular
solution + exact preload) per cycle with ``clock_gettime`` inside C along a recorded path of poses
(the poses of ``benchmarks/preload.py``: half the paper's vertical path, half random interior
poses; copacabana, gravity wrench). Beside it, in the same process and on the same poses, the
Python chain of ``benchmarks/preload.py`` (``fast_kinematics`` + ``preload_exact``; on the C
batch kernels, and numpy). Prints a markdown table: median, p99, p99.9 in us and the ratio of the
medians to the C core.

Second table (issue 10, second piece): the controller step. ``cr_apc_step`` / ``cr_std_step``
(IK at the target, position law, observer, exact preload, force PID, integral projection, clip)
timed inside C cycle by cycle along a 1 kHz reference on copacabana (a smooth loop around the
home pose with eta stepping 0.1 / 0.9 / 0.3, synthetic encoder and force readings), beside
``ApcController.step`` / ``StdController.step`` called from Python on the same inputs (with the
supervisor as users get it, and disabled as in the C core; ``core="python"``), and the default
compiled cycle ``ApcController(..., core="auto")`` / ``StdController(...)`` (one cffi call per step into
``cr_apc_cycle`` / ``cr_std_cycle``, supervisor on; needs the compiled ``cablerobot._cr_core``).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from cablerobot import _ccore, gravity_wrench, load_robot
from cablerobot.kinematics.fast import FastRobot, fast_kinematics
from cablerobot.statics.exact import preload_exact

HERE = Path(__file__).resolve().parent


def _module(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


cc = _module(HERE.parent / "tests" / "c" / "cr_ctypes.py", "cr_ctypes")
ctl_c = _module(HERE.parent / "tests" / "c" / "cr_control_ctypes.py", "cr_control_ctypes")
reference_loop = _module(HERE / "_reference_loop.py", "_reference_loop").reference_loop


def _poses(k: int, rng: np.random.Generator) -> np.ndarray:
    """Half on the paper's vertical path (interior part), half random interior poses (copacabana)."""
    h = k // 2
    path = np.zeros((h, 6))
    path[:, 2] = np.linspace(0.3, 2.0, h)
    rnd = np.column_stack(
        [rng.uniform(-0.4, 0.4, (k - h, 2)), rng.uniform(0.5, 1.8, k - h), rng.uniform(-0.1, 0.1, (k - h, 3))]
    )
    return np.vstack([path, rnd])


def _stats(us: np.ndarray) -> tuple[float, float, float]:
    return float(np.median(us)), float(np.percentile(us, 99)), float(np.percentile(us, 99.9))


def time_python_chain(robot, poses, w, eta, backend, repeats):
    """Per-cycle seconds of fast_kinematics + preload_exact (as benchmarks/preload.py), and statuses."""
    fr = FastRobot.from_robot(robot)
    fmin, fmax = np.array(robot.f_min), np.array(robot.f_max)
    fref = eta * fmax + (1 - eta) * fmin
    out = (np.empty(robot.m), np.empty((robot.n, robot.m)))
    for i in range(min(20, len(poses))):  # warm up (JIT, caches)
        _, AT = fast_kinematics(fr, poses[i], backend, out=out)
        preload_exact(AT, w[i], fref, fmin, fmax, backend=backend)
    samples = []
    status = np.empty(len(poses), dtype=int)
    for _ in range(repeats):
        for i in range(len(poses)):
            t0 = time.perf_counter()
            _, AT = fast_kinematics(fr, poses[i], backend, out=out)
            sol = preload_exact(AT, w[i], fref, fmin, fmax, backend=backend)
            samples.append(time.perf_counter() - t0)
            status[i] = int(sol.status)
    return np.asarray(samples) * 1e6, status


def control_inputs(robot, cycles: int, dt: float = 1e-3, seed: int = 0) -> dict:
    """A 1 kHz reference (smooth loop around the home pose, eta 0.1 / 0.9 / 0.3) and readings."""
    from cablerobot import cable_lengths, motor_angles_from_lengths, preload_forces
    from cablerobot.control.reference import SampledReference

    rng = np.random.default_rng(seed)
    poses, eta = reference_loop(cycles, dt)
    phi = motor_angles_from_lengths(robot, cable_lengths(robot, poses)) + rng.normal(
        0, 1e-3, (cycles, robot.m)
    )
    f = np.asarray(preload_forces(robot, poses, gravity_wrench(robot, poses), 0.4).forces)
    f = f + rng.normal(0, 3.0, f.shape)
    return {"ref": SampledReference(0.0, dt, poses, eta), "poses": poses, "eta": eta, "phi": phi, "f": f}


def time_python_steps(ctl, inp, repeats: int) -> np.ndarray:
    """Per-call microseconds of ``ctl.step`` over the inputs, ``repeats`` passes (one untimed first)."""
    phi, f, dt = inp["phi"], inp["f"], inp["ref"].dt
    samples = []
    for rep in range(repeats + 1):
        for k in range(len(phi)):
            t0 = time.perf_counter()
            ctl.step(k * dt, phi[k], f[k])
            t1 = time.perf_counter()
            if rep:
                samples.append(t1 - t0)
    return np.asarray(samples) * 1e6


def control_table(robot, cycles: int, repeats: int) -> list[tuple]:
    """Rows (what, samples, median, p99, p99.9) of the controller step, C and Python."""
    from cablerobot.control.controllers import ApcController, StdController
    from cablerobot.control.supervision import SupervisorOptions

    inp = control_inputs(robot, cycles)
    off = SupervisorOptions.for_robot(robot, enabled=False)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        lib = ctl_c.load(ctl_c.build(Path(tmp), opt="-O3"))
        for kind, cls in (("apc", ApcController), ("std", StdController)):
            par = ctl_c.params(
                cls(robot, inp["ref"], supervision=off, **({"force_margin": 10.0} if kind == "apc" else {}))
            )
            ns = ctl_c.time_control(
                lib, robot, par, inp["poses"], inp["eta"], inp["phi"], inp["f"], repeats, apc=kind == "apc"
            )
            rows.append((f"C `cr_{kind}_step` (timed inside C)", len(ns), *_stats(ns / 1e3)))
    for kind, cls in (("apc", ApcController), ("std", StdController)):
        kw = {"force_margin": 10.0} if kind == "apc" else {}
        for label, sup in (("supervisor on", None), ("supervisor off", off)):
            ctl = cls(robot, inp["ref"], supervision=sup, core="python", **kw)  # the numpy reference
            us = time_python_steps(ctl, inp, max(1, repeats // 5))
            rows.append((f'Python `{cls.__name__}.step`, `core="python"` ({label})', len(us), *_stats(us)))
    if _ccore.available():  # the compiled cycle (the default, one cffi call per step) beside the Python path
        for kind, cls in (("apc", ApcController), ("std", StdController)):
            kw = {"force_margin": 10.0} if kind == "apc" else {}
            f_min = robot.f_min if kind == "apc" else None
            # the synthetic readings do not follow the commands: without a loosened drive check the
            # supervisor flags every drive as saturated within 15 cycles
            sup = SupervisorOptions.for_robot(robot, planned_f_min=f_min, drive_speed_error=1e3)
            for core in ("python", "auto"):
                us, share = time_fresh_steps(
                    lambda c=core, s=sup, k=cls, a=kw: k(robot, inp["ref"], supervision=s, core=c, **a),
                    inp,
                    repeats,
                )
                what = f'`{cls.__name__}.step`, `core="{core}"` (supervisor on, drive check loosened'
                rows.append((f"Python {what}; {share:.0%} of cycles in C)", len(us), *_stats(us)))
    return rows


def time_fresh_steps(make, inp, repeats: int) -> tuple[np.ndarray, float]:
    """As :func:`time_python_steps` with a fresh controller ``make()`` per pass; also the share of
    cycles that ran in the compiled core (``core_active`` before the step)."""
    phi, f, dt = inp["phi"], inp["f"], inp["ref"].dt
    samples, in_c = [], 0
    for rep in range(repeats + 1):
        ctl = make()
        for k in range(len(phi)):
            active = ctl.core_active
            t0 = time.perf_counter()
            ctl.step(k * dt, phi[k], f[k])
            t1 = time.perf_counter()
            if rep:
                samples.append(t1 - t0)
                in_c += active
    return np.asarray(samples) * 1e6, in_c / max(1, len(samples))


def _realtime() -> str:
    """Real-time priority and one CPU for this process (Linux); the line that says what was set."""
    import os

    cpu = max(os.sched_getaffinity(0))
    try:
        os.sched_setaffinity(0, {cpu})
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(50))
    except (AttributeError, PermissionError, OSError) as exc:
        return f"--realtime: not available ({exc}); timing at normal priority"
    return f"--realtime: SCHED_FIFO priority 50 on CPU {cpu}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=2000, help="poses on the recorded path")
    parser.add_argument("--repeats", type=int, default=5, help="timed passes over the path")
    parser.add_argument("--eta", type=float, default=0.2)
    parser.add_argument("--cycles", type=int, default=3000, help="controller steps on the 1 kHz reference")
    parser.add_argument(
        "--realtime", action="store_true",
        help="run as a controller task would: SCHED_FIFO priority 50, pinned to the last CPU (needs root or "
        "CAP_SYS_NICE; same as `chrt -f 50 taskset -c N`)",
    )
    args = parser.parse_args(argv)
    if args.realtime:
        print(_realtime())
    if cc.compiler() is None:
        print("no C compiler (cc/gcc) found: nothing to benchmark")
        return 1
    robot = load_robot("copacabana")
    rng = np.random.default_rng(0)
    poses = _poses(args.poses, rng)
    w = gravity_wrench(robot, poses)
    geo = cc.geometry(robot)
    fmin, fmax = np.array(robot.f_min), np.array(robot.f_max)
    with tempfile.TemporaryDirectory() as tmp:
        lib = cc.load(cc.build(Path(tmp), opt="-O3"))
        rows = []
        c_med = {}
        worst = []  # per pose the fastest of the passes: what the pose costs without the machine's noise
        for eta in (args.eta, 0.0, 1.0):
            ns, st = cc.time_cycles(lib, geo, poses, w, np.full(len(poses), eta), fmin, fmax, args.repeats)
            med, p99, p999 = _stats(ns / 1e3)
            c_med[eta] = med
            per_pose = (ns / 1e3).reshape(args.repeats, -1).min(axis=0)
            ok = st == 0
            worst.append((eta, np.percentile(per_pose, 99.9), per_pose[ok].max(initial=0.0),
                          per_pose[~ok].max(initial=0.0), int(np.count_nonzero(~ok))))
            rows.append((f"C core, eta = {eta:g}", len(ns), med, p99, p999, int(np.sum(st == 0)), st))
        # a robot with rho = 3 (copacabana with cable 4 duplicated): the dual active set
        r9 = robot.select_cables([*range(8), 3])
        ns, st = cc.time_cycles(
            lib, cc.geometry(r9), poses, w, np.full(len(poses), args.eta), r9.f_min, r9.f_max, args.repeats
        )
        med, p99, p999 = _stats(ns / 1e3)
        name = f"C core, rho = 3 (copacabana + cable 4 again), eta = {args.eta:g}"
        rows.append((name, len(ns), med, p99, p999, int(np.sum(st == 0)), st))
    ref_status = None
    for be in ("c", "numpy"):
        reps = args.repeats if be == "c" else 1
        us, st = time_python_chain(robot, poses, w, args.eta, be, reps)
        med, p99, p999 = _stats(us)
        name = f"Python chain fast_kinematics + preload_exact ({be})"
        rows.append((name, len(us), med, p99, p999, int(np.sum(st == 0)), st))
        ref_status = st if ref_status is None else ref_status
    same = bool(np.array_equal(rows[0][6], ref_status))
    print(
        f"## C real-time core: per-cycle chain (copacabana, {len(poses)} poses)\n"
    )
    ref = c_med[args.eta]
    head = f"median / C core at eta = {args.eta:g}"
    print(f"| what | cycles | median [us] | p99 [us] | p99.9 [us] | {head} | feasible |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, k, med_, p99_, p999_, feas, _ in rows:
        cells = f"{med_:.2f} | {p99_:.2f} | {p999_:.2f} | {med_ / ref:.1f}x"
        print(f"| {name} | {k} | {cells} | {feas} of {len(poses)} |")
    print(f"\nC and Python statuses equal on every pose (eta = {args.eta:g}): {same}")
    print("\nPer pose, the fastest of the passes (its own cost, without the machine's interruptions):\n")
    print("| eta | p99.9 [us] | slowest feasible pose [us] | slowest infeasible pose [us] | infeasible |")
    print("|---:|---:|---:|---:|---:|")
    for eta, p999_, wf, wi, ni in worst:
        print(f"| {eta:g} | {p999_:.2f} | {wf:.2f} | {wi:.2f} | {ni} of {len(poses)} |")
    print("Targets (issue 10): core cycle median <= 3 us, p99.9 <= 10 us.")
    rows = control_table(robot, args.cycles, args.repeats)
    print(f"\n## Controller step, copacabana, {args.cycles} cycles at 1 kHz, margin 10 N (APC)\n")
    c_apc = rows[0][2]
    print("| what | steps | median [us] | p99 [us] | p99.9 [us] | median / C APC step |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, k, med_, p99_, p999_ in rows:
        print(f"| {name} | {k} | {med_:.2f} | {p99_:.2f} | {p999_:.2f} | {med_ / c_apc:.1f}x |")
    print("\nTargets (issue 10): APC core cycle inside C median <= 3 us, p99.9 <= 10 us.")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
