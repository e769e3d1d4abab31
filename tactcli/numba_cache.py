"""Where numba keeps tactcli's compiled kernels, and a word on stderr when they compile.

Kernels compile once per machine and source (numba's `cache=True`), then load from the
cache. The compile is announced, since the first run of a command would otherwise sit
silent while it happens; `make install` compiles them ahead (`python -m tactcli.warm`).
A package folder that cannot be written (a read-only install) keeps its cache in the
user's cache folder instead, or a temporary one.
"""

from __future__ import annotations

import atexit
import contextlib
import hashlib
import os
import sys
import tempfile
from pathlib import Path

import tactcli

#: What one first compile of every kernel costs on a 2-core machine, seconds (measured
#: with `python -m tactcli.warm` on a fresh install: 47 s, 2026-12-19).
COMPILE_SECONDS = 50
PACKAGE = Path(tactcli.__file__).parent
#: TACTCLI_COMPILE_NOTICE=0 keeps the notice off (the test suite, whose stderr is checked
#: line by line).
QUIET = "TACTCLI_COMPILE_NOTICE"


def _writable(folder: Path) -> bool:
    folder.mkdir(parents=True, exist_ok=True)
    return os.access(folder, os.W_OK | os.X_OK)


def cache_dir() -> Path:
    """The folder numba's cache lives in: NUMBA_CACHE_DIR if set, the package's own
    __pycache__ folders if they can be written, else a user cache folder."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    return PACKAGE


def prepare() -> Path:
    """Point numba at a cache it can write, before numba is imported: the package's own
    folders, else the user's cache folder, else a temporary one."""
    if os.environ.get("NUMBA_CACHE_DIR") or os.access(PACKAGE, os.W_OK | os.X_OK):
        return cache_dir()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    for folder in (Path(base) / "tactcli" / "numba", Path(tempfile.gettempdir()) / "tactcli-numba"):
        try:
            if _writable(folder):
                os.environ["NUMBA_CACHE_DIR"] = str(folder)
                return folder
        except OSError:
            continue
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="tactcli-numba-")
    return cache_dir()


def _stamp() -> Path:
    """A marker whose name says which source and numba the cache was filled for."""
    import numba

    h = hashlib.sha256(f"{numba.__version__} {sys.version}".encode())
    for f in sorted(PACKAGE.rglob("*.py")):
        st = f.stat()
        h.update(f"{f.relative_to(PACKAGE)} {st.st_size} {st.st_mtime_ns}".encode())
    folder = cache_dir() / "__pycache__"  # beside numba's own index files, never tracked
    folder.mkdir(parents=True, exist_ok=True)
    return folder / f"tactcli-kernels-{h.hexdigest()[:16]}"


def announce() -> None:
    """Say on stderr that the kernels compile now, unless this source's are cached; once
    the process ends, mark them cached."""
    where = prepare()
    if os.environ.get(QUIET) == "0":
        return
    try:
        stamp = _stamp()
        if stamp.exists():
            return
    except OSError:
        return
    print(
        f"tactcli: compiling kernels, once: ~{COMPILE_SECONDS} s for all of them "
        f"(cached in {where})",
        file=sys.stderr,
        flush=True,
    )

    def done() -> None:
        with contextlib.suppress(OSError):
            stamp.touch()

    atexit.register(done)
