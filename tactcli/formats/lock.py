"""One writer per output: an exclusive lock on `OUT.lock`, held while a run writes OUT.

Taken before anything is created or truncated (a `.partial` above all), so a second
run on the same output, with --force or --resume or neither, is refused with the
first one's process id instead of truncating its work. Readers ask `writer_of`.
The lock is the kernel's (flock): it goes with the process, so a kill -9 leaves no
stale lock, only a lock file that the next writer takes over.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

from tactcli.errors import UsageError


def lock_path(out: str | Path) -> Path:
    p = Path(out)
    return p.with_name(p.name + ".lock")


def _pid(path: Path) -> str:
    with contextlib.suppress(OSError, ValueError):
        return str(int(path.read_text().strip()))
    return "unknown"


def _being_written(path: str | Path, pid: str) -> UsageError:
    return UsageError(
        f"{path} is being written by process {pid}; wait for it to finish "
        "or stop it, then run again"
    )


def refuse_if_written(path: str | Path) -> None:
    """One line if another process is writing `path` (an output or its .partial): checked
    before any other verdict on its files, by writers and readers alike."""
    pid = writer_of(path)
    if pid is not None:
        raise _being_written(path, pid)


@contextlib.contextmanager
def writing(out: str | Path, busy: str | None = None) -> Iterator[None]:
    """Hold `out`'s lock for the block, or refuse at once if another process holds it
    (with `busy`, its `{pid}` filled in, as the line instead of the default)."""
    path = lock_path(out)
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            if busy is not None:
                raise UsageError(busy.format(pid=_pid(path))) from None
            raise _being_written(out, _pid(path)) from None
        # The holder before us may have removed the file after we opened it: then we hold
        # a lock on a file nobody else can see, and must take the one on disk instead.
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path)
        os.close(fd)


def writer_of(path: str | Path) -> str | None:
    """The process id writing `path` (an output or its `.partial`), or None."""
    p = Path(path)
    out = p.with_name(p.name.removesuffix(".partial"))
    lock = lock_path(out)
    if not lock.exists():
        return None
    try:
        fd = os.open(lock, os.O_RDONLY)
    except FileNotFoundError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return _pid(lock)
    finally:
        os.close(fd)
    return None
