"""Crash-safe chunk files of a workspace run: a manifest, one ``.npz`` per chunk, an append-only log.

A run directory holds

- ``manifest.json``: format version, the *run key* (sha256 of a canonical JSON
  of everything that determines the result: robot, grid, etas, evaluation
  options, chunk size, result layout), the key of each of those parts, a short
  description of each (for messages), and the list of chunk ranges
  ``[start, stop)`` over the flat pose axis;
- ``chunks/chunk-NNNNNN.npz``: the arrays of chunk ``NNNNNN`` (float values
  stored as float32, :data:`~cablerobot.analysis.workspace.RESULT_DTYPE`, as the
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

A ``lock`` file (``fcntl.flock``) keeps two runs out of one directory.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import os
import shutil
import uuid
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cablerobot.errors import ScenarioError

__all__ = ["CHUNK_FORMAT", "ChunkRecord", "ChunkStore", "canonical_json", "compact", "read_run",
           "run_key_parts"]

#: version of the directory layout (manifest, chunk files, log); part of the run key
CHUNK_FORMAT = 1

MANIFEST = "manifest.json"
LOG = "chunks.jsonl"
CHUNK_DIR = "chunks"
ARRAY_DIR = "arrays"
RESULT = "result.json"
LOCK = "lock"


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


def _fsync_dir(path: Path) -> None:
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


def _atomic_write(path: Path, data: bytes, fsync: bool) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            if fsync:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    if fsync:
        _fsync_dir(path.parent)


def _result_dtype() -> np.dtype:
    from cablerobot.analysis.workspace import RESULT_DTYPE

    return np.dtype(RESULT_DTYPE)


def compact(arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The arrays as a chunk file stores them: floating values in ``RESULT_DTYPE``, others unchanged."""
    dt = _result_dtype()
    out = {}
    for name, a in arrays.items():
        a = np.asarray(a)
        out[name] = a.astype(dt) if np.issubdtype(a.dtype, np.floating) else a
    return out


class ChunkStore:
    """A run directory of chunk files (see the module docstring); open it with :meth:`open`.

    Attributes
    ----------
    root : Path
    ranges : list of (int, int)
        ``[start, stop)`` of each chunk over the flat pose axis.
    run_key : str
    recomputed : set of int
        Chunks that were recorded but failed verification when the store was opened.
    """

    def __init__(self, root: Path, ranges: list[tuple[int, int]], run_key: str, fsync: bool = True) -> None:
        self.root = root
        self.ranges = ranges
        self.run_key = run_key
        self.fsync = fsync
        self.recomputed: set[int] = set()
        self._records: dict[int, ChunkRecord] = {}
        self._lock_fh: Any = None
        self._log: Any = None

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
        ScenarioError
            ``root`` holds a run and neither ``resume`` nor ``force`` is given; the run keys
            differ; the manifest is unreadable; another process holds the directory.
        """
        root = Path(root)
        ranges = [(int(a), int(b)) for a, b in ranges]
        key, part_keys = run_key_parts(parts)
        root.mkdir(parents=True, exist_ok=True)
        store = cls(root, ranges, key, fsync=fsync)
        store._acquire_lock()
        try:
            store._open(parts, part_keys, dict(describe or {}), resume, force, verify)
        except BaseException:
            store.close()
            raise
        return store

    def _acquire_lock(self) -> None:
        self._lock_fh = open(self.root / LOCK, "a+b")  # held until close()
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

    def _has_run(self) -> bool:
        chunk_dir = self.root / CHUNK_DIR
        return ((self.root / MANIFEST).exists() or (self.root / LOG).exists()
                or (chunk_dir.is_dir() and any(chunk_dir.iterdir())))

    def _clear(self) -> None:
        for name in (CHUNK_DIR, ARRAY_DIR):
            shutil.rmtree(self.root / name, ignore_errors=True)
        for name in (RESULT, MANIFEST, LOG):
            (self.root / name).unlink(missing_ok=True)

    def _open(self, parts, part_keys, describe, resume, force, verify) -> None:
        manifest_path = self.root / MANIFEST
        if self._has_run():
            if not resume and not force:
                n = len(self._read_log())
                raise ScenarioError(
                    f"{self.root} holds a workspace run ({n} chunk(s) recorded): resume it (--resume) "
                    f"or start over (--force)")
            if resume and not manifest_path.exists():
                raise ScenarioError(f"{self.root}: cannot resume: chunk files but no {MANIFEST} "
                                    f"(start over with --force)")
            if not resume:
                self._clear()
        if resume and manifest_path.exists():
            old = self._read_manifest()
            if old.get("run_key") != self.run_key:
                raise ScenarioError(self._mismatch(old, part_keys, describe))
            self._records = self._read_log(repair=True)
            if verify:
                for index in sorted(self._records):
                    if not self.check(self._records[index]):
                        del self._records[index]
                        self.recomputed.add(index)
        else:
            (self.root / CHUNK_DIR).mkdir(parents=True, exist_ok=True)
            manifest = {"format": CHUNK_FORMAT, "run_key": self.run_key, "parts": part_keys,
                        "describe": describe, "chunks": [list(r) for r in self.ranges]}
            _atomic_write(manifest_path, (json.dumps(manifest, indent=1, default=_jsonable) + "\n").encode(),
                          self.fsync)
            (self.root / LOG).unlink(missing_ok=True)
        (self.root / CHUNK_DIR).mkdir(parents=True, exist_ok=True)
        self._log = open(self.root / LOG, "a", encoding="utf-8")  # closed in close()

    def _read_manifest(self) -> dict[str, Any]:
        path = self.root / MANIFEST
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ScenarioError(f"{path}: unreadable manifest ({exc}); start over with --force") from None
        if not isinstance(data, dict) or data.get("format") != CHUNK_FORMAT:
            found = data.get("format") if isinstance(data, dict) else "?"
            raise ScenarioError(f"{path}: manifest format {found}, expected {CHUNK_FORMAT}; "
                                f"start over with --force")
        return data

    def _mismatch(self, old: dict[str, Any], part_keys: dict[str, str], describe: dict[str, Any]) -> str:
        old_keys = old.get("parts", {}) or {}
        old_desc = old.get("describe", {}) or {}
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
        """The latest valid record per chunk; with ``repair``, cut a torn last line off the file."""
        path = self.root / LOG
        try:
            raw = path.read_bytes()
        except FileNotFoundError:
            return {}
        if repair and raw and not raw.endswith(b"\n"):
            keep = raw.rfind(b"\n") + 1
            with open(path, "r+b") as fh:
                fh.truncate(keep)
                fh.flush()
                if self.fsync:
                    os.fsync(fh.fileno())
            raw = raw[:keep]
        records: dict[int, ChunkRecord] = {}
        for line in raw.split(b"\n"):
            try:
                d = json.loads(line)
                rec = ChunkRecord(int(d["index"]), str(d["name"]), int(d["start"]), int(d["stop"]),
                                  str(d["sha256"]), int(d["bytes"]), float(d.get("seconds", float("nan"))))
            except (ValueError, KeyError, TypeError):
                continue  # a torn or foreign line: that chunk counts as missing
            if 0 <= rec.index < len(self.ranges) and self.ranges[rec.index] == (rec.start, rec.stop) \
                    and Path(rec.name).name == rec.name:
                records[rec.index] = rec
        return records

    # ----------------------------------------------------------------- chunks
    def chunk_path(self, index: int) -> Path:
        """Path of chunk ``index``'s file."""
        return self.root / CHUNK_DIR / f"chunk-{index:06d}.npz"

    @property
    def records(self) -> dict[int, ChunkRecord]:
        """The complete, verified chunks: index -> record."""
        return dict(self._records)

    def missing(self) -> list[int]:
        """Indices of the chunks still to compute, in order."""
        return [i for i in range(len(self.ranges)) if i not in self._records]

    def check(self, rec: ChunkRecord) -> bool:
        """True if the chunk file of ``rec`` is in place, of its size and sha256, and readable."""
        path = self.root / CHUNK_DIR / rec.name
        try:
            if path.stat().st_size != rec.bytes:
                return False
            data = path.read_bytes()
            if _sha(data) != rec.sha256:
                return False
            with np.load(io.BytesIO(data), allow_pickle=False) as z:
                n = rec.stop - rec.start
                return all(z[k].ndim >= 1 and n in z[k].shape for k in z.files) and bool(z.files)
        except (OSError, ValueError, KeyError, EOFError):
            return False

    def write(self, index: int, arrays: Mapping[str, np.ndarray],
              seconds: float = float("nan")) -> ChunkRecord:
        """Write chunk ``index`` (arrays compacted, :func:`compact`) and record it in the log.

        The file is complete and in place before its log line is written and fsynced.
        """
        start, stop = self.ranges[index]
        buf = io.BytesIO()
        np.savez(buf, **compact(arrays))
        data = buf.getvalue()
        path = self.chunk_path(index)
        _atomic_write(path, data, self.fsync)
        rec = ChunkRecord(index, path.name, start, stop, _sha(data), len(data), float(seconds))
        self._log.write(json.dumps(dataclasses.asdict(rec)) + "\n")
        self._log.flush()
        if self.fsync:
            os.fsync(self._log.fileno())
        self._records[index] = rec
        return rec

    def load(self, index: int) -> dict[str, np.ndarray]:
        """The arrays of recorded chunk ``index``.

        Raises
        ------
        ScenarioError
            If the chunk is not recorded or its file cannot be read.
        """
        rec = self._records.get(index)
        if rec is None:
            raise ScenarioError(f"{self.root}: chunk {index} is not recorded")
        path = self.root / CHUNK_DIR / rec.name
        try:
            with np.load(path, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
        except (OSError, ValueError, EOFError) as exc:
            raise ScenarioError(f"{path}: unreadable chunk file ({exc}); resume to recompute it") from None

    @property
    def array_dir(self) -> Path:
        """Folder of the assembled grid-shaped ``.npy`` files."""
        return self.root / ARRAY_DIR

    def write_result(self, data: Mapping[str, Any]) -> Path:
        """Write ``result.json`` (atomically, fsynced with ``fsync``): the description of the
        assembled result, JSON (numpy values as lists and numbers). Returns its path."""
        path = self.root / RESULT
        _atomic_write(path, (json.dumps(data, indent=1, default=_jsonable, allow_nan=True) + "\n").encode(),
                      self.fsync)
        return path

    def close(self) -> None:
        """Close the log and release the directory lock."""
        if self._log is not None:
            self._log.close()
            self._log = None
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
        The latest valid record per chunk (not re-hashed; a torn line is ignored).

    Raises
    ------
    ScenarioError
        No manifest (not a run directory), an unreadable one or another format.
    """
    root = Path(root)
    if not (root / MANIFEST).is_file():
        raise ScenarioError(f"{root}: not a workspace run folder (no {MANIFEST})")
    probe = ChunkStore(root, [], "")
    manifest = probe._read_manifest()
    try:
        probe.ranges = [(int(a), int(b)) for a, b in manifest["chunks"]]
    except (KeyError, TypeError, ValueError):
        raise ScenarioError(f"{root / MANIFEST}: no valid chunk list; start over with --force") from None
    probe.run_key = str(manifest.get("run_key", ""))
    return manifest, probe._read_log()
