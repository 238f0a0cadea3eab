"""Plausibility checks of the measurements and the reactions' event log (faults, issue 6).

A :class:`Supervisor` sits between the sensors and the control law of
:class:`~cablerobot.control.StdController` / :class:`~cablerobot.control.ApcController`.
Every cycle it checks (vectorised numpy kernels; the per-cable Python part runs only when a
check fires):

- force sensors: non-finite value, reading outside ``[force_low, force_high]``,
  a jump larger than ``max_force_step`` in one cycle, the very same value for
  ``freeze_cycles`` readings in a row (a real sensor always shows noise). A
  failed sensor is excluded (latched, as a real controller would wait for a
  maintenance reset): its reading is replaced by the last plausible one, and
  APC drops that cable from the force loop (the cable stays position
  controlled, i.e. it falls back to STD for that cable);
- cable loss (APC only; STD cables go slack in normal operation): a finite
  reading below ``loss_force`` for ``loss_time`` on a cable that should carry at
  least ``f_min``. A reading that drops there in one jump is held (not excluded)
  while this is decided. APC then re-plans the preload on the remaining cables;
- encoders: a reading that moved farther in one cycle than the motor can
  (``encoder_speed_factor`` x the speed limit) is replaced by the prediction
  ``phi + omega_cmd dt`` until it agrees with it again (``encoder_tolerance``)
  or ``encoder_timeout`` passes (then it is accepted again: re-referenced; the
  accepted offset is no motion, so the drive check skips that cable in that cycle);
- drives: the motor speed (encoder difference) lags the command by more than
  ``drive_speed_error`` (low-pass over ``drive_time``): a saturated drive. APC
  caps that cable's ``f_max`` to ``drive_force_margin`` x its measured force;
- wrench: the observed wrench's force part leaves its low-pass (time constant
  ``wrench_time_constant``) by more than ``wrench_threshold``: an external load
  (jam) or a fault the other checks missed. Logged (with its end).

The safety floor (issue 18; also with ``enabled=False``): the controller commands the SAFE RESPONSE
(:meth:`Supervisor.hold`: zero speed, or a deceleration of at most ``hold_deceleration`` from the last
command) instead of its control law in a cycle whose inputs it cannot trust:

- the clock: a cycle time that is not finite or earlier than the last cycle's (``clock_fault``; the
  same time again is a legitimate dwell);
- the encoders before they have been validated: on the first cycle, after the controller's
  ``reset`` and after an encoder glitch that outlasts ``encoder_timeout`` with a reading that
  fails the check, EVERY reading must be plausible on its own (finite, inside
  ``[encoder_low, encoder_high]``, within ``encoder_trust_tolerance`` of the target motor angle
  of the reference at that cycle) before any command is issued; until then every drive holds
  (``encoder_untrusted`` names each cable that fails, once per hold; ``encoder_trusted`` when
  control resumes).

Every reaction is a :class:`ControlEvent` ``(t, kind, cable, reason)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from cablerobot.control._kernels import kernels as _kernels
from cablerobot.errors import ModelError

__all__ = ["EVENT_KINDS", "ControlEvent", "Supervisor", "SupervisorOptions"]

#: kinds of :class:`ControlEvent` and what they mean
EVENT_KINDS: dict[str, str] = {
    "sensor_fault": "force sensor excluded (non-finite, range, jump, frozen); cable leaves the force loop",
    "cable_loss": "cable lost (no tension); preload re-planned on the remaining cables",
    "replan": "preload distribution re-planned on the remaining cables",
    "fallback_std": "no redundancy left for the force loop: APC runs as STD",
    "encoder_glitch": "implausible encoder jump; the reading is replaced by the prediction",
    "encoder_recovered": "encoder agrees with the prediction again",
    "encoder_rereferenced": "encoder disagreed for too long; its reading is accepted again",
    "drive_saturation": "drive does not follow its speed command (torque limit)",
    "force_limit_reduced": "a cable's f_max capped to what its drive holds; preload re-planned",
    "wrench_anomaly": "observed wrench jumped (external load, jam)",
    "wrench_normal": "observed wrench back near its low-pass",
    "infeasible": "no force distribution inside the limits: best effort clamped into the limits",
    "feasible": "feasible force distributions again",
    "command_guard": "non-finite speed command replaced by 0",
    "clock_fault": "cycle time not finite or earlier than the last cycle's: safe response (hold)",
    "encoder_untrusted": "encoder reading not plausible on its own (non-finite, out of range, off the "
    "target): every drive holds (safe response)",
    "encoder_trusted": "every encoder reads plausibly again: control resumes",
}

#: m of cable by which an encoder may disagree with the reference's target before it is trusted
#: (:meth:`SupervisorOptions.for_robot` turns it into ``encoder_trust_tolerance`` in rad)
TRUST_LENGTH = 0.05
#: m/s of cable by which a drive may lag its command before it counts as saturated (for_robot: in rad/s
#: of the motor with the drives' median i_G / R_D; 10 rad/s on copacabana's 100 rad/m)
DRIVE_CABLE_SPEED_ERROR = 0.1
#: cable length range (in frame diagonals) inside which an encoder reading is plausible (for_robot)
ENCODER_RANGE_DIAGONALS = 3.0


@dataclass(frozen=True)
class ControlEvent:
    """A reaction of the controller.

    Attributes
    ----------
    t : float, s
    kind : str
        One of :data:`EVENT_KINDS`.
    cable : int
        Cable index, -1 if the event concerns no single cable.
    reason : str
    """

    t: float
    kind: str
    cable: int
    reason: str


@dataclass(frozen=True)
class SupervisorOptions:
    """Thresholds of the :class:`Supervisor` (SI units; see the module docstring).

    Attributes
    ----------
    enabled : bool
        False: no checks (non-finite values are still replaced).
    force_low, force_high : float, N
        Plausible sensor range.
    max_force_step : float, N
        Largest plausible change of a reading in one control cycle.
    freeze_cycles : int
        Identical readings in a row that count as a frozen sensor.
    loss_force : float, N
    loss_time : float, s
    encoder_speed_factor : float
    encoder_tolerance : float, rad
    encoder_timeout : float, s
    drive_speed_error : float, rad/s
    drive_time : float, s
    drive_force_margin : float
    wrench_time_constant : float, s
    wrench_threshold : float, N
    encoder_low, encoder_high : float, rad
        Plausible range of an encoder reading (default unbounded; :meth:`for_robot`: the motor
        angles of cable lengths from 0 to ``ENCODER_RANGE_DIAGONALS`` frame diagonals).
    encoder_trust_tolerance : float, rad
        How far an encoder reading without a trusted history (first cycle, after a reset, after a
        glitch that outlasted ``encoder_timeout``) may lie from the target motor angle before
        control starts (``inf``: not compared; :meth:`for_robot`: ``TRUST_LENGTH`` = 5 cm of cable).
    hold_deceleration : float, rad/s^2
        The safe response: each drive's command moves towards 0 by at most
        ``hold_deceleration * dt`` per cycle (``inf``, the default: zero speed at once).
    """

    enabled: bool = True
    force_low: float = -20.0
    force_high: float = 2000.0
    max_force_step: float = 30.0
    freeze_cycles: int = 50
    loss_force: float = 15.0
    loss_time: float = 0.03
    encoder_speed_factor: float = 1.5
    encoder_tolerance: float = 0.2
    encoder_timeout: float = 0.5
    drive_speed_error: float = 10.0
    drive_time: float = 0.05
    drive_force_margin: float = 0.9
    wrench_time_constant: float = 0.3
    wrench_threshold: float = 120.0
    encoder_low: float = -math.inf
    encoder_high: float = math.inf
    encoder_trust_tolerance: float = 5.0
    hold_deceleration: float = math.inf

    @classmethod
    def for_robot(cls, robot: Any, *, planned_f_min: Any = None, **changes: Any) -> SupervisorOptions:
        """Thresholds scaled to a robot's force limits (the defaults suit limits up to 700 N).

        The force thresholds in N (``force_low``, ``force_high``, ``max_force_step``,
        ``wrench_threshold``) scale with ``s = max(f_max) / 700 N`` (never below 1),
        and ``loss_force`` is at most 30 % of the smallest ``f_min`` the controller
        plans with (``planned_f_min``, APC's ``f_min``; default the robot's): a cable
        that legitimately carries little must not count as lost, and one planned at
        50 N that reads 3 N is lost even on a robot whose file says ``f_min = 0``.
        ``drive_speed_error`` is ``DRIVE_CABLE_SPEED_ERROR`` (0.1 m/s of cable) on the drives' median
        ``i_G / R_D``, at least the default 10 rad/s. The encoder checks come from the drives:
        ``encoder_trust_tolerance`` is
        ``TRUST_LENGTH`` (5 cm) of cable on the drive with the smallest ``i_G / R_D``
        (so at most 5 cm on every cable), ``[encoder_low, encoder_high]`` spans the motor
        angles of cable lengths from 0 to ``ENCODER_RANGE_DIAGONALS`` diagonals of the
        frame anchors' box. The bundled robot (f_max 700 N, f_min 50 N, 100 rad/m) gets the
        plain defaults for everything else. ``changes`` override.

        Examples
        --------
        >>> from cablerobot import load_robot
        >>> r = load_robot("copacabana")
        >>> o = SupervisorOptions.for_robot(r)
        >>> o.force_high, o.loss_force, o.encoder_trust_tolerance
        (2000.0, 15.0, 5.0)
        >>> big = SupervisorOptions.for_robot(r.replace(f_max=r.f_max * 10, f_min=r.f_min / 10))
        >>> big.force_high, big.max_force_step, big.loss_force
        (20000.0, 300.0, 1.5)
        """
        d = cls()
        sc = max(1.0, float(np.max(robot.f_max)) / 700.0)
        floor = float(np.min(robot.f_min if planned_f_min is None else planned_f_min))
        scale = np.asarray(robot.gear_ratios, dtype=float) / np.asarray(robot.drum_radii, dtype=float)
        l0 = np.asarray(robot.length_offsets, dtype=float)
        a = np.asarray(robot.frame_anchors, dtype=float)
        reach = ENCODER_RANGE_DIAGONALS * max(1.0, float(np.linalg.norm(a.max(axis=0) - a.min(axis=0))))
        vals = {
            "force_low": d.force_low * sc,
            "force_high": d.force_high * sc,
            "max_force_step": d.max_force_step * sc,
            "wrench_threshold": d.wrench_threshold * sc,
            "loss_force": min(d.loss_force, max(0.0, 0.3 * floor)),
            "encoder_low": float(np.min(-l0 * scale)),
            "encoder_high": float(np.max((reach - l0) * scale)),
            "encoder_trust_tolerance": TRUST_LENGTH * float(np.min(scale)),
            "drive_speed_error": max(d.drive_speed_error, DRIVE_CABLE_SPEED_ERROR * float(np.median(scale))),
        }
        vals.update(changes)
        return replace(d, **vals)

    def __post_init__(self) -> None:
        for name in (
            "max_force_step",
            "loss_time",
            "encoder_speed_factor",
            "encoder_tolerance",
            "encoder_timeout",
            "drive_speed_error",
            "drive_time",
            "wrench_time_constant",
            "wrench_threshold",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ModelError(f"SupervisorOptions.{name} must be finite and > 0, got {v!r}")
        if not self.force_low < self.force_high:
            raise ModelError("SupervisorOptions: force_low must be below force_high")
        if not 0.0 <= self.loss_force < self.force_high:
            raise ModelError("SupervisorOptions.loss_force must lie in [0, force_high)")
        if self.freeze_cycles < 2:
            raise ModelError("SupervisorOptions.freeze_cycles must be >= 2")
        if not 0.0 < self.drive_force_margin <= 1.0:
            raise ModelError("SupervisorOptions.drive_force_margin must lie in (0, 1]")
        if not self.encoder_low < self.encoder_high:
            raise ModelError(
                f"SupervisorOptions: encoder_low ({self.encoder_low!r} rad) must be below encoder_high "
                f"({self.encoder_high!r} rad)"
            )
        for name in ("encoder_trust_tolerance", "hold_deceleration"):
            v = getattr(self, name)
            if not v > 0.0:  # +inf allowed (not compared / zero speed at once); NaN refused
                raise ModelError(f"SupervisorOptions.{name} must be > 0 (inf allowed), got {v!r}")


def _angle(x: float, sign: str = "", digits: int = 4) -> str:
    """An angle in rad for an event text: fixed point, or 6 significant digits beyond 1e6 rad (a
    reading of 1e300 must not print 300 digits)."""
    return f"{x:{sign}.{digits}f}" if abs(x) < 1e6 else f"{x:{sign}.6g}"


class Supervisor:
    """Measurement checks and fault state of one controller (see the module docstring).

    Parameters
    ----------
    m : int
        Number of cables.
    dt : float, s
        Control period.
    speed_max : (m,) ndarray, rad/s
        Motor speed limits.
    options : SupervisorOptions, optional
    detect_loss : bool
        Decide cable losses (APC) or not (STD).

    Attributes
    ----------
    events : list of ControlEvent
    sensor_ok : (m,) uint8 ndarray
        0 for an excluded force sensor.
    cable_ok : (m,) uint8 ndarray
        0 for a lost cable.
    encoder_ok : (m,) bool ndarray
        False while an encoder reading is replaced by its prediction.
    drive_saturated : (m,) bool ndarray
    wrench_anomaly : bool
    holding : bool
        True while the encoders are not validated (before the first plausible set of readings,
        after :meth:`revalidate`, after a refused re-reference): the controller commands the
        safe response (:meth:`hold`) instead of its law.
    clock_bad : bool
        True if the last cycle's time was not trusted (:meth:`clock`).

    Thread safety: one supervisor per controller; not safe to share between threads.

    Examples
    --------
    >>> import numpy as np
    >>> sup = Supervisor(2, 1e-3, np.full(2, 600.0))
    >>> f = sup.forces(0.0, np.array([100.0, 120.0]))
    >>> f = sup.forces(1e-3, np.array([100.5, np.nan]))
    >>> f.tolist(), sup.sensor_ok.tolist(), sup.events[0].kind
    ([100.5, 120.0], [1, 0], 'sensor_fault')
    """

    def __init__(
        self,
        m: int,
        dt: float,
        speed_max: np.ndarray,
        options: SupervisorOptions | None = None,
        *,
        detect_loss: bool = False,
    ) -> None:
        self.options = options if options is not None else SupervisorOptions()
        self.m, self.dt = int(m), float(dt)
        self.detect_loss = bool(detect_loss)
        #: set by the controller each cycle: a low reading that starts while the preload plan is feasible
        #: (every planned cable should then carry at least f_min) counts towards a cable loss; one that
        #: starts during an infeasible stretch or without a plan (STD fallback) counts only if the reading
        #: fell by more than max_force_step in one cycle (a snapped cable), not if it sank (a slack one)
        self.loss_armed = True
        self._f_loss_prev = np.full(m, np.nan)
        self.speed_max = np.ascontiguousarray(np.broadcast_to(speed_max, (m,)), dtype=float)
        k = _kernels()
        self._check_forces, self._check_encoders = k["check_forces"], k["check_encoders"]
        self._drive_check, self._loss_check = k["drive_check"], k["loss_check"]
        self._wrench_check = k["wrench_check"]
        self._max_step = self.options.encoder_speed_factor * float(self.speed_max.max()) * dt
        self._a_drive = dt / (dt + self.options.drive_time)
        self._a_wrench = dt / (dt + self.options.wrench_time_constant)
        self._loss_need = max(1, round(self.options.loss_time / dt))
        self._n_glitch = 0
        self.events: list[ControlEvent] = []
        self.sensor_ok = np.ones(m, dtype=np.uint8)
        self.cable_ok = np.ones(m, dtype=np.uint8)
        self.encoder_ok = np.ones(m, dtype=bool)
        self.drive_saturated = np.zeros(m, dtype=bool)
        #: cables whose encoder was re-referenced in this cycle (the drive check skips them once)
        self._reref: list[int] = []
        self.wrench_anomaly = False
        self.changed = False  # usable cables or limits changed (read and cleared by the controller)
        self._f_prev = np.full(m, np.nan)
        self._same = np.zeros(m, dtype=np.int64)
        self._fflags = np.zeros(m, dtype=np.int64)
        self._f_good = np.zeros(m)
        self._f_out = np.zeros(m)
        self._suspect = np.zeros(m, dtype=bool)
        self._low = np.zeros(m, dtype=np.int64)
        self._have_f = False
        self._quiet = True  # no sensor excluded, no cable lost, none suspect
        self._f_before = np.full(m, np.nan)
        self._turbulent_until = -np.inf
        self._phi_raw_prev = np.zeros(m)
        self._phi_out = np.zeros(m)
        self._phi_pred = np.zeros(m)
        self._eflags = np.zeros(m, dtype=np.int64)
        self._glitch_since = np.zeros(m)
        self._have_phi = False
        self._speed_err = np.zeros(m)
        self._w_ref = np.zeros(3)
        self._have_w = False
        self.n_excluded = 0
        self._phi_prev = np.zeros(m)  # checked angles of the previous cycle (drive check)
        self._have_phi_prev = False
        self.holding = True  # no validated encoder reading yet
        self._distrusted = np.zeros(m, dtype=bool)  # named in an encoder_untrusted event of this hold
        self.clock_bad = False
        self._t_last = -math.inf

    def log(self, t: float, kind: str, cable: int, reason: str) -> None:
        """Record an event."""
        self.events.append(ControlEvent(float(t), kind, int(cable), reason))

    # ---- the safety floor: clock, validation of the encoders, the safe response --------
    def clock(self, t: float) -> bool:
        """True if the cycle time ``t`` (s) can be trusted: finite and not before the last cycle's.

        An untrusted time logs ``clock_fault`` once per stretch of them; the controller then
        commands :meth:`hold` and runs nothing else in that cycle.
        """
        if math.isfinite(t) and t >= self._t_last:
            self._t_last = t
            self.clock_bad = False
            return True
        if not self.clock_bad:
            self.clock_bad = True
            self.log(t, "clock_fault", -1, self.clock_why(t, self._t_last))
        return False

    @staticmethod
    def clock_why(t: float, t_last: float) -> str:
        """The reason text of a ``clock_fault`` event (``t_last``: the last trusted cycle's time)."""
        why = "not finite" if not math.isfinite(t) else f"before the last cycle's {t_last:.6g} s"
        return f"cycle time {float(t)!r} s is {why}; holding (safe response)"

    @property
    def needs_target(self) -> bool:
        """True if the next :meth:`measure` compares readings with the target motor angles."""
        return self.holding or self._n_glitch > 0

    def revalidate(self) -> None:
        """Validate every encoder again before the next command (as on the first cycle)."""
        self.holding = True
        self._have_phi_prev = False

    def hold(self, omega_prev: np.ndarray, out: np.ndarray) -> np.ndarray:
        """The safe response: ``omega_prev`` moved towards 0 by at most ``hold_deceleration dt``.

        Parameters
        ----------
        omega_prev : (m,) ndarray, rad/s
            The last command (finite, within the speed limits).
        out : (m,) ndarray, rad/s
            Written (may be ``omega_prev`` itself).
        """
        a = self.options.hold_deceleration * self.dt
        np.subtract(omega_prev, np.clip(omega_prev, -a, a), out=out)
        return out

    def _plausible(self, phi: np.ndarray, target: np.ndarray | None) -> np.ndarray:
        """Per-cable flags (32: non-finite or out of range, 64: off the target) of readings judged on
        their own (a new array; only while holding or after an encoder timeout)."""
        o = self.options
        with np.errstate(invalid="ignore"):
            fl = np.where(np.isfinite(phi) & (phi >= o.encoder_low) & (phi <= o.encoder_high), 0, 32)
            if target is not None:
                fl[(fl == 0) & ~(np.abs(phi - target) <= o.encoder_trust_tolerance)] = 64
        return fl

    def untrusted_why(self, v: float, target: float, flag: int) -> str:
        """The reason text of an ``encoder_untrusted`` event (flag 32 range, 64 target)."""
        o = self.options
        if flag & 64:
            what = (
                f"reading {_angle(v)} rad is {_angle(v - target, '+')} rad off the target angle "
                f"{_angle(target)} rad (> {o.encoder_trust_tolerance:.4g} rad)"
            )
        elif math.isfinite(v):
            what = f"reading {_angle(v)} rad outside [{o.encoder_low:.6g}, {o.encoder_high:.6g}] rad"
        else:
            what = "non-finite reading"
        return what + "; every drive holds until each encoder reads plausibly"

    def _validate(self, t: float, phi: np.ndarray, target: np.ndarray | None) -> np.ndarray:
        """Holding: judge every reading on its own; all plausible ends the hold."""
        out = self._phi_out
        fl = self._plausible(phi, target)
        if not fl.any():
            self.holding = False
            out[:] = phi
            self._phi_raw_prev[:] = phi
            self.encoder_ok[:] = True
            self._n_glitch = 0
            for i in np.flatnonzero(self._distrusted):
                self.log(t, "encoder_trusted", int(i), "every encoder reads plausibly; control resumes")
            self._distrusted[:] = False
            return out
        for i in np.flatnonzero((fl != 0) & ~self._distrusted):
            i = int(i)
            self._distrusted[i] = True
            tg = float(target[i]) if target is not None else math.nan
            self.log(t, "encoder_untrusted", i, self.untrusted_why(float(phi[i]), tg, int(fl[i])))
        np.copyto(out, phi, where=fl == 0)
        return out

    # ---- encoders ----------------------------------------------------------
    def measure(
        self,
        t: float,
        phi: np.ndarray,
        omega_prev: np.ndarray,
        f: np.ndarray,
        f_min: np.ndarray | None = None,
        target: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The checks of one cycle (as ``cr_sup_measure``): encoders, drives, forces.

        Parameters
        ----------
        t : float, s
        phi : (m,) ndarray, rad
            Raw encoder angles.
        omega_prev : (m,) ndarray, rad/s
            The previous cycle's command (after the guard or the hold).
        f : (m,) ndarray, N
            Raw force readings.
        f_min : (m,) ndarray, N, optional
            The controller's lower limits (for the cable-loss text).
        target : (m,) ndarray, rad, optional
            Target motor angles of this cycle's reference; needed while :attr:`needs_target`.

        Returns
        -------
        phi, f : (m,) ndarray
            Checked angles and forces (internal buffers). While :attr:`holding` after the call,
            the controller must command :meth:`hold`.
        """
        phi = self.encoders(t, phi, omega_prev, target)
        if self._have_phi_prev:
            self.drives(t, phi, self._phi_prev, omega_prev)
        self._have_phi_prev = not self.holding
        self._phi_prev[:] = phi
        return phi, self.forces(t, f, f_min)

    def encoders(
        self, t: float, phi: np.ndarray, omega_prev: np.ndarray, target: np.ndarray | None = None
    ) -> np.ndarray:
        """Checked encoder angles (m,) (an internal buffer) for the raw reading ``phi``.

        ``omega_prev`` is the previous cycle's (limited) speed command; ``target`` the target
        motor angles (needed while :attr:`needs_target`).
        """
        if self.holding:
            out = self._validate(t, phi, target)
            self._have_phi_prev = False
            return out
        out = self._phi_out
        o = self.options
        if self._reref:
            self._reref.clear()
        if not o.enabled:
            np.copyto(out, phi, where=np.isfinite(phi))
            return out
        max_step = self._max_step
        n = self._check_encoders(phi, self._phi_raw_prev, max_step, self._eflags)
        if n == 0 and self._n_glitch == 0:
            out[:] = phi
            return out
        pred = self._phi_pred
        np.multiply(omega_prev, self.dt, out=pred)
        pred += out
        refused: list[int] = []
        for i in range(self.m):
            v = phi[i]
            if not self.encoder_ok[i]:
                if math.isfinite(v) and abs(v - pred[i]) <= o.encoder_tolerance:
                    self.encoder_ok[i] = True
                    why = f"reading within {o.encoder_tolerance} rad of the prediction"
                    self.log(t, "encoder_recovered", i, why)
                    out[i] = v
                elif t - self._glitch_since[i] >= o.encoder_timeout:
                    self.encoder_ok[i] = True
                    tg = None if target is None else target[i : i + 1]
                    if self._plausible(phi[i : i + 1], tg)[0] == 0:  # plausible on its own: accepted
                        self.log(
                            t,
                            "encoder_rereferenced",
                            i,
                            f"{v - pred[i]:+.3f} rad off the prediction for {o.encoder_timeout} s; accepted",
                        )
                        out[i] = v
                        self._reref.append(i)
                    else:  # no plausible reading after the timeout: validate every encoder again
                        refused.append(i)
                        out[i] = pred[i]
                else:
                    out[i] = pred[i]
            elif self._eflags[i]:
                self.encoder_ok[i] = False
                self._glitch_since[i] = t
                jump = f"jump {_angle(v - pred[i], '+', 3)} rad in one cycle"
                what = "non-finite" if not math.isfinite(v) else jump
                self.log(t, "encoder_glitch", i, f"{what} (> {max_step:.3f} rad possible); using prediction")
                out[i] = pred[i]
            else:
                out[i] = v
        self._n_glitch = int(np.count_nonzero(~self.encoder_ok))
        if refused:
            self.holding = True
            fl = self._plausible(phi, target)
            for i in refused:
                self._distrusted[i] = True
                tg = float(target[i]) if target is not None else math.nan
                self.log(t, "encoder_untrusted", i, self.untrusted_why(float(phi[i]), tg, int(fl[i])))
        return out

    def drives(self, t: float, phi: np.ndarray, phi_prev: np.ndarray, omega_prev: np.ndarray) -> None:
        """Low-pass speed error of each drive; flags a drive that does not follow."""
        o = self.options
        if not o.enabled:
            return
        held = [(i, self._speed_err[i]) for i in self._reref]  # a re-reference's offset is no motion
        n = self._drive_check(
            phi, phi_prev, omega_prev, self.dt, self._a_drive, o.drive_speed_error, self._speed_err,
            self.drive_saturated, self.cable_ok, self.encoder_ok,
        )  # fmt: skip
        for i, e in held:
            self._speed_err[i] = e
        if n:
            e = self._speed_err
            bad = np.abs(e) > o.drive_speed_error
            for i in np.flatnonzero(bad & ~self.drive_saturated & (self.cable_ok == 1) & self.encoder_ok):
                self.drive_saturated[i] = True
                self.changed = True
                self.log(t, "drive_saturation", int(i), f"speed lags the command by {e[i]:+.1f} rad/s")

    # ---- forces ------------------------------------------------------------
    def forces(self, t: float, f: np.ndarray, f_min: np.ndarray | None = None) -> np.ndarray:
        """Checked forces (m,) (an internal buffer) for the raw readings ``f`` (N)."""
        out = self._f_out
        o = self.options
        if not self._have_f:
            self._have_f = True
            self._f_good[:] = np.where(np.isfinite(f), f, 0.0)
        if not o.enabled:
            np.copyto(self._f_good, f, where=np.isfinite(f))
            out[:] = self._f_good
            return out
        self._f_before[:] = self._f_prev
        n = self._check_forces(
            f, self._f_prev, self._same, o.force_low, o.force_high, o.max_force_step, o.freeze_cycles,
            self._fflags,
        )  # fmt: skip
        if n == 0 and self._quiet:
            out[:] = f
            self._f_good[:] = f
        else:
            self._physical_jumps(t, f)
            for i in range(self.m):
                fl = int(self._fflags[i])
                v = f[i]
                if not self.cable_ok[i]:
                    out[i] = 0.0  # a lost cable carries nothing
                    continue
                if not self.sensor_ok[i]:
                    out[i] = self._f_good[i]
                    continue
                low_jump = (
                    fl == 4 and self.detect_loss and v < o.loss_force
                )  # possibly a lost cable: hold, decide below
                if low_jump:
                    self._suspect[i] = True
                if self._suspect[i]:
                    if math.isfinite(v) and v < o.loss_force and (fl & ~4) == 0:
                        out[i] = self._f_good[i]
                        continue
                    self._suspect[i] = False
                    if fl == 0:
                        out[i] = v
                        self._f_good[i] = v
                        continue
                if fl:
                    self.sensor_ok[i] = 0
                    self.n_excluded += 1
                    self.changed = True
                    self.log(t, "sensor_fault", i, self._why(fl, v) + f"; holding {self._f_good[i]:.1f} N")
                    out[i] = self._f_good[i]
                else:
                    out[i] = v
                    self._f_good[i] = v
            self._quiet = self.n_excluded == 0 and bool(self.cable_ok.all()) and not self._suspect.any()
        if self.detect_loss:
            self._losses(t, f, f_min)
        return out

    def _physical_jumps(self, t: float, f: np.ndarray) -> None:
        """Clear the jump flag where the jump is physical, not a sensor fault.

        A jump counts as a sensor fault only if it is the only one in this cycle,
        the other readings moved by less than half the threshold, the observed
        wrench is not anomalous and no such physical event happened in the last
        50 ms (a lost cable, a jam or a slack cable snapping taut moves several
        forces at once).
        """
        fl = self._fflags
        jump = (fl & 4) != 0
        if not jump.any():
            return
        o = self.options
        d = np.abs(f - self._f_before)
        d[~np.isfinite(d)] = 0.0
        single = int(np.count_nonzero(jump)) == 1
        calm = single and float(np.max(np.where(jump, 0.0, d))) < 0.5 * o.max_force_step
        if calm and not self.wrench_anomaly and t >= self._turbulent_until:
            return
        if not single or not calm:
            self._turbulent_until = t + 0.05
        fl[jump] &= ~4

    def _why(self, fl: int, v: float) -> str:
        o = self.options
        parts = []
        if fl & 1:
            parts.append("non-finite reading")
        if fl & 2:
            parts.append(f"reading {v:.1f} N outside [{o.force_low:.4g}, {o.force_high:.4g}] N")
        if fl & 4:
            parts.append(f"jump larger than {o.max_force_step:.4g} N in one cycle (to {v:.1f} N)")
        if fl & 8:
            parts.append(f"frozen for {o.freeze_cycles} cycles at {v:.3f} N")
        return ", ".join(parts)

    def _losses(self, t: float, f: np.ndarray, f_min: np.ndarray | None) -> None:
        o = self.options
        fresh = None if self.loss_armed else self._low == 0
        found = self._loss_check(f, o.loss_force, self.cable_ok, self._low, self._loss_need)
        if fresh is not None:  # not armed: a low reading that starts now counts only if it fell abruptly
            with np.errstate(invalid="ignore"):
                gradual = ~(self._f_loss_prev - f > o.max_force_step)  # a slack cable, not a snapped one
            self._low[fresh & gradual] = 0
            found = int(np.count_nonzero(self._low >= self._loss_need))
        np.copyto(self._f_loss_prev, f)
        if found == 0:
            return
        for i in np.flatnonzero(self._low >= self._loss_need):
            i = int(i)
            self.cable_ok[i] = 0
            self._suspect[i] = False
            self._quiet = False
            self.changed = True
            fm = "" if f_min is None else f" (should carry >= {float(f_min[i]):.0f} N)"
            why = f"reads {f[i]:.1f} N < {o.loss_force:.4g} N for {o.loss_time:g} s{fm}"
            self.log(t, "cable_loss", i, why)

    # ---- wrench ------------------------------------------------------------
    def wrench(self, t: float, w: np.ndarray) -> None:
        """Compare the observed wrench's force part with its low-pass."""
        o = self.options
        if not o.enabled:
            return
        if w.shape[0] < 3:  # a 2-DoF point mass (2T): its force part is [fx, fy], padded with 0
            w = np.concatenate([w, np.zeros(3 - w.shape[0])])
        if not self._have_w:
            self._w_ref[:] = w[:3]
            self._have_w = True
            return
        d = self._wrench_check(w, self._w_ref, self._a_wrench)
        if not self.wrench_anomaly and d > o.wrench_threshold:
            self.wrench_anomaly = True
            why = f"force part {d:.0f} N off its low-pass (> {o.wrench_threshold:.4g} N)"
            self.log(t, "wrench_anomaly", -1, why)
        elif self.wrench_anomaly and d < 0.5 * o.wrench_threshold:
            self.wrench_anomaly = False
            why = f"force part within {0.5 * o.wrench_threshold:.4g} N of its low-pass"
            self.log(t, "wrench_normal", -1, why)
