"""The active layer: reposition toward a fixation point (paper eqs. 8-9)."""

from __future__ import annotations

from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tactcli import jit


class BeliefOnMove(StrEnum):
    """What a repositioning move does to the belief (`--belief-on-move`)."""

    shift = "shift"  # the motion step: the belief moves with the fingertip
    keep = "keep"  # the belief stays where the fingertip was (tactcli 0.1.0)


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


def shift_positions(
    belief: NDArray[np.float64], d: Any, n_angles: int, n_positions: int
) -> NDArray[np.float64]:
    """The motion step (`kernel.shift_positions`) in numpy, the reference: angle-major
    beliefs (..., n_angles * n_positions) as probabilities, each row moved by its `d`
    position classes, the grid's ends absorbing what is carried past them."""
    b = np.asarray(belief).reshape(*np.shape(belief)[:-1], n_angles, n_positions)
    moves = np.broadcast_to(np.asarray(d, dtype=np.int64), b.shape[:-2])
    dest = np.clip(np.arange(n_positions) + moves[..., None], 0, n_positions - 1)
    onto = (dest[..., :, None] == np.arange(n_positions)).astype(b.dtype)  # (.., from, to)
    return np.asarray(np.einsum("...aq,...qr->...ar", b, onto)).reshape(np.shape(belief))


def shift_log_positions(
    log_belief: NDArray[np.float64], d: Any, n_angles: int, n_positions: int
) -> NDArray[np.float64]:
    """`shift_positions` for log beliefs (the numpy reference's): an emptied class is
    log 0 = -inf, which the next update keeps at -inf."""
    moved = shift_positions(np.exp(log_belief), d, n_angles, n_positions)
    with np.errstate(divide="ignore"):
        return np.log(moved)


def classes_moved(move_mm: Any, class_position_mm: np.ndarray) -> NDArray[np.int64]:
    """A move along the edge normal in position classes, for the motion step: eq. 9's
    moves are whole classes (x_fix - x_loc between class centres), so rounding to the
    nearest acts only where the sensing reach cut a move short."""
    step = float(np.median(np.diff(class_position_mm)))
    return np.asarray(np.rint(np.asarray(move_mm) / step), dtype=np.int64)
