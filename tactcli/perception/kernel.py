"""The perception kernel: one tap's update and the reads of its belief, compiled (numba).

Eqs. 3-6 in one fused pass over the classes, on probabilities (likelihood ratios
exp(L - max L) from the evidence bank or a live tap) rather than logs, for any float
type. Every loop takes its taps here: the contour sweep in float32 with flush-to-zero
(explore/fpu.py), evaluate in float64, and the vectorised engine (live runs, the
adaptive and oracle forward models) row by row through `update_rows`. The numpy
functions of bayes.py and decision.py are the documented reference it is tested
against (tests/test_perception.py through evaluate, tests/test_compiled.py through the
sweep's loop and the engine). Eqs. 5-6 stand twice, once here fused into the tap and
once as `bayes.marginals`, which the vectorised engine also reads its whole beliefs
through (eq. 11's prior and eq. 13's mixture are not a tap's pass).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tactcli import jit
from tactcli.angles import wrap


@jit.njit(cache=True, fastmath=True, inline="always")
def vmax(v: np.ndarray) -> float:
    """The largest entry (eq. 7's test reads the angle marginal's)."""
    best: float = v[0]
    for i in range(1, v.shape[0]):
        best = max(best, v[i])
    return best


@jit.njit(cache=True)
def argmax(v: np.ndarray) -> int:
    """The first index of the largest entry: the MAP class (eqs. 7-8)."""
    k, best = 0, v[0]
    for i in range(1, v.shape[0]):
        if v[i] > best:
            k, best = i, v[i]
    return k


@jit.njit(cache=True, fastmath=True, inline="always")
def tap_update(
    post: np.ndarray, r: np.ndarray, inv: Any, ab: np.ndarray, pb: np.ndarray, n_a: int
) -> Any:  # float64 or float32, as the belief
    """Eq. 3 for one tap, renormalising the last tap's belief on the way, with the
    unnormalised marginals (eqs. 5-6) in the same pass; returns the normaliser (eq. 4).
    Beliefs are position-major: class (angle m, position q) sits at q * n_a + m.
    `inv` and the sums take the belief's float type."""
    total = inv - inv  # a zero of the belief's float type
    ab[:] = 0.0
    for q in range(pb.shape[0]):
        b = q * n_a
        s_q = inv - inv
        for m in range(n_a):
            v = post[b + m] * inv * r[b + m]
            post[b + m] = v
            ab[m] += v
            s_q += v
        pb[q] = s_q
        total += s_q
    return total


@jit.njit(cache=True, fastmath=True, inline="always")
def tap_update_or_restart(
    post: np.ndarray,
    r: np.ndarray,
    inv: Any,
    ab: np.ndarray,
    pb: np.ndarray,
    n_a: int,
    flat: Any,
    floor: Any,
) -> Any:
    """`tap_update`, restarting from this tap alone (the prior taken as `flat`, eq. 3
    from the flat prior) when every class's belief underflowed: the normaliser (eq. 4)
    at or below `floor` (0 in float64, 1e-30 under float32's flush-to-zero)."""
    total = tap_update(post, r, inv, ab, pb, n_a)
    if not total > floor:
        post[:] = flat
        total = tap_update(post, r, flat / flat, ab, pb, n_a)  # 1 of the belief's float type
    return total


@jit.njit(cache=True)
def shift_angle_major(b: np.ndarray, d: np.ndarray, n_a: int, n_p: int) -> np.ndarray:
    """The motion step for a batch of angle-major beliefs (rows, n_a * n_p), row i moved
    `d[i]` position classes, as a new array: the vectorised engine's. The grid's ends
    absorb what is carried past them, summed in increasing class order from 0, as the
    numpy reference (`active.shift_positions`) sums it, so the two agree bit for bit."""
    m = b.shape[0]
    out = np.zeros_like(b)
    for i in range(m):
        for a in range(n_a):
            row = a * n_p
            for q in range(n_p):
                r = min(max(q + d[i], 0), n_p - 1)
                out[i, row + r] += b[i, row + q]
    return out


@jit.njit(cache=True, fastmath=True)
def update_rows(
    post: np.ndarray, r: np.ndarray, flat: float, ab: np.ndarray, pb: np.ndarray, n_a: int
) -> None:
    """Eqs. 3-6 for a batch of normalised beliefs (rows, position-major), left
    normalised with their marginals: the vectorised engine's tap."""
    for i in range(post.shape[0]):
        inv = 1.0 / tap_update_or_restart(post[i], r[i], 1.0, ab[i], pb[i], n_a, flat, 0.0)
        post[i] *= inv
        ab[i] *= inv
        pb[i] *= inv


@jit.njit(cache=True, inline="always")
def angle_distance(a: float, b: float) -> float:
    """|a - b| on the circle, degrees in [0, 180] (as decision.circular_error_deg)."""
    d: float = abs(wrap(a - b))
    return d


@jit.njit(cache=True, inline="always")
def shift_positions(v: np.ndarray, d: int, n_a: int) -> None:
    """Active perception's motion step, in place: a position-major belief (or its
    position marginal, n_a = 1) moved `d` position classes with the fingertip's
    repositioning move (eqs. 8-9), a Bayes filter's prediction with a known move.

    The grid's ends absorb: mass carried past an end stays in the end class, as the
    fingertip's position is kept within the grid (evaluate clips it, a rig's reach
    bounds the move); the classes uncovered at the other end start empty, since no
    position on the grid can reach them. Mass is kept, so the normaliser holds; an
    in-range shift is an exact permutation. docs/evaluation.md, "The motion step"."""
    n_p = v.shape[0] // n_a
    if d == 0:
        return
    if d > 0:
        lo = max(n_p - 1 - d, 0)  # these all land in the last class
        for m in range(n_a):
            acc = v[lo * n_a + m]
            for q in range(lo + 1, n_p):
                acc += v[q * n_a + m]
            v[(n_p - 1) * n_a + m] = acc
            for q in range(n_p - 2, -1, -1):
                v[q * n_a + m] = v[(q - d) * n_a + m] if q - d >= 0 else 0.0
    else:
        hi = min(-d, n_p - 1)  # these all land in the first class
        for m in range(n_a):
            acc = v[hi * n_a + m]
            for q in range(hi - 1, -1, -1):
                acc += v[q * n_a + m]
            v[m] = acc
            for q in range(1, n_p):
                v[q * n_a + m] = v[(q - d) * n_a + m] if q - d < n_p else 0.0
