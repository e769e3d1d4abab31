"""Forward models: how the belief is carried to the next exploratory step (paper eq. 12).

`fixed` is the paper's: shift the angle belief by Delta (one 5 deg class) per step,
exact only on its circle. `adaptive` estimates the turn per step online from the
decided angles with a scalar Kalman filter, per contour (docs/forward.md):

    y_k   = wrap(w_k - w_{k-1})                  observed turn, deg per step
    P-    = P + q                                predict: the turn rate drifts slowly
    nu    = y_k - r,  S = P- + R                 innovation and its variance
    |nu| <= gate sqrt(S):  K = P- / S,  r = r + K nu,  P = (1 - K) P-
    |nu| >  gate sqrt(S):  r, P kept             a jump (corner, wrong decision)
    P_fwd(x, w) = sum_j N(w - w_j; r, s^2) P(x, w_j)
    s^2   = max(0, P + q + g max(0, nu^2 - gate^2 S) - step^2 / 12)

It starts from the fixed model's turn (r0 = Delta) with a wide variance, so on the
paper's circle it is the fixed model from the first step, and elsewhere it learns
the turn within a few decisions. A jump is not learnt as a turn rate (a corner
turns once); it widens the next prediction through g nu^2 instead of locking onto it.

`oracle` (engine.py) shifts by the edge's true turn read from the outline: not a model
a robot can run, but the bound on what any forward model could gain on a shape.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from tactcli.angles import wrap_deg

F64 = NDArray[np.float64]


class ForwardModel(StrEnum):
    """How eq. 12 carries the belief to the next step (docs/forward.md)."""

    fixed = "fixed"  # the paper's: shift by Delta
    adaptive = "adaptive"  # the turn per step, estimated online
    oracle = "oracle"  # the outline's true turn: a bound, replay and sim only


@dataclass(frozen=True)
class AdaptiveParams:
    r0_deg: float | None = None  # initial turn per step; None: the fixed model's Delta
    p0_deg2: float = 4.0  # its variance, (2 deg)^2: confident in Delta, as the paper is
    q_deg2: float = 0.25  # process noise: how fast the turn rate may change, (0.5 deg)^2
    r_deg2: float = 25.0  # decision noise: about one 5 deg class
    gate: float = 3.0  # innovations beyond gate * sqrt(S) are jumps, not turn rates
    gamma: float = 4.0  # how much a jump widens the prediction


def kalman_turn(r: F64, p: F64, observed: F64, prm: AdaptiveParams) -> tuple[F64, F64, F64]:
    """One gated filter step per contour: (turn estimate, its variance, innovation)."""
    p_pred = p + prm.q_deg2
    nu = wrap_deg(observed - r)
    s = p_pred + prm.r_deg2
    inlier = nu**2 <= prm.gate**2 * s
    gain = np.where(inlier, p_pred / s, 0.0)
    return np.asarray(r + gain * nu), np.asarray(np.where(inlier, (1.0 - gain) * p_pred, p)), nu


def prediction_spread(p: F64, nu: F64, prm: AdaptiveParams, step_deg: float) -> F64:
    """s of the predicted belief, deg.

    The turn's predicted variance P + q, plus g times the part of the last surprise
    beyond the gate (a jump: a corner or a wrong decision), less the step^2 / 12 the
    angle classes already hold (a decided class is uniform over its width), so that a
    well-learnt turn shifts the belief as sharply as the fixed model does.
    """
    p_pred = np.asarray(p) + prm.q_deg2
    jump = np.maximum(np.asarray(nu) ** 2 - prm.gate**2 * (p_pred + prm.r_deg2), 0.0)
    return np.asarray(np.sqrt(np.maximum(p_pred + prm.gamma * jump - step_deg**2 / 12.0, 0.0)))


def gaussian_shift(
    belief: F64, n_angles: int, n_positions: int, shift_deg: F64, sigma_deg: F64, step_deg: float
) -> F64:
    """Move each contour's angle belief by shift_deg and blur it by sigma_deg (circularly).

    belief (n, n_angles * n_positions); shift and sigma (n,). The kernel is a wrapped
    Gaussian over the angle classes, normalised; the convolution runs by FFT.
    """
    n = belief.shape[0]
    joint = belief.reshape(n, n_angles, n_positions)
    offsets = wrap_deg(np.arange(n_angles, dtype=np.float64) * step_deg)  # class j, signed
    d = wrap_deg(offsets[None, :] - np.asarray(shift_deg)[:, None])
    s = np.maximum(np.asarray(sigma_deg), 0.1 * step_deg)[:, None]
    kernel = np.exp(-0.5 * (d / s) ** 2)
    kernel /= kernel.sum(axis=1, keepdims=True)
    out = np.fft.ifft(
        np.fft.fft(joint, axis=1) * np.fft.fft(kernel, axis=1)[:, :, None], axis=1
    ).real
    out = np.maximum(out, 0.0)
    out /= out.sum(axis=(1, 2), keepdims=True)
    return np.asarray(out.reshape(belief.shape))
