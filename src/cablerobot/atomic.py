"""Atomic files: every output is written to a temporary name in its folder, fsynced and renamed.

A reader therefore sees either the previous file (or none) or the complete new one, never a truncated one,
whatever stops the writer (SIGINT, SIGTERM, SIGKILL, a full disk). The temporary names start with
``.`` and hold :data:`TMP_SUFFIX`, so an interrupted write leaves only a hidden file that
:func:`remove_stale_temporaries` clears.

Lowest layer: imports nothing of the package.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

__all__ = [
    "TMP_SUFFIX",
    "WRITE_DELAY_ENV",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "deferred_interrupts",
    "fsync_dir",
    "remove_stale_temporaries",
    "save_figure",
]

#: end of every temporary file name (``.<name>.<random>.cablerobot-tmp``)
TMP_SUFFIX = ".cablerobot-tmp"
#: test hook: seconds to wait between writing a temporary file and renaming it (lets an interrupt test stop a
#: command in the middle of a given write)
WRITE_DELAY_ENV = "CABLEROBOT_TEST_WRITE_DELAY"


def fsync_dir(path: str | Path) -> None:
    """Flush a folder's entries (a rename in it) to disk; a no-op where folders cannot be opened."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - platform dependent (Windows)
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def _tmp_name(path: Path) -> Path:
    # keep the suffix (savefig, np.savez and pyarrow pick the format or add an extension from it)
    return path.with_name(f".{path.stem}.{uuid.uuid4().hex[:10]}{TMP_SUFFIX}{path.suffix}")


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | Path, fsync: bool = True) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; renamed onto ``path`` when the block ends without error.

    For writers that want a file name (``fig.savefig``, ``np.savez``, pyarrow); the temporary name keeps the
    suffix of ``path``. On any exception (including ``KeyboardInterrupt``) the temporary file is removed and
    ``path`` is left as it was.

    Parameters
    ----------
    path : str or Path
        The final file.
    fsync : bool
        Flush the file and then the folder entry to disk (default).

    Yields
    ------
    Path
        Where to write.

    Raises
    ------
    OSError
        From the writer or the rename; a block that writes no file raises
        ``FileNotFoundError`` naming ``path``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_path(d / "a.txt") as tmp:
    ...     _ = tmp.write_text("hello")
    >>> (d / "a.txt").read_text()
    'hello'
    """
    final = Path(path)
    tmp = _tmp_name(final)
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"{final}: nothing was written")
        if fsync:
            _fsync_file(tmp)
        delay = os.environ.get(WRITE_DELAY_ENV)
        if delay:
            time.sleep(float(delay))
        os.replace(tmp, final)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if isinstance(exc, OSError) and exc.filename is None and not str(exc).startswith(str(final)):
            # a full disk inside a third-party writer: name the file the user will look for
            raise OSError(exc.errno, f"{exc.strerror or exc}", str(final)) from exc
        raise
    if fsync:
        fsync_dir(final.parent)


def atomic_write_bytes(path: str | Path, data: bytes, fsync: bool = True) -> Path:
    """Write ``data`` to ``path`` atomically (temporary name, fsync, rename); returns ``path``.

    Raises
    ------
    OSError
        Naming ``path`` (e.g. no space left on the device); ``path`` is then unchanged.
    """
    final = Path(path)
    with atomic_path(final, fsync) as tmp:
        try:
            with open(tmp, "wb") as fh:
                fh.write(data)
                fh.flush()
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror or str(exc), str(final)) from None
    return final


def atomic_write_text(path: str | Path, text: str, fsync: bool = True, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`); returns ``path``."""
    return atomic_write_bytes(path, text.encode(encoding), fsync)


def remove_stale_temporaries(folder: str | Path) -> list[Path]:
    """Remove the temporary files an interrupted writer left directly in ``folder``; returns them.

    Only names this module creates (hidden, ending in :data:`TMP_SUFFIX` plus a suffix) are touched, and only
    regular files (never a symlink's target).
    """
    removed: list[Path] = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for e in entries:
        if e.name.startswith(".") and TMP_SUFFIX in e.name and e.is_file(follow_symlinks=False):
            with contextlib.suppress(OSError):
                os.unlink(e.path)
                removed.append(Path(e.path))
    return removed


def save_figure(fig: object, path: str | Path, **savefig_kwargs: object) -> Path:
    """``fig.savefig(path, **savefig_kwargs)`` atomically (format from the suffix); returns ``path``."""
    final = Path(path)
    with atomic_path(final) as tmp:
        fig.savefig(tmp, format=final.suffix.lstrip(".") or None, **savefig_kwargs)  # type: ignore[attr-defined]
    return final


@contextlib.contextmanager
def deferred_interrupts() -> Iterator[None]:
    """SIGINT and SIGTERM wait until the block has ended, then act as they would have (main thread only).

    For short writes through libraries that leave a broken object behind when interrupted midway
    (``zipfile`` inside ``np.savez``: ``Exception ignored in ZipFile.__del__``); the temporary file is then
    complete and removed or renamed by :func:`atomic_path` as usual.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[tuple[int, object]] = []
    old: dict[int, object] = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        handler = signal.getsignal(sig)
        if callable(handler):  # a Python handler (Ctrl-C's default, the CLI's SIGTERM): defer it
            old[sig] = handler
            signal.signal(sig, lambda signum, frame: caught.append((signum, frame)))
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)  # type: ignore[arg-type]
        if caught:
            signum, frame = caught[0]
            old[signum](signum, frame)  # type: ignore[operator]
