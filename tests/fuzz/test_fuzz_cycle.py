"""Fuzzing of the control cycle (issue 18): sequences of cycles with faults at any cycle, the first
included (``tests/fuzz/cycle_cases.py``). For every sequence, on the compiled core and on the numpy
reference: every command finite and within the drive limits, a hold is the safe response, every
untrusted input has a finding, and C equals the reference (commands to 1e-9, the same holds, pose
errors and events). The longer campaign: ``scripts/fuzz_cycle_campaign.py``."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from tests.fuzz import cycle_cases as cc
from tests.fuzz.strategies import examples

from cablerobot import _ccore

CORES = ("python", "c") if _ccore.available() else ("python",)


@st.composite
def cases(draw) -> cc.Case:
    name = draw(st.sampled_from(cc.ROBOTS))
    kind = draw(st.sampled_from(sorted(cc.CONTROLLERS)))
    k_cycles = draw(st.integers(2, 90))
    n_faults = draw(st.integers(0, 8))
    decel = draw(st.sampled_from([math.inf, 800.0, 50.0]))
    seed = draw(st.integers(0, 2**32 - 1))
    return cc.make_case(np.random.default_rng(seed), name, kind, k_cycles, n_faults, decel)


@examples(150)
@given(case=cases())
def test_cycle_contract_holds_and_c_equals_reference(case):
    traces = {core: cc.run(case, core) for core in CORES}
    for tr in traces.values():
        cc.check(case, tr)
    if len(traces) == 2:
        cc.assert_same(traces["c"], traces["python"], f"{case.name} {case.kind} faults {case.faults}")


@pytest.mark.parametrize("name", cc.ROBOTS)
@pytest.mark.parametrize("kind", sorted(cc.CONTROLLERS))
def test_every_fault_kind_at_the_first_cycle(name, kind):
    """Each fault kind on its own at cycle 0 (and the clock kinds at cycle 1), every robot and controller."""
    for j, fault in enumerate(cc.FAULT_KINDS):
        rng = np.random.default_rng(1000 + j)
        case = cc.make_case(rng, name, kind, 70, 0, math.inf)
        cc._inject(case, rng, 1 if fault in cc.CLOCK_FAULTS else 0, fault, j % case.robot.m)
        traces = {core: cc.run(case, core) for core in CORES}
        for tr in traces.values():
            figures = cc.check(case, tr)
            if fault in ("phi_nan", "phi_inf", "phi_huge", "phi_wrap"):
                assert tr.holding[0] and np.all(tr.omega[0] == 0.0) and figures["findings"] >= 1, fault
        if len(traces) == 2:
            cc.assert_same(traces["c"], traces["python"], f"{name} {kind} {fault}")
