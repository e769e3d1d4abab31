"""The stage launcher: one process that has loaded tactcli's stages once forks each stage.

A study runs 60-odd stages. A fresh `python -m tactcli` spends 1-2 s of each on imports
(numpy, h5py, numba and its registries, matplotlib) and on loading its kernels from
numba's cache before the stage does any work. The launcher does that once, then forks
a child for every stage it is sent. The child is the stage's own process, as a fresh
one would be: its own pid, its standard streams on the pipeline's pipes, SIGINT and
SIGTERM as the pipeline had them, tactcli's command line run from the top and the interpreter
left as a fresh one leaves it, with its exit code.

`Launcher` is the pipeline's side, `serve` the launcher's. They talk over a Unix socket
pair: the pipeline sends a stage's argv with three descriptors (a socket of its own for
the answer, the stage's stdout and stderr); the launcher answers on that socket with
`pid N` as the child starts and `exit CODE` once it ends. Linux only (it waits on pidfds);
`available()` says whether this machine can, and the pipeline starts each stage fresh
where it cannot or where `--start fresh` asks for it.
"""

from __future__ import annotations

import atexit
import contextlib
import gc
import importlib
import json
import os
import selectors
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import traceback
from pathlib import Path
from typing import IO, Any

#: What a study's stages import, loaded before the first fork (a module that does not
#: import here is left for the stage to import itself).
PRELOAD = (
    "tactcli.collect.run",
    "tactcli.train.run",
    "tactcli.evaluate.run",
    "tactcli.explore.run",
    "tactcli.explore.sweep",
    "tactcli.explore.benchmark",
    "tactcli.explore.compiled",
    "tactcli.explore.fpu",
    "tactcli.pipeline.report",
    "tactcli.plot.figures",
    "tactcli.plot.animate",
)
#: The commands whose modules a stage may run (`tactcli.cli.COMMANDS`'s keys).
COMMANDS = ("collect", "train", "evaluate", "explore", "benchmark", "plot", "info", "sim")
#: How long the launcher may take to load before the pipeline starts stages fresh, s.
READY_S = 120.0
MESSAGE_BYTES = 1 << 20  # a stage's argv, as JSON


def available() -> bool:
    """Whether stages can be forked here: fork, pidfds and descriptor passing."""
    return (
        sys.platform == "linux"
        and hasattr(os, "fork")
        and hasattr(os, "pidfd_open")
        and hasattr(socket, "send_fds")
    )


def preload() -> int:
    """Import what the stages import and load every cached kernel; how many kernels."""
    from tactcli.cli import load_command

    for name in COMMANDS:  # each a tactcli command (tests/test_launcher.py holds it so)
        with contextlib.suppress(Exception):
            load_command(name)
    for module in PRELOAD:
        with contextlib.suppress(ImportError):
            importlib.import_module(module)
    from tactcli import jit

    return jit.preload_cached()


# -- the launcher's side ------------------------------------------------------------------


def serve(fd: int) -> list[str] | None:
    """Load, say `ready`, then fork a child per stage until the pipeline closes the
    socket (None). In a child it returns that stage's argv, with the launcher's
    descriptors closed and its streams and signals set as a fresh process has them."""
    # A Ctrl-C is the stages' and the pipeline's. What the launcher was started with is
    # what each stage gets back (ignored, where a shell started the pipeline so).
    given = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    ctl = socket.socket(fileno=fd)
    preload()
    gc.freeze()  # what is loaded is never collected: a child's GC leaves those pages shared
    ctl.send(b"ready")
    sel = selectors.DefaultSelector()
    sel.register(ctl, selectors.EVENT_READ, None)
    running: dict[int, tuple[int, socket.socket]] = {}  # pidfd -> (pid, answer socket)
    while True:
        for key, _ in sel.select():
            if key.data is None:
                msg, fds, _flags, _addr = socket.recv_fds(ctl, MESSAGE_BYTES, 3)
                if not msg:  # the pipeline has ended (or died): so does the launcher
                    return None
                answer = socket.socket(fileno=fds[0])
                pid = os.fork()
                if pid == 0:
                    for pidfd, (_, other) in running.items():
                        os.close(pidfd)
                        other.close()
                    sel.close()
                    ctl.close()
                    answer.close()
                    return _become_stage(json.loads(msg), fds[1], fds[2], given)
                os.close(fds[1])
                os.close(fds[2])
                with contextlib.suppress(OSError):
                    answer.sendall(f"pid {pid}\n".encode())
                pidfd = os.pidfd_open(pid)
                running[pidfd] = (pid, answer)
                sel.register(pidfd, selectors.EVENT_READ, pid)
            else:
                pidfd = int(key.fd)
                pid, answer = running.pop(pidfd)
                sel.unregister(pidfd)
                os.close(pidfd)
                _, status = os.waitpid(pid, 0)
                with contextlib.suppress(OSError):
                    answer.sendall(f"exit {os.waitstatus_to_exitcode(status)}\n".encode())
                answer.close()


def _become_stage(
    argv: list[str], out: int, err: int, given: dict[signal.Signals, Any]
) -> list[str]:
    """The forked child's streams and signals as `python -m tactcli`'s would be."""
    sys.stdout.flush()
    sys.stderr.flush()
    os.dup2(out, 1)
    os.dup2(err, 2)
    os.close(out)
    os.close(err)
    for sig, handler in given.items():
        signal.signal(sig, handler)
    with contextlib.suppress(OSError):  # `top` and `ps -o comm` name the stage, not us
        Path("/proc/self/comm").write_text(f"tactcli {argv[0] if argv else ''}"[:15])
    import tactcli

    return [str(Path(tactcli.__file__).parent / "__main__.py"), *argv]


def main() -> None:
    """`python -m tactcli.pipeline.launcher FD`: serve, and in a child run its stage."""
    argv = serve(int(sys.argv[1]))
    if argv is None:
        return
    sys.argv = argv
    from tactcli.cli import main as cli

    code: int = 1
    try:
        cli()
        code = 0
    except SystemExit as e:  # as the interpreter reads it: None 0, a number, else text and 1
        if e.code is None or isinstance(e.code, int):
            code = e.code or 0
        else:
            print(e.code, file=sys.stderr)
    except KeyboardInterrupt:
        traceback.print_exc()
        code = -signal.SIGINT  # as Python ends on an uncaught Ctrl-C: killed by SIGINT
    except BaseException:  # what the interpreter would print
        traceback.print_exc()
    finally:
        _exit(code)


def _exit(code: int) -> None:
    """End the child as the interpreter ends a process (its threads joined, atexit run,
    streams flushed), then at once: tearing down the modules the launcher loaded would
    copy every page of them into the child first (copy on write), ~1 s a stage. As
    multiprocessing ends a forked worker."""
    shutdown = getattr(threading, "_shutdown", None)
    if shutdown is not None:
        shutdown()  # non-daemon threads, and concurrent.futures' exit hooks
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    if code < 0:
        signal.signal(-code, signal.SIG_DFL)
        os.kill(os.getpid(), -code)
    os._exit(code & 0xFF)


# -- the pipeline's side ------------------------------------------------------------------


class Launcher:
    """The pipeline's handle on a launcher process: `start` one stage in a fork of it."""

    def __init__(self, env: dict[str, str]) -> None:
        self._ctl, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        # its own errors, read if it fails to load; closed in `close`
        self._log: IO[bytes] = tempfile.TemporaryFile()  # noqa: SIM115
        self._send = threading.Lock()
        self._ready = threading.Event()
        self.failed: str | None = None
        with theirs:
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "tactcli.pipeline.launcher", str(theirs.fileno())],
                pass_fds=[theirs.fileno()],
                env=env,
                stdout=subprocess.DEVNULL,  # the stages' streams are theirs; stdin is shared
                stderr=self._log,
            )
        threading.Thread(target=self._await_ready, daemon=True).start()

    def _await_ready(self) -> None:
        why = "it ended while loading"
        try:
            self._ctl.settimeout(READY_S)
            word = self._ctl.recv(16)
            self._ctl.settimeout(None)
        except OSError as e:  # a timeout, or closed by `close` while it loaded
            word, why = b"", str(e) or "it did not answer"
        if word != b"ready":
            with contextlib.suppress(OSError, ValueError):
                self._log.seek(0)
                tail = self._log.read().decode(errors="replace").strip().splitlines()[-1:]
                why = f"{why}: {tail[0]}" if tail else why
            self.failed = why
        self._ready.set()

    def ready(self) -> bool:
        """Wait until it has loaded; False if it did not (`failed` says why)."""
        self._ready.wait()
        return self.failed is None

    def start(self, argv: list[str]) -> Stage:
        """Fork a child running `tactcli ARGV`; its streams are the returned stage's."""
        mine, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
        out_r, out_w = os.pipe()
        err_r, err_w = os.pipe()
        try:
            with self._send:
                socket.send_fds(
                    self._ctl, [json.dumps(argv).encode()], [theirs.fileno(), out_w, err_w]
                )
        except OSError:
            mine.close()
            os.close(out_r)
            os.close(err_r)
            raise
        finally:
            theirs.close()
            os.close(out_w)
            os.close(err_w)
        return Stage(mine, os.fdopen(out_r), os.fdopen(err_r))

    def close(self) -> None:
        """End the launcher (it exits once the socket closes; one still loading is
        stopped) and reap it."""
        if not self._ready.is_set():
            self._proc.kill()
        self._ready.wait()
        self._ctl.close()
        try:
            self._proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        self._log.close()


class LauncherGone(OSError):
    """The launcher ended (killed from outside) while a stage it forked ran."""


class Stage:
    """One forked stage, as the pipeline sees a `subprocess.Popen`: its text streams,
    `wait()` for its exit code and `terminate()`."""

    def __init__(self, answer: socket.socket, stdout: IO[str], stderr: IO[str]) -> None:
        self._answer = answer.makefile("r")
        answer.close()
        self.stdout, self.stderr = stdout, stderr
        self.returncode: int | None = None
        word, _, pid = self._answer.readline().partition(" ")
        if word != "pid":
            for stream in (self._answer, stdout, stderr):
                stream.close()
            raise OSError("the stage launcher ended before the stage started")
        self.pid = int(pid)

    def wait(self) -> int:
        if self.returncode is None:
            word, _, code = self._answer.readline().partition(" ")
            if word != "exit":
                self._answer.close()
                raise LauncherGone(
                    f"the stage launcher ended while the stage ran (process {self.pid}); "
                    "run the pipeline again (or with --start fresh)"
                )
            self.returncode = int(code)
            self._answer.close()
        return self.returncode

    def poll(self) -> int | None:
        return self.returncode

    def terminate(self) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.kill(self.pid, signal.SIGTERM)


if __name__ == "__main__":
    main()
