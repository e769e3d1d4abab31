"""The Monte Carlo of Sec. 4.1, compiled (numba): one trial at a time, no temporaries.

Each tap is `perception.kernel.tap_update` over the evidence bank's likelihood ratios
(float64), so evaluate runs the same kernel as the contour sweep. A trial draws the
same taps as the numpy reference (`reference.run_trials`, counter-based draws) and
records the first crossing of every threshold on the way (common random numbers).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from tactcli import jit
from tactcli.evidence import draws
from tactcli.evidence.bank import BankArrays, EvidenceBank, bank_arrays
from tactcli.perception import decision, kernel
from tactcli.perception.active import BeliefOnMove, reposition


class TrialsOut(NamedTuple):
    """Each trial's outcome at every threshold (rows: trials; columns: thresholds)."""

    angle_error: np.ndarray  # deg
    position_error: np.ndarray  # mm
    taps: np.ndarray  # int64, taps to the decision
    capped: np.ndarray  # bool, decided by the tap cap, not the threshold
    true_class: np.ndarray  # int64, (n,) the trial's first class


@jit.njit(cache=True, fastmath=True)  # the kernel inlined here keeps its fast reductions
def _trials(
    bank: BankArrays,
    present: np.ndarray,
    ids: np.ndarray,
    th: np.ndarray,
    active: bool,
    shift: bool,
    max_taps: int,
    fix: int,
    out: TrialsOut,
) -> None:
    ratios, order, starts, counts, class_angle, class_pos, key = bank
    out_a, out_p, out_t, capped, true0 = out
    n_a, n_p = class_angle.shape[0], class_pos.shape[0]
    n_cls = n_a * n_p
    m = th.shape[0]
    flat = 1.0 / n_cls
    post = np.empty(n_cls)
    ab = np.empty(n_a)
    pb = np.empty(n_p)
    pending = np.empty(m, np.bool_)
    for i in range(ids.shape[0]):
        c0 = present[draws.index_one(key, ids[i], 0, 0, present.shape[0])]
        true0[i] = c0
        angle, pos = c0 // n_p, c0 % n_p
        post[:] = flat
        inv = 1.0
        pending[:] = True
        left = m
        for t in range(1, max_taps + 1):
            c = angle * n_p + pos
            j = draws.index_one(key, ids[i], t, 1, counts[c])
            r = ratios[order[starts[c] + j]]
            # eqs. 3-6; every class underflowed restarts from this tap
            total = kernel.tap_update_or_restart(post, r, inv, ab, pb, n_a, flat, 1e-300)
            inv = 1.0 / total
            top = kernel.vmax(ab) * inv
            last = t == max_taps
            for s in range(m):
                crossed = decision.exceeds(top, th[s])
                if pending[s] and (crossed or last):  # eq. 7 at each threshold
                    out_a[i, s] = kernel.angle_distance(
                        class_angle[kernel.argmax(ab)], class_angle[angle]
                    )
                    out_p[i, s] = abs(class_pos[kernel.argmax(pb)] - class_pos[pos])
                    out_t[i, s] = t
                    capped[i, s] = not crossed
                    pending[s] = False
                    left -= 1
            if left == 0:
                break
            if active:  # eqs. 8-9 on the class grid, clipped to it
                x_loc = kernel.argmax(pb)
                pos = reposition(pos, fix, x_loc, 0, n_p - 1)
                if shift:  # the motion step: the belief moves with the fingertip
                    kernel.shift_positions(post, fix - x_loc, n_a)


def run_trials(
    bank: EvidenceBank,
    trial_ids: np.ndarray,
    thresholds: np.ndarray,
    mode: str,
    max_taps: int,
    fix_class: int,
    k: int,
    on_move: str = BeliefOnMove.shift,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Trials to their decision at every threshold: (true class, angle error, position
    error, decision taps, capped), as `montecarlo.run_trials` returns them. `on_move`:
    whether each repositioning shifts the belief with the fingertip."""
    n, m = len(trial_ids), len(thresholds)
    out_a = np.zeros((n, m))
    out_p = np.zeros((n, m))
    out_t = np.zeros((n, m), dtype=np.int64)
    capped = np.zeros((n, m), dtype=bool)
    true0 = np.zeros(n, dtype=np.int64)
    arrays = bank_arrays(
        bank.ratios,
        bank.order,
        bank.starts,
        bank.class_angle_deg,
        bank.class_position_mm,
        k,
    )
    _trials(
        arrays,
        bank.present.astype(np.int64),
        np.asarray(trial_ids, dtype=np.int64),
        np.asarray(thresholds, dtype=np.float64),
        mode == "active",
        BeliefOnMove(on_move) is BeliefOnMove.shift,
        int(max_taps),
        int(fix_class),
        TrialsOut(out_a, out_p, out_t, capped, true0),
    )
    return true0, out_a, out_p, out_t, capped
