"""What every tactcli file shares: identity, provenance, validation, atomic writes."""

from __future__ import annotations

import contextlib
import datetime as _dt
import functools
import hashlib
import json
import os
import shlex
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from tactcli import __version__
from tactcli.errors import FormatError, OutputExistsError, UsageError
from tactcli.formats.lock import refuse_if_written
from tactcli.words import article


def utc_now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def command_line() -> str:
    """The command as it can be run again (`tactcli ...`, quoted for a POSIX shell), or
    "(python API)" when tactcli was called from Python."""
    argv0 = Path(sys.argv[0]) if sys.argv else Path()
    if argv0.name == "tactcli" or (argv0.name == "__main__.py" and argv0.parent.name == "tactcli"):
        return "tactcli " + shlex.join(sys.argv[1:])
    return "(python API)"


@functools.cache
def source_commit() -> str:
    """The git commit tactcli's source is at, with "+dirty" for uncommitted changes to
    tracked files; "" when it is not run from a git checkout."""
    src = Path(__file__).resolve().parents[1]

    def git(*args: str) -> str:
        r = subprocess.run(
            ["git", "-C", str(src), *args], capture_output=True, text=True, timeout=5
        )
        return r.stdout.strip() if r.returncode == 0 else ""

    try:
        head = git("rev-parse", "HEAD")
        if not head:
            return ""
        dirty = git("status", "--porcelain", "--untracked-files=no", "--", ".")
    except (OSError, subprocess.SubprocessError):
        return ""
    return head + ("+dirty" if dirty else "")


def provenance_attrs(
    options: dict[str, Any], inputs: dict[str, str | Path] | None = None
) -> dict[str, Any]:
    """Root attributes saying where a file came from: options, input hashes, versions, time."""
    attrs: dict[str, Any] = {
        "tactcli_version": __version__,
        "git_commit": source_commit(),
        "created_utc": utc_now(),
        "command": command_line(),
        "options_json": json.dumps(options, sort_keys=True, default=str),
    }
    for name, path in (inputs or {}).items():
        attrs[f"input_{name}_path"] = str(path)
        attrs[f"input_{name}_sha256"] = sha256_file(path)
    return attrs


def check_output(path: str | Path, force: bool) -> Path:
    """Refuse to overwrite without --force and check the folder is writable, before any work."""
    p = Path(path)
    if p.is_dir():
        raise UsageError(f"{p} is a folder; give a file name inside it")
    if p.exists() and not force:
        raise OutputExistsError(f"{p} exists; pass --force to overwrite it or choose another path")
    parent = p.parent if str(p.parent) else Path(".")
    for up in (parent, *parent.parents):
        if up.exists() and not up.is_dir():
            raise UsageError(f"{up} is a file, not a folder; choose another path for {p.name}")
    if not parent.exists():
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise UsageError(
                f"cannot create the folder {parent} ({e.strerror}); choose another --out"
            ) from e
    if not os.access(parent, os.W_OK):
        raise UsageError(f"cannot write to {parent}; choose another --out")
    return p


def user_mode() -> int:
    """The permission bits a new file gets under the user's umask (0o666 & ~umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str = ".tmp") -> Iterator[Path]:
    """A temporary path beside `path` to write to, renamed into place with the user's
    umask only when the block completes: a reader never sees half a file."""
    p = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=suffix, dir=p.parent or ".")
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, user_mode())  # mkstemp made it private (0600)
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_text(path: str | Path, text: str) -> None:
    """Write a text file atomically (`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


#: Units of datasets whose names do not say them, by leaf name.
_UNIT_NAMES = {
    "position": "mm",
    "start": "mm",
    "corners": "columns: contour, decision, x mm, y mm",
    "log": "columns: contour, decision, tap, x mm, y mm",
    "n_decisions": "decisions",
    "moves": "moves",
    "counts": "taps",
    "normal": "1",
}


def unit_for(name: str) -> str:
    """The unit a dataset called `name` holds, from tactcli's naming: *_deg deg, *_mm mm,
    *_s s, *_hz Hz, taps counted in taps, *_se as its mean; "1" for the dimensionless
    (probabilities, weights, fractions, flags, codes, indices)."""
    leaf = name.rsplit("/", 1)[-1].removesuffix("_se")
    for suffix, unit in (("_deg", "deg"), ("_mm", "mm"), ("_s", "s"), ("_hz", "Hz")):
        if leaf.endswith(suffix):
            return unit
    if leaf in _UNIT_NAMES:
        return _UNIT_NAMES[leaf]
    if leaf == "taps" or leaf.startswith("taps_"):
        return "taps"
    return "1"


def fill_units(f: h5py.File | h5py.Group) -> None:
    """Give every numeric dataset without a `units` attribute the one its name says."""

    def visit(name: str, obj: object) -> None:
        if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "biuf" and "units" not in obj.attrs:
            obj.attrs["units"] = unit_for(name)

    f.visititems(visit)


@contextlib.contextmanager
def atomic_h5(path: str | Path) -> Iterator[h5py.File]:
    """Write an HDF5 file beside `path` and rename it into place only when complete;
    every numeric dataset leaves with its units (`fill_units`).

    The file is built in memory and its image written by Python: a disk that fills up
    is then an ordinary OSError (one line, nothing replaced), not a failed write inside
    HDF5, whose half-closed file crashed the process at exit."""
    with atomic_path(path) as tmp:
        f = h5py.File(f"{tmp}.image", "w", driver="core", backing_store=False)
        try:
            yield f
            fill_units(f)
            f.flush()
            image = f.id.get_file_image()
        finally:
            f.close()
        try:
            with open(tmp, "wb") as out:
                out.write(image)
        except OSError as e:  # a full disk, say: named by the output it was for
            raise OSError(e.errno, e.strerror, str(path)) from e


def open_readable(path: str | Path, what: str = "a tactcli file") -> h5py.File:
    """Open an HDF5 file for reading, with one line for a path that is missing, a
    folder, being written or not HDF5 (`what` names the file wanted)."""
    p = Path(path)
    if not p.exists():
        raise UsageError(f"{p} does not exist; check the path")
    if p.is_dir():
        raise UsageError(f"{p} is a folder; give {what}")
    if not p.is_file():  # a FIFO or a device would block the read or never end it
        raise UsageError(f"{p} is not a regular file (a pipe or a device); give {what}")
    refuse_if_written(p)
    try:
        return h5py.File(p, "r")
    except OSError as e:
        raise FormatError(f"{p} is not a readable HDF5 file; give {what}") from e


def open_h5(path: str | Path, fmt: str, max_version: int) -> h5py.File:
    """Open a tactcli file for reading and check its format name and version."""
    p = Path(path)
    f = open_readable(p, f"a tactcli '{fmt}' file")
    try:
        got = f.attrs.get("tactcli_format")
    except (OSError, KeyError, RuntimeError) as e:
        f.close()
        raise FormatError(f"{p}: the file's attributes cannot be read; it is damaged") from e
    if isinstance(got, bytes):
        got = got.decode()
    if got != fmt:
        f.close()
        what = (
            f"{article(repr(str(got)))} file"
            if got is not None
            else "not a tactcli file (no tactcli_format)"
        )
        raise FormatError(f"{p} is {what}; this needs {article(repr(fmt))} file")
    version = f.attrs.get("format_version")
    if version is None:
        f.close()
        raise FormatError(f"{p}: attribute format_version is missing; add format_version = 1")
    if int(version) > max_version:
        f.close()
        raise FormatError(
            f"{p}: format_version {int(version)} is newer than this tactcli reads "
            f"({max_version}); upgrade tactcli"
        )
    return f


def read_array(
    f: h5py.File,
    name: str,
    *,
    ndim: int,
    kind: str,
    shape: tuple[int | None, ...] | None = None,
    finite: bool = True,
) -> np.ndarray:
    """Read dataset `name`, checking its rank, dtype kind ('u', 'i', 'f', 'iu', ...) and shape."""
    src = Path(f.filename).name
    try:
        return _read_array(f, src, name, ndim=ndim, kind=kind, shape=shape, finite=finite)
    except (OSError, KeyError, RuntimeError, TypeError) as e:  # h5py on damaged internals
        raise FormatError(f"{src}: '{name}' cannot be read; the file is damaged") from e


def _read_array(
    f: h5py.File,
    src: str,
    name: str,
    *,
    ndim: int,
    kind: str,
    shape: tuple[int | None, ...] | None,
    finite: bool,
) -> np.ndarray:
    if name not in f:
        raise FormatError(f"{src}: dataset '{name}' is missing")
    obj = f[name]
    if not isinstance(obj, h5py.Dataset):
        raise FormatError(f"{src}: '{name}' is a group, expected a dataset")
    if obj.ndim != ndim:
        raise FormatError(f"{src}: '{name}' has {obj.ndim} dimensions, expected {ndim}")
    if obj.dtype.kind not in kind:
        raise FormatError(f"{src}: '{name}' has dtype {obj.dtype}, expected kind {kind!r}")
    if shape is not None:
        for axis, (got, want) in enumerate(zip(obj.shape, shape, strict=True)):
            if want is not None and got != want:
                raise FormatError(
                    f"{src}: '{name}' has shape {obj.shape}, expected {want} along axis {axis}"
                )
    arr = np.asarray(obj[()])
    if finite and arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        raise FormatError(f"{src}: '{name}' holds NaN or infinite values")
    return arr


def attr_str(f: h5py.File, name: str, default: str | None = None) -> str:
    value = f.attrs.get(name, default)
    if value is None:
        raise FormatError(f"{Path(f.filename).name}: attribute '{name}' is missing")
    return value.decode() if isinstance(value, bytes) else str(value)


def attr_float(f: h5py.File, name: str) -> float:
    if name not in f.attrs:
        raise FormatError(f"{Path(f.filename).name}: attribute '{name}' is missing")
    try:
        value = float(f.attrs[name])
    except (TypeError, ValueError) as e:
        raise FormatError(f"{Path(f.filename).name}: attribute '{name}' is not a number") from e
    if not np.isfinite(value):
        raise FormatError(f"{Path(f.filename).name}: attribute '{name}' is not finite")
    return value


def write_attrs(obj: h5py.File | h5py.Group | h5py.Dataset, attrs: dict[str, Any]) -> None:
    for k, v in attrs.items():
        if isinstance(v, dict | list | tuple) and not isinstance(v, np.ndarray):
            obj.attrs[k] = json.dumps(v, default=str)
        else:
            obj.attrs[k] = v
