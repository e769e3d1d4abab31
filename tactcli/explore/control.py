"""The control layer's pure functions (paper eqs. 10-14).

Beliefs are probabilities over flat classes c = angle_class * n_positions +
position_class on the last axis.
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


class Strategy(StrEnum):
    """Sensorimotor strategies of Sec. 3.6."""

    none = "none"
    weighted_prior = "weighted-prior"
    weighted_posterior = "weighted-posterior"


class Prediction(StrEnum):
    """What eq. 12 shifts into P_fwd for the next decision (docs/exploration.md).

    For the weighted prior, `mixture` and `posterior` are the same belief.
    """

    mixture = "mixture"  # the decided belief: for the weighted posterior, eq. 13's mixture
    posterior = "posterior"  # the active-perception posterior P(c|z_t), positions carried
    angle = "angle"  # that posterior's angle marginal, positions flat (Sec. 3.6.1)


#: The compiled loop's integer codes (compiled.py branches on them).
STRATEGY_CODES = {s.value: i for i, s in enumerate(Strategy)}
PREDICTION_CODES = {p.value: i for i, p in enumerate(Prediction)}
#: Eq. 12 as printed: P(x_l, w_i + Delta | z~_T), the preceding step's active posterior
#: (Fig. 8b: "the updated posterior is shifted") with its positions carried.
DEFAULT_PREDICTION = Prediction.posterior


def prediction_source(
    decided: F64, posterior: F64, n_angles: int, n_positions: int, prediction: Prediction
) -> F64:
    """The belief the forward model (eq. 12) shifts, under each reading of eqs. 11-13."""
    if prediction is Prediction.mixture:
        return decided
    if prediction is Prediction.posterior:
        return posterior
    joint = posterior.reshape(*posterior.shape[:-1], n_angles, n_positions)
    angle = joint.sum(axis=-1, keepdims=True) / n_positions
    return np.asarray(np.broadcast_to(angle, joint.shape).reshape(posterior.shape))


def exploratory_move(angle_deg: F64, d_mm: float) -> F64:
    """Eq. 10: MOVE = (d cos w_dec, d sin w_dec), along the perceived edge (..., 2)."""
    w = np.radians(np.asarray(angle_deg, dtype=np.float64))
    return np.stack([d_mm * np.cos(w), d_mm * np.sin(w)], axis=-1)


def normal_move(angle_deg: F64, distance_mm: F64) -> F64:
    """An active repositioning (eq. 9) along the outward normal of the perceived edge (..., 2)."""
    n = np.radians(np.asarray(angle_deg, dtype=np.float64) - 90.0)
    dist = np.asarray(distance_mm, dtype=np.float64)
    return np.stack([dist * np.cos(n), dist * np.sin(n)], axis=-1)


def forward_shift(belief: F64, n_angles: int, n_positions: int, shift_classes: int) -> F64:
    """Eq. 12: the forward model moves the angle belief by `shift_classes` classes.

    A positive shift moves mass to larger angles: the direction of travel when
    following a convex outline counter-clockwise. Position beliefs are untouched.
    """
    joint = belief.reshape(*belief.shape[:-1], n_angles, n_positions)
    return np.asarray(np.roll(joint, shift_classes, axis=-2).reshape(belief.shape))


def weighted_prior(p_fwd: F64, alpha: F64 | float) -> F64:
    """Eq. 11: P_prior = alpha * P_fwd + (1 - alpha) * P_flat."""
    a = np.asarray(alpha, dtype=np.float64)[..., None] if np.ndim(alpha) else alpha
    n = p_fwd.shape[-1]
    return np.asarray(a * p_fwd + (1.0 - a) / n)


def weighted_posterior(p_fwd: F64, posterior: F64, alpha: F64 | float) -> F64:
    """Eq. 13: P_posterior = alpha * P_fwd + (1 - alpha) * P(c|z_t)."""
    a = np.asarray(alpha, dtype=np.float64)[..., None] if np.ndim(alpha) else alpha
    return np.asarray(a * p_fwd + (1.0 - a) * posterior)
