"""Closed-loop handling simulation: plant + STD/APC controller on the scenario's timeline."""

from __future__ import annotations

import gc
import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Literal

import numpy as np

from cablerobot import _ccore
from cablerobot.atomic import atomic_path, deferred_interrupts
from cablerobot.control import ControlEvent, SampledReference, StdController
from cablerobot.control._kernels import fk_gauss_newton as _fk_reference
from cablerobot.control.controllers import apc_redundancy_message
from cablerobot.control.parameters import ControllerParameters, build_controller
from cablerobot.control.tuning import check_gains
from cablerobot.errors import ModelError, PoseError, ScenarioError
from cablerobot.kinematics.drives import motor_angles_from_lengths
from cablerobot.kinematics.inverse import cable_lengths
from cablerobot.model.io import load_robot
from cablerobot.model.robot import Robot
from cablerobot.simulation.controller_setup import scenario_controller_parameters
from cablerobot.simulation.mismatch import perturbed_robot
from cablerobot.simulation.plant import Plant, PlantOptions, static_distribution
from cablerobot.simulation.scenario import Scenario, load_scenario
from cablerobot.simulation.stability import DEFAULT_SUBSTEP, choose_substep, plant_stability

__all__ = [
    "CONTROLLERS",
    "CYCLE_CHUNK",
    "ControllerName",
    "RunMemory",
    "SimulationLog",
    "load_log",
    "run_handling",
    "run_memory",
]

ControllerName = Literal["std", "apc"]
CONTROLLERS: tuple[str, ...] = ("std", "apc")

#: control cycles whose reference, sensor noise and load/jam profile are made at a time (the noise and
#: the profiles are not held for the whole run; the same numbers as made at once)
CYCLE_CHUNK = 32768


@dataclass(frozen=True, eq=False)
class SimulationLog:
    """Time series of one closed-loop run, sampled every ``log_interval``.

    ``log_interval`` is the scenario's ``log_interval`` times the run's ``log_every``
    (:func:`run_handling`); ``step_times`` has every control cycle whatever the log interval.

    Arrays have ``K`` rows (log samples) unless noted; forces in N, poses as
    ``[x, y, z, alpha, beta, gamma]`` (m, rad).

    Attributes
    ----------
    t : (K,) s
    target_pose, true_pose : (K, 6)
    encoder_pose : (K, 6)
        Forward kinematics (controller's model) of the encoder angles, as the
        real experiment measured the pose.
    forces_true : (K, m)
        Cable forces at the platform.
    forces_measured : (K, m)
        Winch force sensors (friction, bias, noise).
    forces_target : (K, m)
        APC's ``f_tar``; NaN for STD (no force target).
    eta : (K,)
    observed_wrench : (K, 6)
        ``A^T(y_tar) f_meas``.
    feasible : (K,) bool
        False if some control step since the previous sample had no feasible
        force distribution (always True for STD).
    motor_angles : (K, m) rad
    omega_cmd : (K, m) rad/s
    motor_torques : (K, m) N m
    load_share : (K,)
        Share of the object's weight on the hook.
    jam_force : (K,) N
        Magnitude of the extra downward pull.
    step_times : (S,) s
        Wall time of every controller ``step`` (S control cycles).
    events : tuple of ControlEvent
        The controller's reactions (see :mod:`cablerobot.control.supervision`)
        and, with kinds ``inject_<fault kind>`` / ``end_<fault kind>``, the
        start and end of every injected fault of the scenario's ``[[faults]]``,
        in time order.
    controller, scenario, robot, cable_names, seed, control_period, log_interval,
    f_min, f_max, wall_time, jam_window, load_window, unload_window
        Metadata; ``wall_time`` is the run's wall-clock time (s).
    """

    t: np.ndarray
    target_pose: np.ndarray
    true_pose: np.ndarray
    encoder_pose: np.ndarray
    forces_true: np.ndarray
    forces_measured: np.ndarray
    forces_target: np.ndarray
    eta: np.ndarray
    observed_wrench: np.ndarray
    feasible: np.ndarray
    motor_angles: np.ndarray
    omega_cmd: np.ndarray
    motor_torques: np.ndarray
    load_share: np.ndarray
    jam_force: np.ndarray
    step_times: np.ndarray
    controller: str = ""
    scenario: str = ""
    robot: str = ""
    cable_names: tuple[str, ...] = ()
    seed: int = 0
    control_period: float = 1e-3
    log_interval: float = 1e-2
    f_min: np.ndarray = field(default_factory=lambda: np.zeros(0))
    f_max: np.ndarray = field(default_factory=lambda: np.zeros(0))
    wall_time: float = 0.0
    load_window: tuple[float, float] = (np.inf, np.inf)
    unload_window: tuple[float, float] = (np.inf, np.inf)
    jam_window: tuple[float, float] = (np.inf, np.inf)
    events: tuple[ControlEvent, ...] = ()

    @property
    def duration(self) -> float:
        """Simulated time (s)."""
        return float(self.step_times.size * self.control_period)

    @property
    def real_time_factor(self) -> float:
        """Simulated time over wall time (> 1: faster than real time)."""
        return self.duration / self.wall_time if self.wall_time > 0 else float("inf")

    @property
    def has_force_target(self) -> bool:
        """True for controllers with a force target (APC)."""
        return bool(np.all(np.isfinite(self.forces_target)))

    def save_npz(self, path: str | Path) -> None:
        """Write all arrays and metadata to a compressed ``.npz`` file, atomically (see :func:`load_log`)."""
        data = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "events":
                data["events_t"] = np.array([e.t for e in v], dtype=float)
                data["events_kind"] = np.array([e.kind for e in v], dtype=str)
                data["events_cable"] = np.array([e.cable for e in v], dtype=np.int64)
                data["events_reason"] = np.array([e.reason for e in v], dtype=str)
                continue
            data[f.name] = np.asarray(v)
        final = Path(path) if str(path).endswith(".npz") else Path(f"{path}.npz")  # as numpy names it
        with atomic_path(final) as tmp, deferred_interrupts(), open(tmp, "wb") as fh:
            np.savez_compressed(fh, **data)


def load_log(path: str | Path) -> SimulationLog:
    """Read a log written by :meth:`SimulationLog.save_npz`."""
    with np.load(path, allow_pickle=False) as z:
        kw = {}
        for f in fields(SimulationLog):
            if f.name == "events":
                if "events_t" in z:
                    kw["events"] = tuple(
                        ControlEvent(float(t), str(k), int(c), str(r))
                        for t, k, c, r in zip(
                            z["events_t"],
                            z["events_kind"],
                            z["events_cable"],
                            z["events_reason"],
                            strict=True,
                        )
                    )
                continue
            v = z[f.name]
            if f.name in ("controller", "scenario", "robot"):
                kw[f.name] = str(v)
            elif f.name == "cable_names":
                kw[f.name] = tuple(str(c) for c in v)
            elif f.name == "seed":
                kw[f.name] = int(v)
            elif f.name in ("control_period", "log_interval", "wall_time"):
                kw[f.name] = float(v)
            elif f.name.endswith("_window"):
                kw[f.name] = (float(v[0]), float(v[1]))
            else:
                kw[f.name] = v
    return SimulationLog(**kw)


def _smoothstep(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


class _Events:
    """Load share and jam force of the scenario's object over time."""

    def __init__(self, sc: Scenario) -> None:
        o = sc.object
        self.has = o is not None
        if o is None:
            self.load = self.unload = self.jam = (np.inf, np.inf)
            return
        self.o = o
        self.load = (o.load_time, o.load_time + o.load_ramp)
        self.unload = (o.unload_time, o.unload_time + o.unload_ramp)
        js = sc.jam_start()
        self.jam = (js, js + o.jam_duration) if o.jam_force > 0 and o.jam_duration > 0 else (np.inf, np.inf)

    def share(self, t: float) -> float:
        if not self.has or t < self.load[0]:
            return 0.0
        if t < self.unload[0]:
            return _smoothstep((t - self.load[0]) / self.o.load_ramp)
        return 1.0 - _smoothstep((t - self.unload[0]) / self.o.unload_ramp)

    def jam_force(self, t: float) -> float:
        a, b = self.jam
        if not (a <= t <= b):
            return 0.0
        r = self.o.jam_ramp
        return self.o.jam_force * min(_smoothstep((t - a) / r), _smoothstep((b - t) / r))

    def shares(self, t: np.ndarray) -> np.ndarray:
        """:meth:`share` at every time of ``t`` (the same numbers, computed with numpy)."""
        out = np.zeros(t.shape)
        if not self.has:
            return out
        (l0, _), (u0, _) = self.load, self.unload
        up = (t >= l0) & (t < u0)
        down = t >= u0
        out[up] = _smoothstep_v((t[up] - l0) / self.o.load_ramp)
        out[down] = 1.0 - _smoothstep_v((t[down] - u0) / self.o.unload_ramp)
        return out

    def jam_forces(self, t: np.ndarray) -> np.ndarray:
        """:meth:`jam_force` at every time of ``t``."""
        if not self.has:
            return np.zeros(t.shape)
        return _jam_profile(t, self.jam[0], self.jam[1], self.o.jam_ramp, self.o.jam_force)


def _smoothstep_v(x: np.ndarray) -> np.ndarray:
    """:func:`_smoothstep` elementwise (same operations, same results)."""
    x = np.minimum(np.maximum(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def _jam_profile(t: np.ndarray, a: float, b: float, ramp: float, force: float) -> np.ndarray:
    """``force * min(smooth((t - a) / ramp), smooth((b - t) / ramp))`` inside ``[a, b]``, else 0."""
    out = np.zeros(t.shape)
    on = (a <= t) & (t <= b)
    if on.any():
        ti = t[on]
        out[on] = force * np.minimum(_smoothstep_v((ti - a) / ramp), _smoothstep_v((b - ti) / ramp))
    return out


class _Faults:
    """The scenario's ``[[faults]]`` applied to the plant and the sensor readings.

    Each fault's ``cable`` (1-based number or name, see
    :meth:`~cablerobot.simulation.scenario.FaultSpec.cable_index`) is resolved
    to its 0-based row once, here; the events carry the row (``ControlEvent.cable``)
    and the cable's label in their text.
    """

    def __init__(self, sc: Scenario, robot: Robot, total: float) -> None:
        self.items = []
        for i, f in enumerate(sc.faults):
            try:
                c = f.cable_index(robot.cable_names)
            except ValueError as exc:
                raise ScenarioError(
                    f"{sc.source or 'scenario'}: faults[{i}].cable: {exc} (robot {robot.name!r})"
                ) from None
            a, b = f.window(total)
            # spec, start, end, started, ended, frozen value, cable row
            self.items.append([f, a, b, False, False, 0.0, c])
        self.any = bool(self.items)
        self.next_change = min((it[1] for it in self.items), default=np.inf)
        self.labels = tuple(robot.cable_label(i) for i in range(robot.m))
        self.events: list[ControlEvent] = []
        self.sensor = [it for it in self.items if it[0].kind in ("sensor_dropout", "sensor_bias")]
        self.encoder = [it for it in self.items if it[0].kind == "encoder_glitch"]
        self.jams = [it for it in self.items if it[0].kind == "jam"]

    def _label(self, c: int) -> str:
        return "" if c < 0 else f" on {self.labels[c]}"

    def update(self, t: float, plant: Plant) -> None:
        """Start and end faults at ``t`` (plant-side ones act on ``plant``)."""
        if t < self.next_change:
            return
        nxt = np.inf
        for it in self.items:
            f, a, b, started, ended, _, c = it
            if not started and t >= a:
                it[3] = True
                if f.kind == "sensor_dropout" and f.mode == "freeze":
                    it[5] = float(plant.f_winch[c])
                if f.kind == "torque_saturation":
                    plant.set_torque_limit(c, f.value * float(plant.robot.motor_torque_max[c]))
                if f.kind == "cable_loss":
                    plant.cut_cable(c)
                what = {"sensor_dropout": f"mode {f.mode}", "cable_loss": "permanent"}
                what = what.get(f.kind, f"{f.value:g}")
                self.events.append(
                    ControlEvent(t, f"inject_{f.kind}", c, f"injected{self._label(c)} ({what}) until {b:g} s")
                )
            if it[3] and not ended and t >= b and f.kind != "cable_loss":
                it[4] = True
                if f.kind == "torque_saturation":
                    plant.set_torque_limit(c, None)
                self.events.append(ControlEvent(t, f"end_{f.kind}", c, f"fault{self._label(c)} over"))
            if not it[3]:
                nxt = min(nxt, a)
            elif not it[4] and f.kind != "cable_loss":
                nxt = min(nxt, b)
        self.next_change = nxt

    def sensors(self, fmeas: np.ndarray, enc: np.ndarray) -> None:
        """Corrupt the readings in place while sensor faults are active."""
        for f, _a, _b, started, ended, frozen, c in self.sensor:
            if started and not ended:
                if f.kind == "sensor_bias":
                    fmeas[c] += f.value
                elif f.mode == "nan":
                    fmeas[c] = np.nan
                else:
                    fmeas[c] = frozen
        for f, _a, _b, started, ended, _, c in self.encoder:
            if started and not ended:
                enc[c] += f.value

    def jam_force(self, t: float) -> float:
        """Extra downward pull (N) of the jam faults at ``t``."""
        out = 0.0
        for f, a, b, *_ in self.jams:
            if a <= t <= b:
                r = f.ramp
                out += f.value * min(_smoothstep((t - a) / r), _smoothstep((b - t) / r))
        return out

    def jam_forces(self, t: np.ndarray) -> np.ndarray:
        """:meth:`jam_force` at every time of ``t`` (summed in the same order)."""
        out = np.zeros(t.shape)
        for f, a, b, *_ in self.jams:
            out += _jam_profile(t, a, b, f.ramp, f.value)
        return out


class _EncoderFK:
    """Forward kinematics of the logged encoder angles (controller's model), warm-started.

    ``cr_sim_fk`` of the compiled core when it is available and takes the robot (``m <=
    CR_MAX_CABLES``, :func:`cablerobot._ccore.max_cables`), else the numpy reference
    :func:`cablerobot.control._kernels.fk_gauss_newton` (same iteration, 8 Gauss-Newton steps,
    step tolerance 1e-10). A C call that fails raises :class:`~cablerobot.errors.ModelError`
    (nothing is logged from memory the core did not write).
    """

    ITERATIONS = 8
    TOL = 1e-10

    def __init__(self, model: Robot, start: np.ndarray) -> None:
        self.a = np.ascontiguousarray(model.frame_anchors, dtype=float)
        self.b = np.ascontiguousarray(model.platform_anchors, dtype=float)
        self.RA = np.ascontiguousarray(model.pulley_rotations, dtype=float)
        self.rp = np.ascontiguousarray(model.pulley_radii, dtype=float)
        self.m = model.m
        self.pose = np.array(start, dtype=float)
        self.out = np.empty(6)
        self.lengths = np.empty(model.m)
        mod = _ccore.load()
        self._c = None
        if mod is not None and model.m <= _ccore.max_cables():
            ffi, lib = mod.ffi, mod.lib
            self.work = np.zeros(int(lib.cr_sim_fk_work_size(model.m)) // 8 + 1)
            self.resid = ffi.new("double *")
            ptr = [ffi.cast("double *", ffi.from_buffer(v)) for v in
                   (self.lengths, self.pose, self.a, self.b, self.RA, self.rp, self.out)]  # fmt: skip
            self._c = (lib.cr_sim_fk, ptr, ffi.cast("void *", ffi.from_buffer(self.work)))

    def solve(self, lengths: np.ndarray) -> np.ndarray:
        """Pose (6,) whose model lengths match ``lengths`` (m,); the next call starts from it.

        Returns an internal buffer (overwritten by the next call).
        """
        if self._c is None:
            _fk_reference(lengths, self.pose, self.a, self.b, self.RA, self.rp, self.ITERATIONS, self.TOL,
                          self.out)  # fmt: skip
        else:
            fn, p, work = self._c
            self.lengths[:] = lengths
            st = fn(self.m, p[0], p[1], p[2], p[3], p[4], p[5], self.ITERATIONS, self.TOL, p[6], self.resid,
                    work)  # fmt: skip
            if st != 0:
                raise ModelError(
                    f"C core: forward kinematics of the encoder angles failed (cr_sim_fk returned {st}, "
                    f"m = {self.m} cables)"
                )
        self.pose[:] = self.out
        return self.out


def _c_log(ffi, L: dict, fk: _EncoderFK, enc: np.ndarray, fmeas: np.ndarray, l0: np.ndarray,
           c_len: np.ndarray):  # fmt: skip
    """A ``cr_sim_log`` writing the plant-side traces of ``L`` (row 0 first) in the compiled core.

    Returns the struct and the list of arrays it points into (keep it alive while the log is used).
    """
    lg = ffi.new("cr_sim_log *")
    keep = []

    def ptr(v: np.ndarray):
        v = v if v.flags.c_contiguous and v.dtype == np.float64 else np.ascontiguousarray(v, dtype=np.float64)
        keep.append(v)
        return ffi.cast("double *", ffi.from_buffer(v))

    lg.m = fk.m
    lg.n_rows = L["t"].shape[0]
    lg.row = 0
    for name in ("true_pose", "encoder_pose", "forces_true", "forces_measured", "motor_angles", "omega_cmd",
                 "motor_torques"):  # fmt: skip
        setattr(lg, name, ptr(L[name]))
    lg.enc, lg.fmeas, lg.l0, lg.c_len = ptr(enc), ptr(fmeas), ptr(l0), ptr(c_len)
    lg.a, lg.b, lg.RA, lg.rp = ptr(fk.a), ptr(fk.b), ptr(fk.RA), ptr(fk.rp)
    lg.fk_pose, lg.fk_lengths = ptr(fk.pose), ptr(fk.lengths)
    lg.fk_iterations, lg.fk_tol = fk.ITERATIONS, fk.TOL
    lg.fk_work = ffi.cast("void *", ffi.from_buffer(fk.work))
    keep.append(fk.work)
    return lg, keep


def _compiled_loop(
    plant, ctl, ev, fl, L, fk, enc, fmeas, bias, cycles, q, dt, n_steps, log_every, step_times, model,
    progress,
) -> None:  # fmt: skip
    """The closed loop of :func:`run_handling` with the plant, its sensors and the logging in the core.

    Same cycle as the reference loop there (events, faults, sensors, ``ctl.step``, log, plant) with
    the per-cycle work as compiled calls: ``cr_loop_cycle`` (command, jam force, RK4 sub-steps and,
    without faults, the next cycle's quantised encoders and force readings), ``cr_loop_sense`` (the
    readings, with faults: after the faults act on the plant) and ``cr_sim_log_sample`` (true pose,
    encoder FK, plant-side traces); the same numbers as the reference loop with the numpy plant
    (tests/test_c_sim.py). The sensor noise comes in chunks (:class:`_Cycles`): the core reads the rows
    of the chunk's buffer, and the first reading of each chunk is taken here (the last cycle of the
    previous chunk has no row left to read).
    """
    cpl = plant._c
    ffi, lib = cpl.ffi, cpl.lib
    perf = time.perf_counter
    m = plant.m
    c_plant = cpl.s
    c_sense, c_cycle, c_log_sample = lib.cr_loop_sense, lib.cr_loop_cycle, lib.cr_sim_log_sample
    l0, c_len = model.length_offsets, model.drum_radii / model.gear_ratios
    c_log, _keep = _c_log(ffi, L, fk, enc, fmeas, l0, c_len)  # _keep: the arrays c_log points into
    has_object, faults = ev.has, fl.any
    n_sub = plant._substeps(dt)
    lp = ffi.new("cr_sim_loop *")
    lp.plant = c_plant
    lp.dt, lp.n_sub = dt / n_sub, n_sub
    lp.q, lp.inv_q = q, 1.0 / q
    lp.bias, lp.noise, lp.enc, lp.fmeas = (
        ffi.cast("double *", ffi.from_buffer(v)) for v in (bias, cycles.buf, enc, fmeas)
    )
    lp.n_noise, lp.row = 0, 0
    # without faults the plant cycle reads the next cycle's sensors itself (nothing changes them in
    # between: attaching or detaching the object keeps the motor angles and the cable forces)
    lp.sense_after = 0 if faults else 1
    load0, unload1 = ev.load[0], ev.unload[1]
    attached = plant.payload_attached
    shares_l = jams_l = None
    start = end = 0
    L_t, L_target, L_ftar, L_eta = L["t"], L["target_pose"], L["forces_target"], L["eta"]
    L_w, L_feas, L_share, L_jam = L["observed_wrench"], L["feasible"], L["load_share"], L["jam_force"]
    omega_obj, c_omega = None, None
    infeasible_seen = 0
    next_progress = 0
    j = 0
    log_left = 0
    s_prev = 0.0
    jf_prev = 0.0
    for k in range(n_steps):
        if k == end:  # the next chunk of noise rows and profiles; its first reading (no faults)
            cycles.next()
            start, end = cycles.start, cycles.end
            shares_l, jams_l = cycles.shares.tolist(), cycles.jams.tolist()
            lp.n_noise, lp.row = end - start, 0
            if not faults:
                c_sense(lp)
        t = k * dt
        if has_object:  # hook the object on when loading starts, off when unloading ends
            if not attached and load0 <= t < unload1:
                plant.attach_payload()
                attached = True
            elif attached and t >= unload1:
                plant.detach_payload()
                attached = False
        if faults:
            fl.update(t, plant)
            c_sense(lp)
            fl.sensors(fmeas, enc)
        t1 = perf()
        omega = ctl.step(t, enc, fmeas)
        step_times[k] = perf() - t1
        if not ctl.feasible:
            infeasible_seen += 1
        if omega is not omega_obj:  # the controller's command buffer (the same one cycle after cycle)
            if omega.dtype != np.float64 or not omega.flags.c_contiguous or omega.shape != (m,):
                raise ModelError(f"controller returned a command of shape {omega.shape}, {omega.dtype}")
            omega_obj = omega
            c_omega = ffi.cast("double *", ffi.from_buffer(omega))
            c_log.omega = lp.omega = c_omega
        s1 = shares_l[k - start]
        jf1 = jams_l[k - start]
        if log_left == 0:
            log_left = log_every
            L_t[j] = t
            L_target[j] = ctl.target_pose
            # true pose, encoder FK, forces, angles, command, torques
            if c_log_sample(c_plant, c_log) != 0:
                raise ModelError(
                    f"C core: logging row {j} failed (cr_sim_log_sample: the encoder forward kinematics or "
                    f"the log's buffers, m = {m} cables)"
                )
            L_ftar[j] = ctl.forces_target
            L_eta[j] = ctl.eta
            L_w[j] = ctl.observed_wrench
            L_feas[j] = infeasible_seen == 0
            infeasible_seen = 0
            L_share[j] = s_prev
            L_jam[j] = jf_prev
            j += 1
        log_left -= 1
        bad = c_cycle(lp, s_prev, s1, -jf_prev, -jf1)
        if bad >= 0:
            plant._raise_advance(bad, (k + 1) * dt)
        s_prev, jf_prev = s1, jf1
        if progress is not None and k >= next_progress:
            progress(k / n_steps)
            next_progress += max(1, n_steps // 100)


def _check_controller(p: ControllerParameters, robot: Robot, ref: SampledReference, sc: Scenario) -> None:
    """One ``UserWarning`` per controller parameter implausible for this robot (control/tuning.py),
    with the cable speeds of the reference."""
    apc = p.controller == "apc"
    c = sc.controller
    step = max(1, round(0.01 / ref.dt))  # cable speeds from the reference every 10 ms
    poses = ref.poses[::step]
    if poses.shape[0] >= 2:  # the largest length change between samples, a chunk of poses at a time
        peak = np.zeros(robot.m)
        for a, b in _chunks(poses.shape[0] - 1, _POSE_CHUNK):
            lengths = cable_lengths(robot, poses[a : b + 1])
            np.maximum(peak, np.max(np.abs(np.diff(lengths, axis=0)), axis=0), out=peak)
        peak /= step * ref.dt
    else:
        peak = None
    msgs = check_gains(
        robot, p.gain_pose, kv=p.kv, kp=p.kp if apc else None, ki=p.ki if apc else None,
        output_limit=p.output_limit if apc else None, force_margin=p.force_margin if apc else 0.0,
        f_min=c.f_min, f_max=c.f_max, dt=sc.control_period, kp_velocity=sc.plant.kp_velocity,
        peak_cable_speed=peak, velocity_feedforward=p.velocity_feedforward,
    )  # fmt: skip
    for msg in msgs:
        warnings.warn(f"{sc.source or sc.name}: {msg}", UserWarning, stacklevel=3)


def _controller(kind: str, robot: Robot, ref: SampledReference, sc: Scenario) -> StdController:
    """The scenario's controller on ``robot``: its values, the robot's rules for the rest
    (:func:`~cablerobot.simulation.controller_setup.scenario_controller_parameters`); its parameters
    in ``controller.parameters``."""
    p = scenario_controller_parameters(robot, sc, kind, gain_pose=ref.poses[0], check=False)
    _check_controller(p, robot, ref, sc)
    return build_controller(robot, ref, p)


def _stability_poses(sc: Scenario, robot: Robot, total: float) -> np.ndarray:
    """Poses of the run where the plant is stiffest: the start and where each cable is shortest.

    The trajectory sampled every 10 ms over ``[0, total]`` (at most 10001 samples); poses where
    the robot's geometry is undefined are left out (the plant reports those when it gets there).
    """
    t = np.linspace(0.0, total, min(max(2, round(total / 0.01) + 1), 10001))
    poses = sc.build_trajectory().poses(t)
    try:  # a chunk of poses at a time: the geometry's temporaries stay small
        parts = [cable_lengths(robot, poses[a:b]) for a, b in _chunks(len(poses), _POSE_CHUNK)]
        lengths = np.concatenate(parts)
    except PoseError:  # some pose outside the geometry: take the valid ones
        ok, rows = [], []
        for i, p in enumerate(poses):
            try:
                rows.append(cable_lengths(robot, p))
                ok.append(i)
            except PoseError:
                continue
        if not ok:
            return poses[:1]
        poses, lengths = poses[ok], np.array(rows)
    return poses[np.unique(np.concatenate([[0], np.argmin(lengths, axis=0)]))]


def _plant_options(sc: Scenario, robot: Robot, total: float) -> PlantOptions:
    """The plant options of ``[plant]`` with the sub-step this robot needs.

    ``[plant] substep`` not given, or given by a bundled scenario (only a default there, as its
    ``robot``): the longest ``control_period / n`` within the stable bound of
    :func:`~cablerobot.simulation.stability.plant_stability` (at the stiffest poses of the run, with
    and without the payload) and within 0.5 ms (the bundled scenario's value; 0.5 ms on
    copacabana). Given in a scenario file: used as given, with one ``UserWarning`` naming the
    fastest mode and the bound if it is above it.
    """
    opts = sc.plant_options()
    requested = sc.plant.substep
    st = plant_stability(robot, _stability_poses(sc, robot, total), payload=sc.payload(), options=opts)
    dt = sc.control_period
    if requested is None or sc.source.startswith("<bundled"):
        h = choose_substep(st.substep_max, dt, DEFAULT_SUBSTEP if requested is None else requested)
        return replace(opts, substep=h)
    h = dt / max(1, math.ceil(dt / requested - 1e-9))  # what the plant takes: equal sub-steps per period
    if h > st.substep_max:
        warnings.warn(
            f"{sc.source or sc.name}: plant.substep = {1e3 * requested:.4g} ms is above the stable bound "
            f"{1e3 * st.substep_max:.3g} ms of robot {robot.name!r} ({st.cause()}); the plant may diverge: "
            f"leave substep out to derive it",
            UserWarning,
            stacklevel=3,
        )
    return opts


def _control_steps(sc: Scenario, duration: float | None) -> tuple[float, float, int]:
    """Simulated time (s), control period (s) and control cycles of a run of ``sc``, ``duration`` at most."""
    total = sc.total_duration()
    if duration is not None:
        if not (np.isfinite(duration) and duration > 0):
            raise ScenarioError(f"duration must be > 0, got {duration!r}")
        total = min(total, float(duration))
    dt = sc.control_period
    return total, dt, max(1, round(total / dt))


def _check_log_every(log_every: object) -> int:
    """``log_every`` as a positive int, or a :class:`~cablerobot.errors.ScenarioError`."""
    if isinstance(log_every, bool) or not isinstance(log_every, int | np.integer) or log_every < 1:
        raise ScenarioError(f"log_every must be a positive integer, got {log_every!r}")
    return int(log_every)


#: poses whose cable geometry is computed at a time (its temporaries: about 2 kB per pose on 8 cables)
_POSE_CHUNK = 1024


def _chunks(n: int, size: int = CYCLE_CHUNK):
    """``(start, end)`` of consecutive slices of ``range(n)``, ``size`` long (the last shorter)."""
    for a in range(0, n, size):
        yield a, min(n, a + size)


def _reference(sc: Scenario, traj, n: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Target poses and clipped etas at ``k dt``, ``k < n``, evaluated :data:`CYCLE_CHUNK` at a time (the
    trajectory's temporaries stay a chunk's, the numbers are those of one call on every time)."""
    eta = sc.eta_schedule()
    poses: np.ndarray | None = None
    etas = np.empty(n)
    for a, b in _chunks(n):
        t = np.arange(a, b) * dt
        p = traj.poses(t)
        if poses is None:
            poses = np.empty((n, p.shape[1]))
        poses[a:b] = p
        etas[a:b] = np.clip(eta(t), 0.0, 1.0)
    assert poses is not None  # n >= 1
    return poses, etas


class _Cycles:
    """The per-cycle inputs of the loop, :data:`CYCLE_CHUNK` cycles at a time: the sensor noise rows
    (``std * standard_normal``, drawn in order from ``rng``: the same numbers as one ``(n_steps, m)``
    draw) and the load share and jam force at the end of each cycle (``t + dt``). :meth:`next` makes the
    chunk ``[start, end)`` in place of the previous one; ``noise`` is a view of ``buf``, whose address the
    compiled loop keeps."""

    def __init__(self, rng: np.random.Generator, std: float, m: int, n_steps: int, dt: float, ev: _Events,
                 fl: _Faults) -> None:  # fmt: skip
        self.rng, self.std, self.n_steps, self.dt, self.ev, self.fl = rng, std, n_steps, dt, ev, fl
        self.buf = np.empty((min(CYCLE_CHUNK, n_steps), m))
        self.start = self.end = 0
        self.noise = self.buf[:0]
        self.shares = self.jams = np.zeros(0)

    def next(self) -> None:
        a, b = self.end, min(self.n_steps, self.end + CYCLE_CHUNK)
        noise = self.buf[: b - a]
        self.rng.standard_normal(out=noise)
        noise *= self.std
        t_next = np.arange(a, b) * self.dt + self.dt
        self.shares = self.ev.shares(t_next)
        jams = self.ev.jam_forces(t_next)
        if self.fl.jams:
            jams += self.fl.jam_forces(t_next)
        self.noise, self.jams, self.start, self.end = noise, jams, a, b


#: floats per log row of :class:`SimulationLog`: t, eta, load share, jam force, 4 poses / wrenches (6),
#: besides the 6 per-cable arrays (m each); plus one bool (feasible)
_LOG_FLOATS = 4 + 4 * 6
_LOG_PER_CABLE = 6
#: bytes per control cycle held while a run goes on: the reference (pose 6 + eta 1 floats), the step
#: times (1), and the reference's checks (finite flags, the cable speeds of every 10th pose: about 1)
_RUN_BYTES_PER_CYCLE = 8 * (6 + 1 + 1) + 8
#: peak of building the reference: the trajectory's temporaries of one chunk, bytes per cycle
_TRAJECTORY_BYTES_PER_CYCLE = 176


@dataclass(frozen=True)
class RunMemory:
    """Memory of one :func:`run_handling` (from the array sizes; see :func:`run_memory`).

    Attributes
    ----------
    steps, rows : int
        Control cycles and log rows.
    log_bytes : int
        What the finished run keeps: the log arrays (``rows`` rows) and ``step_times`` (every cycle).
    run_bytes : int
        Held only while it runs: the sampled reference (every cycle), the chunk buffers
        (:data:`CYCLE_CHUNK` cycles of noise and profiles, the trajectory's temporaries).
    """

    steps: int
    rows: int
    log_bytes: int
    run_bytes: int

    @property
    def peak_bytes(self) -> int:
        """Peak of the run over what the process held before it."""
        return self.log_bytes + self.run_bytes


def run_memory(scenario: Scenario, m: int, *, duration: float | None = None, log_every: int = 1) -> RunMemory:
    """The memory :func:`run_handling` of ``scenario`` on a robot of ``m`` cables needs, from the array
    sizes: the number of control cycles (duration / control period), of log rows (cycles over
    ``log_every x log_interval / control_period``) and the cable count. Nothing is allocated (a run of
    1e9 s is sized, not tried).

    Examples
    --------
    >>> from cablerobot.simulation import load_scenario
    >>> mem = run_memory(load_scenario("handling_default"), 8)
    >>> mem.steps, mem.rows, mem.log_bytes
    (80000, 8000, 5512000)
    >>> run_memory(load_scenario("handling_default"), 8, log_every=10).rows
    800
    """
    every = _check_log_every(log_every)
    _, dt, steps = _control_steps(scenario, duration)
    cycles = every * round(scenario.log_interval / dt)
    rows = (steps - 1) // cycles + 1
    log = rows * (8 * (_LOG_FLOATS + _LOG_PER_CABLE * m) + 1) + 8 * steps
    chunk = min(CYCLE_CHUNK, steps)
    run = (steps + 1) * _RUN_BYTES_PER_CYCLE - 8 * steps
    run += chunk * (_TRAJECTORY_BYTES_PER_CYCLE + 8 * m + 8 * 12)
    return RunMemory(steps=steps, rows=rows, log_bytes=int(log), run_bytes=int(run))


def run_handling(
    robot: Robot | str | None = None,
    scenario: Scenario | str | Path | None = None,
    controller: ControllerName = "apc",
    *,
    seed: int | None = None,
    duration: float | None = None,
    progress: Callable[[float], None] | None = None,
    parameters: ControllerParameters | None = None,
    wrap: Callable[[StdController], StdController] | None = None,
    log_every: int = 1,
) -> SimulationLog:
    """Simulate the handling scenario in closed loop with the STD or APC controller.

    The plant is the controller's robot with the scenario's seeded model
    mismatch (the same for both controllers with the same seed), referenced
    (homed) at the home pose with the equilibrium preload of ``eta(0)`` when
    ``plant.calibrate_at_home`` is set. Every control period: read the
    quantised encoders and the noisy winch force sensors, call
    ``controller.step``, and integrate the plant over the period with the
    command held. The plant's RK4 sub-step is derived from the robot's fastest
    mode unless the scenario file sets ``[plant] substep`` (see
    :func:`cablerobot.simulation.stability.plant_stability`).

    Parameters
    ----------
    robot : Robot, str or None
        The controller's model (a bundled name or file path); None loads the
        scenario's ``robot``.
    scenario : Scenario, path, bundled name or None
        None: the bundled default.
    controller : {"std", "apc"}
    seed : int, optional
        Overrides the scenario's seed (mismatch, sensor bias and noise).
    duration : float, s, optional
        Simulate only the first ``duration`` seconds (short runs for tests).
    progress : callable, optional
        Called with the fraction done (0..1) about 100 times.
    parameters : ControllerParameters, optional
        The controller's gains and limits (e.g. an export's, :func:`cablerobot.deploy.controller_parameters`);
        default: the scenario's ``[controller]`` values, the robot's rules for the rest
        (:func:`~cablerobot.simulation.controller_setup.scenario_controller_parameters`). Its
        ``controller`` must be ``controller``.
    wrap : callable, optional
        Applied to each controller built for the run (e.g. a recorder of every cycle); it returns the
        object the loop steps.
    log_every : int
        Keep every ``log_every``-th sample of the scenario's log (the log interval becomes
        ``log_every x log_interval``; 1: every ``log_interval``). The run itself is the same, cycle
        for cycle; ``step_times`` keeps every cycle. The log's memory is
        :func:`run_memory`'s ``log_bytes``.

    Returns
    -------
    SimulationLog

    Raises
    ------
    ScenarioError
        Unknown controller name, bad duration, a negative seed or ``log_every`` not a positive integer.
    PoseError
        If the plant leaves the region where its geometry is defined.
    PlantDivergedError
        (a PoseError) If the plant's state diverged: one line naming the time, the sub-step and
        the stable bound.
    ModelError
        If the robot would need sub-steps below 1 us (derived sub-step).

    Warns
    -----
    UserWarning
        A ``[plant] substep`` set in a scenario file above the robot's stable bound (one line).

    Examples
    --------
    >>> log = run_handling(None, None, "apc", duration=0.05)
    >>> log.t.shape, log.forces_true.shape
    ((5,), (5, 8))
    """
    if controller not in CONTROLLERS:
        raise ScenarioError(f"controller must be one of {list(CONTROLLERS)}, got {controller!r}")
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if robot is None:
        robot = sc.robot
    model = robot if isinstance(robot, Robot) else load_robot(robot)
    if model.motion_pattern != "3R3T":
        raise ModelError(
            f"run_handling needs a spatial robot (3R3T); {model.name!r} is {model.motion_pattern}"
        )
    if controller == "apc" and model.m <= model.n:
        raise ModelError(apc_redundancy_message(model))
    seed = sc.seed if seed is None else int(seed)
    if seed < 0:
        raise ScenarioError(f"seed must be an integer >= 0, got {seed}")
    total, dt, n_steps = _control_steps(sc, duration)
    log_every = _check_log_every(log_every) * round(sc.log_interval / dt)  # control cycles per log sample
    m = model.m

    ss = np.random.SeedSequence(seed)
    rng_mm, rng_bias, rng_noise = (np.random.default_rng(s) for s in ss.spawn(3))
    true_robot = perturbed_robot(model, sc.mismatch(), rng_mm)
    plant = Plant(true_robot, _plant_options(sc, true_robot, total), sc.payload())

    traj = sc.build_trajectory()
    ref = SampledReference(0.0, dt, *_reference(sc, traj, n_steps + 1, dt))
    if parameters is not None and parameters.controller != controller:
        raise ScenarioError(f"parameters are for {parameters.controller!r}, the run asks for {controller!r}")

    def make() -> StdController:
        ctl = build_controller(model, ref, parameters) if parameters is not None else \
            _controller(controller, model, ref, sc)
        return ctl if wrap is None else wrap(ctl)

    ctl = make()

    home = traj.start
    f0 = static_distribution(true_robot, home, float(ref.etas[0]))
    if sc.plant.calibrate_at_home:
        plant.set_rest(home, f0, motor_angles=motor_angles_from_lengths(model, cable_lengths(model, home)))
    else:
        plant.set_rest(home, f0)

    q = 2.0 * np.pi / sc.plant.encoder_counts
    bias = rng_bias.standard_normal(m) * sc.plant.force_bias_std
    ev = _Events(sc)
    fl = _Faults(sc, model, total)
    # sensor noise, load share and jam force at the end of every cycle (t + dt), CYCLE_CHUNK cycles at a time
    cycles = _Cycles(rng_noise, sc.plant.force_noise_std, m, n_steps, dt, ev, fl)

    n_log = (n_steps - 1) // log_every + 1
    L = {
        "t": np.empty(n_log),
        "target_pose": np.empty((n_log, 6)),
        "true_pose": np.empty((n_log, 6)),
        "encoder_pose": np.empty((n_log, 6)),
        "forces_true": np.empty((n_log, m)),
        "forces_measured": np.empty((n_log, m)),
        "forces_target": np.empty((n_log, m)),
        "eta": np.empty(n_log),
        "observed_wrench": np.empty((n_log, 6)),
        "feasible": np.ones(n_log, dtype=bool),
        "motor_angles": np.empty((n_log, m)),
        "omega_cmd": np.empty((n_log, m)),
        "motor_torques": np.empty((n_log, m)),
        "load_share": np.empty(n_log),
        "jam_force": np.empty(n_log),
    }
    step_times = np.empty(n_steps)
    l0, c_len = model.length_offsets, model.drum_radii / model.gear_ratios
    fk = _EncoderFK(model, home)
    enc = np.empty(m)
    fmeas = np.empty(m)
    jam0 = np.zeros(3)
    jam1 = np.zeros(3)
    infeasible_seen = 0
    next_progress = 0
    perf = time.perf_counter
    # compilation / cache load of every kernel of the controller before the clock starts
    ctl_probe = make()
    ctl_probe.step(0.0, motor_angles_from_lengths(model, cable_lengths(model, home)), f0)
    gc_was_enabled = gc.isenabled()
    gc.disable()  # the loop allocates almost nothing; a collection would only add latency outliers
    t_wall0 = perf()
    j = 0
    s_prev = 0.0
    jf_prev = 0.0
    inv_q = 1.0 / q
    motor_angles, f_winch = plant.motor_angles, plant.f_winch
    cpl = plant._c  # the plant on the compiled core (None: numpy reference)
    try:
        if cpl is not None:
            _compiled_loop(plant, ctl, ev, fl, L, fk, enc, fmeas, bias, cycles, q, dt, n_steps, log_every,
                           step_times, model, progress)  # fmt: skip
        else:
            for k in range(n_steps):
                if k == cycles.end:
                    cycles.next()
                noise, shares, jams = cycles.noise, cycles.shares, cycles.jams
                i = k - cycles.start
                t = k * dt
                # events: hook the object on when loading starts, off when unloading ends
                if ev.has:
                    if not plant.payload_attached and ev.load[0] <= t < ev.unload[1]:
                        plant.attach_payload()
                        motor_angles = plant.motor_angles
                    elif plant.payload_attached and t >= ev.unload[1]:
                        plant.detach_payload()
                        motor_angles = plant.motor_angles
                if fl.any:
                    fl.update(t, plant)
                np.multiply(motor_angles, inv_q, out=enc)
                np.round(enc, out=enc)
                enc *= q
                np.add(f_winch, bias, out=fmeas)
                fmeas += noise[i]
                if fl.any:
                    fl.sensors(fmeas, enc)
                t1 = perf()
                omega = ctl.step(t, enc, fmeas)
                step_times[k] = perf() - t1
                if not ctl.feasible:
                    infeasible_seen += 1
                s1 = float(shares[i])
                jf1 = float(jams[i])
                if k % log_every == 0:
                    L["t"][j] = t
                    L["target_pose"][j] = ctl.target_pose
                    L["true_pose"][j] = plant.pose()
                    L["encoder_pose"][j] = fk.solve(l0 + c_len * enc)
                    L["forces_true"][j] = plant.f_plat
                    L["forces_measured"][j] = fmeas
                    L["forces_target"][j] = ctl.forces_target
                    L["eta"][j] = ctl.eta
                    L["observed_wrench"][j] = ctl.observed_wrench
                    L["feasible"][j] = infeasible_seen == 0
                    infeasible_seen = 0
                    L["motor_angles"][j] = enc
                    L["omega_cmd"][j] = omega
                    L["motor_torques"][j] = plant.tau
                    L["load_share"][j] = s_prev
                    L["jam_force"][j] = jf_prev
                    j += 1
                jam0[2] = -jf_prev
                jam1[2] = -jf1
                plant.advance(omega, dt, (s_prev, s1), (jam0, jam1))
                s_prev, jf_prev = s1, jf1
                if progress is not None and k >= next_progress:
                    progress(k / n_steps)
                    next_progress += max(1, n_steps // 100)
    finally:
        if gc_was_enabled:
            gc.enable()
    wall = perf() - t_wall0
    if progress is not None:
        progress(1.0)
    params = getattr(ctl, "parameters", None)  # the controller's limits (a test may wrap the controller)
    if params is None:
        params = scenario_controller_parameters(model, sc, controller, gain_pose=ref.poses[0], check=False)
    f_min, f_max = params.f_min.copy(), params.f_max.copy()
    for v in L.values():
        if v.dtype.kind == "f":
            v.setflags(write=False)
    return SimulationLog(
        **L,
        step_times=step_times,
        controller=controller,
        scenario=sc.name,
        robot=model.name,
        cable_names=tuple(model.cable_names),
        seed=seed,
        control_period=dt,
        log_interval=log_every * dt,
        f_min=f_min,
        f_max=f_max,
        wall_time=wall,
        load_window=tuple(map(float, ev.load)),
        unload_window=tuple(map(float, ev.unload)),
        jam_window=tuple(map(float, ev.jam)),
        events=tuple(sorted(fl.events + list(ctl.events), key=lambda e: e.t)),
    )
