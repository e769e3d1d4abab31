"""Format 'evaluation' version 1: Monte Carlo results of `tactcli evaluate`."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tactcli.formats.common import atomic_h5, open_h5, read_array, write_attrs

FORMAT = "evaluation"
VERSION = 1

#: Per-threshold summaries under each mode group, with their units.
SUMMARY_FIELDS = {
    "angle_error_deg": "deg",
    "angle_error_se": "deg",
    "position_error_mm": "mm",
    "position_error_se": "mm",
    "decision_taps": "taps",
    "decision_taps_se": "taps",
    "capped_fraction": "",
}
PER_CLASS_FIELDS = {
    "per_class_angle_error_deg": "deg",
    "per_class_position_error_mm": "mm",
    "per_class_trials": "trials",
}


@dataclass
class ModeResults:
    thresholds: np.ndarray
    summary: dict[str, np.ndarray]  # SUMMARY_FIELDS -> (n_thresholds,)
    per_class: dict[str, np.ndarray]  # PER_CLASS_FIELDS -> (n_thresholds, n_angles, n_positions)

    def pooled_angle_error(
        self, min_threshold: float | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Angle error by initial class (n_angles, n_positions), NaN where no trial, and its
        trials, pooling the thresholds >= `min_threshold` (all when None; the highest when
        none qualifies): a single threshold leaves few trials per class. Also returns the
        thresholds pooled."""
        use = np.ones(len(self.thresholds), dtype=bool)
        if min_threshold is not None:
            use = self.thresholds >= min_threshold
            if not use.any():
                use = self.thresholds == self.thresholds.max()
        err = np.nan_to_num(self.per_class["per_class_angle_error_deg"][use])
        n_t = self.per_class["per_class_trials"][use]
        n = n_t.sum(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            return (err * n_t).sum(axis=0) / n, n, self.thresholds[use]

    def angle_error_by_position(
        self, min_threshold: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Angle error per position class pooled over angles and thresholds (inf where no
        trial), and its trials; thresholds chosen as in `pooled_angle_error`."""
        err, n, _ = self.pooled_angle_error(min_threshold)
        trials = n.sum(axis=0)
        per_pos = np.nansum(err * n, axis=0) / np.maximum(trials, 1)
        per_pos[trials == 0] = np.inf
        return per_pos, trials


@dataclass
class EvaluationFile:
    modes: dict[str, ModeResults]
    class_angle_deg: np.ndarray
    class_position_mm: np.ndarray
    fixation_class: int
    fixation_mm: float
    attrs: dict[str, Any] = field(default_factory=dict)


def write(path: str | Path, ev: EvaluationFile) -> None:
    with atomic_h5(path) as f:
        f.attrs["tactcli_format"] = FORMAT
        f.attrs["format_version"] = VERSION
        f.attrs["fixation_class"] = int(ev.fixation_class)
        f.attrs["fixation_mm"] = float(ev.fixation_mm)
        write_attrs(f, ev.attrs)
        g = f.create_group("classes")
        g.create_dataset("angle_deg", data=ev.class_angle_deg).attrs["units"] = "deg"
        g.create_dataset("position_mm", data=ev.class_position_mm).attrs["units"] = "mm"
        for mode, res in ev.modes.items():
            m = f.create_group(mode)
            m.create_dataset("thresholds", data=res.thresholds)
            for name, unit in SUMMARY_FIELDS.items():
                m.create_dataset(name, data=res.summary[name]).attrs["units"] = unit
            for name, unit in PER_CLASS_FIELDS.items():
                d = m.create_dataset(name, data=res.per_class[name], compression="gzip")
                d.attrs["units"] = unit
                d.attrs["axes"] = "threshold, angle class, initial position class"


def read(path: str | Path) -> EvaluationFile:
    with open_h5(path, FORMAT, VERSION) as f:
        ang = read_array(f, "classes/angle_deg", ndim=1, kind="if")
        pos = read_array(f, "classes/position_mm", ndim=1, kind="if")
        modes = {}
        for mode in ("passive", "active"):
            if mode not in f:
                continue
            th = read_array(f, f"{mode}/thresholds", ndim=1, kind="f")
            n = len(th)
            summary = {
                k: read_array(f, f"{mode}/{k}", ndim=1, kind="f", shape=(n,))
                for k in ("angle_error_deg", "position_error_mm", "decision_taps")
            }
            for k in SUMMARY_FIELDS:
                if k not in summary and f"{mode}/{k}" in f:
                    summary[k] = read_array(f, f"{mode}/{k}", ndim=1, kind="f", shape=(n,))
            per_class = {
                k: read_array(
                    f,
                    f"{mode}/{k}",
                    ndim=3,
                    kind="fiu",
                    shape=(n, len(ang), len(pos)),
                    finite=False,
                )
                for k in PER_CLASS_FIELDS
                if f"{mode}/{k}" in f
            }
            modes[mode] = ModeResults(th, summary, per_class)
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        return EvaluationFile(
            modes,
            ang,
            pos,
            int(f.attrs.get("fixation_class", -1)),
            float(f.attrs.get("fixation_mm", np.nan)),
            attrs,
        )
