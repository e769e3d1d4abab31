"""A confidence-gated weighted prior: eq. 11's prior, but only after a confident decision.

The paper's weighted prior (Sec. 3.6.1) mixes the forward model's prediction into every
decision's prior. After an uncertain decision that prediction is as likely to be wrong
as right, so this strategy starts from the flat prior unless the prediction's largest
angle marginal reaches `gate`. It is written against tactcli's strategy protocol
(tactcli.explore.strategies.StrategyPlugin) and found through the `tactcli.strategies`
entry point as `gated-prior`, or as `tactcli_gated.strategy:GatedPrior`.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class GatedPrior:
    """alpha P_fwd + (1 - alpha) P_flat where P_fwd is confident, the flat prior elsewhere."""

    name = "gated-prior"
    decides_on_prior = True  # as the weighted prior: a confident prior may decide at once
    reads_forward_while_tapping = False  # only the prior reads P_fwd

    def __init__(self, gate: float = 0.5) -> None:
        if not 0.0 <= gate <= 1.0:
            raise ValueError("gate must be in [0, 1]")
        self.gate = float(gate)
        self.n_angles = 1

    def bind(self, n_angles: int, n_positions: int) -> None:
        """The model's classes, before the first decision."""
        self.n_angles = n_angles

    def params(self) -> dict[str, Any]:
        return {"gate": self.gate}

    def prior(
        self, p_fwd: np.ndarray, has_fwd: np.ndarray, alpha: np.ndarray, flat: float
    ) -> np.ndarray:
        angle = p_fwd.reshape(len(p_fwd), self.n_angles, -1).sum(axis=2)  # eq. 6 of P_fwd
        confident = has_fwd & (angle.max(axis=1) >= self.gate)
        mixed = alpha[:, None] * p_fwd + (1.0 - alpha[:, None]) * flat  # eq. 11
        return np.where(confident[:, None], mixed, flat)

    def belief(
        self, posterior: np.ndarray, p_fwd: np.ndarray, has_fwd: np.ndarray, alpha: np.ndarray
    ) -> np.ndarray:
        return posterior
