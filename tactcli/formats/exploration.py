"""Format 'exploration' version 1: contour-following runs and sweeps of `tactcli explore`.

One file holds either runs (`runs/`, `taps/`, `metrics/`) or a sweep's tables
(`sweep/`); docs/formats.md lists every field.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from tactcli.errors import UsageError
from tactcli.formats.common import atomic_h5, open_h5, read_array, write_attrs

FORMAT = "exploration"
VERSION = 1

METRICS = {
    "angle_error_deg": "deg",
    "position_error_mm": "mm",
    "taps_per_decision": "taps",
    "taps": "taps",
    "moves": "moves",
    "closed": "",
    "hausdorff_mm": "mm",
    "offset_error_mm": "mm",
    "clamped_fraction": "",
}


def write(
    path: str | Path,
    attrs: dict[str, Any],
    groups: dict[str, dict[str, np.ndarray]],
    units: dict[str, str] | None = None,
) -> None:
    """Write groups of arrays ({'metrics': {...}, 'runs': {...}}) with root attributes."""
    units = units or {}
    with atomic_h5(path) as f:
        f.attrs["tactcli_format"] = FORMAT
        f.attrs["format_version"] = VERSION
        write_attrs(f, attrs)
        for gname, arrays in groups.items():
            g = f.require_group(gname)
            for name, arr in arrays.items():
                d = g.create_dataset(
                    name, data=arr, compression="gzip" if np.size(arr) > 256 else None
                )
                u = units.get(f"{gname}/{name}", METRICS.get(name) if gname == "metrics" else None)
                if u is not None:
                    d.attrs["units"] = u


def _attr(value: Any) -> Any:
    """An attribute as Python holds it: text as str, a string array as a list of str."""
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray) and value.dtype.kind in "OSU":
        return [v.decode() if isinstance(v, bytes) else str(v) for v in value.tolist()]
    return value


def read(path: str | Path) -> tuple[dict[str, Any], dict[str, dict[str, np.ndarray]]]:
    """Root attributes and every group's arrays; checks the metrics a run file needs."""
    with open_h5(path, FORMAT, VERSION) as f:
        attrs = {k: _attr(v) for k, v in f.attrs.items()}
        groups: dict[str, dict[str, np.ndarray]] = {}
        if "metrics" in f:
            for name in ("angle_error_deg", "position_error_mm", "closed"):  # required
                read_array(f, f"metrics/{name}", ndim=1, kind="fbiu", finite=False)

        def collect(name: str, obj: h5py.Dataset | h5py.Group) -> None:
            if isinstance(obj, h5py.Dataset) and "/" in name:
                parent, leaf = name.rsplit("/", 1)
                groups.setdefault(parent, {})[leaf] = np.asarray(obj[()])

        f.visititems(collect)
        return attrs, groups


def read_benchmark(path: Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """A benchmark file's options and its cells as rows (strings decoded), in one read,
    for plots and the report."""
    attrs, groups = read(path)
    if attrs.get("kind") != "benchmark" or "benchmark" not in groups:
        raise UsageError(f"{path} is not a shape benchmark; write one with `tactcli benchmark`")
    g = groups["benchmark"]
    rows = []
    for i in range(len(g["shape"])):
        row: dict[str, Any] = {}
        for k, v in g.items():
            x = v[i]
            row[k] = x.decode() if isinstance(x, bytes) else x
        t = row["trace"]
        row["trace"] = t[~np.isnan(t[:, 0])]
        rows.append(row)
    return json.loads(attrs["options_json"]), rows
