"""The opt-in compiled cycle of ``StdController(core="c")`` / ``ApcController(core="c")``.

One cffi call per control cycle into ``cr_apc_cycle`` / ``cr_std_cycle`` (``core_c/cr_cycle.c``):
the supervisor's checks (``cr_sup_measure``), the control law on the checked readings
(``cr_apc_step`` / ``cr_std_step``) and the wrench check (``cr_sup_wrench``). What the Python step
does around them stays in Python and is cheap: the reference sample, the ``infeasible`` /
``feasible`` events and the public scalars.

Interim design (issue 10): the supervisor's REACTIONS (``ApcController._react``) exist only in
Python. The C cycle therefore commits a cycle only while there is nothing to react to; on the first
cycle with a finding (or a preload status the Python reference treats differently), the core rolls
that cycle back, :meth:`CStep.hand_over` copies the whole state (laws, PID, supervisor counters,
latches and filters) into the Python objects, and the controller runs that cycle and the rest of
the run on the Python path.

The controller's public arrays (``omega``, ``phi_d``, ``observed_wrench``, ``structure_matrix``,
``forces_target``, ``pid.integral``) are numpy views onto the C buffers while the C path runs, so
they read the same as on the Python path without copies.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from cablerobot import _ccore

if TYPE_CHECKING:  # pragma: no cover
    from cablerobot.control.controllers import StdController

__all__ = ["CStep"]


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

    def __init__(self, ctl: StdController) -> None:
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
            "wrench_time_constant", "wrench_threshold",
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
        cy.ctl_mem, cy.ctl_mem_size = self.cmem, size
        cy.sup, cy.sup_mem, cy.sup_mem_size = self.sup, self.smem, ssize
        bsize = lib.cr_cycle_backup_size(size, ssize)
        self.backup = ffi.new("unsigned char[]", bsize)
        cy.backup, cy.backup_size = self.backup, bsize
        self.scratch = ffi.new("double[]", 2 * m)
        self.iflags = ffi.new("int[]", m)
        cy.phi, cy.f, cy.flags = self.scratch, self.scratch + m, self.iflags
        self.cy = cy
        self.info = cy.info
        self.m, self.n = m, n
        self.from_buffer = ffi.from_buffer
        self.cycle = lib.cr_apc_cycle if self.apc else lib.cr_std_cycle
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

    def hand_over(self, ctl: StdController) -> None:
        """Copy the C state (as it was before the rolled-back cycle) into the Python objects.

        The controller's arrays stay views onto the C buffers (the C objects live as long as the
        controller holds this object); only the state the Python path keeps elsewhere is copied.
        """
        ffi, m = self.ffi, self.m
        s, sup = self.s, self.sup
        ctl._have_prev = bool(s.have_prev)
        ctl._omega_prev[:] = ctl.omega
        ctl._phi_prev[:] = _view(ffi, sup.phi_prev, m)
        ctl._have_phi = bool(sup.have_phi_prev)
        py = ctl.supervisor
        py.loss_armed = bool(sup.loss_armed)
        py.changed = bool(sup.changed)
        py.wrench_anomaly = bool(sup.wrench_anomaly)
        py.n_excluded = int(sup.n_excluded)
        py._n_glitch = int(sup.n_glitch)
        py._have_f, py._have_phi, py._have_w = bool(sup.have_f), bool(sup.have_phi), bool(sup.have_w)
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
            ctl.pid._started = bool(self.c.started)  # type: ignore[attr-defined]
            ctl.infeasible_steps = int(self.c.infeasible_steps)  # type: ignore[attr-defined]

    def reset(self) -> None:
        """Forget the history in C (as the controller's ``reset``)."""
        if self.apc:
            self.lib.cr_apc_reset(self.c)
        else:
            self.lib.cr_std_reset(self.c)

    def _inputs(self, x: Any) -> Any:
        a = x if type(x) is np.ndarray and x.dtype == np.float64 else np.asarray(x, dtype=float)
        if a.shape != (self.m,):
            return None
        if not a.flags.c_contiguous:
            a = np.ascontiguousarray(a)
        return self.from_buffer("double[]", a)

    def run(self, ctl: Any, t: float, phi: Any, f: Any) -> np.ndarray | None:
        """One cycle in C: the command (``ctl.omega``), or None after handing the state over."""
        p, q = self._inputs(phi), self._inputs(f)
        pose, eta = ctl.reference.target(t)
        if p is None or q is None:  # wrong sizes: the Python path names the problem
            r = -2
        elif self.apc:
            r = self.cycle(self.cy, t, self.from_buffer("double[]", pose), eta, p, q, self.s.omega)
        else:
            r = self.cycle(self.cy, t, self.from_buffer("double[]", pose), p, q, self.s.omega)
        if r != 0:
            self.hand_over(ctl)
            ctl._cstep = None
            return None
        ctl.target_pose = pose
        ctl.eta = eta
        if self.apc:
            info = self.info
            feasible = bool(info.feasible)
            ctl.feasible = feasible
            viol = info.violation
            ctl.violation = viol
            if not feasible:
                ctl._note_infeasible(t, viol)
            elif ctl._infeasible_logged:
                ctl._note_feasible(t)
        return self.omega
