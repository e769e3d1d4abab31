"""A study as data: stages with their command, inputs and outputs (pipelines/*.toml)."""

from __future__ import annotations

import os
import re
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
    params: dict[str, str] = field(default_factory=dict)


_BRACED = re.compile(r"\{([^{}]*)\}")


def _fill(value: Any, subs: dict[str, str]) -> Any:
    """Plain {name} substitution: no attribute, index or format spec reaches Python."""
    if isinstance(value, str):

        def sub(m: re.Match[str]) -> str:
            if m.group(1) not in subs:
                raise KeyError(m.group(0))
            return subs[m.group(1)]

        return _BRACED.sub(sub, value)
    if isinstance(value, list):
        return [_fill(v, subs) for v in value]
    if isinstance(value, dict):
        return {k: _fill(v, subs) for k, v in value.items()}
    return value


def _fill_checked(p: Path, where: str, value: Any, subs: dict[str, str]) -> Any:
    """`_fill`, with a brace that names nothing known turned into a one-line UsageError."""
    try:
        return _fill(value, subs)
    except (KeyError, IndexError, ValueError) as e:
        raise UsageError(
            f"{p}: {where} uses an unknown {{name}} ({e}); define it under [params] "
            "or fix the braces"
        ) from e


def _params(p: Path, raw: dict[str, Any], overrides: dict[str, str]) -> dict[str, str]:
    """The file's [params] table as strings, with `overrides` (from --set) applied."""
    table = raw.get("params", {})
    if not isinstance(table, dict):
        raise UsageError(f"{p}: [params] must be a table of name = value; fix the file")
    params = {str(k): str(v) for k, v in table.items()}
    for name in ("data", "reports"):
        if name in params:
            raise UsageError(f"{p}: [params] may not define {name!r}; set it under [study]")
    for name, value in overrides.items():
        if name not in params:
            known = ", ".join(sorted(params)) or "none"
            raise UsageError(
                f"{p} has no parameter {name!r} to set (it defines: {known}); "
                "check the name or add it under [params]"
            )
        params[name] = value
    return params


def parse_settings(items: list[str]) -> dict[str, str]:
    """NAME=VALUE pairs (`tactcli pipeline --set`) as a dict."""
    out: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise UsageError(f"--set {item!r} is not NAME=VALUE; write e.g. --set contours=5000")
        out[name.strip()] = value.strip()
    return out


#: The run options that name a file a stage writes: each must be a declared output.
OUTPUT_FLAGS = ("--out", "-o", "--csv", "--log", "--can-log")


def _inside(path: str | Path, root: Path) -> bool:
    return Path(path).resolve().is_relative_to(root.resolve())


def _confine(p: Path, root: Path, subs: dict[str, str], stages: list[Stage]) -> None:
    """Every folder and file a pipeline writes lies under `root`, and every file a stage
    writes is one of its declared outputs (the only files its --force may replace)."""
    for name in ("data", "reports"):
        if not _inside(subs[name], root):
            raise UsageError(
                f"{p}: {name} = {subs[name]!r} is outside the project folder {root}; "
                "keep it inside (run from the project folder or pass --root)"
            )
    for st in stages:
        for o in st.outs:
            if not _inside(o, root):
                raise UsageError(
                    f"{p}: stage {st.name!r} writes {o}, outside the project folder {root}; "
                    "keep its outputs inside"
                )
        for flag, value in written(st.run):
            if not _inside(value, root):
                raise UsageError(
                    f"{p}: stage {st.name!r} writes {value} ({flag}), outside the project "
                    f"folder {root}; keep its outputs inside"
                )
            if value not in st.outs:
                raise UsageError(
                    f"{p}: stage {st.name!r} writes {value} ({flag}) but does not declare it; "
                    "add it to the stage's outs"
                )


def reads_from(stages: list[Stage]) -> list[set[int]]:
    """For each stage, the stages (indices) that write what it reads, paths compared
    normalised (`data/./m.h5` is `data/m.h5`)."""
    maker = {os.path.normpath(o): i for i, st in enumerate(stages) for o in st.outs}
    return [{maker[n] for d in st.deps if (n := os.path.normpath(d)) in maker} for st in stages]


def _check_order(p: Path, stages: list[Stage]) -> None:
    """Stages run in the file's order, so each output has one stage that makes it and
    every input an earlier stage makes comes from an earlier stage. A stage that reads
    what a later one makes is refused; where that later stage needs this one's outputs
    (directly or through others), the cycle is named."""
    first: dict[str, str] = {}
    for st in stages:
        for o in st.outs:
            if (seen := first.setdefault(os.path.normpath(o), st.name)) != st.name:
                raise UsageError(
                    f"{p}: stages {seen!r} and {st.name!r} both write {o}; one stage "
                    "writes each output: rename one of them"
                )
    needs = reads_from(stages)
    for i, st in enumerate(stages):
        for j in sorted(k for k in needs[i] if k >= i):
            loop = _path(needs, j, i)
            if loop is not None:
                names = " -> ".join(stages[k].name for k in [i, *loop])
                raise UsageError(
                    f"{p}: the stages form a cycle: {names} (each reads what the next "
                    "makes); break it so every input is made before it is read"
                )
            outs = {os.path.normpath(o) for o in stages[j].outs}
            read = next(d for d in st.deps if os.path.normpath(d) in outs)
            raise UsageError(
                f"{p}: stage {st.name!r} reads {read}, which the later stage "
                f"{stages[j].name!r} makes; put {stages[j].name!r} before {st.name!r}"
            )


def _path(needs: list[set[int]], start: int, goal: int) -> list[int] | None:
    """Stages from `start` to `goal` following what each reads (depth first), or None."""
    seen: set[int] = set()
    stack: list[tuple[int, list[int]]] = [(start, [start])]
    while stack:
        k, trail = stack.pop()
        if k == goal:
            return trail
        if k in seen:
            continue
        seen.add(k)
        stack.extend((n, [*trail, n]) for n in sorted(needs[k], reverse=True))
    return None


def written(run: list[str]) -> list[tuple[str, str]]:
    """Every (flag, path) an output flag of a stage's command gives, in any of the forms
    the command line takes: `--out PATH`, `--out=PATH`, `-o PATH` and `-oPATH`."""
    found = []
    for i, arg in enumerate(run):
        for flag in OUTPUT_FLAGS:
            if arg == flag and i + 1 < len(run):
                found.append((flag, run[i + 1]))
            elif flag.startswith("--") and arg.startswith(flag + "="):
                found.append((flag, arg[len(flag) + 1 :]))
            elif not flag.startswith("--") and arg.startswith(flag) and len(arg) > len(flag):
                found.append((flag, arg[len(flag) :].removeprefix("=")))
    return found


def command_of(run: list[str]) -> str | None:
    """The subcommand a stage runs: its first word that is not a root option (--debug)."""
    return next((a for a in run if not a.startswith("-")), None)


def load(
    path: str | Path, overrides: dict[str, str] | None = None, root: str | Path | None = None
) -> Study:
    """Read a pipeline file; {data}, {reports} and each [params] name in any string are
    filled in, with `overrides` replacing the file's parameter values. Everything it
    writes must lie under `root` (default: the working folder, where stages run)."""
    p = Path(path)
    if not p.exists():
        raise UsageError(f"{p} does not exist; give a pipeline file such as pipelines/paper.toml")
    if p.is_dir():
        raise UsageError(f"{p} is a folder; give a pipeline file such as pipelines/paper.toml")
    if not p.is_file():  # a FIFO would block the read forever
        raise UsageError(f"{p} is not a regular file (a pipe or a device); give a pipeline file")
    try:
        raw = tomllib.loads(p.read_text())
    except UnicodeDecodeError as e:
        raise UsageError(f"{p} is not a text file; give a pipeline file (TOML)") from e
    except tomllib.TOMLDecodeError as e:
        raise UsageError(f"{p} is not valid TOML ({e}); fix the file") from e
    if not isinstance(raw.get("study", {}), dict):
        raise UsageError(f"{p}: [study] must be a table (name, data, reports); fix the file")
    for key in ("data", "reports", "name"):
        if key in raw.get("study", {}) and not isinstance(raw["study"][key], str):
            raise UsageError(f"{p}: [study] {key} must be a string (a folder or a name)")
    derived = "extends" in raw.get("study", {})
    if derived:
        raw = _derive(p, raw)
    study = raw.get("study", {})
    params = _params(p, raw, overrides or {})
    subs = {"data": study.get("data", "data"), "reports": study.get("reports", "reports")}
    subs.update(params)
    stages = []
    names = set()
    for i, s in enumerate(raw.get("stage", [])):
        if "name" not in s or "run" not in s:
            raise UsageError(f"{p}: stage {i + 1} needs a name and a run list; add them")
        if not isinstance(s["run"], list) or not all(isinstance(a, str) for a in s["run"]):
            raise UsageError(
                f"{p}: stage {s['name']!r}: run must be a list of strings, "
                'e.g. run = ["train", "{data}/train.h5", "--out", "{data}/model.h5"]'
            )
        for key in ("deps", "outs"):
            paths = s.get(key, [])
            if not isinstance(paths, list) or not all(isinstance(x, str) for x in paths):
                raise UsageError(
                    f"{p}: stage {s['name']!r}: {key} must be a list of paths (strings), "
                    f'e.g. {key} = ["{{data}}/model.h5"]'
                )
        command = command_of(s["run"])
        if command is None:
            raise UsageError(
                f"{p}: stage {s['name']!r} runs no command; give one, e.g. "
                'run = ["train", "{data}/train.h5", "--out", "{data}/model.h5"]'
            )
        if command == "pipeline":
            raise UsageError(f"{p}: stage {s['name']!r} runs a pipeline; a stage runs one command")
        if s["name"] in names:
            raise UsageError(f"{p}: two stages are called {s['name']!r}; rename one")
        names.add(s["name"])
        s = _fill_checked(p, f"stage {s['name']!r}", s, subs)
        stages.append(
            Stage(s["name"], list(s["run"]), list(s.get("deps", [])), list(s.get("outs", [])))
        )
    if not stages:
        raise UsageError(f"{p} defines no [[stage]]; add at least one")
    _confine(p, Path.cwd() if root is None else Path(root), subs, stages)
    _check_order(p, stages)
    report = _fill_checked(p, "[report]", raw.get("report", {}), subs)
    if derived:  # the base's report, less what the stages left out would have written
        report = _produced(report, {o for st in stages for o in st.outs})
    return Study(
        study.get("name", p.stem),
        p,
        Path(subs["data"]),
        Path(subs["reports"]),
        stages,
        report,
        params,
    )


def _derive(p: Path, raw: dict[str, Any]) -> dict[str, Any]:
    """A study derived from another (`extends` under [study]): the base's stages that
    `keep` names, in the base's order, any of them replaced by a [[stage]] of the same
    name; the base's [params] with this file's values; the base's [report]."""
    study = dict(raw["study"])
    base_path = p.parent / str(study.pop("extends"))
    if not base_path.is_file():
        raise UsageError(f"{p}: extends {base_path}, which is not a pipeline file; fix the path")
    try:
        base = tomllib.loads(base_path.read_text())
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise UsageError(f"{p}: its base {base_path} does not read as TOML ({e})") from e
    if "extends" in base.get("study", {}):
        raise UsageError(f"{p}: its base {base_path} extends another; derive from one file")
    base_stages = {s.get("name"): s for s in base.get("stage", [])}
    keep = study.pop("keep", list(base_stages))
    unknown = [n for n in keep if n not in base_stages]
    if unknown:
        raise UsageError(f"{p}: keep names {unknown[0]!r}, which {base_path} has no stage of")
    replaced = {s.get("name"): s for s in raw.get("stage", [])}
    for name in replaced:
        if name not in keep:
            raise UsageError(f"{p}: stage {name!r} replaces none that is kept; add it to keep")
    params = dict(base.get("params", {}))
    for name, value in raw.get("params", {}).items():
        if name not in params:
            raise UsageError(
                f"{p}: [params] sets {name!r}, which {base_path} does not define; "
                "derive only the base's parameters"
            )
        params[name] = value
    return {
        "study": {**base.get("study", {}), **study},
        "params": params,
        "stage": [replaced.get(n, base_stages[n]) for n in base_stages if n in keep],
        "report": raw.get("report", base.get("report", {})),
    }


def _produced(value: Any, outs: set[str]) -> Any:
    """A report table with only the files the study's stages write: a path another
    stage would have written is dropped, from lists too (figures by their file)."""
    if isinstance(value, dict):
        kept = {}
        for k, v in value.items():
            v = _produced(v, outs)
            if v is not None:
                kept[k] = v
        return kept
    if isinstance(value, list):
        items = []
        for v in value:
            if isinstance(v, dict):
                files = [x for k, x in v.items() if k in ("file", "evaluation")]
                if all(f in outs for f in files):
                    items.append(v)
            elif _produced(v, outs) is not None:
                items.append(v)
        return items
    if isinstance(value, str) and value.endswith((".h5", ".png", ".svg", ".csv")):
        return value if value in outs else None
    return value
