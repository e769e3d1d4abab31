"""Which (angle, position) class a fingertip pose falls in: the grid's nearest centres.

Written once, compiled (numba): the compiled replay loop calls `nearest_class` per
tap, the engine's sources `nearest_classes` on arrays. Classes are flat,
c = angle_class * n_positions + position_class, as in bayes.py.
"""

from __future__ import annotations

import numpy as np

from tactcli import jit
from tactcli.perception.kernel import angle_distance


@jit.njit(cache=True, inline="always")  # each caller its own copy (shapes/outline.py)
def nearest_class(
    angle: float, sd: float, class_angle: np.ndarray, class_pos: np.ndarray, uniform: bool
) -> int:
    """The class whose centres are nearest the edge angle (deg, on the circle) and the
    signed distance (mm, clamped to the grid), the first on ties. `uniform` grids
    (evenly spaced and increasing, as every collected grid is) are indexed, not searched."""
    n_a, n_p = class_angle.shape[0], class_pos.shape[0]
    if uniform:
        step_a = class_angle[1] - class_angle[0] if n_a > 1 else 360.0
        a = int(np.ceil(((angle - class_angle[0]) % 360.0) / step_a - 0.5)) % n_a
        step_p = class_pos[1] - class_pos[0] if n_p > 1 else 1.0
        p = min(max(int(np.ceil((sd - class_pos[0]) / step_p - 0.5)), 0), n_p - 1)
        return int(a * n_p + p)
    a, best = 0, np.inf
    for i in range(n_a):
        d = angle_distance(angle, class_angle[i])
        if d < best:
            a, best = i, d
    p, best = 0, np.inf
    for i in range(n_p):
        d = abs(sd - class_pos[i])
        if d < best:
            p, best = i, d
    return int(a * n_p + p)


@jit.njit(cache=True)
def _nearest_many(
    angle: np.ndarray, sd: np.ndarray, class_angle: np.ndarray, class_pos: np.ndarray
) -> np.ndarray:
    out = np.empty(angle.shape[0], np.int64)
    for i in range(angle.shape[0]):
        out[i] = nearest_class(angle[i], sd[i], class_angle, class_pos, False)
    return out


def nearest_classes(
    angle: np.ndarray, sd: np.ndarray, class_angle: np.ndarray, class_pos: np.ndarray
) -> np.ndarray:
    """`nearest_class` for arrays of poses, by search (any grid)."""
    return np.asarray(
        _nearest_many(
            np.ascontiguousarray(angle, dtype=np.float64).reshape(-1),
            np.ascontiguousarray(sd, dtype=np.float64).reshape(-1),
            np.ascontiguousarray(class_angle, dtype=np.float64),
            np.ascontiguousarray(class_pos, dtype=np.float64),
        )
    )


def is_uniform(centres: np.ndarray, period: float | None) -> bool:
    """Evenly spaced, increasing class centres (covering the period, for angles)."""
    if len(centres) < 2:
        return True
    d = np.diff(centres)
    even = bool(np.all(d > 0) and np.allclose(d, d[0], rtol=0, atol=1e-9))
    if period is not None:
        even = even and abs(d[0] * len(centres) - period) < 1e-9
    return even
