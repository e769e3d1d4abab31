"""Recursive Bayesian evidence accumulation over position-angle classes (paper eqs. 3-6),
in numpy: the documented reference the compiled kernel (kernel.py) is tested against.

Beliefs are kept as log probabilities over flat classes
c = angle_class * n_positions + position_class, the last axis of every array.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


def flat_log_prior(n_classes: int, batch: tuple[int, ...] = ()) -> F64:
    """log P(c|z_0) = log 1/N: the uniform prior."""
    return np.full((*batch, n_classes), -np.log(n_classes))


def log_normalize(log_p: F64) -> F64:
    """Shift log beliefs so they sum to one, safely for any finite values."""
    m = np.max(log_p, axis=-1, keepdims=True)
    lse = m + np.log(np.sum(np.exp(log_p - m), axis=-1, keepdims=True))
    return np.asarray(log_p - lse)


def update(log_prior: F64, log_lik: F64) -> F64:
    """Posterior after one tap, eq. 3, with the evidence of eq. 4 as the normaliser.

    P(c|z_1:t) = P(z_t|c) P(c|z_1:t-1) / sum_n P(z_t|c_n) P(c_n|z_1:t-1)
    """
    return log_normalize(log_prior + log_lik)


def marginals(post: F64, n_angles: int, n_positions: int) -> tuple[F64, F64]:
    """Angle belief P(w_i|z) (eq. 6) and position belief P(x_l|z) (eq. 5) from probabilities."""
    joint = post.reshape(*post.shape[:-1], n_angles, n_positions)
    return np.asarray(joint.sum(axis=-1)), np.asarray(joint.sum(axis=-2))
