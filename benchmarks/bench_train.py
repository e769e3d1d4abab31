"""Fitting and scoring the histogram model.

Bars: fit 2 s; 6,480 taps x 1,296 classes 2 s; one tap 1 ms.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from _common import median_seconds, report

from tactcli.collect.run import CollectConfig, run
from tactcli.formats import dataset
from tactcli.perception.likelihood import evidence_divisor
from tactcli.perception.model import HistogramModel


def plain_log_likelihood(tap: np.ndarray, model: HistogramModel) -> np.ndarray:
    """Eq. 2 as a loop over classes and taxels (vectorised over samples only), summed over
    both and divided as the model's normalisation says (docs/evidence.md)."""
    lp = model.log_p.reshape(model.n_classes, model.n_taxels, model.n_bins)
    b = np.clip(np.searchsorted(model.edges, tap, side="right") - 1, 0, model.n_bins - 1)
    n_samples = tap.shape[0]
    divisor = evidence_divisor(model.evidence, n_samples, model.n_taxels)
    out = np.empty(model.n_classes)
    for c in range(model.n_classes):
        out[c] = sum(lp[c, k, b[:, k]].sum() for k in range(model.n_taxels)) / divisor
    return out


def main() -> None:
    with tempfile.TemporaryDirectory() as d:
        run(CollectConfig(out=Path(d) / "train.h5"))
        run(CollectConfig(out=Path(d) / "test.h5", seed=2))
        tr, te = dataset.read(Path(d) / "train.h5"), dataset.read(Path(d) / "test.h5")

    def fit() -> HistogramModel:
        return HistogramModel.fit(
            tr.taps, tr.angle_class, tr.position_class, tr.class_angle_deg, tr.class_position_mm
        )

    report("fit: 6,480 taps, 1,296 classes x 12 taxels x 100 bins", median_seconds(fit), bar=2.0)
    m = fit()
    report(
        "log-likelihood: 6,480 test taps x 1,296 classes",
        median_seconds(lambda: m.log_likelihood(te.taps)),
        bar=2.0,
    )
    one = te.taps[:1]
    t1 = median_seconds(lambda: m.log_likelihood(one), repeats=51)
    report("log-likelihood: one tap x 1,296 classes", t1, bar=1e-3, unit="ms")
    tp = median_seconds(lambda: plain_log_likelihood(one[0], m), repeats=3)
    report("log-likelihood: one tap, loop over classes (plain reference)", tp, unit="ms")
    np.testing.assert_allclose(plain_log_likelihood(one[0], m), m.log_likelihood(one)[0])
    print(f"{'ratio plain / vectorised (one tap)':<58} {tp / t1:10.1f} x")


if __name__ == "__main__":
    main()
