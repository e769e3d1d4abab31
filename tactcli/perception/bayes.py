"""Recursive Bayesian evidence accumulation over position-angle classes (paper eqs. 3-6).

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


def update_prob(prior: F64, lik: F64, restart: float) -> F64:
    """Eq. 3 on probabilities rather than logs, normalised by eq. 4 (the live engine).

    A row whose every class underflows to 0 (evidence summed over samples) restarts from
    this tap alone, the prior taken as `restart` everywhere (the flat prior).
    """
    p = prior * lik
    total = p.sum(axis=-1, keepdims=True)
    dead = ~(total[..., 0] > 0.0)
    if dead.any():
        p[dead] = lik[dead] * restart
        total[dead] = p[dead].sum(axis=-1, keepdims=True)
    p /= total
    return p
