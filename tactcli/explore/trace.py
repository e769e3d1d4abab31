"""What contour following records and takes: a run's parameters and its trace.

`engine.follow` and the compiled replay loop (`compiled.py`) both fill a `Trace` from
`FollowParams`, so each is defined here, apart from either loop.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tactcli import paper
from tactcli.explore import control
from tactcli.explore.control import Strategy
from tactcli.explore.forward import AdaptiveParams, ForwardModel
from tactcli.perception import decision
from tactcli.perception.active import BeliefOnMove

LOST_NONE, LOST_FAR, LOST_STEPS = 0, 1, 2
CLOSE_TOL_MM = 1e-6  # a loop within a nanometre of the perimeter has closed (rounding)
LOST_REASONS = {
    LOST_NONE: "",
    LOST_FAR: "left the edge",
    LOST_STEPS: "did not close within the decision limit",
}


@dataclass
class FollowParams:
    strategy: Strategy | Any = Strategy.none  # or a strategy object (strategies.py)
    alpha: np.ndarray = field(default_factory=lambda: np.zeros(1))  # per contour
    threshold: np.ndarray = field(default_factory=lambda: np.full(1, 0.9))  # per contour
    active: bool = True
    fixation_class: int = 9  # the class at the centre of the paper's 18
    d_mm: float = paper.STEP_MM
    shift_classes: int = 1
    max_taps: int = paper.MAX_TAPS
    max_decisions: int = 200
    lost_mm: float | None = None  # |signed distance| beyond which a contour is lost
    record_taps: bool = False
    forward: ForwardModel | Any = ForwardModel.fixed  # or a plug-in (forward_models.py)
    adaptive: AdaptiveParams = field(default_factory=AdaptiveParams)
    compiled: bool = True  # replay with the fixed model runs the compiled loop (compiled.py)
    prediction: control.Prediction = control.DEFAULT_PREDICTION  # eq. 12's source
    #: the motion step: each repositioning move shifts the belief with the fingertip
    belief_on_move: BeliefOnMove = BeliefOnMove.shift


@dataclass
class Trace:
    """Per contour (n) and decision (max_decisions) records; unused slots are NaN / 0."""

    start: np.ndarray  # (n, 2)
    position: np.ndarray  # (n, D, 2) fingertip position at each decision
    angle_dec: np.ndarray  # (n, D) decided angle, deg
    position_dec: np.ndarray  # (n, D) decided position, mm
    angle_true: np.ndarray  # (n, D)
    position_true: np.ndarray  # (n, D)
    taps: np.ndarray  # (n, D) taps for the decision
    belief: np.ndarray  # (n, D) largest angle belief at decision
    n_decisions: np.ndarray  # (n,)
    moves: np.ndarray  # (n,) exploratory plus repositioning moves
    progress_mm: np.ndarray  # (n,) arc length travelled round the outline
    closed: np.ndarray  # (n,) bool
    lost: np.ndarray  # (n,) LOST_* code
    tap_log: list[tuple[int, int, int, float, float]] = field(default_factory=list)

    @classmethod
    def empty(cls, start: np.ndarray, big_d: int) -> Trace:
        """Records for len(start) contours of up to big_d decisions, nothing decided yet."""
        n = len(start)
        return cls(
            start=start.copy(),
            position=np.full((n, big_d, 2), np.nan),
            angle_dec=np.full((n, big_d), np.nan),
            position_dec=np.full((n, big_d), np.nan),
            angle_true=np.full((n, big_d), np.nan),
            position_true=np.full((n, big_d), np.nan),
            taps=np.zeros((n, big_d), dtype=np.int64),
            belief=np.full((n, big_d), np.nan),
            n_decisions=np.zeros(n, dtype=np.int64),
            moves=np.zeros(n, dtype=np.int64),
            progress_mm=np.zeros(n),
            closed=np.zeros(n, dtype=bool),
            lost=np.zeros(n, dtype=np.int64),
        )

    @property
    def angle_error(self) -> np.ndarray:
        return decision.circular_error_deg(self.angle_dec, self.angle_true)

    @property
    def position_error(self) -> np.ndarray:
        return np.asarray(np.abs(self.position_dec - self.position_true))
