"""`tactcli info`: summarise any tactcli file (format, shapes, grid, provenance)."""

from __future__ import annotations

import contextlib
import json
from pathlib import Path
from typing import Annotated

import h5py
import numpy as np
import typer
from rich.table import Table
from rich.text import Text

from tactcli.cli.common import handle_errors, out
from tactcli.formats.common import open_readable


def _fmt(v: object) -> str:
    if isinstance(v, bytes):
        v = v.decode(errors="backslashreplace")  # bytes that are not text shown, not refused
    s = str(v)
    if isinstance(v, str) and s.startswith("{"):
        with contextlib.suppress(ValueError):
            s = json.dumps(json.loads(s), sort_keys=True)
    return s if len(s) <= 160 else s[:157] + "..."


def _plain(v: object) -> object:
    """An attribute as JSON takes it, whole: text decoded, JSON text parsed, arrays listed."""
    if isinstance(v, bytes):
        v = v.decode(errors="replace")
    if isinstance(v, str):
        if v[:1] in "{[":
            with contextlib.suppress(ValueError):
                return _finite(json.loads(v))
        return v
    if isinstance(v, np.ndarray):
        return [_plain(x) for x in v.tolist()]
    if isinstance(v, np.generic):
        return _plain(v.item())
    return _finite(v)


def _finite(v: object) -> object:
    """JSON has no NaN or infinity: a non-finite number (in JSON text an attribute held
    too) becomes null, so `info --json` is JSON every parser reads."""
    if isinstance(v, float) and not np.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_finite(x) for x in v]
    return v


def _as_json(path: Path, f: h5py.File) -> str:
    datasets: list[dict[str, object]] = []
    f.visititems(
        lambda name, obj: (
            datasets.append(
                {
                    "name": name,
                    "shape": list(obj.shape),
                    "dtype": str(obj.dtype),
                    "units": _plain(obj.attrs.get("units", "")),
                }
            )
            if isinstance(obj, h5py.Dataset)
            else None
        )
    )
    doc = {
        "path": str(path),
        "format": _plain(f.attrs.get("tactcli_format")),
        "format_version": _plain(f.attrs.get("format_version")),
        "datasets": datasets,
        "attributes": {k: _plain(f.attrs[k]) for k in sorted(f.attrs)},
    }
    return json.dumps(doc, indent=1, default=str, allow_nan=False)


def _profile_info(path: Path, as_json: bool) -> None:
    """A simulator profile file: every value it sets, with units, and how it was fitted."""
    import tomllib
    from dataclasses import asdict

    from tactcli.errors import FormatError
    from tactcli.sensor import profiles

    cfg = profiles.load(str(path))  # checked as collect checks it: one line if it is bad
    try:
        raw = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise FormatError(f"{path} is not a TOML file ({e}); fix the file") from e
    fitted = raw.get("calibration", {}) if isinstance(raw.get("calibration"), dict) else {}
    if as_json:
        print(json.dumps({"path": str(path), "format": "simulator profile",
                          "simulator": asdict(cfg), "calibration": fitted}, indent=1))  # fmt: skip
        return
    out.print(Text.assemble((str(path), "bold"), f": simulator profile {cfg.profile!r}"))
    t = Table("parameter", "value", "geometric profile")
    for k, v in profiles.differences(cfg, profiles.GEOMETRIC).items():
        t.add_row(k, profiles.shown(k, v), profiles.shown(k, getattr(profiles.GEOMETRIC, k)))
    out.print(t)
    if fitted:
        c = Table("calibration", "value")
        for k, v in fitted.items():
            c.add_row(k, _fmt(round(v, 4) if isinstance(v, float) else v))
        out.print(c)


def _toml_kind(path: Path) -> str:
    """Which of tactcli's TOML files this is, by its tables: a pipeline ([[stage]]), a
    calibration objective ([objective]) or a simulator profile (anything else)."""
    import tomllib

    from tactcli.errors import FormatError

    if not path.is_file():
        return "profile"  # the profile loader says what is wrong with the path
    try:
        raw = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise FormatError(f"{path} is not a TOML file ({e}); fix the file") from e
    if "stage" in raw:
        return "pipeline"
    if "objective" in raw:
        return "objective"
    return "profile"


def _pipeline_info(path: Path, as_json: bool) -> None:
    """A pipeline file: its folders, parameters and stages, as `pipeline` reads them."""
    from tactcli.pipeline import spec

    study = spec.load(path, root=Path("/"))  # checked as `pipeline` checks it
    stages = [
        {"name": st.name, "run": st.run, "deps": st.deps, "outs": st.outs} for st in study.stages
    ]
    if as_json:
        print(json.dumps({"path": str(path), "format": "pipeline", "study": study.name,
                          "data": str(study.data), "reports": str(study.reports),
                          "params": study.params, "stages": stages}, indent=1))  # fmt: skip
        return
    out.print(
        Text.assemble(
            (str(path), "bold"),
            f": pipeline {study.name!r}, {len(stages)} stages, data in {study.data}, "
            f"reports in {study.reports}",
        )
    )
    t = Table("stage", "command", "reads", "writes")
    for st in study.stages:
        t.add_row(st.name, spec.command_of(st.run) or "", _fmt(len(st.deps)), ", ".join(st.outs))
    out.print(t)


def _objective_info(path: Path, as_json: bool) -> None:
    """A calibration objective: what `sim calibrate` searches, and against what."""
    from dataclasses import asdict

    from tactcli.calibrate import objective

    obj = objective.load(path)  # checked as `sim calibrate` checks it
    summary = {
        "path": str(path),
        "format": "calibration objective",
        "kind": obj.kind,
        "base": obj.base_name,
        "bounds": {k: list(v) for k, v in obj.bounds.items()},
        "seed_pairs": [list(p) for p in obj.seed_pairs],
        "trials": obj.trials,
        "evidence": str(obj.evidence),
        "optimiser": asdict(obj.optimiser),
        "sha256": obj.sha256,
    }
    if as_json:
        print(json.dumps(summary, indent=1))
        return
    out.print(
        Text.assemble(
            (str(path), "bold"),
            f": calibration objective ({obj.kind}) on profile {obj.base_name!r}, "
            f"{len(obj.seed_pairs)} seed pair(s), {obj.trials:,} trials",
        )
    )
    t = Table("searched parameter", "low", "high")
    for k, (lo, hi) in obj.bounds.items():
        t.add_row(k, _fmt(lo), _fmt(hi))
    out.print(t)


@handle_errors
def info(
    path: Annotated[
        Path,
        typer.Argument(
            help="A tactcli file (.h5 or .h5.partial), or a .toml: a simulator profile, "
            "a pipeline or a calibration objective."
        ),
    ],
    as_json: Annotated[
        bool, typer.Option("--json", help="Print everything as JSON, values whole.")
    ] = False,
) -> None:
    """Show what a tactcli file holds and where it came from.

    Example: tactcli info data/evaluation.h5 --json
    """
    if path.suffix == ".toml":  # a pipeline, calibration objective or simulator profile
        kind = _toml_kind(path)
        show = {"pipeline": _pipeline_info, "objective": _objective_info}.get(kind, _profile_info)
        show(path, as_json)
        return
    with open_readable(path) as f:
        if as_json:
            print(_as_json(path, f))
            return
        fmt = _fmt(f.attrs.get("tactcli_format", "(none: not a tactcli file)"))
        version = _fmt(f.attrs.get("format_version", "?"))
        out.print(Text.assemble((str(path), "bold"), f": format {fmt}, version {version}"))
        t = Table("dataset", "shape", "dtype", "units")
        f.visititems(
            lambda name, obj: (
                t.add_row(name, str(obj.shape), str(obj.dtype), _fmt(obj.attrs.get("units", "")))
                if isinstance(obj, h5py.Dataset)
                else None
            )
        )
        out.print(t)
        if fmt == "dataset" and "angle_class" in f and "classes/angle_deg" in f:
            n_a = len(f["classes/angle_deg"])
            n_p = len(f["classes/position_mm"])
            n = f["angle_class"].shape[0]
            rows = len(np.unique(f["angle_class"][()])) if n else 0
            ang = f["classes/angle_deg"][()]
            pos = f["classes/position_mm"][()]
            done = "complete" if bool(f.attrs.get("complete", True)) else "INCOMPLETE (resumable)"
            out.print(
                f"grid: {n_a} angles ({ang.min():g}..{ang.max():g} deg) x {n_p} positions "
                f"({pos.min():g}..{pos.max():g} mm); {n} taps, {rows} angle rows: {done}"
            )
        a = Table("attribute", "value")
        for k in sorted(f.attrs):
            if k not in ("tactcli_format", "format_version"):
                a.add_row(k, _fmt(f.attrs[k]))
        out.print(a)
