"""Sequences of control cycles with injected faults, their runs and the safety properties (issue 18).

Shared by ``tests/fuzz/test_fuzz_cycle.py`` (hypothesis draws the parameters) and
``scripts/fuzz_cycle_campaign.py`` (a long seeded campaign with figures). A case is a robot, a
controller (STD or APC), a reference and the raw readings of ``K`` cycles around the robot's rest,
with faults written into them: NaN / inf / huge / stuck / jumping / wrapped encoder readings; NaN /
inf / huge / negative / stuck / jumping force readings; cycle times that are NaN, run backwards or
stand still; jumps of the reference pose. :func:`run` steps one controller path through it,
:func:`check` asserts the contract of ``cr_core.h`` (section CYCLE) and returns the figures.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

import cablerobot as cr
from cablerobot.control import ApcController, SampledReference, StdController, SupervisorOptions
from cablerobot.errors import PoseError
from cablerobot.statics.wrench import gravity_wrench

DT = 1e-3
ROBOTS = ("copacabana", "planar4", "pointmass4", "box8")
#: interior rest pose of each robot (m, rad; its pattern's layout)
REST = {
    "copacabana": [0.05, -0.05, 1.2, 0.02, -0.01, 0.03],
    "planar4": [0.1, -0.1, 0.05],
    "pointmass4": [0.1, -0.1, 1.2],
    "box8": [0.05, -0.05, 1.2, 0.02, -0.01, 0.03],
}
ENCODER_FAULTS = ("phi_nan", "phi_inf", "phi_huge", "phi_stuck", "phi_jump", "phi_wrap")
FORCE_FAULTS = ("f_nan", "f_inf", "f_huge", "f_neg", "f_stuck", "f_jump")
CLOCK_FAULTS = ("t_nan", "t_back", "t_same")
FAULT_KINDS = (*ENCODER_FAULTS, *FORCE_FAULTS, *CLOCK_FAULTS, "ref_jump", "ref_invalid")
#: an encoder wrap: 2^32 counts of an encoder with 2^16 counts per revolution, rad
WRAP = 2.0**16 * 2.0 * math.pi
CONTROLLERS = {"std": StdController, "apc": ApcController}


@cache
def robot(name: str) -> cr.Robot:
    if name == "box8":
        return cr.load_robot(Path(__file__).resolve().parents[1] / "data" / "box8.toml")
    return cr.load_robot(name)


@dataclass
class Case:
    """One sequence: robot, controller, reference and raw readings per cycle (after the faults)."""

    name: str
    kind: str
    t: np.ndarray  # (K,) s
    poses: np.ndarray  # (K, pose_size) reference samples
    etas: np.ndarray  # (K,)
    phi: np.ndarray  # (K, m) rad
    f: np.ndarray  # (K, m) N
    hold_deceleration: float
    faults: list[tuple[int, str, int]] = field(default_factory=list)  # (cycle, kind, cable)

    @property
    def robot(self) -> cr.Robot:
        return robot(self.name)

    def options(self) -> SupervisorOptions:
        r = self.robot
        planned = r.f_min if self.kind == "apc" else None
        opts = SupervisorOptions.for_robot(r, planned_f_min=planned)
        return replace(opts, hold_deceleration=self.hold_deceleration)


def make_case(rng: np.random.Generator, name: str, kind: str, k_cycles: int, n_faults: int,
              hold_deceleration: float) -> Case:
    """A sequence of ``k_cycles`` cycles at the rest of ``name`` with ``n_faults`` faults (a third of
    them on the first cycle)."""
    r = robot(name)
    m = r.m
    pose0 = np.array(REST[name])
    phi0 = cr.motor_angles_from_lengths(r, cr.cable_lengths(r, pose0))
    f0 = cr.preload_forces(r, pose0, gravity_wrench(r, pose0), 0.5).forces
    t = np.arange(k_cycles) * DT
    poses = np.tile(pose0, (k_cycles, 1))
    etas = np.full(k_cycles, 0.5)
    phi = phi0 + np.cumsum(rng.normal(0.0, 2e-4, (k_cycles, m)), axis=0)  # the drives creep a little
    f = f0 + rng.normal(0.0, 0.5, (k_cycles, m))  # live force sensors
    case = Case(name, kind, t, poses, etas, phi, f, hold_deceleration)
    for _ in range(n_faults):
        k = 0 if rng.random() < 1 / 3 else int(rng.integers(0, k_cycles))
        _inject(case, rng, k, str(rng.choice(FAULT_KINDS)), int(rng.integers(0, m)))
    return case


def _inject(case: Case, rng: np.random.Generator, k: int, kind: str, c: int) -> None:
    d = int(rng.integers(1, 60))
    end = min(k + d, case.t.size)
    sign = 1.0 if rng.random() < 0.5 else -1.0
    if kind == "phi_nan":
        case.phi[k:end, c] = math.nan
    elif kind == "phi_inf":
        case.phi[k:end, c] = sign * math.inf
    elif kind == "phi_huge":
        case.phi[k:end, c] = sign * 1e300
    elif kind == "phi_stuck":
        case.phi[k:end, c] = case.phi[k, c]
    elif kind == "phi_jump":
        case.phi[k:end, c] += sign * rng.uniform(0.05, 50.0)
    elif kind == "phi_wrap":
        case.phi[k:end, c] += sign * WRAP
    elif kind == "f_nan":
        case.f[k:end, c] = math.nan
    elif kind == "f_inf":
        case.f[k:end, c] = sign * math.inf
    elif kind == "f_huge":
        case.f[k:end, c] = sign * 1e7
    elif kind == "f_neg":
        case.f[k:end, c] = -rng.uniform(50.0, 5000.0)
    elif kind == "f_stuck":
        case.f[k:end, c] = case.f[k, c]
    elif kind == "f_jump":
        case.f[k:end, c] += sign * rng.uniform(10.0, 600.0)
    elif kind == "t_nan":
        case.t[k] = math.nan
    elif kind == "t_back":
        case.t[k] -= rng.uniform(0.5, 20.0) * DT
    elif kind == "t_same":
        case.t[k] = case.t[k - 1] if k > 0 else case.t[k]
    elif kind == "ref_jump":
        step = np.zeros(case.poses.shape[1])
        step[: min(3, step.size)] = rng.uniform(-0.3, 0.3, min(3, step.size))
        case.poses[k:] += step
    elif kind == "ref_invalid":  # one sample where cable c's platform anchor meets its frame anchor
        r = case.robot
        p = case.poses[k]
        p[:] = 0.0
        where = np.asarray(r.frame_anchors[c] - r.platform_anchors[c], dtype=float)
        axes = [i for i in r.pose_indices if i < 3]  # the pose's position entries come first
        p[: len(axes)] = where[axes]
    case.faults.append((k, kind, c))


@dataclass
class Trace:
    """One path's run: commands, holds, pose errors, the poses and etas used, events."""

    omega: np.ndarray  # (K, m) rad/s
    holding: np.ndarray  # (K,) bool
    pose_error: np.ndarray  # (K,) bool
    targets: np.ndarray  # (K, pose_size): the reference sample of each cycle (the last one on a clock fault)
    etas: np.ndarray  # (K,)
    events: list[tuple[float, str, int, str]]
    n_events: np.ndarray  # (K,) events logged up to the end of each cycle


def run(case: Case, core: str, controller: Callable[[SampledReference], Any] | None = None) -> Trace:
    """Step a fresh controller (``core`` "c" or "python") through the case; ``controller(ref)``
    builds it instead where given (e.g. with an export's gains)."""
    r = case.robot
    ref = SampledReference(0.0, DT, case.poses, case.etas)
    if controller is None:
        ctl = CONTROLLERS[case.kind](r, ref, core=core, supervision=case.options())
    else:
        ctl = controller(ref)
    k_cycles, m = case.phi.shape
    omega = np.empty((k_cycles, m))
    holding = np.zeros(k_cycles, dtype=bool)
    perr = np.zeros(k_cycles, dtype=bool)
    targets = np.empty_like(case.poses)
    etas = np.empty(k_cycles)
    n_events = np.empty(k_cycles, dtype=int)
    for k in range(k_cycles):
        try:
            om = ctl.step(float(case.t[k]), case.phi[k], case.f[k])
        except PoseError:
            om = ctl.omega
            perr[k] = True
        omega[k] = om
        holding[k] = ctl.holding
        targets[k] = ctl.target_pose
        etas[k] = ctl.eta
        n_events[k] = len(ctl.events)
    events = [(e.t, e.kind, e.cable, e.reason) for e in ctl.events]
    return Trace(omega, holding, perr, targets, etas, events, n_events)


def check(case: Case, tr: Trace) -> dict[str, int]:
    """Assert the cycle contract on one trace; the figures (cycles, holds, findings, ...)."""
    r = case.robot
    o = case.options()
    smax = np.asarray(r.motor_speed_max, dtype=float)
    # 1. every command finite and within the speed limits
    assert np.all(np.isfinite(tr.omega)), "a non-finite command"
    assert np.all(np.abs(tr.omega) <= smax), "a command beyond the speed limit"
    # 2. a hold is the safe response: towards 0 by at most hold_deceleration dt from the last command
    a = o.hold_deceleration * DT
    prev = np.zeros(r.m)
    for k in range(case.t.size):
        if tr.holding[k]:
            want = prev - np.clip(prev, -a, a)
            np.testing.assert_allclose(tr.omega[k], want, rtol=0, atol=1e-12, err_msg=f"hold at cycle {k}")
        prev = tr.omega[k]
    # 3. every untrusted input has a finding, and the untrusted cycles hold
    t_last, clock_bad, clock_stretches = -math.inf, False, 0
    enc_flag = np.zeros(r.m, dtype=bool)
    sensor_flag = np.zeros(r.m, dtype=bool)
    untrusted = 0
    for k in range(case.t.size):
        t = float(case.t[k])
        ev = [(e[1], e[2]) for e in tr.events[(tr.n_events[k - 1] if k else 0) : tr.n_events[k]]]
        if tr.pose_error[k]:  # an invalid target: the hold (checked above), the PoseError names the cable
            assert tr.holding[k], f"cycle {k}: a pose error without the hold"
        if not (math.isfinite(t) and t >= t_last):
            untrusted += 1
            assert tr.holding[k], f"cycle {k}: t = {t} untrusted but no hold"
            if not clock_bad:
                clock_stretches += 1
                assert ("clock_fault", -1) in ev, f"cycle {k}: no clock_fault for t = {t}"
            clock_bad = True
            continue  # nothing else runs in that cycle
        clock_bad, t_last = False, t
        for kind, c in ev:
            if kind in ("encoder_glitch", "encoder_untrusted"):
                enc_flag[c] = True
            elif kind in ("encoder_recovered", "encoder_rereferenced", "encoder_trusted"):
                enc_flag[c] = False
            elif kind in ("sensor_fault", "cable_loss"):
                sensor_flag[c] = True
        if tr.pose_error[k]:
            continue  # the readings may not have been looked at (a target invalid before the checks)
        phi, f = case.phi[k], case.f[k]
        bad_phi = ~np.isfinite(phi) | (np.abs(phi) > 1e6)  # non-finite, huge or wrapped
        bad_f = ~np.isfinite(f) | (f < o.force_low) | (f > o.force_high)
        untrusted += int(bad_phi.sum() + bad_f.sum())
        for c in np.flatnonzero(bad_phi):
            assert enc_flag[c], f"cycle {k}: encoder {c + 1} reads {phi[c]} without a finding"
        for c in np.flatnonzero(bad_f):
            assert sensor_flag[c], f"cycle {k}: force sensor {c + 1} reads {f[c]} without a finding"
    kinds = [e[1] for e in tr.events]
    return {
        "cycles": int(case.t.size),
        "faults": len(case.faults),
        "untrusted_inputs": untrusted,
        "holds": int(tr.holding.sum()),
        "findings": sum(k not in ("infeasible", "feasible", "replan", "fallback_std", "force_limit_reduced")
                        for k in kinds),
        "clock_stretches": clock_stretches,
        "pose_errors": int(tr.pose_error.sum()),
    }


def assert_same(a: Trace, b: Trace, what: str) -> None:
    """Two paths agree: commands (1e-9 relative), holds, pose errors and events (texts included)."""
    np.testing.assert_array_equal(a.holding, b.holding, err_msg=f"{what}: holds")
    np.testing.assert_array_equal(a.pose_error, b.pose_error, err_msg=f"{what}: pose errors")
    np.testing.assert_array_equal(a.n_events, b.n_events, err_msg=f"{what}: events per cycle")
    np.testing.assert_allclose(a.omega, b.omega, rtol=1e-9, atol=1e-9, err_msg=f"{what}: commands")
    ea = [(e[0] if math.isfinite(e[0]) else str(e[0]), *e[1:]) for e in a.events]
    eb = [(e[0] if math.isfinite(e[0]) else str(e[0]), *e[1:]) for e in b.events]
    assert ea == eb, f"{what}: events differ"


def fuzz_records(case: Case, home: np.ndarray) -> bytes:
    """The case as an input of the libFuzzer harness ``tests/c/cr_fuzz_cycle.c`` (records of
    ``[tau, eta, dy, dphi, f]`` doubles, ``t = (k + tau) dt``, relative to ``home`` and its motor angles)."""
    r = case.robot
    phi_home = cr.motor_angles_from_lengths(r, cr.cable_lengths(r, home))
    k = np.arange(case.t.size)
    with np.errstate(invalid="ignore"):
        tau = case.t / DT - k
    rec = np.column_stack([tau, case.etas, case.poses - home, case.phi - phi_home, case.f])
    return np.ascontiguousarray(rec, dtype="<f8").tobytes()
