"""The documented reference for evaluate's Monte Carlo: numpy, straight from the paper.

`run_trials` batches trials in numpy on log beliefs (perception/bayes.py, eqs. 3-9);
`run_plain` runs one trial at one threshold, tap by tap, as the definition reads. The
stage runs the compiled kernel (compiled.py); the tests hold it to these, and
benchmarks/bench_evaluate.py times `run_plain` as the plain loop beside it.
"""

from __future__ import annotations

import numpy as np

from tactcli.evaluate.montecarlo import TrialResults
from tactcli.evidence import draws
from tactcli.evidence.bank import EvidenceBank
from tactcli.perception import active, bayes, decision
from tactcli.perception.active import BeliefOnMove, Mode


def run_trials(
    bank: EvidenceBank,
    trial_ids: np.ndarray,
    thresholds: np.ndarray,
    mode: str,
    max_taps: int,
    fix_class: int,
    k: int,
    on_move: str = BeliefOnMove.shift,
) -> TrialResults:
    """Run trials to their decision at every threshold. `k` keys the draws; `on_move`
    says whether a repositioning move shifts the belief with the fingertip.

    A trial's taps and moves up to its stop do not depend on the threshold, so one
    run records the first crossing of each threshold: every threshold sees the
    same trials (common random numbers), exactly as separate runs with the same
    draws would.
    """
    a_n, p_n = bank.n_angles, bank.n_positions
    th = np.asarray(thresholds, dtype=np.float64)
    present = bank.present
    n, m = len(trial_ids), len(th)
    true0 = present[draws.integers(k, trial_ids, 0, 0, len(present))]
    angle = true0 // p_n
    pos = true0 % p_n
    log_post = bayes.flat_log_prior(bank.n_classes, (n,))
    out_a = np.zeros((n, m))
    out_p = np.zeros((n, m))
    out_t = np.zeros((n, m), dtype=np.int64)
    capped = np.zeros((n, m), dtype=bool)
    pending = np.ones((n, m), dtype=bool)
    alive = np.arange(n)
    for t in range(1, max_taps + 1):
        cls = angle[alive] * p_n + pos[alive]
        j = draws.integers(k, trial_ids[alive], t, 1, bank.counts[cls])
        tap = bank.order[bank.starts[cls] + j]
        lp = bayes.update(log_post[alive], bank.log_lik[tap])
        ab, pb = bayes.marginals(np.exp(lp), a_n, p_n)
        top = ab.max(axis=1)
        last = t == max_taps
        hit = pending[alive] & ((top[:, None] > th[None, :]) | last)  # eq. 7 per threshold
        rows, cols = np.nonzero(hit)
        if rows.size:
            idx = alive[rows]
            dec_a = decision.map_class(ab[rows])
            dec_p = decision.map_class(pb[rows])
            out_a[idx, cols] = decision.circular_error_deg(
                bank.class_angle_deg[dec_a], bank.class_angle_deg[angle[idx]]
            )
            out_p[idx, cols] = np.abs(
                bank.class_position_mm[dec_p] - bank.class_position_mm[pos[idx]]
            )
            out_t[idx, cols] = t
            capped[idx, cols] = ~(top[rows] > th[cols])
            pending[idx, cols] = False
        keep = pending[alive].any(axis=1)
        alive_next = alive[keep]
        if mode == Mode.active and alive_next.size:
            x_loc = decision.map_class(pb[keep])  # eq. 8
            pos[alive_next] = active.reposition_class(pos[alive_next], x_loc, fix_class, p_n)
            if BeliefOnMove(on_move) is BeliefOnMove.shift:  # the motion step
                lp[keep] = active.shift_log_positions(lp[keep], fix_class - x_loc, a_n, p_n)
        log_post[alive_next] = lp[keep]
        alive = alive_next
        if alive.size == 0:
            break
    return TrialResults(true0, out_a, out_p, out_t, capped)


def run_plain(
    bank: EvidenceBank,
    trial: int,
    threshold: float,
    mode: str,
    max_taps: int,
    fix_class: int,
    k: int,
    on_move: str = BeliefOnMove.shift,
) -> tuple[float, float, int, bool]:
    """One trial written straight from the definition, tap by tap (reference and benchmark).

    Returns (angle error deg, position error mm, decision taps, capped).
    """
    a_n, p_n = bank.n_angles, bank.n_positions
    tid = np.array([trial])
    present = bank.present
    true0 = int(present[draws.integers(k, tid, 0, 0, len(present))[0]])
    angle, pos = divmod(true0, p_n)
    log_post = np.full(bank.n_classes, -np.log(bank.n_classes))
    for t in range(1, max_taps + 1):
        c = angle * p_n + pos
        j = int(draws.integers(k, tid, t, 1, int(bank.counts[c]))[0])
        tap = bank.order[bank.starts[c] + j]
        x = log_post + bank.log_lik[tap]
        log_post = x - np.logaddexp.reduce(x)
        ab, pb = bayes.marginals(np.exp(log_post), a_n, p_n)
        if ab.max() > threshold or t == max_taps:
            da = decision.circular_error_deg(
                bank.class_angle_deg[ab.argmax()], bank.class_angle_deg[angle]
            )
            dp = abs(bank.class_position_mm[pb.argmax()] - bank.class_position_mm[pos])
            return float(da), float(dp), t, not ab.max() > threshold
        if mode == "active":
            move = fix_class - int(pb.argmax())  # eq. 9, in classes
            pos = min(max(pos + move, 0), p_n - 1)
            if on_move == BeliefOnMove.shift:  # the fingertip moved; so does its belief
                p = np.exp(log_post).reshape(a_n, p_n)
                moved = np.zeros_like(p)
                for q in range(p_n):
                    moved[:, min(max(q + move, 0), p_n - 1)] += p[:, q]
                with np.errstate(divide="ignore"):
                    log_post = np.log(moved.ravel())
    raise AssertionError("unreachable")
