"""Build the C real-time core and call it through ctypes (shared by the tests and the benchmark).

Not part of the package: the pip-installed binding is a later step of issue 10. Everything here
works on plain numpy arrays of a :class:`cablerobot.Robot`.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
CORE_DIR = ROOT / "src" / "cablerobot" / "core_c"
HARNESS_DIR = Path(__file__).resolve().parent
CORE_SOURCES = sorted(CORE_DIR.glob("*.c"))
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
SANITIZE = ["-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-fno-sanitize-recover=undefined"]
PATTERN_CODES = {"3R3T": 0, "1R2T": 1, "3T": 2, "2T": 3}
MAGIC = 0x43524331

_D = ctypes.POINTER(ctypes.c_double)
_I = ctypes.POINTER(ctypes.c_int)


def compiler() -> str | None:
    """Path of a C compiler (``cc`` or ``gcc``), or None."""
    return shutil.which("cc") or shutil.which("gcc")


def build_harness(out: Path, harness: str | tuple[str, ...], driver: str, name: str, *,
                  shared: bool = True, sanitize: bool = False, opt: str = "-O2") -> Path:
    """Compile the core and the harness file(s) (``tests/c/<harness>``) into ``out``: ``lib<name>.so`` when
    ``shared``, else the executable ``<driver stem>`` with ``tests/c/<driver>``.

    Raises
    ------
    subprocess.CalledProcessError
        With the compiler's output (warnings are errors).
    """
    cc = compiler()
    if cc is None:
        raise RuntimeError("no C compiler (cc/gcc) found")
    harnesses = (harness,) if isinstance(harness, str) else harness
    sources = [*CORE_SOURCES, *(HARNESS_DIR / h for h in harnesses)]
    flags = [*STRICT, opt, f"-I{CORE_DIR}", f"-I{HARNESS_DIR}"]
    if sanitize:
        flags += ["-g", *SANITIZE]
    if shared:
        target = out / f"lib{name}.so"
        flags += ["-fPIC", "-shared"]
    else:
        target = out / Path(driver).stem
        sources.append(HARNESS_DIR / driver)
    cmd = [cc, *flags, *map(str, sources), "-o", str(target), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return target


def build(out: Path, *, shared: bool = True, sanitize: bool = False, opt: str = "-O2") -> Path:
    """The core with the preload harness (library or ``cr_driver``); see :func:`build_harness`."""
    return build_harness(out, "cr_harness.c", "cr_driver.c", "crcore", shared=shared, sanitize=sanitize,
                         opt=opt)


def sanitizer_available(tmp: Path) -> bool:
    """True if the compiler builds and runs an ASan + UBSan program."""
    src = tmp / "probe_san.c"
    src.write_text("int main(void) { return 0; }\n")
    exe = tmp / "probe_san"
    res = subprocess.run([compiler(), *SANITIZE, str(src), "-o", str(exe)], capture_output=True, text=True)
    return res.returncode == 0 and subprocess.run([str(exe)], capture_output=True).returncode == 0


def run_edge_driver(out: Path, section: str) -> tuple[bool, subprocess.CompletedProcess]:
    """Build ``tests/c/cr_edge_driver.c`` with the core (under ASan + UBSan where available) and run
    one SECTION (core, control, supervise): every size m = n .. CR_MAX_CABLES in exact-size
    misaligned blocks. Returns (sanitized, the finished process)."""
    sanitize = sanitizer_available(out)
    exe = build_harness(out, "cr_harness.c", "cr_edge_driver.c", "credge", shared=False, sanitize=sanitize,
                        opt="-O1")
    env = {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0", "UBSAN_OPTIONS": "print_stacktrace=1"}
    res = subprocess.run([str(exe), section], capture_output=True, text=True, timeout=300, env=env)
    return sanitize, res


def load(path: Path) -> ctypes.CDLL:
    """Load the shared library and declare the harness signatures."""
    lib = ctypes.CDLL(str(path))
    geo = [ctypes.c_int, ctypes.c_int, _D, _D, _D, _D, ctypes.c_int]
    lib.crh_run_cycles.argtypes = [*geo, _D, _D, _D, _D, _D, _D, _D, _D, _D, _D, _I, _I, _I]
    lib.crh_run_preload.argtypes = [*geo, _D, _D, _D, _D, _D, _D, _D, _D, _I, _I, _I]
    lib.crh_time_cycles.argtypes = [*geo, _D, _D, _D, _D, _D, ctypes.c_int, _D, _I]
    for name in ("crh_run_cycles", "crh_run_preload", "crh_time_cycles"):
        getattr(lib, name).restype = ctypes.c_int
    lib.cr_status_text.argtypes = [ctypes.c_int]
    lib.cr_status_text.restype = ctypes.c_char_p
    return lib


def geometry(robot: Any) -> tuple[int, int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(m, pattern, a, b, rp, RA)`` as contiguous float64 arrays (pulley model)."""
    return (
        robot.m,
        PATTERN_CODES[robot.motion_pattern],
        np.ascontiguousarray(robot.frame_anchors, dtype=np.float64),
        np.ascontiguousarray(robot.platform_anchors, dtype=np.float64),
        np.ascontiguousarray(robot.pulley_radii, dtype=np.float64),
        np.ascontiguousarray(robot.pulley_rotations, dtype=np.float64),
    )


def _p(x: np.ndarray):
    return x.ctypes.data_as(_I if x.dtype == np.int32 else _D)


def _c(x: Any, dtype: Any = np.float64) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=dtype)


def _geo_args(geo):
    m, pattern, a, b, rp, RA = geo
    return [m, pattern, _p(a), _p(b), _p(rp), _p(RA)]


def run_cycles(lib, geo, poses, wc, eta, fmin, fmax) -> dict[str, np.ndarray]:
    """``cr_preload_cycle`` over a batch (see ``cr_harness.h``); returns the output arrays."""
    m = geo[0]
    poses, wc, eta, fmin, fmax = map(_c, (poses, wc, eta, fmin, fmax))
    B, n = wc.shape
    out = {
        "lengths": np.empty((B, m)),
        "AT": np.empty((B, n, m)),
        "f": np.empty((B, m)),
        "violation": np.empty(B),
        "residual": np.empty(B),
        "status": np.empty(B, np.int32),
        "cable": np.empty(B, np.int32),
        "iterations": np.empty(B, np.int32),
    }
    rc = lib.crh_run_cycles(
        *_geo_args(geo), B, *map(_p, (poses, wc, eta, fmin, fmax)), *map(_p, out.values())
    )
    if rc != 0:
        raise RuntimeError(f"crh_run_cycles failed with status {rc}")
    return out


def run_preload(lib, geo, AT, wc, fref, fmin, fmax) -> dict[str, np.ndarray]:
    """``cr_preload`` over a batch of given structure matrices."""
    m = geo[0]
    AT, wc, fref, fmin, fmax = map(_c, (AT, wc, fref, fmin, fmax))
    B = AT.shape[0]
    out = {
        "f": np.empty((B, m)),
        "violation": np.empty(B),
        "residual": np.empty(B),
        "status": np.empty(B, np.int32),
        "cable": np.empty(B, np.int32),
        "iterations": np.empty(B, np.int32),
    }
    rc = lib.crh_run_preload(*_geo_args(geo), B, *map(_p, (AT, wc, fref, fmin, fmax)), *map(_p, out.values()))
    if rc != 0:
        raise RuntimeError(f"crh_run_preload failed with status {rc}")
    return out


def time_cycles(lib, geo, poses, wc, eta, fmin, fmax, repeats: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-cycle durations (ns, ``(repeats * B,)``) timed inside C, and the last statuses."""
    poses, wc, eta, fmin, fmax = map(_c, (poses, wc, eta, fmin, fmax))
    B = wc.shape[0]
    ns = np.empty(repeats * B)
    status = np.empty(B, np.int32)
    rc = lib.crh_time_cycles(
        *_geo_args(geo), B, *map(_p, (poses, wc, eta, fmin, fmax)), repeats, _p(ns), _p(status)
    )
    if rc != 0:
        raise RuntimeError(f"crh_time_cycles failed with status {rc}")
    return ns, status


def write_input(path: Path, geo, cycles: tuple, pre: tuple) -> None:
    """The driver's input file (layout in ``cr_driver.c``)."""
    m, pattern, a, b, rp, RA = geo
    poses, wc, eta, fmin, fmax = cycles
    AT, wc2, fref2, fmin2, fmax2 = pre
    hdr = np.array([MAGIC, m, pattern, len(eta), len(AT), 0, 0, 0], dtype=np.int32)
    with open(path, "wb") as fh:
        fh.write(hdr.tobytes())
        for x in (a, b, rp, RA, poses, wc, eta, fmin, fmax, AT, wc2, fref2, fmin2, fmax2):
            fh.write(_c(x).tobytes())


class BinaryReader:
    """The driver's output ``raw`` read in order: ``take(shape, dtype)`` gives the next array."""

    def __init__(self, raw: bytes) -> None:
        self.raw, self.pos = raw, 0

    def __call__(self, shape, dtype) -> np.ndarray:
        k = int(np.prod(shape))
        arr = np.frombuffer(self.raw, dtype=dtype, count=k, offset=self.pos).reshape(shape)
        self.pos += k * np.dtype(dtype).itemsize
        return arr

    def check_end(self) -> None:
        """Raise if bytes are left over (the driver wrote another layout)."""
        if self.pos != len(self.raw):
            raise ValueError(f"driver output has {len(self.raw)} bytes, expected {self.pos}")


def read_output(path: Path, m: int, n: int, nc: int, npre: int) -> tuple[dict, dict]:
    """The driver's output file: (cycle outputs, preload outputs), keys as :func:`run_cycles`."""
    take = BinaryReader(path.read_bytes())

    cyc = {
        "lengths": take((nc, m), np.float64),
        "AT": take((nc, n, m), np.float64),
        "f": take((nc, m), np.float64),
        "violation": take((nc,), np.float64),
        "residual": take((nc,), np.float64),
        "status": take((nc,), np.int32),
        "cable": take((nc,), np.int32),
        "iterations": take((nc,), np.int32),
    }
    pre = {
        "f": take((npre, m), np.float64),
        "violation": take((npre,), np.float64),
        "residual": take((npre,), np.float64),
        "status": take((npre,), np.int32),
        "cable": take((npre,), np.int32),
        "iterations": take((npre,), np.int32),
    }
    take.check_end()
    return cyc, pre
