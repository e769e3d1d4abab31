"""Contour following (paper Fig. 6 with the control layer), vectorised across contours.

Each decision: start from the flat prior (or eq. 11's weighted prior), tap and
update (eqs. 3-4) until the decision belief's largest angle marginal exceeds the
threshold (eq. 7; for the weighted posterior the belief is eq. 13's mixture),
repositioning along the edge normal between taps when active (eqs. 8-9: along
the true normal in replay, as `evaluate` does; on a rig along the normal of the
last decided angle, or of the MAP angle after the decision's first tap; the
moves of one decision stay within the sensing range, as `evaluate` clips them
to the grid); then move d along the decided angle (eq. 10) and shift the decision belief
by the forward model (eq. 12) for the next decision.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from tactcli.angles import wrap_deg
from tactcli.explore import compiled, control, forward
from tactcli.explore.control import Strategy
from tactcli.explore.forward import ForwardModel
from tactcli.explore.sources import ReplaySource, TapSource
from tactcli.explore.trace import CLOSE_TOL_MM, LOST_FAR, LOST_NONE, LOST_STEPS, FollowParams, Trace
from tactcli.perception import active, bayes, decision


def _decide(
    tr: Trace,
    source: TapSource,
    k: int,
    g: np.ndarray,
    pos: np.ndarray,
    ab: np.ndarray,
    pb: np.ndarray,
    t: int,
) -> None:
    """Record decision k of contours g: MAP angle and position (eqs. 7-8) and the truth."""
    tr.angle_dec[g, k] = source.class_angle_deg[decision.map_class(ab)]
    tr.position_dec[g, k] = source.class_position_mm[decision.map_class(pb)]
    ta, tp = source.truth(pos[g])
    tr.angle_true[g, k] = ta
    tr.position_true[g, k] = tp
    tr.taps[g, k] = t
    tr.belief[g, k] = ab.max(axis=1)
    tr.position[g, k] = pos[g]


def follow(
    source: TapSource,
    start: np.ndarray,
    params: FollowParams,
    ids: np.ndarray | None = None,
    on_decision: Callable[[int, Trace], None] | None = None,
) -> Trace:
    """Follow the source's outline from each start position until closed, lost or out of steps.

    `ids` name the contours for the random draws (default 0..n-1), so a contour's
    result does not depend on the batch it runs in; `on_decision(k, trace)` is
    called after each round of decisions (live displays). Replayed taps with the fixed
    forward model run the compiled loop, which takes the same decisions (tested).
    """
    n = len(start)
    if ids is None:
        ids = np.arange(n)
    if (
        params.compiled
        and isinstance(source, ReplaySource)
        and params.forward == ForwardModel.fixed
        and not params.record_taps
        and on_decision is None
    ):
        arrays = compiled.outline_arrays(source.outline)
        if arrays is not None:
            return compiled.follow(source, start, params, ids, arrays)
    a_n, p_n = source.n_angles, source.n_positions
    n_cls = a_n * p_n
    big_d = params.max_decisions
    alpha = np.broadcast_to(np.asarray(params.alpha, dtype=np.float64), (n,)).copy()
    theta = np.broadcast_to(np.asarray(params.threshold, dtype=np.float64), (n,)).copy()
    x_fix = float(source.class_position_mm[params.fixation_class])
    reach = active.sensing_reach(source.class_position_mm)
    perim = source.outline.perimeter_mm
    tr = Trace.empty(start, big_d)
    pos = start.astype(np.float64).copy()
    arc_prev = source.outline.arc_position(pos)
    p_fwd = np.zeros((n, n_cls))
    has_fwd = np.zeros(n, dtype=bool)
    last_angle = np.zeros(n)
    r0 = params.adaptive.r0_deg
    if r0 is None:
        r0 = params.shift_classes * source.angle_step  # start as the fixed model
    rate = np.full(n, float(r0))  # adaptive forward model: turn per step
    rate_var = np.full(n, params.adaptive.p0_deg2)
    running = np.arange(n)
    flat = 1.0 / n_cls
    ids_all = np.asarray(ids)
    for k in range(big_d):
        if running.size == 0:
            break
        idx = running
        if params.strategy is Strategy.weighted_prior:
            post = np.where(
                has_fwd[idx, None], control.weighted_prior(p_fwd[idx], alpha[idx]), flat
            )
        else:
            post = np.full((len(idx), n_cls), flat)
        dec_belief = np.zeros((len(idx), n_cls))
        dec_post = np.zeros((len(idx), n_cls))  # the active posterior at the decision
        ref_angle = np.zeros(len(idx))
        offset = np.zeros(len(idx))
        local = np.arange(len(idx))
        pending = np.ones(len(idx), dtype=bool)

        if params.strategy is Strategy.weighted_prior:
            # Eq. 11's prior can cross the threshold before any tap (paper Sec. 4.2, alpha = 1).
            ab, pb = bayes.marginals(post, a_n, p_n)
            now = has_fwd[idx] & (alpha[idx] > 0) & decision.crossed(ab, theta[idx])
            if now.any():
                rn = local[now]
                _decide(tr, source, k, idx[rn], pos, ab[now], pb[now], 0)
                dec_belief[rn] = post[now]
                dec_post[rn] = post[now]
                pending[rn] = False
        for t in range(1, params.max_taps + 1):
            rows = local[pending]
            if rows.size == 0:
                break
            g = idx[rows]
            if params.record_taps:
                tr.tap_log.extend(
                    (int(i), k, t, float(x), float(y)) for i, (x, y) in zip(g, pos[g], strict=True)
                )
            e = source.evidence(pos[g], ids_all[g], k * (params.max_taps + 1) + t)
            p = bayes.update_prob(post[rows], e, flat)  # eqs. 3-4
            post[rows] = p
            if params.strategy is Strategy.weighted_posterior:
                belief = np.where(
                    has_fwd[g, None], control.weighted_posterior(p_fwd[g], p, alpha[g]), p
                )
            else:
                belief = p
            ab, pb = bayes.marginals(belief, a_n, p_n)
            cross = decision.crossed(ab, theta[g]) | (t == params.max_taps)  # eq. 7
            if cross.any():
                rc = rows[cross]
                _decide(tr, source, k, idx[rc], pos, ab[cross], pb[cross], t)
                dec_belief[rc] = belief[cross]
                dec_post[rc] = p[cross]
                pending[rc] = False
            stay = ~cross
            if params.active and stay.any():
                gs = g[stay]
                rs = rows[stay]
                if t == 1:  # the decision's repositioning direction, fixed for its taps
                    w_map = source.class_angle_deg[decision.map_class(ab[stay])]
                    ref_angle[rs] = np.where(has_fwd[gs], last_angle[gs], w_map)
                if source.reposition == "true":
                    w_ref = source.geometry(pos[gs])[0]
                else:
                    w_ref = ref_angle[rs]
                x_loc = source.class_position_mm[decision.map_class(pb[stay])]
                new = active.reposition_mm(offset[rs], x_fix, x_loc, reach)  # eqs. 8-9
                pos[gs] += control.normal_move(w_ref, new - offset[rs])
                offset[rs] = new
                tr.moves[gs] += 1
        # Control layer: move along the decided edge (eq. 10); forward model (eq. 12).
        move = control.exploratory_move(tr.angle_dec[idx, k], params.d_mm)
        dec_belief = control.prediction_source(dec_belief, dec_post, a_n, p_n, params.prediction)
        if params.forward == ForwardModel.adaptive:
            seen = has_fwd[idx]  # contours with an earlier decision to measure a turn from
            turn = wrap_deg(tr.angle_dec[idx, k] - last_angle[idx])
            r_new, p_new, nu = forward.kalman_turn(rate[idx], rate_var[idx], turn, params.adaptive)
            rate[idx] = np.where(seen, r_new, rate[idx])
            rate_var[idx] = np.where(seen, p_new, rate_var[idx])
            surprise = np.where(seen, nu, 0.0)
            sigma = forward.prediction_spread(
                rate_var[idx], surprise, params.adaptive, source.angle_step
            )
            p_fwd[idx] = forward.gaussian_shift(
                dec_belief, a_n, p_n, rate[idx], sigma, source.angle_step
            )
        elif params.forward == ForwardModel.oracle:
            # The edge's true turn between here and the next decision's position: the
            # best any forward model could predict (a bound, not a model; docs/forward.md).
            _, here = source.outline.nearest(pos[idx])
            _, there = source.outline.nearest(pos[idx] + move)
            turn = wrap_deg(there - here)
            p_fwd[idx] = forward.gaussian_shift(
                dec_belief, a_n, p_n, turn, np.zeros(len(idx)), source.angle_step
            )
        else:
            p_fwd[idx] = control.forward_shift(dec_belief, a_n, p_n, params.shift_classes)
        has_fwd[idx] = True
        pos[idx] += move
        last_angle[idx] = tr.angle_dec[idx, k]
        tr.moves[idx] += 1
        tr.n_decisions[idx] += 1
        arc = source.outline.arc_position(pos[idx])
        step = (arc - arc_prev[idx] + 0.5 * perim) % perim - 0.5 * perim
        arc_prev[idx] = arc
        tr.progress_mm[idx] += step
        tr.closed[idx] = tr.progress_mm[idx] >= perim - CLOSE_TOL_MM
        if params.lost_mm is not None:
            far = np.abs(source.outline.signed_distance(pos[idx])) > params.lost_mm
            tr.lost[idx[far & ~tr.closed[idx]]] = LOST_FAR
        running = idx[~tr.closed[idx] & (tr.lost[idx] == LOST_NONE)]
        if on_decision is not None:
            on_decision(k, tr)
    tr.lost[running] = LOST_STEPS
    return tr
