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
from dataclasses import dataclass

import numpy as np

from tactcli import plugins
from tactcli.angles import wrap_deg
from tactcli.explore import control, forward, forward_models, strategies
from tactcli.explore.forward import ForwardModel
from tactcli.explore.sources import ReplaySource, TapSource
from tactcli.explore.trace import CLOSE_TOL_MM, LOST_FAR, LOST_NONE, LOST_STEPS, FollowParams, Trace
from tactcli.perception import active, bayes, decision, kernel
from tactcli.perception.active import BeliefOnMove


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


class _Run:
    """The state contour following carries across decisions, one row per contour."""

    def __init__(self, source: TapSource, start: np.ndarray, params: FollowParams, ids: np.ndarray):
        n = len(start)
        self.source, self.params = source, params
        self.a_n, self.p_n = source.n_angles, source.n_positions
        self.n_cls = self.a_n * self.p_n
        self.flat = 1.0 / self.n_cls
        self.ids = np.asarray(ids)
        self.strategy = strategies.resolve(params.strategy)
        strategies.bind(self.strategy, self.a_n, self.p_n)
        self.alpha = np.broadcast_to(np.asarray(params.alpha, dtype=np.float64), (n,)).copy()
        self.theta = np.broadcast_to(np.asarray(params.threshold, dtype=np.float64), (n,)).copy()
        self.x_fix = float(source.class_position_mm[params.fixation_class])
        self.reach = active.sensing_reach(source.class_position_mm)
        self.perim = source.outline.perimeter_mm
        self.tr = Trace.empty(start, params.max_decisions)
        self.pos = start.astype(np.float64).copy()
        self.arc_prev = source.outline.arc_position(self.pos)
        self.p_fwd = np.zeros((n, self.n_cls))
        self.has_fwd = np.zeros(n, dtype=bool)
        self.last_angle = np.zeros(n)
        r0 = params.adaptive.r0_deg
        if r0 is None:
            r0 = params.shift_classes * source.angle_step  # start as the fixed model
        self.rate = np.full(n, float(r0))  # adaptive forward model: turn per step
        self.rate_var = np.full(n, params.adaptive.p0_deg2)
        if forward_models.is_plugin(params.forward):  # a plug-in sizes its own state
            plugins.call(
                params.forward,
                "start",
                n,
                self.a_n,
                self.p_n,
                source.angle_step,
                params.shift_classes,
            )


def _update(run: _Run, prior: np.ndarray, lik: np.ndarray) -> np.ndarray:
    """Eqs. 3-4 for each row through the perception kernel, which runs position-major
    (class (a, p) at p * n_angles + a); the engine's beliefs are angle-major."""
    m, a_n, p_n = len(prior), run.a_n, run.p_n

    def position_major(x: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(x.reshape(m, a_n, p_n).transpose(0, 2, 1)).reshape(m, -1)

    post, r = position_major(prior), position_major(lik)
    kernel.update_rows(post, r, run.flat, np.empty((m, a_n)), np.empty((m, p_n)), a_n)
    return np.ascontiguousarray(post.reshape(m, p_n, a_n).transpose(0, 2, 1)).reshape(m, -1)


class _Decision:
    """One round of decisions for the running contours `idx`: their beliefs as they tap."""

    def __init__(self, run: _Run, idx: np.ndarray) -> None:
        m = len(idx)
        self.idx = idx
        # The strategy's start belief: the flat prior, or eq. 11's once there is a P_fwd.
        s = run.strategy
        self.post = strategies.call(
            s, "prior", run.p_fwd[idx], run.has_fwd[idx], run.alpha[idx], run.flat
        )
        self.belief = np.zeros((m, run.n_cls))  # the belief decided on
        self.posterior = np.zeros((m, run.n_cls))  # the active posterior at the decision
        self.ref_angle = np.zeros(m)
        self.offset = np.zeros(m)
        self.local = np.arange(m)
        self.pending = np.ones(m, dtype=bool)


def _prior_belief(run: _Run, d: _Decision) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The start beliefs' marginals, and which contours may decide on them: eq. 11's prior
    can cross the threshold before any tap (paper Sec. 4.2, alpha = 1)."""
    idx = d.idx
    ab, pb = bayes.marginals(d.post, run.a_n, run.p_n)
    return ab, pb, run.has_fwd[idx] & (run.alpha[idx] > 0)


def _decide_on_prior(
    run: _Run, d: _Decision, k: int, now: np.ndarray, ab: np.ndarray, pb: np.ndarray
) -> None:
    """Decision k of the contours `now` (a mask over d's rows), on the prior alone."""
    if now.any():
        rn = d.local[now]
        _decide(run.tr, run.source, k, d.idx[rn], run.pos, ab[now], pb[now], 0)
        d.belief[rn] = d.post[now]
        d.posterior[rn] = d.post[now]
        d.pending[rn] = False


def _prior_decisions(run: _Run, d: _Decision, k: int) -> None:
    """The threshold's test of the prior (eq. 7 on eq. 11's prior)."""
    ab, pb, may = _prior_belief(run, d)
    _decide_on_prior(run, d, k, may & decision.crossed(ab, run.theta[d.idx]), ab, pb)


@dataclass
class Observed:
    """One tap's update for the contours still deciding: rows of the decision, their
    contours, the posterior, the belief decided on and its marginals."""

    rows: np.ndarray
    g: np.ndarray
    posterior: np.ndarray
    belief: np.ndarray
    angle: np.ndarray
    position: np.ndarray


def _observe(run: _Run, d: _Decision, k: int, t: int) -> Observed | None:
    """Tap t of decision k for the contours still deciding, and update (eqs. 3-4, 13);
    None once none is left."""
    params, source, tr, pos = run.params, run.source, run.tr, run.pos
    rows = d.local[d.pending]
    if rows.size == 0:
        return None
    g = d.idx[rows]
    if params.record_taps:
        tr.tap_log.extend(
            (int(i), k, t, float(x), float(y)) for i, (x, y) in zip(g, pos[g], strict=True)
        )
    e = source.evidence(pos[g], run.ids[g], k * (params.max_taps + 1) + t)
    p = _update(run, d.post[rows], e)  # eqs. 3-4
    d.post[rows] = p
    # The belief decided on: the posterior, or eq. 13's mixture once there is a P_fwd.
    belief = strategies.call(run.strategy, "belief", p, run.p_fwd[g], run.has_fwd[g], run.alpha[g])
    ab, pb = bayes.marginals(belief, run.a_n, run.p_n)
    return Observed(rows, g, p, belief, ab, pb)


def _resolve(run: _Run, d: _Decision, k: int, t: int, o: Observed, cross: np.ndarray) -> None:
    """Decide for the rows `cross` (eq. 7's test, or a policy's choice) and reposition
    the rest (eqs. 8-9) with the motion step."""
    params, source, tr, pos = run.params, run.source, run.tr, run.pos
    rows, g, p, belief, ab, pb = o.rows, o.g, o.posterior, o.belief, o.angle, o.position
    if cross.any():
        rc = rows[cross]
        _decide(tr, source, k, d.idx[rc], pos, ab[cross], pb[cross], t)
        d.belief[rc] = belief[cross]
        d.posterior[rc] = p[cross]
        d.pending[rc] = False
    stay = ~cross
    if params.active and stay.any():
        gs = g[stay]
        rs = rows[stay]
        if t == 1:  # the decision's repositioning direction, fixed for its taps
            w_map = source.class_angle_deg[decision.map_class(ab[stay])]
            d.ref_angle[rs] = np.where(run.has_fwd[gs], run.last_angle[gs], w_map)
        w_ref = source.geometry(pos[gs])[0] if source.reposition == "true" else d.ref_angle[rs]
        x_loc = source.class_position_mm[decision.map_class(pb[stay])]
        new = active.reposition_mm(d.offset[rs], run.x_fix, x_loc, run.reach)  # eqs. 8-9
        move = new - d.offset[rs]
        pos[gs] += control.normal_move(w_ref, move)
        d.offset[rs] = new
        if params.belief_on_move is BeliefOnMove.shift:  # the motion step
            moved = active.classes_moved(move, source.class_position_mm)
            d.post[rs] = kernel.shift_angle_major(d.post[rs], moved, run.a_n, run.p_n)
            carried = params.prediction is not control.Prediction.angle  # else flat
            if run.strategy.reads_forward_while_tapping and carried:  # eq. 13's P_fwd
                run.p_fwd[gs] = kernel.shift_angle_major(run.p_fwd[gs], moved, run.a_n, run.p_n)
        tr.moves[gs] += 1


def _tap(run: _Run, d: _Decision, k: int, t: int) -> bool:
    """Tap t of decision k for the contours still deciding: update (eqs. 3-4), test
    (eqs. 7, 13), and reposition the rest (eqs. 8-9). False once none is left."""
    o = _observe(run, d, k, t)
    if o is None:
        return False
    cross = decision.crossed(o.angle, run.theta[o.g]) | (t == run.params.max_taps)  # eq. 7
    _resolve(run, d, k, t, o, cross)
    return True


def _predict(run: _Run, d: _Decision, k: int, move: np.ndarray) -> None:
    """The forward model (eq. 12, or beyond it: docs/forward.md) sets P_fwd for decision k+1."""
    params, source, idx = run.params, run.source, d.idx
    a_n, p_n = run.a_n, run.p_n
    shifted = control.prediction_source(d.belief, d.posterior, a_n, p_n, params.prediction)
    if forward_models.is_plugin(params.forward):
        decided = run.tr.angle_dec[idx, k]
        p_fwd = plugins.call(params.forward, "predict", idx, shifted, decided, run.has_fwd[idx])
        run.p_fwd[idx] = _checked_prediction(params.forward, p_fwd, (len(idx), run.n_cls))
    elif params.forward == ForwardModel.adaptive:
        seen = run.has_fwd[idx]  # contours with an earlier decision to measure a turn from
        turn = wrap_deg(run.tr.angle_dec[idx, k] - run.last_angle[idx])
        r_new, p_new, nu = forward.kalman_turn(
            run.rate[idx], run.rate_var[idx], turn, params.adaptive
        )
        run.rate[idx] = np.where(seen, r_new, run.rate[idx])
        run.rate_var[idx] = np.where(seen, p_new, run.rate_var[idx])
        surprise = np.where(seen, nu, 0.0)
        sigma = forward.prediction_spread(
            run.rate_var[idx], surprise, params.adaptive, source.angle_step
        )
        run.p_fwd[idx] = forward.gaussian_shift(
            shifted, a_n, p_n, run.rate[idx], sigma, source.angle_step
        )
    elif params.forward == ForwardModel.oracle:
        # The edge's true turn between here and the next decision's position: the
        # best any forward model could predict (a bound, not a model; docs/forward.md).
        _, here = source.outline.nearest(run.pos[idx])
        _, there = source.outline.nearest(run.pos[idx] + move)
        turn = wrap_deg(there - here)
        run.p_fwd[idx] = forward.gaussian_shift(
            shifted, a_n, p_n, turn, np.zeros(len(idx)), source.angle_step
        )
    else:
        run.p_fwd[idx] = control.forward_shift(shifted, a_n, p_n, params.shift_classes)
    run.has_fwd[idx] = True


def _checked_prediction(model: object, p_fwd: object, shape: tuple[int, int]) -> np.ndarray:
    """A plug-in's P_fwd, or one line on what is wrong with it."""
    p = np.asarray(p_fwd, dtype=np.float64)
    if p.shape != shape or not np.all(np.isfinite(p)) or np.any(p < 0):
        raise plugins.PluginError(
            f"forward model {getattr(model, 'name', model)!r} predicted shape {p.shape} "
            f"(wanted {shape}, finite and non-negative); fix the plug-in"
        )
    return p


def _advance(run: _Run, idx: np.ndarray, k: int, move: np.ndarray) -> np.ndarray:
    """Eq. 10's move along the decided edge; progress round the outline, closed or lost.
    Returns the contours still running."""
    tr, outline, perim = run.tr, run.source.outline, run.perim
    run.pos[idx] += move
    run.last_angle[idx] = tr.angle_dec[idx, k]
    tr.moves[idx] += 1
    tr.n_decisions[idx] += 1
    arc = outline.arc_position(run.pos[idx])
    step = (arc - run.arc_prev[idx] + 0.5 * perim) % perim - 0.5 * perim
    run.arc_prev[idx] = arc
    tr.progress_mm[idx] += step
    tr.closed[idx] = tr.progress_mm[idx] >= perim - CLOSE_TOL_MM
    if run.params.lost_mm is not None:
        far = np.abs(outline.signed_distance(run.pos[idx])) > run.params.lost_mm
        tr.lost[idx[far & ~tr.closed[idx]]] = LOST_FAR
    return np.asarray(idx[~tr.closed[idx] & (tr.lost[idx] == LOST_NONE)])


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
        and strategies.is_builtin(strategies.resolve(params.strategy))
        and isinstance(source, ReplaySource)
        and params.forward == ForwardModel.fixed
        and not params.record_taps
        and on_decision is None
    ):
        from tactcli.explore import compiled  # numba's intrinsics load with it

        arrays = compiled.outline_arrays(source.outline)
        if arrays is not None:
            return compiled.follow(source, start, params, ids, arrays)
    run = _Run(source, start, params, ids)
    running = np.arange(n)
    for k in range(params.max_decisions):
        if running.size == 0:
            break
        d = _Decision(run, running)
        if run.strategy.decides_on_prior:
            _prior_decisions(run, d, k)
        for t in range(1, params.max_taps + 1):
            if not _tap(run, d, k, t):
                break
        # Control layer: move along the decided edge (eq. 10); forward model (eq. 12).
        move = control.exploratory_move(run.tr.angle_dec[running, k], params.d_mm)
        _predict(run, d, k, move)
        running = _advance(run, running, k, move)
        if on_decision is not None:
            on_decision(k, run.tr)
    run.tr.lost[running] = LOST_STEPS
    return run.tr
