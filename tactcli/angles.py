"""Angles in degrees on the circle, the one wrap every layer uses."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tactcli import jit


@jit.njit(cache=True, inline="always")
def wrap(a: Any) -> Any:
    """An angle or angle difference brought into [-180, 180): compiled for the loops'
    scalars; `wrap_deg` is its numpy form."""
    return (a + 180.0) % 360.0 - 180.0


def wrap_deg(a: ArrayLike) -> NDArray[np.float64]:
    """An angle or angle difference brought into [-180, 180), for numbers or arrays."""
    return np.asarray(wrap.py_func(np.asarray(a)))
