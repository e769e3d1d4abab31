"""Fit a model file from a dataset file, with a sanity accuracy figure."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tactcli.errors import FormatError, UsageError
from tactcli.evidence.bank import check_compatible
from tactcli.formats import dataset
from tactcli.formats import model as model_file
from tactcli.formats.common import check_output, provenance_attrs
from tactcli.perception.decision import circular_error_deg
from tactcli.perception.likelihood import Evidence
from tactcli.perception.model import (
    DEFAULT_BINS,
    DEFAULT_EPSILON,
    DEFAULT_EVIDENCE,
    HistogramModel,
)


@dataclass
class TrainConfig:
    dataset: Path
    out: Path
    n_bins: int = DEFAULT_BINS
    epsilon: float = DEFAULT_EPSILON
    value_min: float | None = None
    value_max: float | None = None
    test: Path | None = None
    force: bool = False
    evidence: Evidence = DEFAULT_EVIDENCE


@dataclass
class TrainResult:
    model: HistogramModel
    train_accuracy: float
    test_accuracy: float | None
    train_angle_error_deg: float
    test_angle_error_deg: float | None
    seconds: float


def check_coverage(ds: dataset.Dataset) -> None:
    """Every class of the grid needs at least one tap to have a histogram."""
    present = np.bincount(ds.class_index, minlength=ds.n_classes)
    empty = np.flatnonzero(present == 0)
    if empty.size:
        a, p = divmod(int(empty[0]), ds.n_positions)
        raise FormatError(
            f"{ds.path}: class (angle {ds.class_angle_deg[a]:g} deg, position "
            f"{ds.class_position_mm[p]:g} mm) has no taps ({empty.size} empty classes); "
            "collect the full grid or resume the collection"
        )


def single_tap_scores(model: HistogramModel, ds: dataset.Dataset) -> tuple[float, float]:
    """Single-tap MAP class accuracy and mean angle error (deg) over the file's taps."""
    correct = 0
    err = 0.0
    for s in range(0, len(ds.taps), 2048):
        ll = model.log_likelihood(ds.taps[s : s + 2048])
        pred = ll.argmax(axis=1)
        truth = ds.class_index[s : s + 2048]
        correct += int(np.sum(pred == truth))
        err += float(
            np.sum(
                circular_error_deg(
                    model.class_angle_deg[pred // model.n_positions],
                    ds.class_angle_deg[truth // ds.n_positions],
                )
            )
        )
    return correct / len(ds.taps), err / len(ds.taps)


def simulator_of(ds: dataset.Dataset) -> dict[str, object] | None:
    """The simulator parameters a simulated dataset was collected with (rig_json)."""
    try:
        rig = json.loads(str(ds.attrs.get("rig_json", "{}")))
    except ValueError:
        return None
    sim = rig.get("simulator") if isinstance(rig, dict) else None
    return sim if isinstance(sim, dict) else None


def run(cfg: TrainConfig) -> TrainResult:
    import time

    if cfg.n_bins < 1:
        raise UsageError("--bins must be at least 1; the paper uses 100")
    if not cfg.epsilon > 0:
        raise UsageError("--epsilon must be positive: empty bins would give log 0")
    if (cfg.value_min is None) != (cfg.value_max is None):
        raise UsageError("give both --min and --max to fix the bin range, or neither")
    if cfg.value_min is not None and cfg.value_max is not None and cfg.value_max <= cfg.value_min:
        raise UsageError("--max must be larger than --min")
    out = check_output(cfg.out, cfg.force)
    t0 = time.perf_counter()
    ds = dataset.read(cfg.dataset)
    check_coverage(ds)
    test = dataset.read(cfg.test) if cfg.test else None
    rng = None if cfg.value_min is None else (float(cfg.value_min), float(cfg.value_max))  # type: ignore[arg-type]
    model = HistogramModel.fit(
        ds.taps,
        ds.angle_class,
        ds.position_class,
        ds.class_angle_deg,
        ds.class_position_mm,
        cfg.n_bins,
        cfg.epsilon,
        rng,
        cfg.evidence,
    )
    if test is not None:
        check_compatible(model, test)
    options = {
        "n_bins": cfg.n_bins,
        "epsilon": cfg.epsilon,
        "evidence": Evidence(cfg.evidence).value,
        "value_min": cfg.value_min,
        "value_max": cfg.value_max,
    }
    inputs: dict[str, str | Path] = {"dataset": cfg.dataset}
    acc, err = single_tap_scores(model, ds)
    t_acc = t_err = None
    if test is not None and cfg.test is not None:
        inputs["test"] = cfg.test
        t_acc, t_err = single_tap_scores(model, test)
    attrs = provenance_attrs(options, inputs)
    attrs.update(
        {
            "train_single_tap_accuracy": acc,
            "train_single_tap_angle_error_deg": err,
            "n_training_taps": len(ds.taps),
            "sensor": ds.sensor,
        }
    )
    sim = simulator_of(ds)
    if sim is not None:
        attrs["simulator_json"] = json.dumps(sim)
    if t_acc is not None:
        attrs.update({"test_single_tap_accuracy": t_acc, "test_single_tap_angle_error_deg": t_err})
    model_file.save(model, out, attrs)
    return TrainResult(model, acc, t_acc, err, t_err, time.perf_counter() - t0)
