"""Every tactcli file as flat tables, for `tactcli export` and for pandas.

A table is a dict of equal-length 1-D columns. Each file kind has a main table and
possibly others:

- dataset: `taps`, one row a tap: its pose and class, then every reading as
  `sSSS_tTT` (sample, taxel), in counts;
- evaluation: `summary`, one row per mode and threshold (P1-P4's figures);
- runs (explore): `decisions`, one row per contour and decision, and `metrics`, one row
  a contour;
- sweep: `cells`, one row per strategy, alpha and threshold;
- benchmark: `cells`, one row per shape and setting.

`from_table` turns a `taps` table (as export writes it, or a grid recorded elsewhere)
back into a dataset.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from tactcli.errors import FormatError, UsageError
from tactcli.formats import dataset, evaluation, exploration
from tactcli.formats.common import open_readable

Table = dict[str, np.ndarray]
READING = re.compile(r"^s(\d{3})_t(\d{2})$")


def kind_of(path: Path) -> str:
    """The file's tactcli kind: dataset, model, evaluation, runs, sweep or benchmark."""
    with open_readable(path) as f:
        fmt = _text(f.attrs.get("tactcli_format"))
        sub = _text(f.attrs.get("kind"))
    if fmt == "exploration":
        return sub or "runs"
    if fmt in ("dataset", "model", "evaluation"):
        return fmt
    raise FormatError(f"{path} is not a tactcli file tactcli can export (format {fmt!r})")


def _text(v: Any) -> str:
    return v.decode() if isinstance(v, bytes) else "" if v is None else str(v)


def tables(path: Path) -> dict[str, Table]:
    """The file's tables, the main one first."""
    kind = kind_of(path)
    if kind == "dataset":
        return {"taps": taps_table(dataset.read(path, partial_ok=True))}
    if kind == "evaluation":
        return {"summary": _summary(evaluation.read(path))}
    if kind == "model":
        raise UsageError(f"{path} is a model: export it --to npz (its arrays), not a table")
    _, groups = exploration.read(path)
    if kind == "sweep":
        return {"cells": _sweep_cells(groups)}
    if kind == "benchmark":
        g = groups["benchmark"]
        keep = {k: v for k, v in g.items() if v.ndim == 1}
        return {"cells": {k: _decoded(v) for k, v in keep.items()}}
    return {"decisions": _decisions(groups["runs"]), "metrics": dict(groups["metrics"])}


def taps_table(ds: dataset.Dataset) -> Table:
    n, n_s, n_t = ds.taps.shape
    t: Table = {
        "tap": np.arange(n),
        "angle_deg": ds.angle_deg,
        "position_mm": ds.position_mm,
        "angle_class": ds.angle_class,
        "position_class": ds.position_class,
    }
    flat = ds.taps.reshape(n, n_s * n_t)
    for s in range(n_s):
        for x in range(n_t):
            t[f"s{s:03d}_t{x:02d}"] = flat[:, s * n_t + x]
    return t


def _summary(ev: evaluation.EvaluationFile) -> Table:
    rows: dict[str, list[Any]] = {"mode": [], "threshold": []}
    rows.update({k: [] for k in evaluation.SUMMARY_FIELDS})
    for mode, res in ev.modes.items():
        for i, th in enumerate(res.thresholds):
            rows["mode"].append(mode)
            rows["threshold"].append(float(th))
            for k in evaluation.SUMMARY_FIELDS:
                rows[k].append(float(res.summary[k][i]))
    return {k: np.asarray(v) for k, v in rows.items()}


def _sweep_cells(groups: dict[str, dict[str, np.ndarray]]) -> Table:
    rows: dict[str, list[Any]] = {"strategy": [], "alpha": [], "threshold": []}
    for name, g in groups.items():
        if not name.startswith("sweep/"):
            continue
        metrics = [k for k, v in g.items() if v.ndim == 2]
        for i, a in enumerate(g["alphas"]):
            for j, th in enumerate(g["thresholds"]):
                rows["strategy"].append(name.removeprefix("sweep/"))
                rows["alpha"].append(float(a))
                rows["threshold"].append(float(th))
                for k in metrics:
                    rows.setdefault(k, []).append(float(g[k][i, j]))
    return {k: np.asarray(v) for k, v in rows.items()}


def _decisions(runs: dict[str, np.ndarray]) -> Table:
    n = runs["n_decisions"].astype(int)
    c = np.repeat(np.arange(len(n)), n)
    k = np.concatenate([np.arange(m) for m in n]) if len(n) else np.zeros(0, int)
    t: Table = {"contour": c, "decision": k}
    t["x_mm"], t["y_mm"] = runs["position"][c, k, 0], runs["position"][c, k, 1]
    for name in ("angle_dec_deg", "angle_true_deg", "position_dec_mm", "position_true_mm",
                 "taps", "belief"):  # fmt: skip
        t[name] = runs[name][c, k]
    return t


def _decoded(v: np.ndarray) -> np.ndarray:
    return np.array([x.decode() for x in v]) if v.dtype.kind == "S" else v


def arrays(path: Path) -> dict[str, np.ndarray]:
    """Every dataset of the file by its HDF5 path, and its root attributes as `attrs/NAME`
    (text and numbers only), for `--to npz`."""
    out: dict[str, np.ndarray] = {}
    with open_readable(path) as f:
        f.visititems(
            lambda name, obj: (
                out.__setitem__(name, np.asarray(obj[()]))
                if isinstance(obj, h5py.Dataset)
                else None
            )
        )
        for k, v in f.attrs.items():
            v = _text(v) if isinstance(v, bytes) else v
            if isinstance(v, str | int | float | np.number):
                out[f"attrs/{k}"] = np.asarray(v)
    return out


def from_table(t: dict[str, np.ndarray], where: str) -> dataset.Dataset:
    """A dataset from a `taps` table: columns angle_deg and position_mm, the readings as
    sSSS_tTT, and optionally angle_class and position_class (else each distinct angle
    and position is a class)."""
    for need in ("angle_deg", "position_mm"):
        if need not in t:
            raise FormatError(f"{where}: column {need!r} is missing; see docs/formats.md")
    cells = sorted((int(m.group(1)), int(m.group(2)), k) for k in t if (m := READING.match(k)))
    if not cells:
        raise FormatError(
            f"{where}: no reading columns sSSS_tTT (sample, taxel); see docs/formats.md"
        )
    n_s, n_t = cells[-1][0] + 1, max(x for _, x, _ in cells) + 1
    if len(cells) != n_s * n_t:
        raise FormatError(f"{where}: the reading columns are not a full sample x taxel grid")
    raw = np.stack([np.asarray(t[k], dtype=np.float64) for _, _, k in cells], axis=1)
    if not np.all(np.isfinite(raw)) or raw.min() < 0 or raw.max() > 255:
        raise FormatError(f"{where}: readings must be counts 0..255 (8-bit taxels)")
    taps = raw.reshape(-1, n_s, n_t).astype(np.uint8)
    return _with_classes(taps, t, where)


def from_arrays(a: dict[str, np.ndarray], where: str) -> dataset.Dataset:
    """A dataset from NPZ arrays: taps (n, samples, taxels), angle_deg, position_mm and,
    optionally, angle_class, position_class (else each distinct value is a class)."""
    for need in ("taps", "angle_deg", "position_mm"):
        if need not in a:
            raise FormatError(f"{where}: array {need!r} is missing; see docs/formats.md")
    taps = np.asarray(a["taps"])
    if taps.ndim != 3 or taps.size == 0:
        raise FormatError(f"{where}: taps must be (tap, sample, taxel), got shape {taps.shape}")
    if not np.all(np.isfinite(taps)) or taps.min() < 0 or taps.max() > 255:
        raise FormatError(f"{where}: taps must be counts 0..255 (8-bit taxels)")
    return _with_classes(taps.astype(np.uint8), a, where)


def _with_classes(taps: np.ndarray, t: dict[str, np.ndarray], where: str) -> dataset.Dataset:
    n = len(taps)
    ang = np.asarray(t["angle_deg"], dtype=np.float64)
    pos = np.asarray(t["position_mm"], dtype=np.float64)
    if (
        ang.shape != (n,)
        or pos.shape != (n,)
        or not (np.isfinite(ang).all() and np.isfinite(pos).all())
    ):
        raise FormatError(f"{where}: angle_deg and position_mm need one finite value a tap")
    if "angle_class" in t and "position_class" in t:
        ac = np.asarray(t["angle_class"]).astype(np.int64)
        pc = np.asarray(t["position_class"]).astype(np.int64)
        class_ang = np.array([ang[ac == i].mean() for i in range(ac.max() + 1)])
        class_pos = np.array([pos[pc == i].mean() for i in range(pc.max() + 1)])
        if np.isnan(class_ang).any() or np.isnan(class_pos).any():
            raise FormatError(f"{where}: a class index is unused; number the classes 0..k-1")
    else:
        class_ang, ac = np.unique(ang, return_inverse=True)
        class_pos, pc = np.unique(pos, return_inverse=True)
    return dataset.Dataset(
        taps=taps,
        angle_deg=ang,
        position_mm=pos,
        angle_class=ac.astype(np.int64),
        position_class=pc.astype(np.int64),
        class_angle_deg=np.asarray(class_ang, dtype=np.float64),
        class_position_mm=np.asarray(class_pos, dtype=np.float64),
    )
