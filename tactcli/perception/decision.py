"""The decision layer: threshold stop rule and MAP decisions (paper eq. 7)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from tactcli.angles import wrap_deg


def crossed(
    angle_belief: NDArray[np.float64], threshold: float | NDArray[np.float64]
) -> NDArray[np.bool_]:
    """Eq. 7's stop rule: any angle belief above the threshold (one per row, or shared)."""
    return np.asarray(np.max(angle_belief, axis=-1) > threshold)


def map_class(belief: NDArray[np.float64]) -> NDArray[np.int64]:
    """MAP estimate over the last axis (eq. 7 for angles, eq. 8 for positions)."""
    return np.asarray(np.argmax(belief, axis=-1), dtype=np.int64)


def circular_error_deg(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Absolute angular distance in degrees, in [0, 180]."""
    return np.asarray(np.abs(wrap_deg(np.asarray(a) - np.asarray(b))))
