"""The contact model's per-tap arithmetic, compiled (numba): steps 1 and 3 of
`simulator.py`'s docstring for every sample of a tap at once.

A tap's stress on taxel k at sample t is r_k(t) = sum_u w_uk max(0, d(t) - h_u), with
d(t) = delta * s(t) the press depth at that sample and w_uk the skin point's load times
its taxel weight. The skin points' heights h_u are fixed by the fingertip's geometry,
so with the points sorted by height and the samples by depth,

    r_k(t) = d(t) A_k(d(t)) - B_k(d(t)),
    A_k(d) = sum_{h_u < d} w_uk,  B_k(d) = sum_{h_u < d} w_uk h_u,

one pass over the points and one over the samples: O(G K + S K) a tap instead of the
O(S G K) of summing every sample's indentation (`reference.py` keeps that sum; the tests
hold the two equal). The sum is the same; only its order, and so its last bits, differ.
"""

from __future__ import annotations

import numpy as np

from tactcli import jit


@jit.njit(cache=True)
def force_depths(
    load: np.ndarray,
    inside: np.ndarray,
    order: np.ndarray,
    height: np.ndarray,
    area: np.ndarray,
    target: float,
    max_depth: float,
) -> np.ndarray:
    """Depth (n,) at which each tap's load (n, G) reaches the flat press's force `target`,
    capped at `max_depth` (Sec. 3.2's pressure feedback). F(delta) = sum_u w_u max(0, delta
    - h_u) is piecewise linear in delta, so the crossing is exact on the sorted heights;
    the sums run in `TapSimulator.force_depth`'s order, so the depths are its own."""
    n, g = load.shape
    out = np.full(n, max_depth)
    cw = np.empty(g)
    cwh = np.empty(g)
    for i in range(n):
        sw, swh, below = 0.0, 0.0, 0
        for j in range(g):
            u = order[j]
            w = load[i, u] * area[u] if inside[i, u] else 0.0
            sw += w
            swh += w * height[u]
            cw[j], cwh[j] = sw, swh
            nxt = height[order[j + 1]] if j + 1 < g else height[u] + 1e6
            # the force at the next breakpoint; non-decreasing in j, so a count finds the first
            if sw * nxt - swh < target:
                below += 1
        if below < g and cw[below] > 0:
            out[i] = min((target + cwh[below]) / cw[below], max_depth)
    return out


@jit.njit(cache=True)
def taxel_stress(
    load: np.ndarray,
    depth: np.ndarray,
    order: np.ndarray,
    height: np.ndarray,
    weights: np.ndarray,
    profile: np.ndarray,
    samples: np.ndarray,
    n_samples: int,
) -> np.ndarray:
    """Noise-free stress (n, n_samples, K), per mm of indentation, of taps whose skin
    points carry `load` (n, G; 0 off the object) pressed to `depth` (n,) mm.

    `order` sorts the points by height, `profile` (S,) is the press fraction at the
    active `samples` (S,), whose other samples stay 0.
    """
    n, g = load.shape
    k = weights.shape[1]
    out = np.zeros((n, n_samples, k))
    by_depth = np.argsort(profile, kind="mergesort")
    a = np.empty(k)
    b = np.empty(k)
    for i in range(n):
        a[:] = 0.0
        b[:] = 0.0
        j = 0
        for q in range(profile.shape[0]):
            s = by_depth[q]
            d = depth[i] * profile[s]
            while j < g and height[order[j]] < d:  # points this depth reaches, in turn
                u = order[j]
                lu = load[i, u]
                if lu != 0.0:
                    h = height[u]
                    for t in range(k):
                        w = weights[u, t] * lu
                        a[t] += w
                        b[t] += w * h
                j += 1
            for t in range(k):
                out[i, samples[s], t] = d * a[t] - b[t]
    return out


@jit.njit(cache=True)
def place(
    xy: np.ndarray, local: np.ndarray, offset: np.ndarray, cos: np.ndarray, sin: np.ndarray
) -> np.ndarray:
    """Object-frame x-y (n, G, 2) of fingertip-fixed points `local` (G, 2) for taps at xy
    (n, 2) on an object moved by `offset`, the fingertip turned by the angle whose cosine
    and sine are `cos`, `sin` (n,) about position 0 (`simulator.place`, in its order of
    operations, so the points are its own)."""
    n, g = xy.shape[0], local.shape[0]
    out = np.empty((n, g, 2))
    for i in range(n):
        c, s = cos[i], sin[i]
        for u in range(g):
            x, y = local[u, 0], local[u, 1]
            out[i, u, 0] = (xy[i, 0] + (c * x - s * y)) - offset[0]
            out[i, u, 1] = (xy[i, 1] + (s * x + c * y)) - offset[1]
    return out


@jit.njit(cache=True)
def loads(sd: np.ndarray, edge_gain: float, edge_length: float) -> np.ndarray:
    """Step 2's surface load per mm of indentation at signed distances `sd` (n, G): the
    edge concentration over the object, 0 off it."""
    out = np.zeros(sd.shape)
    for i in range(sd.shape[0]):
        for u in range(sd.shape[1]):
            if sd[i, u] < 0.0:
                out[i, u] = 1.0 + edge_gain * np.exp(sd[i, u] / edge_length)
    return out


@jit.njit(cache=True)
def readings(
    stress: np.ndarray, base: np.ndarray, scale: np.ndarray, noise: np.ndarray, noise_sd: float
) -> np.ndarray:
    """Step 4 before rounding: base_k + scale_k * stress + noise_sd * noise, in numpy's
    order of operations for `simulate`'s expression, so the counts are its own."""
    out = np.empty(stress.shape)
    n, s, k = stress.shape
    for i in range(n):
        for j in range(s):
            for t in range(k):
                out[i, j, t] = (base[t] + scale[t] * stress[i, j, t]) + noise_sd * noise[i, j, t]
    return out


@jit.njit(cache=True)
def quantise(counts: np.ndarray, top: float) -> np.ndarray:
    """Counts rounded to the nearest integer (half to even) and clipped to [0, top], 8 bits."""
    out = np.empty(counts.shape, np.uint8)
    flat, q = counts.ravel(), out.ravel()
    for i in range(flat.shape[0]):
        q[i] = np.uint8(min(max(np.rint(flat[i]), 0.0), top))
    return out
