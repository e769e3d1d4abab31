"""The active layer: reposition toward a fixation point (paper eqs. 8-9)."""

from __future__ import annotations

from enum import StrEnum

import numpy as np
from numpy.typing import NDArray


class Mode(StrEnum):
    """Perception without (passive) or with (active) eqs. 8-9's repositioning."""

    passive = "passive"
    active = "active"


def move_mm(x_fix_mm: float, x_loc_mm: NDArray[np.float64]) -> NDArray[np.float64]:
    """Eq. 9's policy pi(x_loc) = x_fix - x_loc: the move along the edge normal, mm."""
    return np.asarray(x_fix_mm - np.asarray(x_loc_mm, dtype=np.float64))


def reposition_mm(
    offset_mm: NDArray[np.float64], x_fix_mm: float, x_loc_mm: NDArray[np.float64], reach_mm: float
) -> NDArray[np.float64]:
    """Eqs. 8-9 on a rig: the decision's offset along the normal after one more move, kept
    within the sensing range (+-reach) of where the decision began, as the grid bounds it."""
    return np.asarray(np.clip(offset_mm + move_mm(x_fix_mm, x_loc_mm), -reach_mm, reach_mm))


def reposition_class(
    position_class: NDArray[np.int64],
    x_loc_class: NDArray[np.int64],
    fix_class: int,
    n_positions: int,
) -> NDArray[np.int64]:
    """Eqs. 8-9 on a grid of position classes: x <- x + (x_fix - x_loc), clipped to the grid."""
    moved = np.asarray(position_class) + (fix_class - np.asarray(x_loc_class))
    return np.asarray(np.clip(moved, 0, n_positions - 1), dtype=np.int64)


def sensing_reach(class_position_mm: np.ndarray) -> float:
    """How far one decision's repositioning may move from where it began: half the
    recorded position range plus half a class (as `evaluate` clips to the grid)."""
    cp = class_position_mm
    return 0.5 * float(np.ptp(cp) + np.median(np.diff(cp)))
