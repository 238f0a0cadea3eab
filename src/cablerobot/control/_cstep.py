"""The compiled cycle of ``StdController`` / ``ApcController`` (``core="auto"`` or ``"c"``).

One cffi call per control cycle into ``cr_apc_cycle`` / ``cr_std_cycle`` (``core_c/cr_cycle.c``):
the supervisor's checks (``cr_sup_measure``), APC's reactions (``cr_apc_react``: f_max cap, re-plan
on k cables, STD fallback, a sensor out of the force loop), the control law on the checked
readings (``cr_apc_step`` / ``cr_std_step``) and the wrench check (``cr_sup_wrench``). Every cycle
runs in C, whatever the supervisor finds and whatever the preload status (optimal, infeasible,
iteration cap, singular). What the Python step does around the call stays in Python and is cheap:
the reference sample, the event log (:meth:`CStep._log` writes the supervisor's findings and the
reactions from the C flags with the texts of the Python path), the ``infeasible`` / ``feasible``
events and the public scalars. A pose error raises :class:`~cablerobot.errors.PoseError` as the
Python path does.

:meth:`CStep.hand_over` copies the whole state (laws, PID, supervisor counters, latches and
filters, the reaction masks) into the Python objects, so that the controller can continue on the
Python path (the tests use it to check the two paths' states against each other). Inputs C cannot
take (readings of the wrong size, a reference of the wrong width) are refused with a
:class:`~cablerobot.errors.ModelError` before anything runs; nothing reaches C unchecked.

The controller's public arrays (``omega``, ``phi_d``, ``observed_wrench``, ``structure_matrix``,
``forces_target``, ``pid.integral``) are numpy views onto the C buffers while the C path runs, so
they read the same as on the Python path without copies.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cablerobot import _ccore
from cablerobot.control.supervision import _angle

#: a ``StdController`` or ``ApcController``, typed loosely: ``controllers`` imports this module, so this
#: module does not import it back (no import cycle, tests/test_layers.py)
_Controller = Any

__all__ = ["CStep"]

# finding bits of cr_core.h (CR_SUP_EV_*), flag bits (CR_SUP_E_*) and reaction bits (CR_REACT_*)
_SENSOR, _LOSS, _GLITCH, _RECOVERED, _REREF, _DRIVE = 256, 512, 1024, 2048, 4096, 8192
_ANOMALY, _NORMAL = 16384, 32768
_CLOCK, _UNTRUSTED, _TRUSTED = 65536, 131072, 262144
_E_RANGE, _E_TARGET = 32, 64
_EV_REDUCED, _EV_REPLAN, _EV_FALLBACK = 1, 2, 4
_NO_REDUNDANCY = 1
_SINGULAR = 3  # CR_SINGULAR
# return values of cr_apc_cycle / cr_std_cycle: committed (>= 0, a mask) or not (< 0)
_LOG, _FLAGGED, _STD_MODE, _HOLD = 1, 2, 4, 8  # CR_CYCLE_LOG, _FLAGGED, _STD_MODE, _HOLD
_CYCLE_STATUS, _CYCLE_STATUS_LOG = -2, -3  # a pose error (or bad argument) of the step
_NDARRAY, _F64 = np.ndarray, np.dtype(np.float64)


def _view(ffi: Any, ptr: Any, k: int, dtype: Any = np.float64) -> np.ndarray:
    """A writable numpy view of ``k`` items at the cffi pointer ``ptr``."""
    item = np.dtype(dtype).itemsize
    return np.frombuffer(ffi.buffer(ptr, k * item), dtype=dtype)


class CStep:
    """State of the compiled cycle of one controller (built by the controller; see the module docstring).

    Parameters
    ----------
    ctl : StdController or ApcController
        The controller, freshly constructed (its state is the initial one).
    """

    def __init__(self, ctl: _Controller) -> None:
        mod = _ccore.load()
        assert mod is not None
        ffi, lib = mod.ffi, mod.lib
        self.ffi, self.lib = ffi, lib
        robot = ctl.robot
        m, n = ctl.m, ctl.n
        self.apc = ctl.name == "apc"
        keep: list[Any] = []  # arrays the C structs point into during init

        def arr(x: Any) -> Any:
            a = np.ascontiguousarray(x, dtype=float)
            keep.append(a)
            return ffi.cast("double *", ffi.from_buffer(a))

        rb = ffi.new("cr_robot *")
        rb.m = m
        rb.pattern = _ccore.PATTERN_CODES[robot.motion_pattern]
        rb.frame_anchors = arr(robot.frame_anchors)
        rb.platform_anchors = arr(robot.platform_anchors)
        rb.pulley_radii = arr(robot.pulley_radii)
        rb.pulley_rotations = arr(robot.pulley_rotations)
        sp = ffi.new("cr_std_params *")
        sp.dt, sp.kv, sp.velocity_feedforward = ctl.dt, ctl.kv, int(ctl.velocity_feedforward)
        sp.length_offsets, sp.scale, sp.speed_max = arr(ctl._l0), arr(ctl._scale), arr(ctl._speed_max)
        if self.apc:
            pid = ctl.pid  # type: ignore[attr-defined]
            ap = ffi.new("cr_apc_params *")
            ap.std = sp[0]
            ap.kp, ap.ki, ap.kd, ap.output_limit = pid.kp, pid.ki, pid.kd, pid.output_limit
            ap.derivative_filter = pid.dt / pid._alpha - pid.dt
            ap.force_margin = ctl.force_margin  # type: ignore[attr-defined]
            ap.integral_leak_time = ctl.integral_leak_time  # type: ignore[attr-defined]
            ap.f_min, ap.f_max = arr(ctl.f_min), arr(ctl.f_max)  # type: ignore[attr-defined]
            size = lib.cr_apc_size(m, n)
            self.c = ffi.new("cr_apc *")
            self.cmem = ffi.new("unsigned char[]", size)
            st = lib.cr_apc_init(self.c, self.cmem, size, rb, ap)
            self.s = ffi.addressof(self.c, "std")
        else:
            size = lib.cr_std_size(m, n)
            self.c = ffi.new("cr_std *")
            self.cmem = ffi.new("unsigned char[]", size)
            st = lib.cr_std_init(self.c, self.cmem, size, rb, sp)
            self.s = self.c
        if st != 0:
            raise RuntimeError(
                f"C core: controller init failed ({ffi.string(lib.cr_status_text(st)).decode()})"
            )
        sup = ctl.supervisor
        o = sup.options
        so = ffi.new("cr_sup_options *")
        for name in (
            "force_low", "force_high", "max_force_step", "loss_force", "loss_time", "encoder_speed_factor",
            "encoder_tolerance", "encoder_timeout", "drive_speed_error", "drive_time", "drive_force_margin",
            "wrench_time_constant", "wrench_threshold", "encoder_low", "encoder_high",
            "encoder_trust_tolerance", "hold_deceleration",
        ):  # fmt: skip
            setattr(so, name, float(getattr(o, name)))
        so.enabled, so.freeze_cycles = int(o.enabled), int(o.freeze_cycles)
        ssize = lib.cr_sup_size(m)
        self.sup = ffi.new("cr_supervisor *")
        self.smem = ffi.new("unsigned char[]", ssize)
        st = lib.cr_sup_init(
            self.sup, self.smem, ssize, m, ctl.dt, arr(sup.speed_max), so, int(sup.detect_loss)
        )
        if st != 0:
            raise RuntimeError("C core: supervisor init failed")
        cy = ffi.new("cr_cycle *")
        if self.apc:
            cy.apc = self.c
        cy.std = self.s
        cy.sup = self.sup
        self.scratch = ffi.new("double[]", 2 * m)
        self.iflags = ffi.new("int[]", m)
        cy.phi, cy.f, cy.flags = self.scratch, self.scratch + m, self.iflags
        self.cy = cy
        self.info = cy.info
        self.m, self.n = m, n
        self._shape = (m,)
        #: (phi array, its cffi pointer, f array, its pointer) of the last cycle's contiguous inputs
        self._pinned: tuple[Any, Any, Any, Any] = (None, None, None, None)
        self.from_buffer = ffi.from_buffer
        self.s_omega = self.s.omega
        self.pose_size = int(robot.pose_size)
        self.bind(ctl.reference)
        self.cycle = lib.cr_apc_cycle_ref if self.apc else lib.cr_std_cycle_ref
        # the controller's arrays become views onto the C buffers: the controller keeps this
        # object (and with it the C memory) for its whole life, also after a handover
        ctl._c_memory = self
        s = self.s
        ctl.omega = _view(ffi, s.omega, m)
        ctl.phi_d = _view(ffi, s.phi_d, m)
        ctl._phi_d_prev = _view(ffi, s.phi_d_prev, m)
        ctl.observed_wrench = _view(ffi, s.w_obs, n)
        ctl._AT = _view(ffi, s.ws.AT, n * m).reshape(n, m)
        ctl._lengths = _view(ffi, s.ws.lengths, m)
        self.omega = ctl.omega
        if self.apc:
            ctl.forces_target = _view(ffi, self.c.f_tar, m)
            ctl.pid.integral = _view(ffi, self.c.integral, m)  # type: ignore[attr-defined]
            ctl.pid._ef = _view(ffi, self.c.ef, m)  # type: ignore[attr-defined]

    def hand_over(self, ctl: _Controller) -> None:
        """Copy the C state (between two cycles) into the Python objects.

        The controller's arrays stay views onto the C buffers (the C objects live as long as the
        controller holds this object); only the state the Python path keeps elsewhere is copied.
        """
        ffi, m = self.ffi, self.m
        s, sup = self.s, self.sup
        last = self.target()
        if last is not None:
            ctl._target_pose, ctl._eta = last
        ctl._have_prev = bool(s.have_prev)
        ctl._omega_prev[:] = ctl.omega
        py = ctl.supervisor
        py._phi_prev[:] = _view(ffi, sup.phi_prev, m)
        py._have_phi_prev = bool(sup.have_phi_prev)
        py.holding, py.clock_bad, py._t_last = bool(sup.holding), bool(sup.clock_bad), float(sup.t_last)
        py._distrusted[:] = _view(ffi, sup.distrusted, m, np.intc) != 0
        py.loss_armed = bool(sup.loss_armed)
        py.changed = bool(sup.changed)
        py.wrench_anomaly = bool(sup.wrench_anomaly)
        py.n_excluded = int(sup.n_excluded)
        py._n_glitch = int(sup.n_glitch)
        py._have_f, py._have_w = bool(sup.have_f), bool(sup.have_w)
        py._quiet = bool(sup.quiet)
        py._turbulent_until = float(sup.turbulent_until)
        py._w_ref[:] = list(sup.w_ref)
        for name in (
            "f_prev", "f_before", "f_good", "f_loss_prev",
            "phi_raw_prev", "phi_out", "glitch_since", "speed_err",
        ):  # fmt: skip
            getattr(py, "_" + name)[:] = _view(ffi, getattr(sup, name), m)
        lsize = ffi.sizeof("long")
        ldt = np.int64 if lsize == 8 else np.int32
        py._same[:] = _view(ffi, sup.same, m, ldt)
        py._low[:] = _view(ffi, sup.low, m, ldt)
        py._fflags[:] = _view(ffi, sup.fflags, m, np.intc)
        py._eflags[:] = _view(ffi, sup.eflags, m, np.intc)
        py.sensor_ok[:] = _view(ffi, sup.sensor_ok, m, np.intc)
        py.cable_ok[:] = _view(ffi, sup.cable_ok, m, np.intc)
        py.encoder_ok[:] = _view(ffi, sup.encoder_ok, m, np.intc) != 0
        py.drive_saturated[:] = _view(ffi, sup.drive_saturated, m, np.intc) != 0
        py._suspect[:] = _view(ffi, sup.suspect, m, np.intc) != 0
        if self.apc:
            c = self.c
            ctl.pid._started = bool(c.started)  # type: ignore[attr-defined]
            ctl.infeasible_steps = int(c.infeasible_steps)  # type: ignore[attr-defined]
            self._masks(ctl)
            ctl._plan([int(c.idx[j]) for j in range(int(c.k))])  # type: ignore[attr-defined]

    def _masks(self, ctl: Any) -> None:
        """The reaction masks of the C controller into the Python controller's public arrays."""
        ffi, m, c = self.ffi, self.m, self.c
        ctl.active[:] = _view(ffi, c.plan, m, np.intc)
        ctl.force_loop[:] = _view(ffi, c.loop, m, np.intc)
        ctl.f_max_effective[:] = _view(ffi, c.f_max_eff, m)
        ctl.std_mode = bool(c.std_mode)

    def _log(self, ctl: Any, t: float, p: Any, q: Any) -> None:
        """Log the committed cycle's findings and reactions as the Python path does (same order, texts)."""
        cy, sup, m = self.cy, self.sup, self.m
        py = ctl.supervisor
        o = py.options
        found = int(cy.findings)
        fl = cy.flags
        if found & _CLOCK:
            py.log(t, "clock_fault", -1, py.clock_why(t, float(sup.t_last)))
        if found & (_GLITCH | _RECOVERED | _REREF):
            for i in range(m):
                b = fl[i]
                if b & _RECOVERED:
                    why = f"reading within {o.encoder_tolerance} rad of the prediction"
                    py.log(t, "encoder_recovered", i, why)
                elif b & _REREF:
                    off = cy.enc_offset[i]
                    why = f"{off:+.3f} rad off the prediction for {o.encoder_timeout} s; accepted"
                    py.log(t, "encoder_rereferenced", i, why)
                elif b & _GLITCH:
                    v = float(p[i])
                    what = (
                        "non-finite"
                        if not math.isfinite(v)
                        else f"jump {_angle(v - cy.phi[i], '+', 3)} rad in one cycle"
                    )
                    why = f"{what} (> {sup.max_step:.3f} rad possible); using prediction"
                    py.log(t, "encoder_glitch", i, why)
        if found & _UNTRUSTED:
            for i in range(m):
                b = fl[i]
                if b & _UNTRUSTED:
                    tg = float(sup.phi_target[i]) if b & _E_TARGET else math.nan
                    why = py.untrusted_why(float(p[i]), tg, b & (_E_RANGE | _E_TARGET))
                    py.log(t, "encoder_untrusted", i, why)
        if found & _TRUSTED:
            for i in range(m):
                if fl[i] & _TRUSTED:
                    py.log(t, "encoder_trusted", i, "every encoder reads plausibly; control resumes")
        if found & _DRIVE:
            for i in range(m):
                if fl[i] & _DRIVE:
                    why = f"speed lags the command by {sup.speed_err[i]:+.1f} rad/s"
                    py.log(t, "drive_saturation", i, why)
        if found & _SENSOR:
            for i in range(m):
                if fl[i] & _SENSOR:
                    why = py._why(int(sup.fflags[i]), float(q[i]))
                    py.log(t, "sensor_fault", i, why + f"; holding {sup.f_good[i]:.1f} N")
        if found & _LOSS:
            for i in range(m):
                if fl[i] & _LOSS:
                    fm = f" (should carry >= {float(ctl.f_min[i]):.0f} N)"
                    why = f"reads {float(q[i]):.1f} N < {o.loss_force:.4g} N for {o.loss_time:g} s{fm}"
                    py.log(t, "cable_loss", i, why)
        if found & _ANOMALY:
            why = f"force part {cy.wrench_d:.0f} N off its low-pass (> {o.wrench_threshold:.4g} N)"
            py.log(t, "wrench_anomaly", -1, why)
        elif found & _NORMAL:
            why = f"force part within {0.5 * o.wrench_threshold:.4g} N of its low-pass"
            py.log(t, "wrench_normal", -1, why)
        ri = cy.react
        ev = int(ri.events)
        if self.apc and found & (_SENSOR | _LOSS | _DRIVE):  # a reaction ran (it may change the masks only)
            self._masks(ctl)
        if ev == 0:
            return
        c, n = self.c, self.n
        if ev & _EV_REDUCED:
            for i in range(m):
                if (int(ri.reduced) >> i) & 1:
                    why = f"f_max {ctl.f_max[i]:.0f} -> {c.f_max_eff[i]:.0f} N"
                    py.log(t, "force_limit_reduced", i, why)
        k = sum(int(c.plan[i]) for i in range(m))
        if ev & _EV_REPLAN:
            lost = int(ri.lost)
            names = ", ".join(ctl.robot.cable_label(j) for j in range(m) if (lost >> j) & 1)
            py.log(t, "replan", -1, f"preload on {k} cables (without {names}), redundancy {k - n}")
        if ev & _EV_FALLBACK:
            if int(ri.fallback) == _NO_REDUNDANCY:
                py.log(t, "fallback_std", -1, f"{k} cables left for n = {n}: no redundancy")
            else:
                py.log(t, "fallback_std", -1, "no plausible force sensor left")
        self._masks(ctl)

    def reset(self) -> None:
        """Forget the history in C (as the controller's ``reset``: the encoders are validated again)."""
        if self.apc:
            self.lib.cr_apc_reset(self.c)
        else:
            self.lib.cr_std_reset(self.c)
        self.lib.cr_sup_revalidate(self.sup)

    def bind(self, ref: Any) -> None:
        """The reference's samples as C pointers (the controller's ``reference`` setter calls it).

        Checked once here, never per cycle: C reads ``pose_size`` doubles per sample and one eta,
        so the buffers must be C-contiguous float64 of shapes ``(K, pose_size)`` and ``(K,)``
        (copies are made where they are not).

        Raises
        ------
        ModelError
            Poses of another width than the robot's pose, etas of another length, no sample.
        """
        from cablerobot.errors import ModelError

        poses = np.ascontiguousarray(ref.poses, dtype=np.float64)
        etas = np.ascontiguousarray(ref.etas, dtype=np.float64)
        if poses.ndim != 2 or poses.shape[1] != self.pose_size or poses.shape[0] < 1:
            want = f"(K, {self.pose_size}) with K >= 1"
            raise ModelError(f"reference poses: expected {want}, got {poses.shape}")
        if etas.shape != (poses.shape[0],):
            raise ModelError(f"reference etas: expected ({poses.shape[0]},), got {etas.shape}")
        if not (math.isfinite(float(ref.t0)) and float(ref.dt) > 0.0 and math.isfinite(float(ref.dt))):
            raise ModelError(f"reference: t0 must be finite and dt > 0 finite, got {ref.t0!r}, {ref.dt!r}")
        self._ref = ref
        self._poses = poses
        self._pose_c = self.from_buffer("double[]", self._poses, require_writable=False)
        self._ps = int(self._poses.shape[1])
        self._etas = etas
        cy = self.cy
        cy.ref_poses = self._pose_c
        cy.ref_etas = self.from_buffer("double[]", self._etas, require_writable=False)
        cy.ref_count = int(self._poses.shape[0])
        cy.ref_t0, cy.ref_dt = float(ref.t0), float(ref.dt)
        cy.ref_k = -1

    def target(self) -> tuple[np.ndarray, float] | None:
        """``(pose, eta)`` of the reference sample the last cycle used (None before the first)."""
        k = self.cy.ref_k
        return None if k < 0 else (self._poses[k], float(self._etas[k]))

    def _inputs(self, x: Any) -> Any:
        """``x`` as a cffi ``double[]`` of ``m`` entries (a copy where it is not one already), or None."""
        try:
            a = x if type(x) is np.ndarray and x.dtype == np.float64 else np.asarray(x, dtype=float)
        except (TypeError, ValueError):
            return None
        if a.shape != (self.m,):
            return None
        if not a.flags.c_contiguous:
            a = np.ascontiguousarray(a)
        return self.from_buffer("double[]", a)

    def run(self, ctl: Any, t: float, phi: Any, f: Any) -> np.ndarray:
        """One cycle in C: the command (``ctl.omega``: the law's, or the safe response).

        The reference sample is taken in C as ``SampledReference.target`` does (nearest sample,
        clamped to the ends; ``cr_apc_cycle_ref``); the controller's ``target_pose`` and ``eta``
        read it from there (:meth:`target`).

        Raises
        ------
        PoseError
            The target pose is invalid for the kinematic model (as the Python path; the safe
            response was commanded).
        ModelError
            Readings of the wrong size or not numbers (nothing ran).
        """
        fb = self.from_buffer
        try:  # the common case: contiguous float64 arrays of m entries (from_buffer refuses others)
            if phi is self._pinned[0] and f is self._pinned[2]:  # the caller's buffers of the last cycle
                p, q = self._pinned[1], self._pinned[3]
            else:
                if type(phi) is not _NDARRAY or phi.dtype is not _F64 or phi.shape != self._shape:
                    raise TypeError
                if type(f) is not _NDARRAY or f.dtype is not _F64 or f.shape != self._shape:
                    raise TypeError
                p, q = fb("double[]", phi), fb("double[]", f)
                # kept (with the arrays, so they stay alive and cannot be resized) for the next cycle
                self._pinned = (phi, p, f, q)
        except (TypeError, ValueError, BufferError):
            p, q = self._inputs(phi), self._inputs(f)
            if p is None or q is None:  # wrong sizes or not numbers: nothing ran in C, the state is untouched
                ctl._readings(phi, "encoder_angles")  # raises the Python path's ModelError
                ctl._readings(f, "measured_forces")
        r = self.cycle(self.cy, t, p, q, self.s_omega)  # target pose and eta sampled in C
        ctl.holding = r < 0 or bool(r & _HOLD)
        if r == 0:  # committed, nothing to log, feasible
            if self.apc:
                ctl.feasible = True
                ctl.violation = self.info.violation
                if ctl._infeasible_logged:
                    ctl._note_feasible(t)
            return self.omega
        if r < 0:
            self._failed(ctl, t, r, p, q)
        if r & _LOG:
            self._log(ctl, t, p, q)
        if r & _HOLD:  # the safe response: the law did not run (no preload bookkeeping, as Python)
            return self.omega
        if self.apc and not r & _STD_MODE:  # in STD mode: no preload bookkeeping (as Python)
            info = self.info
            viol = info.violation if info.preload != _SINGULAR else math.inf
            ctl.violation = viol
            if r & _FLAGGED:
                ctl.feasible = False
                ctl._note_infeasible(t, viol)
            else:
                ctl.feasible = True
                if ctl._infeasible_logged:
                    ctl._note_feasible(t)
        return self.omega

    def _failed(self, ctl: Any, t: float, r: int, p: Any, q: Any) -> None:
        """A cycle C did not complete: log what the supervisor found, then raise as the Python path."""
        from cablerobot.errors import PoseError

        if r == _CYCLE_STATUS_LOG:
            self._log(ctl, t, p, q)
        info = self.info
        st = int(info.status)
        if (
            r in (_CYCLE_STATUS, _CYCLE_STATUS_LOG) and st in (11, 12, 13) and int(info.cable) >= 0
        ):  # CR_POSE_*
            from cablerobot.kinematics.fast import _IK_WHY

            where = f"{ctl.robot.cable_label(int(info.cable))}: {_IK_WHY[st - 10]}"
            pos = np.array2string(np.asarray(ctl.target_pose), precision=6)
            raise PoseError(f"controller: target pose invalid: {where} at pose {pos}")
        text = self.ffi.string(self.lib.cr_status_text(st)).decode()
        raise RuntimeError(f"C core: control cycle failed at t = {t:.6g} s (code {r}, {text})")
