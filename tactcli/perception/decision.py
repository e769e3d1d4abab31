"""The decision layer: threshold stop rule and MAP decisions (paper eqs. 7, 14).

`exceeds` is the stop rule for every loop: compiled, it is the contour sweep's and
evaluate's test; its plain function (`exceeds.py_func`) is the vectorised one's.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from tactcli import jit
from tactcli.angles import wrap_deg


@jit.njit(cache=True, fastmath=True, inline="always")
def exceeds(best: Any, threshold: Any) -> Any:
    """Eq. 7 (eq. 14 on eq. 13's mixture): decide once the largest angle belief is
    above the threshold. Scalars compiled, arrays through `.py_func`."""
    return best > threshold


def crossed(
    angle_belief: NDArray[np.float64], threshold: float | NDArray[np.float64]
) -> NDArray[np.bool_]:
    """Eq. 7's stop rule for each row of angle beliefs (one threshold per row, or shared)."""
    return np.asarray(exceeds.py_func(np.max(angle_belief, axis=-1), threshold))


def map_class(belief: NDArray[np.float64]) -> NDArray[np.int64]:
    """MAP estimate over the last axis (eq. 7 for angles, eq. 8 for positions)."""
    return np.asarray(np.argmax(belief, axis=-1), dtype=np.int64)


def circular_error_deg(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Absolute angular distance in degrees, in [0, 180]."""
    return np.asarray(np.abs(wrap_deg(np.asarray(a) - np.asarray(b))))
