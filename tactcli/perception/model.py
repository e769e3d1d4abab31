"""The histogram likelihood model as an object: fit, save, load, log-likelihood of taps."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tactcli.perception import likelihood as lk

DEFAULT_BINS = 100
DEFAULT_EPSILON = 0.01
DEFAULT_EVIDENCE = lk.Evidence.taxel_sum  # what Sec. 4.1 supports: docs/evidence.md


@dataclass
class HistogramModel:
    """log P_k(b|c) over classes (angle, position), taxels and bins (eqs. 1-2)."""

    log_p: NDArray[np.float64]  # (n_angles, n_positions, n_taxels, n_bins)
    edges: NDArray[np.float64]
    class_angle_deg: NDArray[np.float64]
    class_position_mm: NDArray[np.float64]
    epsilon: float
    counts: NDArray[np.int64] | None = None
    evidence: lk.Evidence = DEFAULT_EVIDENCE  # eq. 2's normalisation
    #: the model file's provenance attributes (empty for a model fitted in memory)
    attrs: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)
    #: log_p as (n_taxels * n_bins, n_classes), built on the first call of log_likelihood
    _table_t: NDArray[np.float64] | None = field(default=None, repr=False, compare=False)

    @property
    def n_angles(self) -> int:
        return int(self.log_p.shape[0])

    @property
    def n_positions(self) -> int:
        return int(self.log_p.shape[1])

    @property
    def n_classes(self) -> int:
        return self.n_angles * self.n_positions

    @property
    def n_taxels(self) -> int:
        return int(self.log_p.shape[2])

    @property
    def n_bins(self) -> int:
        return int(self.log_p.shape[3])

    @classmethod
    def fit(
        cls,
        taps: NDArray[np.generic],
        angle_class: NDArray[np.int64],
        position_class: NDArray[np.int64],
        class_angle_deg: NDArray[np.float64],
        class_position_mm: NDArray[np.float64],
        n_bins: int = DEFAULT_BINS,
        epsilon: float = DEFAULT_EPSILON,
        value_range: tuple[float, float] | None = None,
        evidence: lk.Evidence = DEFAULT_EVIDENCE,
    ) -> HistogramModel:
        """Fit eq. 1 on training taps; bins span the data's range unless `value_range` is given."""
        lo, hi = value_range if value_range else (float(taps.min()), float(taps.max()))
        edges = lk.uniform_bin_edges(lo, hi, n_bins)
        n_a, n_p = len(class_angle_deg), len(class_position_mm)
        idx = np.asarray(angle_class, dtype=np.int64) * n_p + np.asarray(position_class)
        counts = lk.class_histograms(taps, idx, n_a * n_p, edges)
        log_p = lk.log_probabilities(counts, epsilon)
        k = taps.shape[2]
        return cls(
            log_p=log_p.reshape(n_a, n_p, k, n_bins),
            edges=edges,
            class_angle_deg=np.asarray(class_angle_deg, dtype=np.float64),
            class_position_mm=np.asarray(class_position_mm, dtype=np.float64),
            epsilon=float(epsilon),
            counts=counts.reshape(n_a, n_p, k, n_bins),
            evidence=lk.Evidence(evidence),
        )

    def log_likelihood(self, taps: NDArray[np.generic]) -> NDArray[np.float64]:
        """Eq. 2 for a batch of taps (n, n_samples, n_taxels): (n, n_classes), summed over
        the bins each tap occupies (`likelihood.log_likelihood_few`; `log_likelihood` is
        the dense reference the tests hold it to)."""
        if self._table_t is None:
            self._table_t = np.ascontiguousarray(self.log_p.reshape(self.n_classes, -1).T)
        return lk.log_likelihood_few(taps, self._table_t, self.edges, self.evidence)
