"""A long-lived worker process for hostile-input tests: runs ``drillstring.simulate`` or the
command line on an input and reports the outcome, so that an abort (SIGABRT from a failed
allocation), a hang or a panic in the core ends the worker, not the test process.

The worker runs under an address-space limit (:data:`MEMORY_LIMIT`), so that a huge allocation
fails at once instead of exhausting the machine; it is restarted after it dies or is killed
for exceeding the per-call timeout. Requests and replies are pickled frames on its stdin and
stdout.
"""

from __future__ import annotations

import os
import pickle
import resource
import select
import signal
import struct
import subprocess
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

#: Address space of the worker, bytes (the extension, numpy, pandas and a short run fit).
MEMORY_LIMIT = 3 * 2**30

_WORKER = r"""
import io, os, pickle, struct, sys, tempfile, traceback

out = os.fdopen(os.dup(1), "wb")
inp = os.fdopen(os.dup(0), "rb")
devnull = os.open(os.devnull, os.O_RDWR)
os.dup2(devnull, 0)
os.dup2(devnull, 1)  # stray prints must not corrupt the frames

def send(obj):
    data = pickle.dumps(obj)
    out.write(struct.pack("<Q", len(data)) + data)
    out.flush()

def receive():
    head = inp.read(8)
    if len(head) < 8:
        sys.exit(0)
    (n,) = struct.unpack("<Q", head)
    return pickle.loads(inp.read(n))

import drillstring as ds
from drillstring import cli
from drillstring.errors import ConfigError

def simulate(data):
    try:
        cfg = ds.Config.from_dict(data)
    except ConfigError as exc:
        return {"status": "rejected", "type": type(exc).__name__, "field": exc.field,
                "message": str(exc)[:2000]}
    try:
        res = ds.simulate(cfg)
    except ConfigError as exc:
        return {"status": "rejected", "type": type(exc).__name__, "field": exc.field,
                "message": str(exc)[:2000]}
    except BaseException as exc:
        return {"status": "raised", "type": type(exc).__name__,
                "message": "".join(traceback.format_exception(exc))[-4000:]}
    return {"status": "ran", "failure": res.failure, "n_samples": len(res.t),
            "summary": {k: float(v) for k, v in res.summary.items()}}

def run_cli(argv):
    with tempfile.TemporaryFile() as err_file, tempfile.TemporaryFile() as out_file:
        sys.stdout.flush(); sys.stderr.flush()
        saved = os.dup(2), os.dup(1)
        os.dup2(err_file.fileno(), 2)
        os.dup2(out_file.fileno(), 1)
        sys.stderr = io.TextIOWrapper(os.fdopen(os.dup(2), "wb"), write_through=True)
        sys.stdout = io.TextIOWrapper(os.fdopen(os.dup(1), "wb"), write_through=True)
        try:
            code = cli.main(argv)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 2
        except BaseException as exc:
            traceback.print_exception(exc)
            code = "escaped"
        finally:
            sys.stderr.flush(); sys.stdout.flush()
            sys.stderr.close(); sys.stdout.close()
            os.dup2(saved[0], 2); os.dup2(saved[1], 1)
            os.close(saved[0]); os.close(saved[1])
            sys.stderr, sys.stdout = sys.__stderr__, sys.__stdout__
        err_file.seek(0)
        return {"status": "cli", "code": code, "stderr": err_file.read().decode("utf-8", "replace")}

send("ready")
while True:
    kind, payload = receive()
    send(simulate(payload) if kind == "simulate" else run_cli(payload))
"""


@dataclass
class Outcome:
    """What a call did: ``status`` is ``rejected`` (a ConfigError: ``info`` has ``type``,
    ``field``, ``message``), ``ran`` (``failure``, ``summary``, ``n_samples``), ``raised``
    (another exception or a panic: ``type``, ``message`` with the traceback), ``cli``
    (``code``, ``stderr``), ``died`` (``info["signal"]`` or ``info["code"]``) or
    ``timeout``."""

    status: str
    info: dict[str, Any] = field(default_factory=dict)
    elapsed: float = 0.0


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


class Sandbox:
    """The worker process; :meth:`call` sends one request and waits at most ``timeout`` s."""

    def __init__(self, timeout: float = 20.0) -> None:
        self.timeout = timeout
        self.proc: subprocess.Popen | None = None
        self.restarts = 0

    def _start(self) -> None:
        env = {**os.environ, "RAYON_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
        self.proc = subprocess.Popen(
            [sys.executable, "-c", _WORKER],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            preexec_fn=_limit_memory,
            env=env,
        )
        if self._read(120.0) != "ready":
            raise RuntimeError("the sandbox worker did not start")

    def _read(self, timeout: float) -> Any:
        assert self.proc is not None and self.proc.stdout is not None
        fd = self.proc.stdout.fileno()
        deadline = time.monotonic() + timeout
        data = b""
        need = 8
        header = True
        while len(data) < need:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([fd], [], [], left)[0]:
                raise TimeoutError
            chunk = os.read(fd, need - len(data))
            if not chunk:
                raise EOFError
            data += chunk
            if header and len(data) == 8:
                need = 8 + struct.unpack("<Q", data)[0]
                header = False
        return pickle.loads(data[8:])

    def call(self, kind: str, payload: Any) -> Outcome:
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        assert self.proc is not None and self.proc.stdin is not None
        data = pickle.dumps((kind, payload))
        start = time.monotonic()
        try:
            self.proc.stdin.write(struct.pack("<Q", len(data)) + data)
            self.proc.stdin.flush()
            reply = self._read(self.timeout)
        except TimeoutError:
            self.kill()
            return Outcome("timeout", elapsed=time.monotonic() - start)
        except (EOFError, BrokenPipeError):
            code = self.proc.wait()
            self.proc = None
            self.restarts += 1
            info = {"signal": signal.Signals(-code).name} if code < 0 else {"code": code}
            return Outcome("died", info, elapsed=time.monotonic() - start)
        return Outcome(reply.pop("status"), reply, elapsed=time.monotonic() - start)

    def kill(self) -> None:
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None
            self.restarts += 1

    def close(self) -> None:
        if self.proc is not None:
            assert self.proc.stdin is not None
            self.proc.stdin.close()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            self.proc = None


@contextmanager
def deadline(seconds: int):
    """Raise TimeoutError (instead of hanging) if the block takes longer than ``seconds``."""

    def expired(signum, frame):
        raise TimeoutError(f"no result within {seconds} s")

    old = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
