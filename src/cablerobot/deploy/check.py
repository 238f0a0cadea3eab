"""``cablerobot export-c --check``: build the export, replay its samples, compare with Python.

:func:`check_export` builds the host example of an export folder (``make -C DIR``), runs the command
of its ``INTEGRATION.md`` in the folder (``./cr_host samples.csv omega.csv events.csv``) and compares
the host's motor speed commands with the Python controller's of the same cycles
(``samples_expected.csv``, written with the samples by :func:`cablerobot.deploy.export.export_c`), cycle
by cycle and cable by cable (:func:`compare_commands`).
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from cablerobot.deploy.samples import EXPECTED_FILE, SAMPLES_FILE
from cablerobot.errors import CableRobotError

__all__ = [
    "CHECK_RTOL",
    "HOST_EVENTS",
    "HOST_OUTPUT",
    "CheckResult",
    "ExportCheckError",
    "build_host",
    "check_export",
    "compare_commands",
    "host_compiler",
    "read_commands_csv",
]

#: largest difference allowed between the host's and Python's commands, relative to the cycle's
#: largest command (at least 1 rad/s)
CHECK_RTOL = 1e-9
#: the host's output files in the export folder (INTEGRATION.md's command)
HOST_OUTPUT = "omega.csv"
HOST_EVENTS = "events.csv"
#: seconds the build and the replay may take
BUILD_TIMEOUT = 600.0
RUN_TIMEOUT = 300.0


class ExportCheckError(CableRobotError, RuntimeError):
    """The check could not run: no C compiler or ``make``, a failed build or replay, no samples."""


@dataclass(frozen=True)
class CheckResult:
    """The host's commands against Python's.

    Attributes
    ----------
    cycles : int
        Cycles compared.
    m : int
        Cables.
    max_error : float
        Largest difference, relative to its cycle's largest Python command (at least 1 rad/s).
    rtol : float
        Tolerance of the check.
    first_cycle : int or None
        First cycle (0-based row) with a difference above ``rtol``; None when the check passed.
    first_cable : int or None
        Its cable with the largest difference (0-based row; "cable first_cable + 1").
    host, python : float
        The two commands there (rad/s; NaN when the check passed).
    first_error : float
        Their relative difference (NaN when the check passed).
    t : float
        Time of that cycle (s; NaN when the check passed).
    build_time, run_time : float
        Wall time of ``make`` and of the replay (s; 0 when not measured).
    reason : str
        Why the tables cannot be compared cycle by cycle ("" when they can).
    """

    cycles: int
    m: int
    max_error: float
    rtol: float = CHECK_RTOL
    first_cycle: int | None = None
    first_cable: int | None = None
    host: float = float("nan")
    python: float = float("nan")
    first_error: float = float("nan")
    t: float = float("nan")
    build_time: float = 0.0
    run_time: float = 0.0
    reason: str = ""

    @property
    def passed(self) -> bool:
        """True when every command agrees within ``rtol``."""
        return not self.reason and self.first_cycle is None

    def line(self) -> str:
        """One line: the largest difference and "check passed", or the first difference."""
        if self.reason:
            return f"check failed: {self.reason}"
        if self.passed:
            return (f"{self.cycles} cycles x {self.m} cables: largest difference {self.max_error:.3g} "
                    f"(relative, tolerance {self.rtol:g}): check passed")  # fmt: skip
        return (
            f"check failed: cycle {self.first_cycle} (t = {self.t:.6g} s), cable {self.first_cable + 1}: "
            f"host omega = {self.host:.17g} rad/s, Python {self.python:.17g} rad/s: relative difference "
            f"{self.first_error:.3g} > {self.rtol:g} (largest over the run {self.max_error:.3g})"
        )


def compare_commands(
    host_t: np.ndarray,
    host_omega: np.ndarray,
    python_t: np.ndarray,
    python_omega: np.ndarray,
    rtol: float = CHECK_RTOL,
) -> CheckResult:
    """Compare the host's commands with Python's, cycle by cycle and cable by cable.

    The difference of cable ``i`` at cycle ``k`` is ``|host - python| / max(1, max_i |python_k,i|)``
    (relative to the cycle's largest command, rad/s); a NaN anywhere is a difference.

    Parameters
    ----------
    host_t, python_t : (K,) ndarray, s
    host_omega, python_omega : (K, m) ndarray, rad/s
    rtol : float

    Returns
    -------
    CheckResult
        ``max_error`` is the largest difference over the run; ``first_cycle`` / ``first_cable`` the
        first above ``rtol`` (None if none).
    """
    ho, po = np.asarray(host_omega, dtype=float), np.asarray(python_omega, dtype=float)
    ht, pt = np.asarray(host_t, dtype=float), np.asarray(python_t, dtype=float)
    m = int(po.shape[1]) if po.ndim == 2 else 0
    if ho.shape != po.shape or ht.shape != pt.shape:
        return CheckResult(
            cycles=int(min(ht.size, pt.size)), m=m, max_error=float("inf"), rtol=rtol,
            reason=f"the host wrote {ho.shape[0]} cycles x {ho.shape[1] if ho.ndim == 2 else 0} commands, "
            f"Python {po.shape[0]} x {m}",
        )  # fmt: skip
    bad_t = np.flatnonzero(ht != pt)
    if bad_t.size:
        k = int(bad_t[0])
        why = f"cycle {k}: the host's t = {ht[k]:.17g} s, Python's {pt[k]:.17g} s"
        return CheckResult(cycles=int(pt.size), m=m, max_error=float("inf"), rtol=rtol, reason=why)
    scale = np.maximum(1.0, np.max(np.abs(po), axis=1, initial=0.0))[:, None]
    with np.errstate(invalid="ignore"):
        err = np.abs(ho - po) / scale
    err = np.where(np.isnan(err), np.inf, err)
    worst = float(err.max(initial=0.0))
    over = np.flatnonzero(np.any(err > rtol, axis=1))
    if not over.size:
        return CheckResult(cycles=int(pt.size), m=m, max_error=worst, rtol=rtol)
    k = int(over[0])
    i = int(np.argmax(err[k]))
    return CheckResult(cycles=int(pt.size), m=m, max_error=worst, rtol=rtol, first_cycle=k, first_cable=i,
                       host=float(ho[k, i]), python=float(po[k, i]), first_error=float(err[k, i]),
                       t=float(pt[k]))  # fmt: skip


def read_commands_csv(path: str | Path, m: int) -> tuple[np.ndarray, np.ndarray]:
    """``t`` (K,) and the commands (K, m) of ``samples_expected.csv`` or ``cr_host``'s output (its first
    ``1 + m`` columns; one header line).

    Raises
    ------
    ExportCheckError
        A row with fewer than ``1 + m`` numbers (names the file).
    """
    p = Path(path)
    try:
        data = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise ExportCheckError(f"{p}: not a table of numbers ({' '.join(str(exc).split())})") from None
    if data.shape[1] < 1 + m:
        raise ExportCheckError(f"{p}: {data.shape[1]} columns, expected t and omega_1 .. omega_{m}")
    return data[:, 0], data[:, 1 : 1 + m]


def host_compiler() -> tuple[str, str]:
    """``make`` and the C compiler the export's ``Makefile`` calls (``$CC``, else ``cc``), as found on
    ``PATH``.

    Raises
    ------
    ExportCheckError
        One of them is missing (one line naming it).
    """
    make = shutil.which("make")
    cc_cmd = os.environ.get("CC") or "cc"
    words = shlex.split(cc_cmd) or ["cc"]
    cc = shutil.which(words[0])
    tools = (("make", make), (f"the C compiler {words[0]!r}", cc))
    missing = [name for name, found in tools if found is None]
    if missing:
        raise ExportCheckError(
            f"--check needs make and a C99 compiler to build the host: {' and '.join(missing)} not found on "
            "PATH (install them, e.g. build-essential, or set CC); the export itself is written"
        )
    return str(make), str(cc)


def _last_lines(text: str, n: int = 3) -> str:
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return " | ".join(lines[-n:])


def build_host(out_dir: str | Path) -> float:
    """``make -C out_dir`` (``cr_host``); returns the wall time (s).

    Raises
    ------
    ExportCheckError
        No ``make`` / compiler (:func:`host_compiler`), or the build failed (its last lines).
    """
    make, _cc = host_compiler()
    out = Path(out_dir)
    t0 = time.perf_counter()
    try:
        res = subprocess.run([make, "-C", str(out)], capture_output=True, text=True, timeout=BUILD_TIMEOUT)
    except subprocess.TimeoutExpired:
        raise ExportCheckError(f"make -C {out} took longer than {BUILD_TIMEOUT:g} s") from None
    if res.returncode != 0:
        why = _last_lines(res.stderr + res.stdout)
        raise ExportCheckError(f"make -C {out} failed (exit {res.returncode}): {why}")
    return time.perf_counter() - t0


def _cables(out: Path) -> int:
    found = re.search(r"^#define\s+CRP_M\s+(\d+)", (out / "cr_robot_params.h").read_text(encoding="utf-8"),
                      re.MULTILINE)  # fmt: skip
    if found is None:
        raise ExportCheckError(f"{out / 'cr_robot_params.h'}: no #define CRP_M (not an export of export-c)")
    return int(found.group(1))


def check_export(out_dir: str | Path, rtol: float = CHECK_RTOL) -> CheckResult:
    """Build the export in ``out_dir``, replay its samples through ``cr_host``, compare the commands.

    Runs, in ``out_dir``: ``make`` (:func:`build_host`), then ``./cr_host samples.csv omega.csv
    events.csv`` (INTEGRATION.md's command), then :func:`compare_commands` of ``omega.csv`` against
    ``samples_expected.csv``.

    Parameters
    ----------
    out_dir : str or Path
        A folder written by :func:`cablerobot.deploy.export.export_c` with samples.
    rtol : float

    Returns
    -------
    CheckResult
        ``passed`` or the first differing cycle and cable.

    Raises
    ------
    ExportCheckError
        No samples in the folder, no ``make`` / compiler, a failed build, a host that exits with an
        error (its line on stderr).
    """
    out = Path(out_dir)
    for name in (SAMPLES_FILE, EXPECTED_FILE):
        if not (out / name).is_file():
            raise ExportCheckError(f"{out}: no {name} to replay (see the sample section of INTEGRATION.md)")
    m = _cables(out)
    build = build_host(out)
    t0 = time.perf_counter()
    try:
        res = subprocess.run(["./cr_host", SAMPLES_FILE, HOST_OUTPUT, HOST_EVENTS], cwd=out,
                             capture_output=True, text=True, timeout=RUN_TIMEOUT)  # fmt: skip
    except subprocess.TimeoutExpired:
        raise ExportCheckError(f"{out}/cr_host took longer than {RUN_TIMEOUT:g} s") from None
    run = time.perf_counter() - t0
    if res.returncode != 0:
        raise ExportCheckError(
            f"{out}/cr_host {SAMPLES_FILE} {HOST_OUTPUT} {HOST_EVENTS} failed (exit {res.returncode}): "
            f"{_last_lines(res.stderr, 1)}"
        )
    host_t, host_omega = read_commands_csv(out / HOST_OUTPUT, m)
    py_t, py_omega = read_commands_csv(out / EXPECTED_FILE, m)
    cmp = compare_commands(host_t, host_omega, py_t, py_omega, rtol)
    return replace(cmp, build_time=build, run_time=run)
