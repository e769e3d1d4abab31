"""Contour following on replayed taps, compiled (numba): the sweep's inner loop.

The same algorithm as `engine.follow` with a `ReplaySource` and the fixed forward
model (paper eqs. 3-14), one contour at a time with no temporaries: each tap is one
fused pass over the 1,296 classes (position-major, float32, flush-to-zero: fpu.py).
The draws are the same counter-based hashes (`evaluate.draws`), so a contour takes the
same taps here as in the float64 vectorised engine; `tests/test_compiled.py` holds the
two to the same decisions. Speeds are in docs/exploration.md.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from tactcli import jit
from tactcli.evidence import draws
from tactcli.evidence.bank import BankArrays, bank_arrays
from tactcli.explore import control, strategies
from tactcli.explore.control import PREDICTION_CODES
from tactcli.explore.fpu import FTZ_DAZ, get_csr, set_csr
from tactcli.explore.sources import ReplaySource
from tactcli.explore.trace import CLOSE_TOL_MM, FollowParams, Trace
from tactcli.perception import decision, kernel
from tactcli.perception.active import BeliefOnMove, normal_step, reposition, sensing_reach
from tactcli.perception.classes import is_uniform, nearest_class
from tactcli.shapes.outline import (
    Circle,
    Outline,
    Polygon,
    PolygonArrays,
    circle_point,
    polygon_point,
)

CIRCLE, POLYGON = 0, 1


@jit.njit(cache=True, fastmath=True)  # fast-math named: numba keeps it whoever calls first
def _geometry(
    kind: int, circle: np.ndarray, polygon: PolygonArrays, x: float, y: float
) -> tuple[float, float, float]:
    """True edge angle (deg), signed distance (mm) and arc position (mm) at (x, y): the
    outlines' own per-point geometry (shapes/outline.py), inlined here under the loop's
    fast-math."""
    if kind == CIRCLE:
        return circle_point(circle[0], circle[1], circle[2], x, y)
    return polygon_point(polygon, x, y)


class OutlineArrays(NamedTuple):
    """An outline as `_geometry` reads it: a circle's (x, y, r), or a polygon's arrays
    (empty for a circle)."""

    kind: int  # CIRCLE or POLYGON
    circle: np.ndarray  # (3,); zeros for a polygon
    polygon: PolygonArrays
    perimeter: float  # mm


class Policy(NamedTuple):
    """The loop's settings: strategy and decision (eqs. 7, 11-14), active
    repositioning (eqs. 8-9), the exploratory move (eq. 10) and when a contour ends."""

    strategy: int  # STRATEGY_CODES
    alpha: np.ndarray  # (n,) per contour
    theta: np.ndarray  # (n,) per contour
    active: bool
    x_fix: float  # mm, the fixation position
    reach: float  # mm, how far repositioning may move off the first tap
    d_mm: float
    shift: int  # eq. 12's shift, angle classes
    prediction: int  # PREDICTION_CODES
    max_taps: int
    lost_mm: float  # negative: never lost
    close_tol: float  # mm short of the perimeter that counts as closed
    uniform: bool  # the class grid is uniform (classes.nearest_class)
    on_move: bool  # the motion step: a repositioning move shifts the belief
    class_step: float  # mm between position classes (the motion step's unit)


class TraceArrays(NamedTuple):
    """The `Trace` arrays the loop fills in place."""

    angle_dec: np.ndarray
    position_dec: np.ndarray
    angle_true: np.ndarray
    position_true: np.ndarray
    taps: np.ndarray
    belief: np.ndarray
    position: np.ndarray
    n_decisions: np.ndarray
    moves: np.ndarray
    progress: np.ndarray
    closed: np.ndarray
    lost: np.ndarray


@jit.njit(cache=True, fastmath=True)
def follow_replay(
    outline: OutlineArrays,
    bank: BankArrays,
    policy: Policy,
    start: np.ndarray,
    ids: np.ndarray,
    out: TraceArrays,
) -> None:
    """Follow each contour (row of `start`) and fill the Trace arrays in place.

    `bank.ratios` rows are position-major (`ReplaySource.ratios`, `kernel.tap_update`).
    Beliefs are float32 with flush-to-zero set (fpu.py) for the run.
    """
    kind, circle, polygon, perimeter = outline
    ratios, order, starts, counts, class_angle, class_pos, key = bank
    strategy, alpha, theta, active, x_fix, reach, d_mm, shift = policy[:8]
    prediction, max_taps, lost_mm, close_tol, uniform, on_move, class_step = policy[8:]
    angle_dec, position_dec, angle_true, position_true, taps, belief_out = out[:6]
    position_out, n_decisions, moves, progress, closed, lost = out[6:]
    f32 = np.float32
    n_a, n_p = class_angle.shape[0], class_pos.shape[0]
    n_cls = n_a * n_p
    big_d = angle_dec.shape[1]
    flat = f32(1.0 / n_cls)
    post = np.empty(n_cls, f32)  # the belief times `total`; `inv` renormalises it lazily
    p_fwd = np.empty(n_cls, f32)  # eq. 12's forward belief and its marginals
    fwd_ab = np.empty(n_a, f32)
    fwd_pb = np.empty(n_p, f32)
    ab = np.empty(n_a, f32)  # the decision's angle and position marginals
    pb = np.empty(n_p, f32)
    mab = np.empty(n_a, f32)  # eq. 13's mixture marginals, where the posterior is carried
    mpb = np.empty(n_p, f32)
    # The forward marginals' order, kept exact: a decision from eq. 11's prior alone
    # flattens the belief by (1 - alpha) each step, which float32 loses after a few
    # steps, but the prior's argmax is the forward belief's argmax for any alpha > 0.
    rank_ab = np.empty(n_a, f32)
    rank_pb = np.empty(n_p, f32)
    rolled = np.empty(n_a, f32)
    csr: np.uint32 = get_csr()
    set_csr(csr | FTZ_DAZ)
    for i in range(start.shape[0]):
        x, y = start[i, 0], start[i, 1]
        arc_prev = _geometry(kind, circle, polygon, x, y)[2]
        has_fwd = False
        a_i, th_i = f32(alpha[i]), f32(theta[i])
        b_i = f32(1.0) - a_i
        state = 2  # lost for want of decisions unless it closes or leaves the edge
        for k in range(big_d):
            # The decision's starting belief: flat, or eq. 11's weighted prior.
            prior = strategy == 1 and has_fwd
            if prior:
                for c in range(n_cls):
                    post[c] = control.prior_mix(a_i, b_i, p_fwd[c], n_cls)
            else:
                post[:] = flat
            inv = f32(1.0)
            offset = 0.0
            t = 0
            pending = True
            if prior and a_i > 0:
                for m in range(n_a):
                    ab[m] = control.prior_mix(a_i, b_i, fwd_ab[m], n_a)
                for q in range(n_p):
                    pb[q] = control.prior_mix(a_i, b_i, fwd_pb[q], n_p)
                # the prior crosses before any tap (alpha = 1)
                pending = not decision.exceeds(kernel.vmax(ab), th_i)
            mix = strategy == 2 and has_fwd
            ang, sd, _ = _geometry(kind, circle, polygon, x, y)
            c0 = nearest_class(ang, sd, class_angle, class_pos, uniform)
            while pending and t < max_taps:
                t += 1
                j = draws.index_one(key, ids[i], k * (max_taps + 1) + t, 1, counts[c0])
                r = ratios[order[starts[c0] + j]]
                # eqs. 3-6; every class flushed to 0 restarts from this tap
                total = kernel.tap_update_or_restart(post, r, inv, ab, pb, n_a, flat, f32(1e-30))
                inv = f32(1.0) / total
                if mix:  # eq. 13: the belief tested is the mixture
                    best = f32(0.0)
                    for m in range(n_a):
                        best = max(best, control.posterior_mix(a_i, b_i, fwd_ab[m], ab[m] * inv))
                else:
                    best = kernel.vmax(ab) * inv
                if decision.exceeds(best, th_i) or t == max_taps:  # eq. 7
                    pending = False
                elif active:
                    # eqs. 8-9 on the tested belief; replay repositions along the true
                    # normal, as `evaluate`
                    if mix:
                        q_best, v_best = 0, f32(-1.0)
                        for q in range(n_p):
                            v = control.posterior_mix(a_i, b_i, fwd_pb[q], pb[q] * inv)
                            if v > v_best:
                                q_best, v_best = q, v
                        x_loc = class_pos[q_best]
                    else:
                        x_loc = class_pos[kernel.argmax(pb)]
                    new = reposition(offset, x_fix, x_loc, -reach, reach)
                    dist = new - offset
                    moves[i] += 1
                    if dist != 0.0:
                        if on_move:  # the motion step, in whole classes (eq. 9's moves)
                            d_cls = int(np.rint(dist / class_step))
                            kernel.shift_positions(post, d_cls, n_a)
                            if mix and prediction != 2:  # eq. 13's P_fwd, where it
                                # holds positions (the angle prediction's are flat)
                                kernel.shift_positions(p_fwd, d_cls, n_a)
                                kernel.shift_positions(fwd_pb, d_cls, 1)
                        dx, dy = normal_step(ang, dist)
                        x += dx
                        y += dy
                        offset = new
                        ang, sd, _ = _geometry(kind, circle, polygon, x, y)
                        c0 = nearest_class(ang, sd, class_angle, class_pos, uniform)
            # The decided belief and its marginals (eq. 14 for the weighted posterior).
            rec_ab, rec_pb = ab, pb  # the marginals the decision is recorded from
            if t > 0:
                if mix and prediction != 0:
                    # Record the mixture's decision (eq. 14), carry the posterior (eq. 12).
                    for m in range(n_a):
                        mab[m] = control.posterior_mix(a_i, b_i, fwd_ab[m], ab[m] * inv)
                    for q in range(n_p):
                        mpb[q] = control.posterior_mix(a_i, b_i, fwd_pb[q], pb[q] * inv)
                    ab *= inv
                    pb *= inv
                    rec_ab, rec_pb = mab, mpb
                elif mix:
                    for c in range(n_cls):
                        post[c] = control.posterior_mix(a_i, b_i, p_fwd[c], post[c] * inv)
                    for m in range(n_a):
                        ab[m] = control.posterior_mix(a_i, b_i, fwd_ab[m], ab[m] * inv)
                    for q in range(n_p):
                        pb[q] = control.posterior_mix(a_i, b_i, fwd_pb[q], pb[q] * inv)
                    inv = f32(1.0)
                else:
                    ab *= inv
                    pb *= inv
                rank_ab[:] = rec_ab
                rank_pb[:] = rec_pb
            # Record the decision and the truth where it was made.
            angle_dec[i, k] = class_angle[kernel.argmax(rank_ab)]
            position_dec[i, k] = class_pos[kernel.argmax(rank_pb)]
            angle_true[i, k] = class_angle[c0 // n_p]
            position_true[i, k] = class_pos[c0 % n_p]
            taps[i, k] = t
            belief_out[i, k] = kernel.vmax(rec_ab)
            position_out[i, k, 0] = x
            position_out[i, k, 1] = y
            # Control layer: eq. 12's forward shift, then eq. 10's move along the edge.
            one = f32(1.0)
            control.shift_blocks(ab, one, shift, n_a, fwd_ab)
            if prediction == 2:  # the angle marginal alone, positions flat
                w_p = f32(1.0 / n_p)
                for q in range(n_p):
                    for m in range(n_a):
                        p_fwd[q * n_a + m] = fwd_ab[m] * w_p
                fwd_pb[:] = w_p
                rank_pb[:] = fwd_pb  # a decision from this prior alone has no position
            else:
                control.shift_blocks(post, inv, shift, n_a, p_fwd)
                fwd_pb[:] = pb
            control.shift_blocks(rank_ab, one, shift, n_a, rolled)
            rank_ab, rolled = rolled, rank_ab
            has_fwd = True
            dx, dy = control.step(angle_dec[i, k], d_mm)
            x += dx
            y += dy
            moves[i] += 1
            n_decisions[i] += 1
            ang, sd, arc = _geometry(kind, circle, polygon, x, y)
            progress[i] += (arc - arc_prev + 0.5 * perimeter) % perimeter - 0.5 * perimeter
            arc_prev = arc
            if progress[i] >= perimeter - close_tol:
                closed[i] = True
                state = 0
                break
            if lost_mm >= 0 and abs(sd) > lost_mm:
                state = 1
                break
        lost[i] = state
    set_csr(csr)


def _no_polygon() -> PolygonArrays:
    """The empty polygon arrays a circle's `OutlineArrays` carry."""
    v, e = np.zeros((0, 2)), np.zeros(0)
    return PolygonArrays(v, v, e, e, e, e)


def outline_arrays(outline: Outline) -> OutlineArrays | None:
    """The outline as the kernel takes it, or None for an outline it does not know."""
    perim = float(outline.perimeter_mm)
    if isinstance(outline, Circle):
        circle = np.array([*outline.centre, outline.radius_mm])
        return OutlineArrays(CIRCLE, circle, _no_polygon(), perim)
    if isinstance(outline, Polygon):
        return OutlineArrays(POLYGON, np.zeros(3), outline.arrays, perim)
    return None


def follow(
    source: ReplaySource,
    start: np.ndarray,
    params: FollowParams,
    ids: np.ndarray,
    outline: OutlineArrays,
) -> Trace:
    """`engine.follow` for a replay source and the fixed forward model, compiled;
    `outline` is the source's outline as `outline_arrays` gives it."""
    n = len(start)
    tr = Trace.empty(start, params.max_decisions)
    cp = source.class_position_mm
    policy = Policy(
        strategies.resolve(params.strategy).code,  # type: ignore[attr-defined]
        np.broadcast_to(np.asarray(params.alpha, dtype=np.float64), (n,)).copy(),
        np.broadcast_to(np.asarray(params.threshold, dtype=np.float64), (n,)).copy(),
        bool(params.active),
        float(cp[params.fixation_class]),
        sensing_reach(cp),
        float(params.d_mm),
        int(params.shift_classes),
        PREDICTION_CODES[params.prediction.value],
        int(params.max_taps),
        -1.0 if params.lost_mm is None else float(params.lost_mm),
        CLOSE_TOL_MM,
        is_uniform(source.class_angle_deg, 360.0) and is_uniform(cp, None),
        BeliefOnMove(params.belief_on_move) is BeliefOnMove.shift,
        float(np.median(np.diff(cp))),
    )
    bank = bank_arrays(
        source.ratios, source.order, source.starts, source.class_angle_deg, cp, source.key
    )
    out = TraceArrays(
        tr.angle_dec,
        tr.position_dec,
        tr.angle_true,
        tr.position_true,
        tr.taps,
        tr.belief,
        tr.position,
        tr.n_decisions,
        tr.moves,
        tr.progress_mm,
        tr.closed,
        tr.lost,
    )
    follow_replay(
        outline,
        bank,
        policy,
        np.ascontiguousarray(start, dtype=np.float64),
        np.asarray(ids, dtype=np.int64),
        out,
    )
    return tr
