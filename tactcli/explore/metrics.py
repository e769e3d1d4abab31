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
    #: mean |decided position - the fingertip's true signed distance from the outline|,
    #: unclamped: what the class error hides once a replayed contour leaves the data range
    offset_error_mm: np.ndarray
    #: fraction of the contour's decisions made beyond an end of the data range, where
    #: replay clamps the taps (and the score) to the end class
    clamped_fraction: np.ndarray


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


def drift(
    tr: Trace, outline: Outline, class_position_mm: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per contour: the mean unclamped offset error (mm) and the fraction of decisions
    made beyond the data range (outside the classes' centres by more than half a class).

    The fingertip's true signed distance at each decision is the outline's, wherever the
    fingertip went; replay scores against the nearest recorded class instead."""
    decided = ~np.isnan(tr.position_dec)
    offset = np.full(tr.position_dec.shape, np.nan)
    offset[decided] = outline.signed_distance(tr.position[decided])
    half = 0.5 * float(np.median(np.diff(class_position_mm))) if len(class_position_mm) > 1 else 0.0
    lo, hi = float(class_position_mm.min()) - half, float(class_position_mm.max()) + half
    beyond = ((offset < lo) | (offset > hi)) & decided
    n = decided.sum(axis=1)
    with np.errstate(invalid="ignore"):
        err = np.nanmean(np.abs(tr.position_dec - offset), axis=1)
    frac = np.where(n > 0, beyond.sum(axis=1) / np.maximum(n, 1), np.nan)
    return np.asarray(err), np.asarray(frac)


def contour_metrics(
    tr: Trace,
    outline: Outline | None = None,
    class_position_mm: np.ndarray | None = None,
    fidelity: bool = True,
) -> ContourMetrics:
    """Per-contour metrics. With the outline, the Hausdorff distance (`fidelity`, costly:
    shapely per contour); with the outline and the model's position classes, the drift
    beyond the data range (`drift`). What is not computed is NaN."""
    n = len(tr.start)
    used = tr.taps.sum(axis=1)
    with np.errstate(invalid="ignore"):
        ae = np.nanmean(tr.angle_error, axis=1)
        pe = np.nanmean(tr.position_error, axis=1)
    h = np.full(n, np.nan)
    if outline is not None and fidelity:
        h = np.array([hausdorff(tr, i, outline) for i in range(n)])
    off, frac = np.full(n, np.nan), np.full(n, np.nan)
    if outline is not None and class_position_mm is not None:
        off, frac = drift(tr, outline, class_position_mm)
    return ContourMetrics(
        ae,
        pe,
        used / np.maximum(tr.n_decisions, 1),
        used,
        tr.moves.copy(),
        tr.closed.copy(),
        h,
        off,
        frac,
    )
