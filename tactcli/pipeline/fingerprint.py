"""The code a pipeline stage runs, as one hash: tactcli's version and its package source.

A stage is up to date only if its command, its inputs, its outputs and this fingerprint
are unchanged, so a changed simulator or model never silently reuses old results.
"""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

import tactcli

PACKAGE_ROOT = Path(tactcli.__file__).resolve().parent


#: What the package runs: its modules and the data files they read (the calibrated
#: profile, the objective files).
SOURCE_SUFFIXES = (".py", ".toml")


def source_hash(root: Path = PACKAGE_ROOT) -> str:
    """sha256 over every module and data file below `root`, by relative path and content."""
    h = hashlib.sha256()
    files = [p for p in root.rglob("*") if p.suffix in SOURCE_SUFFIXES and p.is_file()]
    for p in sorted(files):
        rel = p.relative_to(root).as_posix()
        h.update(rel.encode() + b"\0")
        h.update(p.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


@lru_cache(maxsize=1)
def code_fingerprint() -> dict[str, str]:
    """What the lock records of the code: the installed version and the source hash."""
    return {"version": tactcli.__version__, "source_sha256": source_hash()}
