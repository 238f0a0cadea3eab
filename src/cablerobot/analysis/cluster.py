"""Connecting to a Dask cluster, and failing cleanly: deadlines, security, one-line errors.

The workspace runs on a Dask cluster through a ``distributed.Client``
(:func:`~cablerobot.analysis.workspace.compute_workspace` and
:func:`~cablerobot.analysis.workspace_run.run_workspace` with ``client``, the
CLI's ``cablerobot workspace --scheduler ADDRESS``). This module holds what lies
around that client:

- :func:`connect_scheduler`: the address (or a Dask scheduler file,
  :func:`read_scheduler_file`), the protocol checked against the installed
  comm backends, the security settings (:func:`scheduler_security`) and a
  **hard deadline** over the whole handshake. Before the client is built, a
  probe connection does the TCP (and TLS) connect, Dask's handshake and an
  ``identity`` request under one :func:`asyncio.wait_for` in its own thread and
  event loop, so a server that accepts and stays silent, or answers in another
  protocol (an HTTP server, the dashboard port), fails within ``timeout``; only
  a server that answered as a Dask scheduler gets a ``distributed.Client``
  (with the time left). A client whose start fails is closed on the spot.
- :func:`close_client`: closes a client and its IO loop with a short timeout on
  every path, and leaves nothing for ``Client.__del__`` (no ``Exception ignored
  in ... __del__`` at exit, no second wait of twice the connect timeout).
- :func:`dask_errors`: turns any failure of a run on the cluster (scheduler
  lost, ``FutureCancelledError``, ``KilledWorker``, a task that raised on a
  worker) into one :class:`~cablerobot.errors.SchedulerError` naming the
  address and, for a run folder, how many chunks are saved and that
  ``--resume`` continues (:func:`saved_chunks`).

Every error is a :class:`~cablerobot.errors.SchedulerError` (a
:class:`~cablerobot.errors.CableRobotError` and a ``ConnectionError``) with one
line of text naming the address; the CLI prints it as ``cablerobot: error: ...``
with exit code 2.

TLS goes through Dask's own security configuration
(``distributed.security.Security``): ``tls_ca_file``/``tls_cert``/``tls_key``
(the CLI's ``--tls-ca-file``/``--tls-cert``/``--tls-key``) build
``Security(tls_ca_file=..., tls_client_cert=..., tls_client_key=...,
require_encryption=True)``; without them a ``tls://`` address uses the
``distributed.comm.tls`` configuration (``ca-file``, ``client.cert``,
``client.key``; Dask's YAML files or ``DASK_DISTRIBUTED__COMM__TLS__...``
environment variables). Dask's TLS is mutual: the CA and a client certificate
are both needed. Files are checked (exist, readable, loadable) before any
connection, each error naming the file.
"""

from __future__ import annotations

import contextlib
import json
import os
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from cablerobot.errors import CableRobotError, SchedulerError

__all__ = [
    "CLOSE_TIMEOUT",
    "DEFAULT_CONNECT_TIMEOUT",
    "client_address",
    "close_client",
    "connect_scheduler",
    "dask_errors",
    "read_scheduler_file",
    "run_error",
    "saved_chunks",
    "scheduler_security",
]

#: seconds to wait for a scheduler given by address (the whole handshake)
DEFAULT_CONNECT_TIMEOUT = 10.0
#: seconds :func:`close_client` waits for a client to close (Dask's default is twice the connect timeout)
CLOSE_TIMEOUT = 5.0
#: seconds the probe thread may overrun its own deadline before the caller gives up on it
_PROBE_GRACE = 1.0
#: the CLI's TLS options (named in the errors)
_TLS_OPTIONS = "--tls-ca-file CA.pem --tls-cert CERT.pem [--tls-key KEY.pem]"
_TLS_CONFIG = "distributed.comm.tls.ca-file and distributed.comm.tls.client.cert (.key) in the Dask config"


def _text(exc: BaseException) -> str:
    """One line for an exception: ``Type: message`` (whitespace collapsed)."""
    msg = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "--scheduler needs the 'distributed' package: pip install 'cablerobot[distributed]'"
        ) from exc
    return distributed


def read_scheduler_file(path: str | os.PathLike[str]) -> str:
    """The scheduler address in a Dask scheduler file (``dask scheduler --scheduler-file FILE``).

    Parameters
    ----------
    path : path
        JSON file with at least ``"address"``, as the scheduler writes it.

    Returns
    -------
    str
        The address, e.g. ``"tls://10.0.0.5:8786"``.

    Raises
    ------
    SchedulerError
        If the file is missing, unreadable, not JSON or has no address (names the file).

    Examples
    --------
    >>> import json, tempfile, os
    >>> with tempfile.TemporaryDirectory() as d:
    ...     f = os.path.join(d, "scheduler.json")
    ...     _ = open(f, "w").write(json.dumps({"address": "tcp://127.0.0.1:8786", "type": "Scheduler"}))
    ...     read_scheduler_file(f)
    'tcp://127.0.0.1:8786'
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SchedulerError(f"--scheduler-file {p}: no such file (the scheduler writes it when started "
                             f"with: dask scheduler --scheduler-file {p})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SchedulerError(f"--scheduler-file {p}: cannot read it ({_text(exc)})") from None
    try:
        data = json.loads(text)
    except (ValueError, RecursionError):
        raise SchedulerError(f"--scheduler-file {p}: not a Dask scheduler file (not JSON)") from None
    address = data.get("address") if isinstance(data, dict) else None
    if not isinstance(address, str) or not address.strip():
        raise SchedulerError(f"--scheduler-file {p}: not a Dask scheduler file (no \"address\")")
    return address.strip()


def _scheme(address: str) -> str:
    distributed = _import_distributed()
    try:
        scheme, _ = distributed.comm.parse_address(address)
    except (ValueError, TypeError) as exc:
        raise SchedulerError(f"bad Dask scheduler address {address!r}: {_text(exc)}") from None
    return str(scheme)


def _check_protocol(address: str) -> str:
    """The address's scheme, if this installation can open a client connection with it."""
    from distributed.comm import registry

    scheme = _scheme(address)
    try:
        registry.get_backend(scheme).get_connector()
    except Exception as exc:
        known = ", ".join(f"{s}://" for s in ("tcp", "tls") if s in registry.backends)
        ucx = scheme.startswith("ucx")
        extra = " (UCX needs the distributed-ucxx package and a UCX build)" if ucx else ""
        raise SchedulerError(
            f"cannot connect to the Dask scheduler at {address!r}: the protocol {scheme}:// is not usable "
            f"with this installation{extra} ({_text(exc)}); use {known}") from None
    return scheme


def _check_file(path: str, what: str) -> str:
    """``path`` if it is a readable regular file (SchedulerError naming ``what`` and the file)."""
    p = Path(path)
    if not p.exists():
        raise SchedulerError(f"{what} {path}: no such file")
    if not p.is_file():
        raise SchedulerError(f"{what} {path}: not a file")
    try:
        with open(p, "rb") as fh:
            fh.read(1)
    except OSError as exc:
        raise SchedulerError(f"{what} {path}: cannot read it ({exc.strerror or _text(exc)})") from None
    return str(p)


def _is_pem_text(value: str) -> bool:
    return "\n" in value  # Dask's own rule: a value with a newline is the PEM text itself, not a file name


def scheduler_security(address: str, *, tls_ca_file: str | None = None, tls_cert: str | None = None,
                       tls_key: str | None = None) -> Any:
    """The ``distributed.security.Security`` for a client of the scheduler at ``address``, checked.

    Parameters
    ----------
    address : str
        Scheduler address; a ``tls://`` address needs certificates.
    tls_ca_file, tls_cert, tls_key : str, optional
        CA certificate, client certificate and its key (PEM files; the key may be in the
        certificate file). Given: ``Security(tls_ca_file=..., tls_client_cert=...,
        tls_client_key=..., require_encryption=True)``; not given: ``Security()``, which reads the
        ``distributed.comm.tls`` configuration.

    Returns
    -------
    distributed.security.Security or None
        None for a non-TLS address without TLS options (Dask's defaults apply).

    Raises
    ------
    SchedulerError
        TLS options with a non-``tls://`` address, a CA without a certificate or the other way
        round, a ``tls://`` address without certificates anywhere (names the options), a file
        that is missing, unreadable or not a loadable certificate or key (names the file).
    """
    _import_distributed()
    from distributed.security import Security

    scheme = _scheme(address)
    given = {"--tls-ca-file": tls_ca_file, "--tls-cert": tls_cert, "--tls-key": tls_key}
    if any(v is not None for v in given.values()):
        if scheme != "tls":
            opts = ", ".join(k for k, v in given.items() if v is not None)
            raise SchedulerError(f"{opts} need a tls:// scheduler address, got {address!r}")
        if tls_ca_file is None or tls_cert is None:
            missing = " and ".join(k for k in ("--tls-ca-file", "--tls-cert") if given[k] is None)
            raise SchedulerError(f"TLS to the Dask scheduler at {address!r} needs {missing} too (Dask's TLS "
                                 f"is mutual: the cluster's CA and a client certificate): {_TLS_OPTIONS}")
        for opt, value in given.items():
            if value is not None:
                _check_file(value, opt)
        sec = Security(tls_ca_file=tls_ca_file, tls_client_cert=tls_cert, tls_client_key=tls_key,
                       require_encryption=True)
        names = {"ca": f"--tls-ca-file {tls_ca_file}",
                 "cert": f"--tls-cert {tls_cert}" + ("" if tls_key is None else f" / --tls-key {tls_key}")}
    elif scheme == "tls":
        sec = Security()
        if not (sec.tls_ca_file and sec.tls_client_cert):
            raise SchedulerError(
                f"the Dask scheduler at {address!r} uses TLS but no certificates are given: pass "
                f"{_TLS_OPTIONS}, or --scheduler-file of a TLS scheduler with those options, or set "
                f"{_TLS_CONFIG}")
        for key, value in (("distributed.comm.tls.ca-file", sec.tls_ca_file),
                           ("distributed.comm.tls.client.cert", sec.tls_client_cert),
                           ("distributed.comm.tls.client.key", sec.tls_client_key)):
            if value and not _is_pem_text(value):
                _check_file(value, f"Dask config {key}:")
        names = {"ca": "the CA of distributed.comm.tls.ca-file",
                 "cert": "the certificate/key of distributed.comm.tls.client.cert/.key"}
    else:
        return None
    _check_tls_context(sec, names)
    return sec


def _check_tls_context(sec: Any, names: dict[str, str]) -> None:
    """Build the client TLS context once (loads every file): SchedulerError naming the file that fails."""
    import ssl

    ca = sec.tls_ca_file
    try:
        if _is_pem_text(ca):
            ssl.create_default_context(purpose=ssl.Purpose.SERVER_AUTH, cadata=ca)
        else:
            ssl.create_default_context(purpose=ssl.Purpose.SERVER_AUTH, cafile=ca)
    except (ssl.SSLError, OSError, ValueError) as exc:
        raise SchedulerError(f"{names['ca']}: not a loadable CA certificate (PEM) ({_text(exc)})") from None
    try:
        sec.get_connection_args("client")
    except (ssl.SSLError, OSError, ValueError) as exc:
        raise SchedulerError(f"{names['cert']}: cannot load the client certificate and its key (PEM; a "
                             f"key that belongs to the certificate) ({_text(exc)})") from None


def _probe(address: str, timeout: float, connection_args: dict[str, Any]) -> Any:
    """Connect, handshake and ask ``identity`` under one hard deadline; returns the reply.

    Runs in a thread of its own with a fresh event loop, so that it works from any caller
    (also one inside a running event loop) and a stuck read is cancelled (which aborts the
    socket) when the deadline passes.
    """
    import asyncio

    from distributed.comm import connect

    # Dask's connect retries a refused or unanswered TCP connect until its own timeout and then raises
    # an OSError ("cannot reach"); it ends a little before the overall deadline, so that a TimeoutError
    # of wait_for means: connected, but no handshake or no answer (a silent server)
    connect_timeout = max(timeout - min(0.25, timeout / 10), timeout * 0.9)

    async def identity() -> Any:
        comm = await connect(address, timeout=connect_timeout, **connection_args)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    async def bounded() -> Any:
        return await asyncio.wait_for(identity(), timeout)

    outcome: dict[str, Any] = {}

    def target() -> None:
        try:
            outcome["reply"] = asyncio.run(bounded())
        except BaseException as exc:  # handed to the caller's thread
            outcome["error"] = exc

    thread = threading.Thread(target=target, name="cablerobot-scheduler-probe", daemon=True)
    thread.start()
    thread.join(timeout + _PROBE_GRACE)
    if thread.is_alive():  # pragma: no cover - wait_for has cancelled it long before
        raise TimeoutError(f"no answer within {timeout:g} s")
    if "error" in outcome:
        raise outcome["error"]
    return outcome.get("reply")


def _probe_error(address: str, timeout: float, exc: BaseException) -> SchedulerError:
    """The one-line error for a failed probe of ``address``."""
    import asyncio
    import ssl

    from distributed.comm.core import CommClosedError

    at = f"the Dask scheduler at {address!r}"
    tls = address.startswith("tls://")
    text = _text(exc)
    if isinstance(exc, TimeoutError):  # asyncio.wait_for's (Dask's own connect timeout is an OSError)
        return SchedulerError(
            f"no answer from {at} within {timeout:g} s (--timeout): the server accepts the connection but "
            f"does not complete Dask's handshake; is it a Dask scheduler (usually port 8786, not the "
            f"dashboard 8787), and not overloaded?")
    if isinstance(exc, ssl.SSLError) or "SSL" in text or "certificate" in text.lower():
        return SchedulerError(f"TLS handshake with {at} failed ({text}): check --tls-ca-file (the CA that "
                              f"signed the scheduler's certificate) and --tls-cert/--tls-key")
    if isinstance(exc, CommClosedError) and "Timed out" not in text:
        hint = ("" if tls else "; a TLS scheduler needs tls:// and " + _TLS_OPTIONS)
        return SchedulerError(f"{at} closed the connection during Dask's handshake ({text}): not a Dask "
                              f"scheduler, or another protocol or Dask version{hint}")
    if isinstance(exc, OSError):
        root = exc
        while root.__cause__ is not None:  # Dask's "Timed out trying to connect" <- ... <- the OS's reason
            root = root.__cause__
        if isinstance(root, TimeoutError | asyncio.CancelledError):  # each attempt ran out of time
            why = ("no TCP" + ("/TLS" if tls else "") + " connection completed in time (refused, or the "
                   "attempts went unanswered)")
        else:
            why = root.strerror if isinstance(root, OSError) and root.strerror else _text(root)
        return SchedulerError(f"cannot reach {at} within {timeout:g} s (--timeout): {why}")
    # e.g. an HTTP reply read as Dask's frame header: a "length" of exabytes (MemoryError), bad msgpack
    return SchedulerError(
        f"{at} answered, but not in Dask's protocol: it is not a Dask scheduler (an HTTP server? the "
        f"dashboard port, usually 8787, instead of the scheduler's, usually 8786?)")


def _closing_client_class() -> type:
    """``distributed.Client`` that closes itself when its start fails (nothing left for ``__del__``)."""
    global _CLOSING_CLIENT
    if _CLOSING_CLIENT is None:
        distributed = _import_distributed()

        class Client(distributed.Client):
            """A ``distributed.Client`` closed at once (short timeout, loop stopped) if its start fails."""

            def start(self, **kwargs: Any) -> None:
                try:
                    super().start(**kwargs)
                except BaseException:
                    close_client(self, timeout=1.0)
                    raise

        _CLOSING_CLIENT = Client
    return _CLOSING_CLIENT


_CLOSING_CLIENT: type | None = None


def connect_scheduler(address: str | None = None, timeout: float = DEFAULT_CONNECT_TIMEOUT, *,
                      scheduler_file: str | os.PathLike[str] | None = None, security: Any = None,
                      tls_ca_file: str | None = None, tls_cert: str | None = None,
                      tls_key: str | None = None) -> Any:
    """Connect to a running Dask scheduler within a hard deadline.

    Parameters
    ----------
    address : str, optional
        Scheduler address, e.g. ``"tcp://127.0.0.1:8786"`` or ``"tls://10.0.0.5:8786"``.
    timeout : float, s
        Deadline for the whole handshake: TCP (and TLS) connect, Dask's handshake and the
        scheduler's first answer. A silent server fails after about this long.
    scheduler_file : path, optional
        Dask scheduler file instead of ``address`` (:func:`read_scheduler_file`).
    security : distributed.security.Security, optional
        Security settings to use as given (not with the ``tls_*`` options).
    tls_ca_file, tls_cert, tls_key : str, optional
        TLS files (:func:`scheduler_security`).

    Returns
    -------
    distributed.Client
        Connected, not set as the default client. Close it with :func:`close_client`.

    Raises
    ------
    ImportError
        If ``distributed`` is not installed (extra ``cablerobot[distributed]``).
    SchedulerError
        One line naming the address: unreachable within ``timeout``, silent, not a Dask
        scheduler, an unusable protocol (e.g. ``ucx://`` without UCX), bad TLS settings or files.
    ValueError
        Neither or both of ``address`` and ``scheduler_file``; ``security`` with ``tls_*``
        options; a timeout that is not positive.
    """
    if (address is None) == (scheduler_file is None):
        raise ValueError("give the scheduler's address or its scheduler file (one of them)")
    if security is not None and any(v is not None for v in (tls_ca_file, tls_cert, tls_key)):
        raise ValueError("give security or the tls_* files, not both")
    timeout = float(timeout)
    if not (timeout > 0 and timeout < float("inf")):
        raise ValueError(f"timeout must be positive seconds, got {timeout!r}")
    _import_distributed()
    from distributed.security import Security

    address = read_scheduler_file(scheduler_file) if scheduler_file is not None else str(address)
    start = time.monotonic()
    _check_protocol(address)
    if security is None:
        security = scheduler_security(address, tls_ca_file=tls_ca_file, tls_cert=tls_cert, tls_key=tls_key)
    try:
        connection_args = (security or Security()).get_connection_args("client")
    except Exception as exc:
        raise SchedulerError(f"bad security settings for the Dask scheduler at {address!r}: {_text(exc)}") \
            from None
    try:
        reply = _probe(address, timeout, connection_args)
    except Exception as exc:
        raise _probe_error(address, timeout, exc) from None
    kind = reply.get("type") if isinstance(reply, dict) else None
    if kind != "Scheduler":
        what = f"a Dask {kind}" if isinstance(kind, str) and kind else "something that is not Dask"
        raise SchedulerError(f"{address!r} is {what}, not a Dask scheduler: give the scheduler's address "
                             f"(dask scheduler prints it; usually port 8786)")
    left = max(timeout - (time.monotonic() - start), min(1.0, timeout))
    client_cls = _closing_client_class()
    try:
        return client_cls(address, timeout=left, set_as_default=False, security=security)
    except Exception as exc:
        raise SchedulerError(f"cannot connect a Dask client to the scheduler at {address!r} within "
                             f"{timeout:g} s: {_text(exc)}") from None


def close_client(client: Any, timeout: float = CLOSE_TIMEOUT) -> None:
    """Close a ``distributed.Client`` and its IO loop now, whatever state it is in; never raises.

    ``Client.close`` waits up to twice the connect timeout for a scheduler that is gone, and a
    client left to the garbage collector tries again in ``__del__`` (``Exception ignored in
    ... __del__`` at exit). This waits at most ``timeout`` seconds, then marks the client closed
    and stops its loop, so that ``__del__`` has nothing left to do.

    Parameters
    ----------
    client : distributed.Client
    timeout : float, s
    """
    with _quiet_dask_logs():  # e.g. a reconnect task cancelled by the close, logged with its traceback
        with contextlib.suppress(Exception):
            client.close(timeout=timeout)
        with contextlib.suppress(Exception):
            client.status = "closed"  # Client.__del__ / close() return at once from here on
        runner = getattr(client, "_loop_runner", None)
        if runner is not None:
            with contextlib.suppress(Exception):
                runner.stop(timeout=timeout)


@contextlib.contextmanager
def _quiet_dask_logs() -> Iterator[None]:
    """Within the block, Dask's loggers (``distributed.*``) are disabled (restored afterwards)."""
    import logging

    names = [n for n in list(logging.root.manager.loggerDict) if n.split(".")[0] == "distributed"]
    loggers = [logging.getLogger(n) for n in names]
    before = [lg.disabled for lg in loggers]
    for lg in loggers:
        lg.disabled = True
    try:
        yield
    finally:
        for lg, was in zip(loggers, before, strict=True):
            lg.disabled = was


def saved_chunks(run_dir: str | os.PathLike[str] | None) -> tuple[int, int] | None:
    """``(saved, total)`` chunks of the run folder ``run_dir``, or None if it holds no run.

    Read without locking or changing the folder
    (:func:`~cablerobot.analysis.chunk_store.read_run`); used for the resume hint of a failed run.

    Examples
    --------
    >>> saved_chunks("/nonexistent/run") is None
    True
    """
    if run_dir is None:
        return None
    from cablerobot.analysis.chunk_store import read_run

    try:
        manifest, records = read_run(run_dir)
        return len(records), len(manifest["chunks"])
    except (CableRobotError, OSError, KeyError, TypeError, ValueError):
        return None


def _run_failure(exc: BaseException) -> str:
    """What went wrong in a run on the cluster (one phrase)."""
    import asyncio
    import concurrent.futures

    from distributed.client import ClosedClientError
    from distributed.comm.core import CommClosedError

    name = type(exc).__name__
    if name == "KilledWorker":
        return (f"a chunk's task was lost with the workers running it too often, so Dask gave up on it "
                f"({_text(exc)})")
    if isinstance(exc, concurrent.futures.CancelledError | asyncio.CancelledError | ClosedClientError
                  | CommClosedError | TimeoutError):
        reason = getattr(exc, "reason", None)  # FutureCancelledError's, e.g. "scheduler-connection-lost"
        return f"lost the connection to the scheduler ({name}{f': {reason}' if reason else ''})" \
            if isinstance(exc, concurrent.futures.CancelledError) else \
            f"lost the connection to the scheduler ({_text(exc)})"
    return f"a task failed on a worker ({_text(exc)})"


def run_error(address: str, exc: BaseException, run_dir: str | os.PathLike[str] | None = None,
              resume: str | None = None) -> SchedulerError:
    """The one-line :class:`~cablerobot.errors.SchedulerError` for a run on ``address`` that failed.

    Parameters
    ----------
    address : str
    exc : BaseException
        What the run raised.
    run_dir : path, optional
        The run folder: the line says how many chunks are saved there and that ``--resume``
        continues.
    resume : str, optional
        The command that resumes (the CLI's); default a generic hint.

    Returns
    -------
    SchedulerError
        With ``address``, ``run_dir``, ``saved`` and ``total`` set (``saved``/``total`` None
        without a run).
    """
    msg = f"the Dask run on the scheduler at {address!r} failed: {_run_failure(exc)}"
    counts = saved_chunks(run_dir)
    if counts is not None:
        saved, total = counts
        how = (f"resume with: {resume}" if resume else
               "run the same command again with --resume (Python: resume=True) to continue")
        msg += (f"; {saved} of {total} chunks are saved in {run_dir}: {how} (only the {total - saved} "
                f"missing chunks are computed)")
    err = SchedulerError(msg)
    err.address, err.run_dir = address, None if run_dir is None else Path(run_dir)
    err.saved, err.total = (None, None) if counts is None else counts
    err.reason = exc
    return err


@contextlib.contextmanager
def dask_errors(address: str, run_dir: str | os.PathLike[str] | None = None,
                resume: str | None = None) -> Iterator[None]:
    """Within the block, a failure of the run on the cluster is one :func:`run_error` line.

    Passed through unchanged: errors of this package (they are one line already, e.g. the run
    folder's), an ``OSError`` naming a file (the run folder's disk), ``KeyboardInterrupt``
    (Ctrl-C, :class:`~cablerobot.analysis.workspace_run.WorkspaceInterrupted`). Everything else
    (``FutureCancelledError`` of a lost scheduler, ``CommClosedError``, ``KilledWorker``, an
    exception of a task on a worker) becomes a :class:`~cablerobot.errors.SchedulerError`.

    Parameters
    ----------
    address : str
        The scheduler's address (named in the line).
    run_dir : path, optional
        Run folder (the saved chunks are counted for the resume hint).
    resume : str, optional
        The command that resumes (:func:`run_error`).
    """
    try:
        yield
    except CableRobotError:
        raise
    except OSError as exc:
        if exc.filename is not None:
            raise
        raise run_error(address, exc, run_dir, resume) from exc
    except Exception as exc:
        raise run_error(address, exc, run_dir, resume) from exc


def client_address(client: Any) -> str:
    """The scheduler address of a ``distributed.Client`` (for messages), or ``"the Dask cluster"``."""
    try:
        return str(client.scheduler.address)
    except Exception:
        return "the Dask cluster"
