"""cffi builder of ``cablerobot._cr_core``: the C real-time core compiled at ``pip install``.

Used by ``setup.py`` (``cffi_modules=["src/cablerobot/core_c/build_cffi.py:ffibuilder"]``) in
cffi's API mode: the generated wrapper includes ``cr_core.h`` and is compiled together with the
core's sources into one extension module. Only the kinematics / preload part of the core is
bound here (``CORE_SOURCES``); the cdef below declares exactly that API.

Paths are given relative to the project root (the current folder while setuptools builds).
"""

from __future__ import annotations

import os

from cffi import FFI

__all__ = ["CDEF", "CORE_SOURCES", "ffibuilder"]

_HERE = os.path.dirname(os.path.abspath(__file__))

#: the core's sources compiled into the binding (listed explicitly: not every cr_*.c)
CORE_SOURCES = ("cr_core.c", "cr_kinematics.c", "cr_preload.c")


def _rel(path: str) -> str:
    """``path`` relative to the project root, '/'-separated (setuptools wants relative sources)."""
    try:
        rel = os.path.relpath(path, os.getcwd())
    except ValueError:  # another drive (Windows)
        return path
    return path if rel.startswith("..") else rel.replace(os.sep, "/")


#: declarations of the bound API (a subset of cr_core.h; ``...;`` lets cffi take the real layout)
CDEF = """
#define CR_MAX_CABLES ...
#define CR_MAX_DOF ...
#define CR_WS_MAGIC ...

typedef enum cr_status {
    CR_OK = 0,
    CR_INFEASIBLE = 1,
    CR_ITERATION_CAP = 2,
    CR_SINGULAR = 3,
    CR_POSE_ON_SWIVEL_AXIS = 11,
    CR_POSE_INSIDE_PULLEY = 12,
    CR_POSE_AT_ANCHOR = 13,
    CR_INVALID_ARGUMENT = 20
} cr_status;

typedef enum cr_pattern {
    CR_PATTERN_3R3T = 0,
    CR_PATTERN_1R2T = 1,
    CR_PATTERN_3T = 2,
    CR_PATTERN_2T = 3
} cr_pattern;

typedef struct cr_robot {
    int m;
    cr_pattern pattern;
    const double *frame_anchors;
    const double *platform_anchors;
    const double *pulley_radii;
    const double *pulley_rotations;
} cr_robot;

typedef struct cr_settings {
    double rank_tol;
    double feas_rtol;
    double balance_rtol;
    double swivel_tol;
    double anchor_tol;
    int max_dual_iter;
} cr_settings;

typedef struct cr_info {
    cr_status status;
    int cable;
    int iterations;
    double violation;
    double tolerance;
    double balance_residual;
} cr_info;

typedef struct cr_workspace {
    int initialised;
    int m, n, rho;
    int pattern;
    int pose_size;
    cr_settings settings;
    double *lengths;
    double *AT;
    double *N;
    double *fp;
    double *lam;
    double *f;
    ...;
} cr_workspace;

size_t cr_workspace_size(int m, int n);
size_t cr_workspace_struct_size(void);
int cr_pattern_dof(int pattern);
cr_status cr_workspace_init(cr_workspace *ws, void *mem, size_t mem_size, const cr_robot *robot);
cr_status cr_ik(cr_workspace *ws, const double pose[], double lengths[], double AT[], cr_info *info);
cr_status cr_preload(cr_workspace *ws, const double AT[], const double w_c[], const double f_ref[],
                     const double f_min[], const double f_max[], double f_out[], cr_info *info);
cr_status cr_preload_cycle(cr_workspace *ws, const double pose[], const double w_c[], double eta,
                           const double f_min[], const double f_max[], double f_out[], cr_info *info);
const char *cr_status_text(int status);
"""

ffibuilder = FFI()
ffibuilder.cdef(CDEF)
ffibuilder.set_source(
    "cablerobot._cr_core",
    '#include "cr_core.h"',
    sources=[_rel(os.path.join(_HERE, name)) for name in CORE_SOURCES],
    include_dirs=[_rel(_HERE)],
    extra_compile_args=["-std=c99", "-O2"] if os.name != "nt" else [],
    libraries=["m"] if os.name != "nt" else [],
)
