"""The control layer's pure functions (paper eqs. 10-14).

The equations are compiled functions (numba) of scalars, which the contour sweep's
loop calls; their plain functions (`.py_func`) take numpy arrays for the vectorised
engine, so each is written once.

Beliefs are probabilities over flat classes c = angle_class * n_positions +
position_class on the last axis.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tactcli import jit
from tactcli.perception import bayes
from tactcli.perception.active import normal_step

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
    angle = bayes.marginals(posterior, n_angles, n_positions)[0][..., None] / n_positions  # eq. 6
    joint_shape = (*posterior.shape[:-1], n_angles, n_positions)
    return np.asarray(np.broadcast_to(angle, joint_shape).reshape(posterior.shape))


@jit.njit(cache=True, fastmath=True, inline="always")
def step(angle_deg: Any, d_mm: Any) -> tuple[Any, Any]:
    """Eq. 10: MOVE = (d cos w_dec, d sin w_dec), along the perceived edge."""
    w = np.radians(angle_deg)
    return d_mm * np.cos(w), d_mm * np.sin(w)


@jit.njit(cache=True, fastmath=True, inline="always")
def prior_mix(alpha: Any, beta: Any, p_fwd: Any, n: int) -> Any:
    """Eq. 11: alpha P_fwd + (1 - alpha) P_flat over n classes, with beta = 1 - alpha
    (taken once per contour, in the belief's float type). The same weights give the
    prior's marginals from P_fwd's (n the angles or the positions)."""
    return alpha * p_fwd + beta / n


@jit.njit(cache=True, fastmath=True, inline="always")
def posterior_mix(alpha: Any, beta: Any, p_fwd: Any, posterior: Any) -> Any:
    """Eq. 13: alpha P_fwd + (1 - alpha) P(c|z_t), with beta = 1 - alpha; the same
    weights mix the marginals (eq. 14 decides on them)."""
    return alpha * p_fwd + beta * posterior


@jit.njit(cache=True, fastmath=True, inline="always")
def shift_blocks(src: np.ndarray, scale: Any, shift: int, block: int, dst: np.ndarray) -> None:
    """Eq. 12's shift: within each run of `block` entries, dst[m + shift] = src[m] * scale,
    cyclically (dst is not src). Position-major beliefs shift in blocks of n_angles; an
    angle-major one is one block shifted by shift * n_positions. Unsigned indices spare
    numba's negative-index checks, so the copy vectorises."""
    u = np.uint64
    nb_ = u(block)
    s = u(shift % block)
    for q in range(u(src.shape[0] // block)):
        b = q * nb_
        for m in range(nb_ - s):
            dst[b + m + s] = src[b + m] * scale
        for m in range(nb_ - s, nb_):
            dst[b + m + s - nb_] = src[b + m] * scale


def exploratory_move(angle_deg: F64, d_mm: float) -> F64:
    """Eq. 10 for each row: the moves along the perceived edges (..., 2)."""
    dx, dy = step.py_func(np.asarray(angle_deg, dtype=np.float64), d_mm)
    return np.stack([dx, dy], axis=-1)


def normal_move(angle_deg: F64, distance_mm: F64) -> F64:
    """Eq. 9's repositioning moves along the outward normals of the perceived edges (..., 2)."""
    a = np.asarray(angle_deg, dtype=np.float64)
    dx, dy = normal_step.py_func(a, np.asarray(distance_mm, dtype=np.float64))
    return np.stack([dx, dy], axis=-1)


def forward_shift(belief: F64, n_angles: int, n_positions: int, shift_classes: int) -> F64:
    """Eq. 12: the forward model moves the angle belief by `shift_classes` classes.

    A positive shift moves mass to larger angles: the direction of travel when
    following a convex outline counter-clockwise. Position beliefs are untouched.
    Rows are angle-major, so the shift is one cyclic block of shift * n_positions.
    """
    src = np.ascontiguousarray(belief, dtype=np.float64).reshape(-1, n_angles * n_positions)
    out = np.empty_like(src)
    for row, dst in zip(src, out, strict=True):
        shift_blocks(row, 1.0, shift_classes * n_positions, row.shape[0], dst)
    return out.reshape(np.shape(belief))


def weighted_prior(p_fwd: F64, alpha: F64 | float) -> F64:
    """Eq. 11 for each row (alpha one per row, or shared)."""
    a = np.asarray(alpha, dtype=np.float64)[..., None] if np.ndim(alpha) else alpha
    return np.asarray(prior_mix.py_func(a, 1.0 - a, p_fwd, p_fwd.shape[-1]))


def weighted_posterior(p_fwd: F64, posterior: F64, alpha: F64 | float) -> F64:
    """Eq. 13 for each row (alpha one per row, or shared)."""
    a = np.asarray(alpha, dtype=np.float64)[..., None] if np.ndim(alpha) else alpha
    return np.asarray(posterior_mix.py_func(a, 1.0 - a, p_fwd, posterior))
