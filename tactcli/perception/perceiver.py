"""A stateful perceiver for online use: one tap in, belief and a decision or a move out.

It holds only the log posterior; every step is the pure functions of the layers:
eq. 2 (likelihood), eqs. 3-6 (bayes), eq. 7 (decision), eqs. 8-9 (active).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tactcli.perception import active, bayes, decision
from tactcli.perception.model import HistogramModel


@dataclass(frozen=True)
class Step:
    """What one tap told the perceiver."""

    taps: int  # taps accumulated so far (decision time t)
    decided: bool  # eq. 7 crossed
    angle_deg: float  # MAP angle class centre
    position_mm: float  # MAP position class centre (x_loc)
    angle_belief: NDArray[np.float64]  # P(w_i|z_1:t), eq. 6
    position_belief: NDArray[np.float64]  # P(x_l|z_1:t), eq. 5
    move_mm: float  # eq. 9's move along the edge normal (then `Perceiver.moved`); 0 when
    # decided or passive


class Perceiver:
    """Recursive Bayesian perception over a model's classes, tap by tap."""

    def __init__(
        self, model: HistogramModel, threshold: float = 0.9, fixation_mm: float | None = None
    ) -> None:
        if not 0.0 <= threshold < 1.0:
            raise ValueError("threshold must be in [0, 1)")
        self.model = model
        self.threshold = threshold
        self.fixation_mm = fixation_mm
        self.log_post = bayes.flat_log_prior(model.n_classes)
        self.taps = 0

    def reset(self, log_prior: NDArray[np.float64] | None = None) -> None:
        """Start a new decision from `log_prior` (default: the flat prior)."""
        self.log_post = (
            bayes.flat_log_prior(self.model.n_classes) if log_prior is None else log_prior.copy()
        )
        self.taps = 0

    @property
    def posterior(self) -> NDArray[np.float64]:
        return np.asarray(np.exp(self.log_post))

    def moved(self, move_mm: float) -> None:
        """The motion step, once the caller has made a step's repositioning move (eq.
        9): the belief shifts along position with the fingertip, in whole classes."""
        d = active.classes_moved(move_mm, self.model.class_position_mm)
        n_a, n_p = self.model.n_angles, self.model.n_positions
        self.log_post = active.shift_log_positions(self.log_post, d, n_a, n_p)

    def observe(self, tap: NDArray[np.generic]) -> Step:
        """Accumulate one tap (n_samples, n_taxels) and report the belief."""
        ll = self.model.log_likelihood(np.asarray(tap)[None])[0]
        self.log_post = bayes.update(self.log_post, ll)
        self.taps += 1
        ab, pb = bayes.marginals(self.posterior, self.model.n_angles, self.model.n_positions)
        decided = bool(decision.crossed(ab, self.threshold))
        x_loc = float(self.model.class_position_mm[int(decision.map_class(pb))])
        move = 0.0
        if not decided and self.fixation_mm is not None:
            move = float(active.move_mm(self.fixation_mm, np.array([x_loc]))[0])
        return Step(
            taps=self.taps,
            decided=decided,
            angle_deg=float(self.model.class_angle_deg[int(decision.map_class(ab))]),
            position_mm=x_loc,
            angle_belief=ab,
            position_belief=pb,
            move_mm=move,
        )
