"""A study as data: stages with their command, inputs and outputs (pipelines/*.toml)."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tactcli.errors import UsageError


@dataclass
class Stage:
    name: str
    run: list[str]  # tactcli arguments, e.g. ["train", "data/train.h5", "--out", ...]
    deps: list[str] = field(default_factory=list)
    outs: list[str] = field(default_factory=list)


@dataclass
class Study:
    name: str
    path: Path
    data: Path
    reports: Path
    stages: list[Stage]
    report: dict[str, Any]


def _fill(value: Any, subs: dict[str, str]) -> Any:
    if isinstance(value, str):
        return value.format(**subs)
    if isinstance(value, list):
        return [_fill(v, subs) for v in value]
    if isinstance(value, dict):
        return {k: _fill(v, subs) for k, v in value.items()}
    return value


def load(path: str | Path) -> Study:
    """Read a pipeline file; {data} and {reports} in any string are filled in."""
    p = Path(path)
    if not p.exists():
        raise UsageError(f"{p} does not exist; give a pipeline file such as pipelines/paper.toml")
    try:
        raw = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as e:
        raise UsageError(f"{p} is not valid TOML ({e}); fix the file") from e
    study = raw.get("study", {})
    subs = {"data": study.get("data", "data"), "reports": study.get("reports", "reports")}
    stages = []
    names = set()
    for i, s in enumerate(raw.get("stage", [])):
        if "name" not in s or "run" not in s:
            raise UsageError(f"{p}: stage {i + 1} needs a name and a run list; add them")
        if s["name"] in names:
            raise UsageError(f"{p}: two stages are called {s['name']!r}; rename one")
        names.add(s["name"])
        s = _fill(s, subs)
        stages.append(
            Stage(s["name"], list(s["run"]), list(s.get("deps", [])), list(s.get("outs", [])))
        )
    if not stages:
        raise UsageError(f"{p} defines no [[stage]]; add at least one")
    return Study(
        study.get("name", p.stem),
        p,
        Path(subs["data"]),
        Path(subs["reports"]),
        stages,
        _fill(raw.get("report", {}), subs),
    )
