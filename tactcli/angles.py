"""Angles in degrees on the circle, the one wrap every layer uses."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def wrap_deg(a: ArrayLike) -> NDArray[np.float64]:
    """An angle or angle difference brought into [-180, 180)."""
    return np.asarray((np.asarray(a) + 180.0) % 360.0 - 180.0)
