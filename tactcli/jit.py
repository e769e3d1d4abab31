"""Compiled functions that cost nothing until one runs.

`njit` is numba's decorator, deferred: a module that defines compiled functions imports
no numba (about a second with its registries), so `tactcli --help`, `--version`, the
option checks and every command that does not compute start at once. The first call of
any compiled function imports numba (without the scipy.linalg its BLAS probe would
load) and turns every deferred function into its dispatcher, in its own module and
wherever it was imported by name, so a compiled caller finds compiled callees as numba
requires. `.py_func` is the plain function, without numba.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable
from typing import Any, Generic, ParamSpec, Protocol, TypeVar

P = ParamSpec("P")
R = TypeVar("R")
T = TypeVar("T")


class Compiled(Protocol, Generic[P, R]):
    """What `njit` gives: the function, callable as before, and its plain form."""

    py_func: Callable[P, R]

    def __call__(self, *args: P.args, **kwargs: P.kwargs) -> R: ...


_pending: list[Deferred] = []
_dispatchers: list[Any] = []  # every dispatcher made so far (`preload_cached`)
_lock = threading.Lock()
_ready = False


class Deferred:
    """A function numba compiles once anything compiled is first called."""

    def __init__(self, fn: Callable[..., Any], options: dict[str, Any]) -> None:
        self.py_func = fn
        self.options = options
        self.dispatcher: Any = None
        self.__name__ = fn.__name__
        self.__qualname__ = fn.__qualname__
        self.__doc__ = fn.__doc__
        self.__module__ = fn.__module__
        self.__wrapped__ = fn

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return ready(self)(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:  # the dispatcher's own attributes
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(ready(self), name)

    def __repr__(self) -> str:
        return f"<deferred compiled function {self.__module__}.{self.__qualname__}>"

    def __reduce__(self) -> tuple[Any, tuple[str, str]]:  # pickled by name, as a function
        return _by_name, (self.__module__, self.__qualname__)


def _by_name(module: str, qualname: str) -> Any:
    """The module's own object of that name (its dispatcher once numba has loaded)."""
    import importlib

    obj: Any = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj


def njit(**options: Any) -> Callable[[Callable[P, T]], Compiled[P, T]]:
    """`numba.njit(**options)`, deferred until a compiled function first runs."""

    def wrap(fn: Callable[P, T]) -> Compiled[P, T]:
        if _ready:
            import numba

            return numba.njit(**options)(fn)  # type: ignore[no-any-return]
        d = Deferred(fn, options)
        _pending.append(d)
        return d

    return wrap


def ready(d: Deferred) -> Any:
    """The dispatcher of `d`, compiling every deferred function's dispatcher first."""
    if d.dispatcher is None:
        load()
    if d.dispatcher is None:  # made after the swap (a copy): compiled on its own
        import numba

        d.dispatcher = numba.njit(**d.options)(d.py_func)
    return d.dispatcher


def load() -> None:
    """Import numba and put the dispatchers in place of every deferred function."""
    global _ready
    with _lock:
        if _ready:
            return
        from tactcli import numba_cache

        numba_cache.prepare()  # before numba reads its configuration
        import numba

        _registries_without_blas_probe()
        numba_cache.announce()
        for d in _pending:
            d.dispatcher = numba.njit(**d.options)(d.py_func)
            _dispatchers.append(d.dispatcher)
        swap = {id(d): d.dispatcher for d in _pending}
        for name, mod in list(sys.modules.items()):
            if not name.startswith("tactcli") or mod is None:
                continue
            space = vars(mod)
            for key, value in list(space.items()):
                if isinstance(value, Deferred) and id(value) in swap:
                    space[key] = swap[id(value)]
        _pending.clear()
        _ready = True


#: numba's start-up probe for a BLAS imports this, and with it all of scipy.linalg
_BLAS_PROBE = "scipy.linalg.cython_blas"


def _registries_without_blas_probe() -> None:
    """Load numba's CPU registries now, with its BLAS probe answered "none".

    numba checks for a BLAS as its registries load by importing scipy.linalg: 0.35-0.5 s
    of CPU in every command that computes. tactcli's kernels call no BLAS, and the
    probe's answer only picks np.correlate's inner loop, which no kernel uses. The probe
    is answered only while the registries load: a kernel that called np.dot would still
    find scipy when it compiled. Where scipy.linalg is loaded already (`sim calibrate`'s
    optimisers), or numba is not laid out as expected, nothing changes.
    """
    if _BLAS_PROBE in sys.modules or "scipy.linalg" in sys.modules:
        return
    sys.modules[_BLAS_PROBE] = None  # type: ignore[assignment]  # import fails: no BLAS
    try:
        from numba.core.registry import cpu_target

        cpu_target.target_context.refresh()
    except (ImportError, AttributeError):
        pass  # another numba: its registries load at the first compile, probe and all
    finally:
        if sys.modules.get(_BLAS_PROBE, ...) is None:
            del sys.modules[_BLAS_PROBE]


def preload_cached() -> int:
    """Load every overload numba's cache holds for this source's kernels (those whose
    modules are imported), returning how many: a process that forks stages
    (`tactcli.pipeline.launcher`) does it once instead of each stage at its first call.

    Only what the cache already holds is loaded, never compiled: an index entry for
    another numba, machine or function body is passed over. Uses numba's cache index,
    which is not public API; on a numba laid out otherwise nothing is loaded and every
    kernel loads at its first call, as before."""
    load()
    loaded = 0
    for d in _dispatchers:
        try:
            cache = d._cache
            index = cache._cache_file._load_index()
            codegen = d.targetctx.codegen()
            magic = codegen.magic_tuple()
            for key in index:
                sig, machine = key[0], key[1]
                if machine != magic or tuple(sig) in d.overloads:
                    continue
                if cache._index_key(sig, codegen) != key:
                    continue  # another body of the function: its stale entry
                d.compile(sig)
                loaded += 1
        except Exception:  # numba's internals moved: load at first call
            continue
    return loaded
