"""The active layer: reposition toward a fixation point (paper eqs. 8-9)."""

from __future__ import annotations

from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tactcli import jit


class Mode(StrEnum):
    """Perception without (passive) or with (active) eqs. 8-9's repositioning."""

    passive = "passive"
    active = "active"


@jit.njit(cache=True, fastmath=True, inline="always")
def reposition(x: Any, x_fix: Any, x_loc: Any, lo: Any, hi: Any) -> Any:
    """Eq. 9: x <- x + pi(x_loc) with pi(x_loc) = x_fix - x_loc, kept within [lo, hi]
    (a rig's sensing range, or the class grid). Scalars compiled (the compiled loops),
    arrays through `.py_func` (the vectorised engine and the numpy references)."""
    return np.minimum(np.maximum(x + (x_fix - x_loc), lo), hi)


@jit.njit(cache=True, fastmath=True, inline="always")
def normal_step(angle_deg: Any, distance_mm: Any) -> tuple[Any, Any]:
    """Eq. 9's move as (dx, dy): `distance_mm` along the outward normal of an edge at
    `angle_deg` (the edge angle less 90 degrees)."""
    n = np.radians(angle_deg - 90.0)
    return distance_mm * np.cos(n), distance_mm * np.sin(n)


def move_mm(x_fix_mm: float, x_loc_mm: NDArray[np.float64]) -> NDArray[np.float64]:
    """Eq. 9's policy pi(x_loc) = x_fix - x_loc on its own: the move along the edge
    normal, mm (a reposition from 0 with no bounds)."""
    x = np.asarray(x_loc_mm, dtype=np.float64)
    return np.asarray(reposition.py_func(0.0, x_fix_mm, x, -np.inf, np.inf))


def reposition_mm(
    offset_mm: NDArray[np.float64], x_fix_mm: float, x_loc_mm: NDArray[np.float64], reach_mm: float
) -> NDArray[np.float64]:
    """Eqs. 8-9 on a rig: the decision's offset along the normal after one more move, kept
    within the sensing range (+-reach) of where the decision began, as the grid bounds it."""
    x_loc = np.asarray(x_loc_mm, dtype=np.float64)
    return np.asarray(reposition.py_func(offset_mm, x_fix_mm, x_loc, -reach_mm, reach_mm))


def reposition_class(
    position_class: NDArray[np.int64],
    x_loc_class: NDArray[np.int64],
    fix_class: int,
    n_positions: int,
) -> NDArray[np.int64]:
    """Eqs. 8-9 on a grid of position classes: x <- x + (x_fix - x_loc), clipped to the grid."""
    moved = reposition.py_func(
        np.asarray(position_class), fix_class, np.asarray(x_loc_class), 0, n_positions - 1
    )
    return np.asarray(moved, dtype=np.int64)


def sensing_reach(class_position_mm: np.ndarray) -> float:
    """How far one decision's repositioning may move from where it began: half the
    recorded position range plus half a class (as `evaluate` clips to the grid)."""
    cp = class_position_mm
    return 0.5 * float(np.ptp(cp) + np.median(np.diff(cp)))
