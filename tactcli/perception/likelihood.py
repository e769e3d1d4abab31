"""The histogram measurement model (paper Sec. 3.4.2, eqs. 1-2).

Classes are flat indices c = angle_class * n_positions + position_class.

How much one tap's log-likelihood weighs (docs/evidence.md): eq. 2 as printed is the
mean over samples and taxels (`mean`); `taxel-sum` sums the taxels' terms and averages
the samples (12 x eq. 2 for the iCub fingertip); `sum` sums both, the full i.i.d. joint
likelihood (1,200 x eq. 2).
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from tactcli import jit

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


class Evidence(StrEnum):
    """The normalisation of eq. 2: what one tap's log-likelihood is divided by."""

    mean = "mean"  # eq. 2 as printed: / (N_samples * N_taxels)
    taxel_sum = "taxel-sum"  # taxels summed, samples averaged: / N_samples
    sum = "sum"  # every sample and taxel summed: / 1


def evidence_divisor(evidence: Evidence, n_samples: int, n_taxels: int) -> int:
    """The divisor of eq. 2's double sum under each normalisation."""
    if evidence is Evidence.mean:
        return n_samples * n_taxels
    if evidence is Evidence.taxel_sum:
        return n_samples
    return 1


def uniform_bin_edges(lo: float, hi: float, n_bins: int) -> F64:
    """`n_bins + 1` equally spaced edges from `lo` to `hi` (the training data's range)."""
    if n_bins < 1:
        raise ValueError("n_bins must be at least 1")
    if not hi > lo:
        hi = lo + 1.0  # constant data: one-unit-wide bins keep the model defined
    return np.linspace(lo, hi, n_bins + 1)


def bin_index(samples: NDArray[np.generic], edges: F64) -> I64:
    """Bin of each sample; values outside the edges go to the end bins.

    8-bit samples (the skin's counts) take their bin from a 256-entry table of the same
    search, so a bank of thousands of taps is binned by one lookup per sample."""
    n_bins = len(edges) - 1
    samples = np.asarray(samples)
    if samples.dtype == np.uint8:
        table = bin_index(np.arange(256, dtype=np.int64), edges)
        return np.asarray(table[samples.view(np.uint8)])
    idx = np.searchsorted(edges, samples, side="right") - 1
    return np.clip(idx, 0, n_bins - 1).astype(np.int64)


def tap_bin_counts(taps: NDArray[np.generic], edges: F64) -> I64:
    """Per-tap histogram counts (n_taps, n_taxels, n_bins) of each taxel's samples."""
    return np.asarray(_count_bins(bin_index(taps, edges), len(edges) - 1))


@jit.njit(cache=True)
def _count_bins(b: np.ndarray, n_bins: int) -> np.ndarray:
    """Counts of each tap's bins (n, S, K) -> (n, K, n_bins); integers, so exact."""
    n, n_s, k = b.shape
    out = np.zeros((n, k, n_bins), np.int64)
    for i in range(n):
        for j in range(n_s):
            for t in range(k):
                out[i, t, b[i, j, t]] += 1
    return out


def class_histograms(
    taps: NDArray[np.generic], class_index: I64, n_classes: int, edges: F64
) -> I64:
    """h_kn(b) of eq. 1: sample counts per class, taxel and bin (n_classes, n_taxels, n_bins)."""
    _, _, k = taps.shape
    n_bins = len(edges) - 1
    b = bin_index(taps, edges)  # (n, S, K)
    flat = (class_index[:, None, None] * k + np.arange(k)[None, None, :]) * n_bins + b
    counts = np.bincount(flat.ravel(), minlength=n_classes * k * n_bins)
    return counts.reshape(n_classes, k, n_bins).astype(np.int64)


def log_probabilities(counts: I64, epsilon: float) -> F64:
    """log P_k(b|c) of eq. 1, regularised: (h + eps) / (sum_b h + n_bins * eps)."""
    if epsilon <= 0:
        raise ValueError("epsilon must be positive: empty bins would give log 0")
    h = counts.astype(np.float64)
    n_bins = h.shape[-1]
    total = h.sum(axis=-1, keepdims=True) + n_bins * epsilon
    return np.asarray(np.log(h + epsilon) - np.log(total))


def log_likelihood(
    taps: NDArray[np.generic], log_p: F64, edges: F64, evidence: Evidence = Evidence.mean
) -> F64:
    """log P(z|c) of eq. 2 for each tap and class (n_taps, n_classes).

    The sum over samples and taxels of log P_k(s_k(j)|c) divided as `evidence` says
    (eq. 2 as printed: the mean), computed as each tap's bin counts times the log table:
    one matrix product for all classes.
    """
    n, s, k = taps.shape
    counts = tap_bin_counts(taps, edges).reshape(n, -1).astype(np.float64)
    table = log_p.reshape(log_p.shape[0], -1)
    if table.shape[1] != counts.shape[1]:
        raise ValueError(
            f"taps give {k} taxels x {len(edges) - 1} bins but the model has "
            f"{log_p.shape[1]} x {log_p.shape[2]}"
        )
    return np.asarray((counts @ table.T) / evidence_divisor(evidence, s, k))


def log_likelihood_few(
    taps: NDArray[np.generic], table_t: F64, edges: F64, evidence: Evidence = Evidence.mean
) -> F64:
    """Eq. 2 on the bins the taps occupy, from the transposed log table
    (n_taxels * n_bins, n_classes): a tap fills at most n_samples of its taxel-bins, and
    a hold-phase taxel only a handful, so only those rows are summed (compiled:
    `_occupied_rows`). Equals `log_likelihood` to rounding."""
    _, s, k = taps.shape
    n_bins = len(edges) - 1
    if table_t.shape[0] != k * n_bins:
        raise ValueError(
            f"taps give {k} taxels x {n_bins} bins but the model has {table_t.shape[0]} taxel-bins"
        )
    bins = np.ascontiguousarray(bin_index(taps, edges))
    out = _occupied_rows(bins, table_t, n_bins)
    return np.asarray(out / evidence_divisor(evidence, s, k))


@jit.njit(cache=True)
def _occupied_rows(bins: I64, table_t: F64, n_bins: int) -> F64:
    """Per tap (n, S, K bins): the sum over its occupied taxel-bins of the bin's sample
    count times that row of the log table (n, n_classes)."""
    n, n_s, k = bins.shape
    n_c = table_t.shape[1]
    out = np.zeros((n, n_c))
    counts = np.zeros(k * n_bins, np.int64)
    for i in range(n):
        for j in range(n_s):
            for t in range(k):
                counts[t * n_bins + bins[i, j, t]] += 1
        for j in range(n_s):
            for t in range(k):
                row = t * n_bins + bins[i, j, t]
                c = counts[row]
                if c == 0:
                    continue  # this taxel-bin is summed already
                counts[row] = 0
                w = float(c)
                for q in range(n_c):
                    out[i, q] += w * table_t[row, q]
    return out
