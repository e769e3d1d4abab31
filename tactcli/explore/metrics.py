"""Per-contour metrics of a trace: contour-averaged errors, time, closure, shape fidelity."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tactcli.angles import wrap_deg
from tactcli.explore.trace import Trace
from tactcli.shapes.outline import Outline


@dataclass
class ContourMetrics:
    """One value per contour (n,)."""

    angle_error_deg: np.ndarray  # mean over the contour's decisions
    position_error_mm: np.ndarray
    taps_per_decision: np.ndarray
    taps: np.ndarray  # exploration time: all taps
    moves: np.ndarray  # exploratory plus repositioning moves
    closed: np.ndarray
    hausdorff_mm: np.ndarray  # NaN when not computed


def edge_points(tr: Trace, i: int) -> np.ndarray:
    """Where contour i's decisions put the edge: fingertip position minus x_dec along the
    perceived normal (n_decisions, 2)."""
    k = int(tr.n_decisions[i])
    w = np.radians(tr.angle_dec[i, :k] - 90.0)
    return np.asarray(
        tr.position[i, :k] - tr.position_dec[i, :k, None] * np.column_stack([np.cos(w), np.sin(w)])
    )


def hausdorff(tr: Trace, i: int, outline: Outline) -> float:
    """Symmetric Hausdorff distance (mm) between the traced edge and the outline."""
    import shapely

    pts = edge_points(tr, i)
    if len(pts) == 0:
        return float("nan")
    traced = shapely.LineString(pts) if len(pts) > 1 else shapely.Point(pts[0])
    ring = shapely.LinearRing(outline.boundary(720))
    return float(shapely.hausdorff_distance(traced, ring, densify=0.05))


def corners(tr: Trace, i: int, turn_deg: float = 60.0, window: int = 3) -> np.ndarray:
    """Decision indices where the decided angle turns by at least `turn_deg` within
    `window` decisions: one index per corner, at the middle of its turn.

    A corner is seldom one decision: the fingertip rounds it in a few 2 mm steps, each
    turning part of the way.
    """
    k = int(tr.n_decisions[i])
    a = tr.angle_dec[i, :k]
    if k <= window:
        return np.zeros(0, dtype=np.int64)
    step = wrap_deg(np.diff(a))  # signed turn per step
    run = np.convolve(step, np.ones(window), mode="valid")  # turn over `window` steps
    hot = np.abs(run) >= turn_deg
    out = []
    j = 0
    while j < len(hot):
        if not hot[j]:
            j += 1
            continue
        end = j
        while end + 1 < len(hot) and hot[end + 1]:
            end += 1
        best = j + int(np.argmax(np.abs(run[j : end + 1])))
        out.append(best + window // 2 + 1)
        j = end + 1
    return np.asarray(out, dtype=np.int64)


def contour_metrics(tr: Trace, outline: Outline | None = None) -> ContourMetrics:
    used = tr.taps.sum(axis=1)
    with np.errstate(invalid="ignore"):
        ae = np.nanmean(tr.angle_error, axis=1)
        pe = np.nanmean(tr.position_error, axis=1)
    h = np.full(len(tr.start), np.nan)
    if outline is not None:
        h = np.array([hausdorff(tr, i, outline) for i in range(len(tr.start))])
    return ContourMetrics(
        ae, pe, used / np.maximum(tr.n_decisions, 1), used, tr.moves.copy(), tr.closed.copy(), h
    )
