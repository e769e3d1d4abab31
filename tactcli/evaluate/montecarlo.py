"""The off-line Monte Carlo of the paper's Sec. 4.1: trial outcomes, on the compiled kernel.

A trial draws its true class uniformly from the classes present, starts from the
flat prior and, for t = 1, 2, ..., draws one test tap of its current class with
replacement, updates (eqs. 3-4) and stops when the largest angle belief exceeds
the threshold (eq. 7) or t reaches the cap. In active mode a tap that does not
stop the trial moves the current position class by fix - x_loc (eqs. 8-9), and the
belief moves with it (the motion step, `--belief-on-move shift`) unless told to keep.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tactcli.evaluate import compiled
from tactcli.evidence.bank import EvidenceBank
from tactcli.perception.active import BeliefOnMove, Mode

MODES = tuple(Mode)


@dataclass
class TrialResults:
    """Per-trial outcomes at each threshold: arrays (n_trials, n_thresholds)."""

    true_class: np.ndarray  # (n_trials,) initial true class
    angle_error_deg: np.ndarray
    position_error_mm: np.ndarray
    decision_taps: np.ndarray
    capped: np.ndarray  # the trial hit max_taps without crossing that threshold

    @staticmethod
    def concat(parts: list[TrialResults]) -> TrialResults:
        return TrialResults(
            *(
                np.concatenate([getattr(p, f) for p in parts])
                for f in (
                    "true_class",
                    "angle_error_deg",
                    "position_error_mm",
                    "decision_taps",
                    "capped",
                )
            )
        )


def run_batched(
    bank: EvidenceBank,
    trial_ids: np.ndarray,
    thresholds: np.ndarray,
    mode: str,
    max_taps: int,
    fix_class: int,
    k: int,
    batch: int = 1024,
    on_move: str = BeliefOnMove.shift,
) -> TrialResults:
    """The given trials in batches, on the compiled kernel (compiled.py); the result
    does not depend on `batch`, and equals the numpy reference (reference.py)."""
    parts = [
        TrialResults(
            *compiled.run_trials(
                bank, trial_ids[s : s + batch], thresholds, mode, max_taps, fix_class, k, on_move
            )
        )
        for s in range(0, len(trial_ids), batch)
    ]
    return TrialResults.concat(parts)
