"""Forward models: how the belief is carried to the next exploratory step (paper eq. 12).

`fixed` is the paper's: shift the angle belief by Delta (one 5 deg class) per step,
exact only on its circle. `adaptive` estimates the turn per step online from the
decided angles with a scalar Kalman filter, per contour (docs/forward.md):

    y_k   = wrap(w_k - w_{k-1})                  observed turn, deg per step
    r-    = r,  P- = P + q                       predict: the turn rate drifts
    nu    = y_k - r-,  S = P- + R,  K = P- / S   innovation, its variance, gain
    r     = r- + K nu,  P = (1 - K) P-           update
    P_fwd(x, w) = sum_j N(w - w_j; r, s^2) P(x, w_j),   s^2 = P + q + g nu^2

The predicted belief is shifted by the estimated turn and spread by its uncertainty;
a surprising turn (a corner, a wrong decision) widens the prediction through g nu^2
instead of locking onto it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class AdaptiveParams:
    r0_deg: float = 0.0  # initial turn per step
    p0_deg2: float = 100.0  # its variance: (10 deg)^2
    q_deg2: float = 4.0  # process noise: how fast the turn rate may change
    r_deg2: float = 25.0  # decision noise: about one 5 deg class
    gamma: float = 0.25  # how much a surprise widens the prediction


def wrap_deg(a: F64) -> F64:
    return np.asarray((np.asarray(a) + 180.0) % 360.0 - 180.0)


def kalman_turn(r: F64, p: F64, observed: F64, prm: AdaptiveParams) -> tuple[F64, F64, F64]:
    """One filter step per contour: (turn estimate, its variance, innovation)."""
    p_pred = p + prm.q_deg2
    nu = wrap_deg(observed - r)
    gain = p_pred / (p_pred + prm.r_deg2)
    return np.asarray(r + gain * nu), np.asarray((1.0 - gain) * p_pred), nu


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
