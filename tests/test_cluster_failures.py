"""A Dask cluster that fails cleanly (issue 20): deadlines, one-line errors, TLS, a scheduler lost mid-run.

Every failure of ``cablerobot workspace --scheduler ...`` is one line ``cablerobot: error: ...`` naming the
address, exit code 2, no traceback, no ``Exception ignored in ... __del__`` at exit (checked on the stderr
of a real subprocess), within ``--timeout`` + 2 s of the connection attempt. A local TLS cluster with a
self-signed certificate (made by ``openssl``) gives the same arrays as a local run; a scheduler killed
mid-run leaves a line with the saved chunks and the command that resumes, and ``--resume`` completes.
"""

from __future__ import annotations

import http.server
import json
import os
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import cablerobot.cli.workspace as ws_cli
from cablerobot.analysis.cluster import connect_scheduler, read_scheduler_file, scheduler_security
from cablerobot.cli.main import main
from cablerobot.errors import SchedulerError

distributed = pytest.importorskip("distributed")

# 2 orientations x 27 positions = 54 poses, 11 chunks of 5 (the last one of 4)
ARGS = ["copacabana", "--grid", "-0.4", "1.6", "3", "-0.4", "0.4", "3", "0.5", "1.7", "3", "--orientations",
        "0,0,0", "0,0,10", "--degrees", "--eta", "0.2", "0.8", "--chunk", "5", "--no-figures", "--no-mesh",
        "--no-progress"]
CHUNKS = 11
CLI = [sys.executable, "-m", "cablerobot.cli.main", "workspace"]
#: the slack the issue allows over --timeout
SLACK = 2.0


def _one_error_line(err: str, *needles: str) -> str:
    assert "Traceback" not in err and "Exception ignored" not in err, err
    assert "MemoryError" not in err and "EiB" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cablerobot: error: "), err
    for n in needles:
        assert n in lines[0], (n, err)
    return lines[0]


def _cli(*argv: str, env: dict | None = None, timeout: float = 60) -> tuple[int, str, str, float]:
    """The CLI in a subprocess: (exit code, stdout, stderr, seconds)."""
    t0 = time.monotonic()
    proc = subprocess.run([*CLI, *argv], capture_output=True, text=True, timeout=timeout,
                          env=None if env is None else {**os.environ, **env})
    return proc.returncode, proc.stdout, proc.stderr, time.monotonic() - t0


def _main(capsys, *argv: str) -> tuple[int, str, str, float]:
    """The CLI in this process (its start-up paid already): (exit code, stdout, stderr, seconds)."""
    t0 = time.monotonic()
    rc = main(["workspace", *argv])
    dt = time.monotonic() - t0
    out, err = capsys.readouterr()
    return rc, out, err, dt


@pytest.fixture(scope="module")
def startup(tmp_path_factory) -> float:
    """Seconds the CLI subprocess needs up to the connection attempt (a protocol refused before it)."""
    rc, _, err, dt = _cli(*ARGS, "--scheduler", "foo://127.0.0.1:1", "--out",
                          str(tmp_path_factory.mktemp("startup") / "ws"))
    assert rc == 2, err
    _one_error_line(err, "foo://127.0.0.1:1", "protocol foo://")
    return dt


class _Server:
    """A TCP server in a thread: ``mode`` "silent" accepts and never answers, "http-reply" answers any
    connection with an HTTP error at once (as a web server that greets would)."""

    def __init__(self, mode: str) -> None:
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.mode, self.conns, self.stop = mode, [], False
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        self.sock.settimeout(0.2)
        while not self.stop:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            if self.mode == "http-reply":
                conn.sendall(b"HTTP/1.0 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
                conn.close()
            else:
                self.conns.append(conn)  # held open, never read, never written

    def close(self) -> None:
        self.stop = True
        self.thread.join(2)
        for c in self.conns:
            c.close()
        self.sock.close()


@pytest.fixture
def silent_server():
    s = _Server("silent")
    yield s
    s.close()


def test_silent_server_fails_within_the_timeout(silent_server, startup, capsys, tmp_path):
    address = f"tcp://127.0.0.1:{silent_server.port}"
    # a real process (first: a hang ends at the subprocess timeout): one line, nothing at exit
    # (Client.__del__), no extra seconds over its start-up
    rc, _, err, dt = _cli(*ARGS, "--scheduler", address, "--timeout", "3", "--out", str(tmp_path / "b"))
    assert rc == 2, err
    _one_error_line(err, address, "no answer")
    assert dt <= startup + 3 + SLACK, (dt, startup)
    # in this process: the time of the connection attempt itself
    rc, _, err, dt = _main(capsys, *ARGS, "--scheduler", address, "--timeout", "3", "--out",
                           str(tmp_path / "a"))
    assert rc == 2, err
    line = _one_error_line(err, address, "no answer", "3 s")
    assert 2.5 <= dt <= 3 + SLACK, (dt, line)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_http_server_is_not_a_scheduler(capsys, startup, tmp_path):
    """``http.server`` (waits for a request line: a silent server to Dask) and a server that answers with
    an HTTP reply (read as Dask's frame header it announced exabytes: the old ``MemoryError``)."""
    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):  # not into this test's stderr
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        address = f"tcp://127.0.0.1:{server.server_address[1]}"
        rc, _, err, dt = _cli(*ARGS, "--scheduler", address, "--timeout", "2", "--out", str(tmp_path / "a"))
        assert rc == 2, err
        _one_error_line(err, address)
        assert dt <= startup + 2 + SLACK, (dt, startup)
    finally:
        server.shutdown()
        server.server_close()
    replying = _Server("http-reply")
    try:
        address = f"tcp://127.0.0.1:{replying.port}"
        rc, _, err, dt = _main(capsys, *ARGS, "--scheduler", address, "--timeout", "5", "--out",
                               str(tmp_path / "b"))
        assert rc == 2, err
        _one_error_line(err, address, "not a Dask scheduler")
        assert dt < 5, dt  # it answered: no need to wait for the deadline
    finally:
        replying.close()


def test_ucx_without_ucx_is_one_line(tmp_path):
    rc, _, err, _ = _cli(*ARGS, "--scheduler", "ucx://127.0.0.1:1", "--timeout", "3", "--out",
                         str(tmp_path / "a"))
    assert rc == 2, err
    _one_error_line(err, "ucx://127.0.0.1:1", "protocol ucx://")


def test_unreachable_names_the_reason(capsys, tmp_path):
    # a port nobody listens on, below the ephemeral range (a retried connect to a free ephemeral port
    # can connect to itself, TCP's simultaneous open)
    port = 9
    with socket.socket() as s:
        if s.connect_ex(("127.0.0.1", port)) == 0:
            pytest.skip(f"something listens on port {port}")
    address = f"tcp://127.0.0.1:{port}"
    rc, _, err, dt = _main(capsys, *ARGS, "--scheduler", address, "--timeout", "1.5", "--out", str(tmp_path))
    assert rc == 2 and dt <= 1.5 + SLACK, (dt, err)
    _one_error_line(err, address, "cannot reach", "1.5 s")  # the reason: refused, or attempts timed out


@pytest.mark.parametrize("extra, needles", [
    (["--scheduler", "tls://127.0.0.1:1"], ["tls://127.0.0.1:1", "--tls-ca-file", "--tls-cert"]),
    (["--scheduler", "tcp://127.0.0.1:1", "--tls-ca-file", "ca.pem", "--tls-cert", "c.pem"], ["need a tls://"]),
    (["--scheduler", "tls://127.0.0.1:1", "--tls-cert", "c.pem"], ["--tls-ca-file"]),
    (["--scheduler", "tls://127.0.0.1:1", "--tls-ca-file", "nope-ca.pem", "--tls-cert", "nope-c.pem"],
     ["--tls-ca-file nope-ca.pem: no such file"]),
    (["--scheduler-file", "nope-scheduler.json"], ["--scheduler-file nope-scheduler.json: no such file"]),
    (["--tls-ca-file", "ca.pem", "--tls-cert", "c.pem"], ["need --scheduler"]),
])
def test_bad_cluster_options_are_one_line(capsys, tmp_path, monkeypatch, extra, needles):
    monkeypatch.chdir(tmp_path)
    rc, _, err, dt = _main(capsys, *ARGS, *extra, "--out", "ws")
    assert rc == 2 and dt < 5, (dt, err)
    _one_error_line(err, *needles)


def test_scheduler_file_and_config_errors(tmp_path, monkeypatch):
    f = tmp_path / "scheduler.json"
    f.write_text("{not json")
    with pytest.raises(SchedulerError, match="not a Dask scheduler file"):
        read_scheduler_file(f)
    f.write_text(json.dumps({"address": "tcp://127.0.0.1:8786"}))
    assert read_scheduler_file(f) == "tcp://127.0.0.1:8786"
    assert scheduler_security("tcp://127.0.0.1:8786") is None
    import dask

    with dask.config.set({"distributed.comm.tls.ca-file": str(tmp_path / "missing-ca.pem"),
                          "distributed.comm.tls.client.cert": str(tmp_path / "missing.pem")}):
        with pytest.raises(SchedulerError, match=r"tls\.ca-file: .*missing-ca\.pem: no such"):
            connect_scheduler("tls://127.0.0.1:1", timeout=1)
    with pytest.raises(ValueError, match="one of them"):
        connect_scheduler()


# ---- a local TLS cluster with a self-signed certificate ----

@pytest.fixture(scope="module")
def certificate(tmp_path_factory) -> tuple[Path, Path]:
    """A self-signed certificate (its own CA) and its key, for scheduler, worker and client."""
    if shutil.which("openssl") is None:
        pytest.skip("openssl is needed to make a test certificate")
    d = tmp_path_factory.mktemp("tls")
    cert, key = d / "cert.pem", d / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out",
                    str(cert), "-days", "2", "-subj", "/CN=localhost"], check=True, capture_output=True,
                   timeout=60)
    return cert, key


@pytest.fixture(scope="module")
def local_reference(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ref") / "ws"
    assert main(["workspace", *ARGS, "--out", str(out)]) == 0
    return out


def _same_arrays(a: Path, b: Path) -> None:
    with np.load(a / "workspace.npz") as za, np.load(b / "workspace.npz") as zb:
        assert sorted(za.files) == sorted(zb.files)
        for k in za.files:
            x, y = za[k], zb[k]
            assert x.dtype == y.dtype and x.shape == y.shape, k
            assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), k


def test_tls_cluster_gives_the_local_result(certificate, local_reference, tmp_path, capsys):
    from distributed.security import Security

    cert, key = (str(p) for p in certificate)
    sec = Security(tls_ca_file=cert, tls_scheduler_cert=cert, tls_scheduler_key=key, tls_worker_cert=cert,
                   tls_worker_key=key, tls_client_cert=cert, tls_client_key=key, require_encryption=True)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tls://",
                                  security=sec, dashboard_address=None, host="127.0.0.1") as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tls://")
        out = tmp_path / "ws"
        rc, text, err, _ = _main(capsys, *ARGS, "--scheduler", address, "--tls-ca-file", cert, "--tls-cert",
                                 cert, "--tls-key", key, "--timeout", "10", "--out", str(out))
        assert rc == 0, err
        assert f"scheduler {address}" in text
        _same_arrays(local_reference, out)
        # the same scheduler without certificates or as tcp://: one line each, no "TLS expects a ssl_context"
        rc, _, err, _ = _main(capsys, *ARGS, "--scheduler", address, "--out", str(tmp_path / "b"))
        assert rc == 2, err
        _one_error_line(err, address, "--tls-ca-file")
        plain = address.replace("tls://", "tcp://")
        rc, _, err, dt = _main(capsys, *ARGS, "--scheduler", plain, "--timeout", "3", "--out",
                               str(tmp_path / "c"))
        assert rc == 2 and dt <= 3 + SLACK, (dt, err)
        _one_error_line(err, plain)


# ---- a scheduler killed mid-run ----

def _wait_for_scheduler_file(path: Path, timeout: float = 30.0) -> str:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            address = json.loads(path.read_text()).get("address")
            if address:
                return address
        except (OSError, ValueError):
            pass
        time.sleep(0.05)
    raise TimeoutError(f"no scheduler address in {path} after {timeout} s")


def _dask(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "dask", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)


def _kill(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(10)


def test_scheduler_killed_mid_run_then_resume(local_reference, tmp_path, capsys):
    sched_file = tmp_path / "scheduler.json"
    scheduler = _dask("scheduler", "--scheduler-file", str(sched_file), "--host", "127.0.0.1", "--port", "0",
                      "--no-dashboard")
    worker = None
    try:
        address = _wait_for_scheduler_file(sched_file)
        worker = _dask("worker", "--scheduler-file", str(sched_file), "--nthreads", "1", "--no-nanny",
                       "--no-dashboard")
        out = tmp_path / "ws"
        cli = subprocess.Popen([*CLI, *ARGS, "--scheduler-file", str(sched_file), "--timeout", "5", "--out",
                                str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env={**os.environ, ws_cli.CHUNK_DELAY_ENV: "0.4"})
        log = out / "run" / "chunks.jsonl"
        end = time.monotonic() + 90
        while time.monotonic() < end and cli.poll() is None:
            if log.is_file() and log.read_text().count("\n") >= 2:
                break
            time.sleep(0.05)
        assert cli.poll() is None, cli.communicate()
        os.killpg(scheduler.pid, signal.SIGKILL)
        t0 = time.monotonic()
        _, err = cli.communicate(timeout=60)
        dt = time.monotonic() - t0
    finally:
        _kill(scheduler)
        if worker is not None:
            _kill(worker)
    assert cli.returncode == 2, err
    line = _one_error_line(err, address, f"of {CHUNKS} chunks are saved in", "--resume")
    assert dt < 5 + SLACK + 3, dt  # the lost scheduler is noticed at once; the close is short
    saved = int(line.split("; ")[-1].split(" of ")[0])
    assert 2 <= saved < CHUNKS and saved == len(log.read_text().splitlines())
    cmd = shlex.split(line.split("resume with: ")[1].split(" (only the")[0])
    assert cmd[:2] == ["cablerobot", "workspace"] and cmd[-1] == "--resume"
    i = cmd.index("--scheduler-file")  # the scheduler is gone: resume on local threads
    del cmd[i:i + 2]
    rc, text, err, _ = _main(capsys, *cmd[2:])
    assert rc == 0, err
    assert f"{saved} reused" in text
    _same_arrays(local_reference, out)
