"""The exported control core under fuzzing (issue 18): the C part built with AddressSanitizer + UBSan.

1. The exported host (``cablerobot export-c``, ``make sanitize``) replays hypothesis' fault sequences
   (``tests/fuzz/cycle_cases.py``) with the same commands (1e-9) and events as the Python controller
   built with the export's gains, and no sanitizer report.
2. A libFuzzer harness of ``cr_apc_cycle`` / ``cr_std_cycle`` (``tests/c/cr_fuzz_cycle.c``) against the
   export's ``cr_robot_params.h``, seeded with such sequences: every command finite and within the
   speed limits, a hold is the safe response, the cycle never fails (a violation traps). Needs clang
   with libFuzzer (Debian: ``clang libclang-rt-14-dev``; ``.ci/run`` installs it).
"""

from __future__ import annotations

import csv
import io
import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from tests.fuzz import cycle_cases as cc
from tests.fuzz.strategies import examples

from cablerobot import deploy
from cablerobot.control import ApcController, StdController

HERE = Path(__file__).resolve().parent
MAKE = shutil.which("make")
CC = shutil.which("cc") or shutil.which("gcc")
pytestmark = pytest.mark.skipif(MAKE is None or CC is None, reason="no C compiler (cc/gcc) or make found")
#: (robot, controller) pairs exported and fuzzed
EXPORTS = (("copacabana", "apc"), ("copacabana", "std"), ("box8", "apc"), ("planar4", "apc"))
#: the libFuzzer runs: (robot, controller); their time each (s) and input cap (CI; the campaign sets
#: CABLEROBOT_LIBFUZZER_SECONDS for a long run without the cap: docs/robustness.md)
LIBFUZZER = (("copacabana", "apc"), ("copacabana", "std"), ("planar4", "apc"))
LIBFUZZER_SECONDS = int(os.environ.get("CABLEROBOT_LIBFUZZER_SECONDS", "6"))
LIBFUZZER_RUNS = -1 if "CABLEROBOT_LIBFUZZER_SECONDS" in os.environ else 4000
#: events the Python controller logs that the C core leaves to the host's bookkeeping
PYTHON_ONLY = ("infeasible", "feasible", "command_guard")

_DIRS: dict[tuple[str, str], tuple[Path, deploy.ControllerParameters]] = {}


@pytest.fixture(scope="module")
def export_root(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz_export")


def _export(root: Path, name: str, kind: str, target: str | None = "sanitize"):
    """The export of ``name`` / ``kind`` (built with ``make target``), cached per module."""
    key = (name, kind)
    if key not in _DIRS:
        out = root / f"{name}_{kind}"
        res = deploy.export_c(cc.robot(name), out, controller=kind)
        _DIRS[key] = (out, res.parameters)
    out, params = _DIRS[key]
    if target is not None and not (out / "cr_host_san").is_file():
        res = subprocess.run([MAKE, "-C", str(out), target], capture_output=True, text=True)
        assert res.returncode == 0, res.stdout + res.stderr
    return out, params


def _python_controller(name: str, kind: str, p: deploy.ControllerParameters):
    """The Python controller (numpy reference) with the export's gains, limits and supervisor options."""
    r = cc.robot(name)

    def build(ref):
        common = dict(kv=p.kv, velocity_feedforward=p.velocity_feedforward, dt=p.dt,
                      supervision=p.supervision, core="python")  # fmt: skip
        if kind == "std":
            return StdController(r, ref, **common)
        return ApcController(r, ref, kp=p.kp, ki=p.ki, kd=p.kd, output_limit=p.output_limit, f_min=p.f_min,
                             f_max=p.f_max, force_margin=p.force_margin,
                             integral_leak_time=p.integral_leak_time, **common)  # fmt: skip

    return build


def _host_csv(case: cc.Case, tr: cc.Trace) -> str:
    """The host's input: per row t, the target and eta the Python controller used, the raw readings."""
    rows = np.column_stack([case.t, tr.targets, tr.etas, case.phi, case.f])
    buf = io.StringIO()
    buf.write("header\n")
    for row in rows:
        buf.write(",".join(repr(float(x)) for x in row) + "\n")
    return buf.getvalue()


@st.composite
def host_cases(draw) -> cc.Case:
    name, kind = draw(st.sampled_from(EXPORTS))
    seed = draw(st.integers(0, 2**32 - 1))
    k_cycles = draw(st.integers(2, 90))
    n_faults = draw(st.integers(0, 8))
    return cc.make_case(np.random.default_rng(seed), name, kind, k_cycles, n_faults, math.inf)


@examples(40)
@given(case=host_cases())
def test_exported_host_under_sanitizers_equals_python(export_root, tmp_path_factory, case):
    out, params = _export(export_root, case.name, case.kind)
    tr = cc.run(case, "python", _python_controller(case.name, case.kind, params))
    cc.check(case, tr)
    work = tmp_path_factory.mktemp("host")
    (work / "in.csv").write_text(_host_csv(case, tr))
    res = subprocess.run([str(out / "cr_host_san"), str(work / "in.csv"), str(work / "omega.csv"),
                          str(work / "events.csv")], capture_output=True, text=True, timeout=120)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "runtime error" not in res.stderr and "Sanitizer" not in res.stderr, res.stderr
    got = np.loadtxt(work / "omega.csv", delimiter=",", skiprows=1, ndmin=2)
    m = case.robot.m
    np.testing.assert_allclose(got[:, 1 : 1 + m], tr.omega, rtol=1e-9, atol=1e-9)
    cycle = got[:, 3 + m].astype(int)
    held = (cycle < 0) | ((cycle >= 0) & ((cycle & 8) != 0))
    np.testing.assert_array_equal(held, tr.holding)
    with (work / "events.csv").open(newline="") as fh:
        rows = list(csv.reader(fh))[1:]
    host = [(kind, int(cable) - 1) for _t, kind, cable, _detail in rows]
    want = [(e[1], e[2]) for e in tr.events if e[1] not in PYTHON_ONLY]
    assert host == want


def _libfuzzer() -> str | None:
    """A clang that links libFuzzer with ASan + UBSan, or None."""
    for name in ("clang", "clang-19", "clang-18", "clang-17", "clang-16", "clang-15", "clang-14"):
        exe = shutil.which(name)
        if exe is None:
            continue
        probe = HERE / "c" / "cr_fuzz_cycle.c"  # any file: only the flags are probed
        res = subprocess.run([exe, "-fsanitize=fuzzer,address,undefined", "-x", "c", "-", "-o", "/dev/null"],
                             input="#include <stdint.h>\n#include <stddef.h>\nint LLVMFuzzerTestOneInput("
                             "const uint8_t *d, size_t n) { (void)d; (void)n; return 0; }\n",
                             capture_output=True, text=True)  # fmt: skip
        if res.returncode == 0 and probe.is_file():
            return exe
    return None


@pytest.mark.slow
@pytest.mark.parametrize(("name", "kind"), LIBFUZZER)
def test_libfuzzer_campaign_of_the_cycle(export_root, tmp_path, name, kind):
    """libFuzzer on the exported cycle (CI: 4000 inputs or 6 s), seeded with 24 fault sequences."""
    clang = _libfuzzer()
    if clang is None:
        pytest.skip("no clang with libFuzzer (Debian: apt-get install clang libclang-rt-14-dev)")
    out, _params = _export(export_root, name, kind, target=None)
    home = np.array(cc.REST[name])
    (out / "cr_fuzz_home.h").write_text(
        "static const double crf_home[CRP_POSE_SIZE] = {" + ", ".join(repr(float(x)) for x in home) + "};\n"
    )
    exe = tmp_path / "fuzz"
    core = [str(out / f) for f in deploy.controller_files() if f.endswith(".c")]
    res = subprocess.run([clang, "-g", "-O1", "-std=c99", "-fsanitize=fuzzer,address,undefined",
                          "-fno-sanitize-recover=undefined", f"-I{out}", str(HERE / "c" / "cr_fuzz_cycle.c"),
                          *core, "-lm", "-o", str(exe)], capture_output=True, text=True)  # fmt: skip
    assert res.returncode == 0, res.stderr
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    rng = np.random.default_rng(17)
    for j in range(24):
        case = cc.make_case(rng, name, kind, int(rng.integers(20, 150)), j % 6, math.inf)
        (corpus / f"seed{j:02d}").write_bytes(cc.fuzz_records(case, home))
    record = 8 * (2 + len(home) + 2 * cc.robot(name).m)
    args = [f"-runs={LIBFUZZER_RUNS}", f"-max_total_time={LIBFUZZER_SECONDS}", f"-max_len={150 * record}",
            "-print_final_stats=1"]  # fmt: skip
    res = subprocess.run([str(exe), *args, str(corpus)], capture_output=True, text=True,
                         timeout=LIBFUZZER_SECONDS + 300)  # fmt: skip
    assert res.returncode == 0, res.stderr[-4000:]
    stats = dict(ln[len("stat::"):].split(":") for ln in res.stderr.splitlines() if ln.startswith("stat::"))
    stats = {k.strip(): v.strip() for k, v in stats.items()}
    print(f"libFuzzer {name} {kind}: {stats}")  # the campaign's figures (pytest -s)
    assert int(stats["number_of_executed_units"]) > 24
