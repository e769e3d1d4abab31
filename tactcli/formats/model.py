"""Format 'model' version 1: the histogram likelihood model written by `tactcli train`."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tactcli.errors import FormatError
from tactcli.formats.common import atomic_h5, attr_float, open_h5, read_array, write_attrs
from tactcli.perception.likelihood import Evidence
from tactcli.perception.model import HistogramModel

FORMAT = "model"
VERSION = 1


@dataclass
class ModelFile:
    log_likelihood: np.ndarray  # (n_angles, n_positions, n_taxels, n_bins) log P_k(b|c)
    bin_edges: np.ndarray  # (n_bins + 1,)
    class_angle_deg: np.ndarray
    class_position_mm: np.ndarray
    epsilon: float
    counts: np.ndarray | None = None  # (n_angles, n_positions, n_taxels, n_bins) h_kn(b)
    attrs: dict[str, Any] = field(default_factory=dict)
    #: eq. 2's normalisation (docs/evidence.md); files from before it was stored are "mean"
    evidence: str = "mean"


def write(path: str | Path, m: ModelFile) -> None:
    with atomic_h5(path) as f:
        f.attrs["tactcli_format"] = FORMAT
        f.attrs["format_version"] = VERSION
        f.attrs["epsilon"] = float(m.epsilon)
        f.attrs["evidence"] = m.evidence
        write_attrs(f, m.attrs)
        d = f.create_dataset(
            "log_likelihood",
            data=m.log_likelihood,
            compression="gzip",
            compression_opts=4,
            shuffle=True,
        )
        d.attrs["description"] = "log P_k(b|c) (eq. 1), axes (angle, position, taxel, bin)"
        d.attrs["units"] = "natural log"
        e = f.create_dataset("bin_edges", data=m.bin_edges)
        e.attrs["units"] = "counts"
        e.attrs["description"] = "uniform edges; samples outside go to the end bins"
        if m.counts is not None:
            c = f.create_dataset("counts", data=m.counts, compression="gzip", shuffle=True)
            c.attrs["description"] = "training sample counts h_kn(b), same axes"
        g = f.create_group("classes")
        g.create_dataset("angle_deg", data=m.class_angle_deg)
        g.create_dataset("position_mm", data=m.class_position_mm)
        g["angle_deg"].attrs["units"] = "deg"
        g["position_mm"].attrs["units"] = "mm"


def read(path: str | Path) -> ModelFile:
    with open_h5(path, FORMAT, VERSION) as f:
        ll = read_array(f, "log_likelihood", ndim=4, kind="f")
        edges = read_array(f, "bin_edges", ndim=1, kind="if", shape=(ll.shape[3] + 1,))
        ang = read_array(f, "classes/angle_deg", ndim=1, kind="if", shape=(ll.shape[0],))
        pos = read_array(f, "classes/position_mm", ndim=1, kind="if", shape=(ll.shape[1],))
        if np.any(ll > 1e-9):
            raise FormatError(
                f"{Path(path).name}: 'log_likelihood' holds values above 0 (log P > 0)"
            )
        if np.any(np.diff(edges) <= 0):
            raise FormatError(f"{Path(path).name}: 'bin_edges' must increase strictly")
        counts = read_array(f, "counts", ndim=4, kind="iu") if "counts" in f else None
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        evidence = str(attrs.get("evidence", "mean"))
        if evidence not in set(Evidence):
            raise FormatError(
                f"{Path(path).name}: attribute evidence is {evidence!r}; "
                f"it must be one of {', '.join(Evidence)}"
            )
        return ModelFile(
            log_likelihood=ll.astype(np.float64),
            bin_edges=edges.astype(np.float64),
            class_angle_deg=ang.astype(np.float64),
            class_position_mm=pos.astype(np.float64),
            epsilon=attr_float(f, "epsilon"),
            counts=counts,
            attrs=attrs,
            evidence=evidence,
        )


def save(model: HistogramModel, path: str | Path, attrs: dict[str, Any] | None = None) -> None:
    """Write a trained model (its tables and the provenance `attrs`) atomically."""
    write(
        path,
        ModelFile(
            model.log_p,
            model.edges,
            model.class_angle_deg,
            model.class_position_mm,
            model.epsilon,
            model.counts,
            attrs or {},
            model.evidence.value,
        ),
    )


def load(path: str | Path) -> HistogramModel:
    """A trained model, checked, ready to score taps."""
    m = read(path)
    return HistogramModel(
        m.log_likelihood,
        m.bin_edges,
        m.class_angle_deg,
        m.class_position_mm,
        m.epsilon,
        m.counts,
        Evidence(m.evidence),
        dict(m.attrs),
    )
