"""Build hook for the compiled core (everything else is in ``pyproject.toml``).

``cffi_modules`` builds ``cablerobot._cr_core`` (cffi API mode, the C99 sources in
``src/cablerobot/core_c/``) at ``pip install``. The extension is optional: without a working C
compiler the install still succeeds with one warning, and the package uses its numpy
implementation instead (``cablerobot._ccore.available()`` tells which one is in use).
"""

from __future__ import annotations

import sys

from setuptools import setup
from setuptools.command.build_ext import build_ext


class OptionalBuildExt(build_ext):
    """``build_ext`` that turns a failed compilation of the core into one warning."""

    def run(self) -> None:
        try:
            super().run()
        except Exception as exc:  # no compiler at all (distutils raises before compiling)
            _warn(exc)

    def build_extension(self, ext) -> None:
        try:
            super().build_extension(ext)
        except Exception as exc:  # compile or link error
            _warn(exc)


_WARNED: list[bool] = []


def _warn(exc: BaseException) -> None:
    """One line on stderr, once (an editable install also fails to copy the missing module)."""
    if _WARNED:
        return
    _WARNED.append(True)
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    print(
        f"WARNING: cablerobot: the C core (cablerobot._cr_core) was not built ({first}); "
        "the package falls back to its numpy implementation",
        file=sys.stderr,
    )


setup(
    cffi_modules=["src/cablerobot/core_c/build_cffi.py:ffibuilder"],
    cmdclass={"build_ext": OptionalBuildExt},
)
