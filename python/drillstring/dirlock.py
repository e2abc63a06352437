"""An exclusive, advisory lock on an output directory, so that two runs never write one study.

The lock is ``fcntl.flock`` on the file :data:`LOCK_FILE` in the directory: the kernel releases
it when its holder exits, however it exits (SIGKILL included), so there is no stale lock to
clean up. The holder writes its process id, host and start time into the file; a refused run
names them. The lock is advisory (it binds drillstring runs, not other programs) and, on a
network file system, only as reliable as that file system's ``flock``. On a platform without
``fcntl`` (Windows) there is no lock and a warning says so.
"""

from __future__ import annotations

import contextlib
import datetime
import os
import socket
import warnings
from collections.abc import Iterator
from pathlib import Path

from .errors import StudyError, shorten

__all__ = ["LOCK_FILE", "exclusive", "pid_alive"]

#: Name of the lock file inside a locked directory.
LOCK_FILE = ".drillstring.lock"


def pid_alive(pid: int) -> bool:
    """Whether a process with id ``pid`` exists on this host."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, owned by someone else
        return True
    except (OverflowError, ValueError):
        return False
    return True


@contextlib.contextmanager
def exclusive(directory: str | Path) -> Iterator[None]:
    """Hold the lock of ``directory`` (which must exist) for the ``with`` block.

    Raises :class:`StudyError` at once, without waiting, if another process holds it; the
    message names the directory and the holder.
    """
    directory = Path(directory)
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        warnings.warn(
            f"no fcntl on this platform: {directory} is not locked against a second writer",
            stacklevel=3,
        )
        yield
        return
    path = directory / LOCK_FILE
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    except OSError as exc:
        raise StudyError(f"cannot lock {shorten(str(directory))}: {exc.strerror or exc}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode("utf-8", "replace").strip() or "unknown"
            raise StudyError(
                f"{shorten(str(directory))} is in use by another drillstring run"
                f" ({shorten(holder)}); wait for it to finish or use another output directory"
            ) from None
        started = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()}, since {started}\n".encode(), 0)
        yield
    finally:
        os.close(fd)  # releases the lock
