"""Where independent chunks of work run: this process, a process pool, or Dask.

`--executor local` (default), `processes[:N]`, `dask[:ADDRESS]` (no address: a
LocalCluster on loopback). A task is `fn(shared, chunk)`: the large shared input
(the test set's evidence) goes to each worker once, the chunks carry only ids. Every
random draw depends on trial or contour ids alone, so results are identical on every
executor for the same seed and chunking.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import Any

from tactcli.errors import UsageError

_SHARED: Any = None  # a process-pool worker's copy of the shared input


def _init_worker(shared: Any) -> None:
    global _SHARED
    _SHARED = shared


def _call_with_shared(fn: Callable[[Any, Any], Any], chunk: Any) -> Any:
    return fn(_SHARED, chunk)


class Executor(ABC):
    name = "executor"

    @abstractmethod
    def map(
        self,
        fn: Callable[[Any, Any], Any],
        shared: Any,
        chunks: Sequence[Any],
        on_result: Callable[[int, Any], None] | None = None,
    ) -> list[Any]:
        """fn(shared, chunk) for every chunk, results in chunk order; on_result(i, result)
        as each ends (progress, checkpoints)."""

    def close(self) -> None:
        return None

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class LocalExecutor(Executor):
    name = "local"

    def map(self, fn, shared, chunks, on_result=None):  # type: ignore[no-untyped-def]
        out = []
        for i, c in enumerate(chunks):
            out.append(fn(shared, c))
            if on_result:
                on_result(i, out[-1])
        return out


class ProcessExecutor(Executor):
    name = "processes"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers

    def map(self, fn, shared, chunks, on_result=None):  # type: ignore[no-untyped-def]
        with cf.ProcessPoolExecutor(
            self.workers, initializer=_init_worker, initargs=(shared,)
        ) as pool:
            futures = {pool.submit(_call_with_shared, fn, c): i for i, c in enumerate(chunks)}
            out: list[Any] = [None] * len(chunks)
            try:
                for f in cf.as_completed(futures):
                    out[futures[f]] = f.result()
                    if on_result:
                        on_result(futures[f], out[futures[f]])
            except BaseException:
                for f in futures:
                    f.cancel()
                raise
        return out


#: How long a dask scheduler named by address is given to answer, s.
DASK_CONNECT_S = 3.0
#: The port a dask scheduler listens on unless its address names another.
DASK_PORT = 8786


class DaskExecutor(Executor):
    """dask.distributed: a LocalCluster on loopback, or the scheduler at `address`.

    The shared input is scattered once (broadcast to the workers); a lost worker's
    tasks are re-run by Dask; Ctrl-C cancels what has not finished.
    """

    name = "dask"

    def __init__(self, address: str | None = None, workers: int = 2) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError as e:
            raise UsageError(
                "--executor dask needs the dask extra: pip install "
                "'tactcli[dask]' (dask and distributed)"
            ) from e
        self.cluster = None
        self._scattered: tuple[Any, Any] | None = None
        if address:
            try:
                self.client = Client(address, timeout=f"{DASK_CONNECT_S:g}s")
            except (OSError, TimeoutError) as e:
                raise _unreachable(address, e.__class__.__name__) from e
        else:
            self.cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address="127.0.0.1:0",
            )
            self.client = Client(self.cluster)

    def map(self, fn, shared, chunks, on_result=None):  # type: ignore[no-untyped-def]
        from distributed import as_completed

        # Scattered once per shared object and kept: a second map over the same input
        # (evaluate's passive then active trials) reuses it.
        if self._scattered is None or self._scattered[0] is not shared:
            self._scattered = (shared, self.client.scatter(shared, broadcast=True, hash=False))
        shared_f = self._scattered[1]
        futures = [self.client.submit(fn, shared_f, c, pure=False) for c in chunks]
        index = {f.key: i for i, f in enumerate(futures)}
        out: list[Any] = [None] * len(chunks)
        try:
            for f in as_completed(futures):
                out[index[f.key]] = f.result()
                if on_result:
                    on_result(index[f.key], out[index[f.key]])
        except BaseException:
            self.client.cancel(futures)
            raise
        return out

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


#: Worker processes a run may start for each core: more only queue for the cores, and an
#: unbounded count (processes:100000) would fork until the machine gives way.
PROCESSES_PER_CORE = 4


def max_processes() -> int:
    """The most worker processes a run may start on this machine."""
    return PROCESSES_PER_CORE * (os.cpu_count() or 1)


def check_workers(n: int, what: str) -> None:
    """Refuse a worker count past `max_processes()` in one line naming the bound."""
    if n > max_processes():
        cores = os.cpu_count() or 1
        raise UsageError(
            f"{what} {n} is more worker processes than this machine runs usefully "
            f"({PROCESSES_PER_CORE} a core, {cores} cores); give {max_processes()} or fewer"
        )


def check_spec(spec: str) -> tuple[str, str]:
    """Check an --executor value without starting anything: its kind and argument."""
    kind, _, arg = spec.partition(":")
    if kind == "local" and not arg:
        return kind, arg
    if kind == "processes":
        try:
            n = int(arg) if arg else None
        except ValueError:
            raise UsageError(f"--executor {spec}: give processes:N with N a number") from None
        if n is not None and n < 1:
            raise UsageError("--executor processes:N needs N >= 1")
        if n is not None:
            check_workers(n, "--executor processes:N: N")
        return kind, arg
    if kind == "dask":
        if arg:
            _check_reachable(arg)
        return kind, arg
    raise UsageError(f"unknown --executor {spec!r}; use local, processes[:N] or dask[:ADDRESS]")


def _unreachable(address: str, why: str) -> UsageError:
    return UsageError(
        f"cannot reach the dask scheduler at {address} within {DASK_CONNECT_S:g} s ({why}); "
        "start it there, or use --executor dask (a local cluster) or processes:N"
    )


def _check_reachable(address: str) -> None:
    """A scheduler named by a TCP address answers a connection, checked before any data is
    loaded: a refused or unreachable address is one line at once, not after the load."""
    import socket
    from urllib.parse import urlsplit

    url = urlsplit(address if "://" in address else f"tcp://{address}")
    if url.scheme not in ("tcp", "tls"):
        return  # another transport: the client says when it connects
    try:
        host, port = url.hostname, url.port
    except ValueError:
        host, port = None, None
    if not host:
        raise UsageError(f"--executor dask:{address}: give the scheduler as tcp://HOST:PORT")
    port = DASK_PORT if port is None else port
    try:
        socket.create_connection((host, port), timeout=DASK_CONNECT_S).close()
    except OSError as e:
        raise _unreachable(address, e.strerror or e.__class__.__name__) from e


def parse(spec: str) -> Executor:
    """'local', 'processes[:N]' or 'dask[:ADDRESS]'."""
    kind, arg = check_spec(spec)
    if kind == "local":
        return LocalExecutor()
    if kind == "processes":
        return ProcessExecutor(int(arg) if arg else None)
    return DaskExecutor(arg or None)
