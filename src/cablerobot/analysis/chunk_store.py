"""Crash-safe chunk files of a workspace run: a manifest, one ``.npz`` per chunk, an append-only log.

A run directory holds

- ``manifest.json``: format version, the *run key* (sha256 of a canonical JSON
  of everything that determines the result: robot, grid, etas, evaluation
  options, chunk size, result layout), the key of each of those parts, a short
  description of each (for messages), and the list of chunk ranges
  ``[start, stop)`` over the flat pose axis;
- ``chunks/chunk-NNNNNN.npz``: the arrays of chunk ``NNNNNN`` (float values
  stored as float32, :data:`~cablerobot.analysis.workspace_dtypes.RESULT_DTYPE`, as the
  in-memory workspace keeps them), written to a temporary name, fsynced and
  renamed (:func:`os.replace`) into place;
- ``chunks.jsonl``: one line per finished chunk (``index``, ``name``,
  ``start``, ``stop``, ``sha256``, ``bytes``, ``seconds``), appended, flushed
  and fsynced *after* its file is in place;
- ``arrays/NAME.npy`` and ``result.json``: written by
  :func:`~cablerobot.analysis.workspace_run.run_workspace` once every chunk is
  in place (the assembled grid-shaped arrays, then, atomically and last, what
  is needed to rebuild the result without the robot file; see
  :func:`~cablerobot.analysis.workspace_run.open_workspace_run`). Not part of
  the run key: folders of older versions have no ``result.json``.

So a kill at any instant (Ctrl-C, ``kill -9``, power loss) leaves every chunk
either recorded and complete, or not recorded (a stray temporary file or an
unrecorded chunk file is ignored); a torn last line of the log is dropped when
the store is opened again. On resume every recorded chunk is *verified*: its
size and sha256 are checked again and its arrays opened; a chunk that fails is
treated as missing and recomputed. A later record of a chunk supersedes an
earlier one.

The store trusts nothing it did not create:

- **no symbolic link is followed** inside a run folder: the folder itself,
  ``manifest.json``, ``chunks.jsonl``, ``chunks/``, every chunk file,
  ``arrays/`` and its ``.npy`` files, ``result.json`` and ``lock`` are checked
  with :func:`os.lstat` and opened with ``O_NOFOLLOW``; a link anywhere there is
  refused with one line (:class:`SymlinkRefusedError`), with ``--resume`` and
  with ``--force`` alike (``--force`` never deletes or writes through a link);
  new files are created exclusively (``O_CREAT | O_EXCL``) under a temporary name
  and renamed into place, which replaces a name, never writes through it;
- **every log record is checked against its index**: the index must be in
  range, the ``start``/``stop`` those of that chunk in the manifest and the file
  name the one derived from the index (:func:`chunk_name`); a record that fails
  makes its chunk missing (counted in :attr:`ChunkStore.recomputed` on resume),
  so a line naming another chunk's file is never trusted;
- a manifest, log line or ``result.json`` nested too deeply for the JSON parser
  (``RecursionError``) is unreadable like any other corrupt file: one line, no
  traceback.

A full disk (``ENOSPC``) while writing raises an :class:`OSError` naming the file
(:func:`disk_full_error` adds how many chunks are saved and that ``--resume``
continues once space is freed).

A ``lock`` file (``fcntl.flock``) keeps two runs out of one directory.

This is the bottom layer of the workspace modules: it imports nothing of
:mod:`~cablerobot.analysis.workspace` or :mod:`~cablerobot.analysis.workspace_run`
(they import it).
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import hashlib
import io
import json
import os
import re
import shutil
import stat
import uuid
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from cablerobot.analysis.workspace_dtypes import RESULT_DTYPE
from cablerobot.atomic import TMP_SUFFIX, fsync_dir, remove_stale_temporaries
from cablerobot.errors import ScenarioError

__all__ = ["CHUNK_FORMAT", "ChunkRecord", "ChunkStore", "SymlinkRefusedError", "canonical_json", "chunk_name",
           "compact", "create_npy", "disk_full_error", "open_npy", "read_file", "read_run", "refuse_link",
           "refuse_links", "run_key_parts", "saved_chunk_bytes"]

#: version of the directory layout (manifest, chunk files, log); part of the run key
CHUNK_FORMAT = 1

MANIFEST = "manifest.json"
LOG = "chunks.jsonl"
CHUNK_DIR = "chunks"
ARRAY_DIR = "arrays"
RESULT = "result.json"
LOCK = "lock"

#: errno values of a full disk, a full quota and a file size limit (``ulimit -f``)
DISK_FULL_ERRNOS = frozenset(e for e in (errno.ENOSPC, getattr(errno, "EDQUOT", None), errno.EFBIG)
                             if e is not None)

_O_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_O_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_O_NONBLOCK = getattr(os, "O_NONBLOCK", 0)  # opening a FIFO planted in the folder must not block
_O_BINARY = getattr(os, "O_BINARY", 0)
_SHA256 = re.compile(r"[0-9a-f]{64}")


class SymlinkRefusedError(ScenarioError):
    """A path inside a workspace run folder is a symbolic link: it is never followed, the run is refused.

    The message is one line naming the path and saying ``is a symbolic link; refused``.
    """


def _link_error(path: str | Path) -> SymlinkRefusedError:
    return SymlinkRefusedError(
        f"{path} is a symbolic link; refused (a workspace run folder holds only files cablerobot wrote "
        f"and follows no link: remove the link, or choose another --out)")


def refuse_link(path: str | Path, kind: str | None = None) -> os.stat_result | None:
    """``os.lstat`` of ``path`` (never following a link); None if there is nothing at ``path``.

    Parameters
    ----------
    path : path
    kind : {"file", "dir"}, optional
        What ``path`` must be if it exists: a regular file or a folder.

    Returns
    -------
    os.stat_result or None

    Raises
    ------
    SymlinkRefusedError
        ``path`` is a symbolic link (dangling or not).
    ScenarioError
        ``path`` exists but is not of ``kind``.
    """
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    if stat.S_ISLNK(st.st_mode):
        raise _link_error(path)
    if kind == "file" and not stat.S_ISREG(st.st_mode):
        raise ScenarioError(f"{path} is not a regular file; refused (remove it, or choose another --out)")
    if kind == "dir" and not stat.S_ISDIR(st.st_mode):
        raise ScenarioError(f"{path} is not a folder; refused (remove it, or choose another --out)")
    return st


def _open(path: str | Path, flags: int, mode: int = 0o644) -> int:
    """``os.open`` with ``O_NOFOLLOW``: a symbolic link at ``path`` raises :class:`SymlinkRefusedError`."""
    try:
        return os.open(path, flags | _O_NOFOLLOW | _O_CLOEXEC | _O_BINARY, mode)
    except OSError as exc:
        if exc.errno in (errno.ELOOP, errno.EMLINK) or os.path.islink(path):
            raise _link_error(path) from None
        raise


def read_file(path: str | Path) -> bytes:
    """The bytes of the regular file ``path``, never read through a symbolic link.

    Raises
    ------
    SymlinkRefusedError
        ``path`` is a symbolic link.
    ScenarioError
        ``path`` is not a regular file (a folder, a FIFO, a device).
    OSError
        ``path`` cannot be opened or read (``FileNotFoundError`` if absent).
    """
    fd = _open(path, os.O_RDONLY | _O_NONBLOCK)
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise ScenarioError(f"{path} is not a regular file; refused (remove it, or choose another --out)")
        return fh.read()


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def _named(exc: OSError, path: str | Path) -> OSError:
    """``exc`` as an ``OSError`` naming ``path`` (a failed ``os.write`` names no file)."""
    if exc.filename is not None and exc.errno is not None:
        return exc
    return OSError(exc.errno, exc.strerror or str(exc) or type(exc).__name__, str(path))


def _tmp_path(path: Path) -> Path:
    # the naming of cablerobot.atomic, so remove_stale_temporaries clears what a killed writer left
    return path.with_name(f".{path.stem}.{uuid.uuid4().hex[:10]}{TMP_SUFFIX}{path.suffix}")


def _write_new(path: Path, data: bytes, fsync: bool) -> None:
    """Write ``data`` to ``path`` atomically without following any link.

    The data go to a new temporary file beside ``path`` (created with ``O_CREAT | O_EXCL |
    O_NOFOLLOW``), fsynced with ``fsync``, then renamed onto ``path``: a link at ``path`` is
    replaced, never written through. Errors name ``path``.
    """
    refuse_link(path.parent, "dir")
    tmp = _tmp_path(path)
    try:
        fd = _open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        try:
            _write_all(fd, data)
            if fsync:
                os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):  # name the file the user knows, not the temporary one
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
        raise
    if fsync:
        fsync_dir(path.parent)


def create_npy(path: str | Path, dtype: Any, shape: tuple[int, ...]) -> tuple[BinaryIO, int]:
    """Create the new ``.npy`` file ``path`` (exclusively, never through a link), sized for its array.

    The header is that of :func:`numpy.lib.format.open_memmap`; the data (zeros, a sparse
    file where the file system allows) are to be filled with positioned writes.

    Parameters
    ----------
    path : path
        Must not exist (a temporary name).
    dtype : dtype
    shape : tuple of int

    Returns
    -------
    file : binary file, unbuffered, open for reading and writing (close it)
    offset : int
        Byte offset of the data.

    Raises
    ------
    FileExistsError, SymlinkRefusedError, OSError
        Something at ``path`` already; no space (naming ``path``).
    """
    dt = np.dtype(dtype)
    header = {"descr": np.lib.format.dtype_to_descr(dt), "fortran_order": False, "shape": tuple(shape)}
    fd = _open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
    fh = os.fdopen(fd, "r+b", buffering=0)
    try:
        try:
            np.lib.format.write_array_header_1_0(fh, header)
        except ValueError:  # a header too long for format 1.0
            fh.seek(0)
            np.lib.format.write_array_header_2_0(fh, header)
        offset = fh.tell()
        size = int(np.prod(shape, dtype=np.int64)) * dt.itemsize
        os.ftruncate(fd, offset + size)
    except OSError as exc:
        fh.close()
        raise _named(exc, path) from None
    except BaseException:
        fh.close()
        raise
    return fh, offset


def open_npy(path: str | Path) -> np.memmap:
    """A read-only memory map of the ``.npy`` file ``path``, never opened through a link.

    Equal to ``np.load(path, mmap_mode="r")`` (object arrays refused, as without pickles).

    Raises
    ------
    SymlinkRefusedError
        ``path`` is a symbolic link.
    ScenarioError
        Not a regular file.
    OSError, ValueError
        Unreadable, not a ``.npy`` file, an object array.
    """
    fd = _open(path, os.O_RDONLY | _O_NONBLOCK)
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise ScenarioError(f"{path} is not a regular file; refused (remove it, or choose another --out)")
        version = np.lib.format.read_magic(fh)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(fh)
        elif version == (2, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(fh)
        else:
            raise ValueError(f"unsupported .npy format version {version}")
        if dtype.hasobject:
            raise ValueError("an object array (pickles are not loaded)")
        return np.memmap(fh, dtype=dtype, mode="r", shape=shape, offset=fh.tell(),
                         order="F" if fortran else "C")


def disk_full_error(exc: OSError, done: int, total: int, run_dir: str | Path) -> OSError:
    """The error to raise for a full disk (or quota, or file size limit) during a run.

    One line naming the file (``exc.filename``, else ``run_dir``), saying how many chunks
    are saved and that ``--resume`` continues once space is freed. Errors of other kinds
    are returned unchanged.

    Examples
    --------
    >>> import errno
    >>> full = OSError(errno.ENOSPC, "No space left on device", "run/chunks/c.npz")
    >>> e = disk_full_error(full, 3, 11, "run")
    >>> e.filename, "--resume" in e.strerror, e.errno == errno.ENOSPC
    ('run/chunks/c.npz', True, True)
    """
    if exc.errno not in DISK_FULL_ERRNOS:
        return exc
    what = exc.strerror or os.strerror(exc.errno)
    return OSError(exc.errno, f"{what}; {done} of {total} chunks are saved in {run_dir}: free some space, "
                              f"then run the same command again with --resume to continue (only the "
                              f"{total - done} missing chunks are computed)",
                   exc.filename if exc.filename is not None else str(run_dir))


def _jsonable(obj: Any) -> Any:
    """``json.dumps`` fallback: numpy values, arrays, dataclasses, pydantic models."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {"__type__": type(obj).__name__,
                **{f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}}
    if hasattr(obj, "model_dump"):  # pydantic
        return {"__type__": type(obj).__name__, **obj.model_dump()}
    if isinstance(obj, (set, frozenset)):
        return sorted(obj, key=repr)
    text = repr(obj)
    if " at 0x" in text:  # an identity-based repr cannot key a run
        raise ValueError(f"cannot build a run key from {type(obj).__name__} {text}")
    return {"__repr__": text}


def canonical_json(obj: Any) -> str:
    """A canonical JSON text of ``obj`` (sorted keys, no spaces, floats as shortest round-trip repr).

    Equal inputs give equal text; numpy arrays and scalars are written as lists and numbers.
    """
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=_jsonable, allow_nan=True)


def _sha(text: str | bytes) -> str:
    return hashlib.sha256(text.encode() if isinstance(text, str) else text).hexdigest()


def run_key_parts(parts: Mapping[str, Any]) -> tuple[str, dict[str, str]]:
    """Run key and per-part keys of the parts that determine a result.

    Parameters
    ----------
    parts : mapping of str to JSON-able values
        E.g. ``robot``, ``grid``, ``etas``, ``options``, ``chunk``, ``layout``.

    Returns
    -------
    run_key : str
        sha256 (hex) of the canonical JSON of all parts.
    part_keys : dict of str to str
        sha256 of each part's canonical JSON.
    """
    keys = {name: _sha(canonical_json(value)) for name, value in parts.items()}
    return _sha(canonical_json(dict(parts))), keys


def chunk_name(index: int) -> str:
    """File name of chunk ``index`` in ``chunks/``: the only name a log record of that chunk may give.

    Examples
    --------
    >>> chunk_name(7)
    'chunk-000007.npz'
    """
    return f"chunk-{int(index):06d}.npz"


@dataclass(frozen=True)
class ChunkRecord:
    """One line of ``chunks.jsonl``: a chunk file in place and its checksum."""

    index: int
    name: str
    start: int
    stop: int
    sha256: str
    bytes: int
    seconds: float = float("nan")


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _parse_record(line: bytes) -> ChunkRecord | None:
    """The record of one log line, or None for a torn, foreign or malformed line (never raises)."""
    try:
        d = json.loads(line)
    except (ValueError, RecursionError):
        return None
    if not isinstance(d, dict):
        return None
    index, start, stop, size = d.get("index"), d.get("start"), d.get("stop"), d.get("bytes")
    name, sha, seconds = d.get("name"), d.get("sha256"), d.get("seconds", float("nan"))
    if not (all(_is_int(v) for v in (index, start, stop, size)) and isinstance(name, str)
            and isinstance(sha, str) and _SHA256.fullmatch(sha) and size >= 0):
        return None
    if seconds is None or isinstance(seconds, bool) or not isinstance(seconds, (int, float)):
        seconds = float("nan")
    return ChunkRecord(index, name, start, stop, sha, size, float(seconds))


def _result_dtype() -> np.dtype:
    return np.dtype(RESULT_DTYPE)


def compact(arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The arrays as a chunk file stores them: floating values in ``RESULT_DTYPE``, others unchanged."""
    dt = _result_dtype()
    out = {}
    for name, a in arrays.items():
        a = np.asarray(a)
        out[name] = a.astype(dt) if np.issubdtype(a.dtype, np.floating) else a
    return out


#: what each known name of a run folder must be (checked with ``lstat``, never followed)
_KINDS = {MANIFEST: "file", LOG: "file", RESULT: "file", LOCK: "file", CHUNK_DIR: "dir", ARRAY_DIR: "dir"}


def refuse_links(root: str | Path) -> None:
    """Refuse a run folder holding a symbolic link where the store reads or writes.

    Checks (with :func:`os.lstat`, following nothing) ``root`` itself, every name of the
    layout (``manifest.json``, ``chunks.jsonl``, ``result.json``, ``lock``, ``chunks/``,
    ``arrays/``) and every entry of ``chunks/`` and ``arrays/``.

    Raises
    ------
    SymlinkRefusedError
        One of them is a symbolic link.
    ScenarioError
        One of them is of the wrong kind (e.g. a folder named ``manifest.json``, a FIFO in ``chunks/``).
    """
    root = Path(root)
    refuse_link(root, "dir")
    for name, kind in _KINDS.items():
        st = refuse_link(root / name, kind)
        if kind == "dir" and st is not None:
            with os.scandir(root / name) as entries:
                for e in entries:
                    refuse_link(e.path, "file")


class ChunkStore:
    """A run directory of chunk files (see the module docstring); open it with :meth:`open`.

    Attributes
    ----------
    root : Path
    ranges : list of (int, int)
        ``[start, stop)`` of each chunk over the flat pose axis.
    run_key : str
    recomputed : set of int
        Chunks that were recorded but failed verification when the store was opened (a
        file of the wrong size or checksum, unreadable, or a record whose range or file
        name is not the one of its index).
    """

    def __init__(self, root: Path, ranges: list[tuple[int, int]], run_key: str, fsync: bool = True) -> None:
        self.root = root
        self.ranges = ranges
        self.run_key = run_key
        self.fsync = fsync
        self.recomputed: set[int] = set()
        self._records: dict[int, ChunkRecord] = {}
        self._rejected: set[int] = set()
        self._lock_fh: Any = None
        self._log_fd: int | None = None

    # ----------------------------------------------------------------- opening
    @classmethod
    def open(cls, root: str | Path, parts: Mapping[str, Any], ranges: Iterable[tuple[int, int]], *,
             describe: Mapping[str, Any] | None = None, resume: bool = False, force: bool = False,
             fsync: bool = True, verify: bool = True) -> ChunkStore:
        """Open (or create) the run directory ``root`` for the run described by ``parts``.

        Parameters
        ----------
        root : path
        parts : mapping
            Everything that determines the result (JSON-able), see :func:`run_key_parts`.
        ranges : iterable of (start, stop)
            The chunks, in order.
        describe : mapping, optional
            Short human-readable text per part (shown when a resumed run's key differs).
        resume : bool
            Continue the run in ``root``: its run key must match (else :class:`ScenarioError`
            naming the parts that differ); recorded chunks are verified and kept.
        force : bool
            Without ``resume``: delete a previous run's files in ``root`` and start over.
        fsync : bool
            fsync every chunk file, the directory and the log line (crash safety).
        verify : bool
            On resume, re-hash every recorded chunk (else trust size and record).

        Raises
        ------
        SymlinkRefusedError
            ``root`` or a file or folder of the run in it is a symbolic link (with ``resume``,
            ``force`` or neither: nothing is deleted or written).
        ScenarioError
            ``root`` holds a run and neither ``resume`` nor ``force`` is given; the run keys
            differ; the manifest is unreadable; another process holds the directory.
        """
        root = Path(root)
        ranges = [(int(a), int(b)) for a, b in ranges]
        key, part_keys = run_key_parts(parts)
        refuse_link(root, "dir")
        root.mkdir(parents=True, exist_ok=True)
        store = cls(root, ranges, key, fsync=fsync)
        store._acquire_lock()
        try:
            refuse_links(root)
            store._open(parts, part_keys, dict(describe or {}), resume, force, verify)
        except BaseException:
            store.close()
            raise
        return store

    def _acquire_lock(self) -> None:
        refuse_link(self.root, "dir")
        fd = _open(self.root / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        self._lock_fh = os.fdopen(fd, "r+b")  # held until close()
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows: no lock
            return
        try:
            fcntl.flock(self._lock_fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock_fh.close()
            self._lock_fh = None
            raise ScenarioError(f"{self.root}: another workspace run is using this folder") from None

    def _exists(self, name: str) -> bool:
        return os.path.lexists(self.root / name)

    def _has_run(self) -> bool:
        if self._exists(MANIFEST) or self._exists(LOG):
            return True
        chunk_dir = self.root / CHUNK_DIR
        if refuse_link(chunk_dir, "dir") is None:
            return False
        with os.scandir(chunk_dir) as entries:
            return any(True for _ in entries)

    def _clear(self) -> None:
        """Delete the run's files (after :func:`refuse_links`: no link among them, none followed)."""
        for name in (CHUNK_DIR, ARRAY_DIR):
            if refuse_link(self.root / name, "dir") is not None:
                shutil.rmtree(self.root / name)  # never follows a link inside (it unlinks the link)
        for name in (RESULT, MANIFEST, LOG):
            refuse_link(self.root / name, "file")
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.root / name)

    def _mkdir(self, name: str) -> None:
        try:
            os.mkdir(self.root / name)
        except FileExistsError:
            refuse_link(self.root / name, "dir")

    def _open(self, parts, part_keys, describe, resume, force, verify) -> None:
        manifest_path = self.root / MANIFEST
        if self._has_run():
            if not resume and not force:
                n = len(self._read_log())
                raise ScenarioError(
                    f"{self.root} holds a workspace run ({n} chunk(s) recorded): resume it (--resume) "
                    f"or start over (--force)")
            if resume and not self._exists(MANIFEST):
                raise ScenarioError(f"{self.root}: cannot resume: chunk files but no {MANIFEST} "
                                    f"(start over with --force)")
            if not resume:
                self._clear()
        for folder in (self.root, self.root / CHUNK_DIR, self.root / ARRAY_DIR):
            remove_stale_temporaries(folder)  # regular files only, never a link's target
        if resume and self._exists(MANIFEST):
            old = self._read_manifest()
            if old.get("run_key") != self.run_key:
                raise ScenarioError(self._mismatch(old, part_keys, describe))
            self._records = self._read_log(repair=True)
            self.recomputed |= self._rejected
            if verify:
                for index in sorted(self._records):
                    if not self.check(self._records[index]):
                        del self._records[index]
                        self.recomputed.add(index)
        else:
            self._mkdir(CHUNK_DIR)
            manifest = {"format": CHUNK_FORMAT, "run_key": self.run_key, "parts": part_keys,
                        "describe": describe, "chunks": [list(r) for r in self.ranges]}
            _write_new(manifest_path, (json.dumps(manifest, indent=1, default=_jsonable) + "\n").encode(),
                       self.fsync)
            refuse_link(self.root / LOG, "file")
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.root / LOG)
        self._mkdir(CHUNK_DIR)
        self._log_fd = _open(self.root / LOG, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)  # see close()

    def _read_manifest(self) -> dict[str, Any]:
        path = self.root / MANIFEST
        try:
            data = json.loads(read_file(path).decode("utf-8"))
        except ScenarioError:
            raise
        except (OSError, ValueError, RecursionError) as exc:
            why = "nested too deeply" if isinstance(exc, RecursionError) else str(exc)
            raise ScenarioError(f"{path}: corrupt or unreadable manifest ({why}); start over with "
                                f"--force") from None
        if not isinstance(data, dict) or data.get("format") != CHUNK_FORMAT:
            found = data.get("format") if isinstance(data, dict) else "?"
            raise ScenarioError(f"{path}: manifest format {found}, expected {CHUNK_FORMAT}; "
                                f"start over with --force")
        return data

    def _mismatch(self, old: dict[str, Any], part_keys: dict[str, str], describe: dict[str, Any]) -> str:
        old_keys = old.get("parts", {}) or {}
        old_desc = old.get("describe", {}) or {}
        if not isinstance(old_keys, dict) or not isinstance(old_desc, dict):
            old_keys, old_desc = {}, {}
        diff = []
        for name in sorted(set(part_keys) | set(old_keys)):
            if part_keys.get(name) != old_keys.get(name):
                here, there = describe.get(name), old_desc.get(name)
                same = here == there or here is None
                diff.append(name if same else f"{name} ({here} now, {there} in the folder)")
        what = ", ".join(diff) or "run key"
        return (f"{self.root}: cannot resume: this run differs from the one in the folder in {what}; "
                f"use the same settings, another --out, or start over with --force")

    def _read_log(self, repair: bool = False) -> dict[int, ChunkRecord]:
        """The latest valid record per chunk; with ``repair``, cut a torn last line off the file.

        A record is valid if its index is one of the manifest's chunks, its ``start``/``stop``
        are that chunk's and its file name is :func:`chunk_name` of its index. An invalid
        record of an existing index makes that chunk missing (and is remembered in
        ``_rejected``) until a later valid record; a line that is no record is skipped.
        """
        path = self.root / LOG
        try:
            raw = read_file(path)
        except FileNotFoundError:
            return {}
        except ScenarioError:
            raise
        except OSError as exc:
            raise ScenarioError(f"{path}: unreadable chunk log ({exc.strerror or exc}); start over with "
                                f"--force") from None
        if repair and raw and not raw.endswith(b"\n"):
            keep = raw.rfind(b"\n") + 1
            fd = _open(path, os.O_RDWR)
            try:
                os.ftruncate(fd, keep)
                if self.fsync:
                    os.fsync(fd)
            finally:
                os.close(fd)
            raw = raw[:keep]
        records: dict[int, ChunkRecord] = {}
        rejected: set[int] = set()
        n = len(self.ranges)
        for line in raw.split(b"\n"):
            if not line.strip():
                continue
            rec = _parse_record(line)
            if rec is None or not 0 <= rec.index < n:
                continue  # a torn or foreign line: that chunk counts as missing
            if self.ranges[rec.index] == (rec.start, rec.stop) and rec.name == chunk_name(rec.index):
                records[rec.index] = rec
                rejected.discard(rec.index)
            else:  # a record that does not match its index (e.g. naming another chunk's file)
                records.pop(rec.index, None)
                rejected.add(rec.index)
        self._rejected = rejected
        return records

    # ----------------------------------------------------------------- chunks
    def chunk_path(self, index: int) -> Path:
        """Path of chunk ``index``'s file."""
        return self.root / CHUNK_DIR / chunk_name(index)

    @property
    def records(self) -> dict[int, ChunkRecord]:
        """The complete, verified chunks: index -> record."""
        return dict(self._records)

    def missing(self) -> list[int]:
        """Indices of the chunks still to compute, in order."""
        return [i for i in range(len(self.ranges)) if i not in self._records]

    def check(self, rec: ChunkRecord) -> bool:
        """True if the chunk file of ``rec`` is in place, of its size and sha256, and readable.

        Also False for a record whose index is out of range, whose range is not its chunk's
        or whose file name is not :func:`chunk_name` of its index.

        Raises
        ------
        SymlinkRefusedError
            The chunk file is a symbolic link.
        """
        if not (0 <= rec.index < len(self.ranges) and self.ranges[rec.index] == (rec.start, rec.stop)
                and rec.name == chunk_name(rec.index)):
            return False
        path = self.chunk_path(rec.index)
        try:
            st = refuse_link(path, "file")
            if st is None or st.st_size != rec.bytes:
                return False
            data = read_file(path)
            if _sha(data) != rec.sha256:
                return False
            with np.load(io.BytesIO(data), allow_pickle=False) as z:
                n = rec.stop - rec.start
                return all(z[k].ndim >= 1 and n in z[k].shape for k in z.files) and bool(z.files)
        except SymlinkRefusedError:
            raise
        except (OSError, ValueError, KeyError, EOFError):
            return False

    def write(self, index: int, arrays: Mapping[str, np.ndarray],
              seconds: float = float("nan")) -> ChunkRecord:
        """Write chunk ``index`` (arrays compacted, :func:`compact`) and record it in the log.

        The file is complete and in place before its log line is written and fsynced.

        Raises
        ------
        OSError
            Naming the chunk file or the log (e.g. no space left on the device); the chunk
            is then not recorded.
        """
        if self._log_fd is None:
            raise ScenarioError(f"{self.root}: the run store is closed")
        start, stop = self.ranges[index]
        buf = io.BytesIO()
        np.savez(buf, **compact(arrays))
        data = buf.getvalue()
        path = self.chunk_path(index)
        _write_new(path, data, self.fsync)
        rec = ChunkRecord(index, path.name, start, stop, _sha(data), len(data), float(seconds))
        try:
            _write_all(self._log_fd, (json.dumps(dataclasses.asdict(rec)) + "\n").encode())
            if self.fsync:
                os.fsync(self._log_fd)
        except OSError as exc:  # a torn line is cut off when the store is opened again
            raise _named(exc, self.root / LOG) from None
        self._records[index] = rec
        return rec

    def load(self, index: int) -> dict[str, np.ndarray]:
        """The arrays of recorded chunk ``index``.

        Raises
        ------
        SymlinkRefusedError
            The chunk file is a symbolic link.
        ScenarioError
            If the chunk is not recorded or its file cannot be read.
        """
        rec = self._records.get(index)
        if rec is None:
            raise ScenarioError(f"{self.root}: chunk {index} is not recorded")
        path = self.chunk_path(index)
        try:
            with np.load(io.BytesIO(read_file(path)), allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
        except SymlinkRefusedError:
            raise
        except (OSError, ValueError, EOFError) as exc:
            raise ScenarioError(f"{path}: unreadable chunk file ({exc}); resume to recompute it") from None

    @property
    def array_dir(self) -> Path:
        """Folder of the assembled grid-shaped ``.npy`` files."""
        return self.root / ARRAY_DIR

    def make_array_dir(self) -> Path:
        """Create :attr:`array_dir` if missing (never through a link); returns it."""
        self._mkdir(ARRAY_DIR)
        return self.array_dir

    def write_result(self, data: Mapping[str, Any]) -> Path:
        """Write ``result.json`` (atomically, fsynced with ``fsync``): the description of the
        assembled result, JSON (numpy values as lists and numbers). Returns its path."""
        path = self.root / RESULT
        _write_new(path, (json.dumps(data, indent=1, default=_jsonable, allow_nan=True) + "\n").encode(),
                   self.fsync)
        return path

    def close(self) -> None:
        """Close the log and release the directory lock."""
        if self._log_fd is not None:
            os.close(self._log_fd)
            self._log_fd = None
        if self._lock_fh is not None:
            self._lock_fh.close()
            self._lock_fh = None

    def __enter__(self) -> ChunkStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_run(root: str | Path) -> tuple[dict[str, Any], dict[int, ChunkRecord]]:
    """Read a run directory without locking or changing it: its manifest and chunk records.

    Parameters
    ----------
    root : path
        The run directory (holding ``manifest.json``).

    Returns
    -------
    manifest : dict
    records : dict of int to ChunkRecord
        The latest valid record per chunk (not re-hashed; a torn line is ignored, a record
        whose range or file name does not match its index makes its chunk missing).

    Raises
    ------
    SymlinkRefusedError
        ``root``, its manifest or its log is a symbolic link.
    ScenarioError
        No manifest (not a run directory), an unreadable one or another format.
    """
    root = Path(root)
    refuse_link(root, "dir")
    if refuse_link(root / MANIFEST, "file") is None:
        raise ScenarioError(f"{root}: not a workspace run folder (no {MANIFEST})")
    probe = ChunkStore(root, [], "")
    manifest = probe._read_manifest()
    try:
        probe.ranges = [(int(a), int(b)) for a, b in manifest["chunks"]]
    except (KeyError, TypeError, ValueError):
        raise ScenarioError(f"{root / MANIFEST}: no valid chunk list; start over with --force") from None
    probe.run_key = str(manifest.get("run_key", ""))
    return manifest, probe._read_log()


def saved_chunk_bytes(root: str | Path) -> int:
    """Bytes of the chunk files of ``root`` that a resume would reuse (the disk they need no more).

    Counts the recorded chunks (valid records, :func:`read_run`) whose file is in place, a
    regular file of the recorded size; not re-hashed, no link followed. Stray temporary files,
    unrecorded or foreign files and links count for nothing. 0 if ``root`` is no readable run
    folder (opening the store then says why).

    Examples
    --------
    >>> saved_chunk_bytes("/nonexistent/run")
    0
    """
    try:
        _, records = read_run(root)
    except (ScenarioError, OSError):
        return 0
    total = 0
    for rec in records.values():
        try:
            st = os.lstat(Path(root) / CHUNK_DIR / rec.name)
        except OSError:
            continue
        if stat.S_ISREG(st.st_mode) and st.st_size == rec.bytes:
            total += rec.bytes
    return total
