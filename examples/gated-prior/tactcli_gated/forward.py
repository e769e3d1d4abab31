"""A forward model that repeats the last turn: an example forward-model plug-in.

The paper's forward model (eq. 12) shifts the angle belief by a fixed Delta each step,
exact only on its circle. This one shifts it by the turn between the last two decided
angles, smoothed over `memory` steps, in whole angle classes: a model of "the edge goes
on turning as it just did". It is found through the `tactcli.forward_models` entry
point as `last-turn`, or as `tactcli_gated.forward:LastTurn`.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class LastTurn:
    """Shift P_fwd along angle by the smoothed turn of the last decisions."""

    name = "last-turn"

    def __init__(self, memory: float = 0.5) -> None:
        if not 0.0 <= memory < 1.0:
            raise ValueError("memory must be in [0, 1)")
        self.memory = float(memory)

    def params(self) -> dict[str, Any]:
        return {"memory": self.memory}

    def start(
        self,
        n_contours: int,
        n_angles: int,
        n_positions: int,
        angle_step_deg: float,
        shift_classes: int,
    ) -> None:
        self.n_angles, self.n_positions, self.step = n_angles, n_positions, angle_step_deg
        self.turn = np.full(n_contours, shift_classes * angle_step_deg)  # start as the paper's
        self.last = np.zeros(n_contours)

    def predict(
        self, rows: np.ndarray, belief: np.ndarray, decided_deg: np.ndarray, seen: np.ndarray
    ) -> np.ndarray:
        observed = (decided_deg - self.last[rows] + 180.0) % 360.0 - 180.0
        smoothed = self.memory * self.turn[rows] + (1.0 - self.memory) * observed
        self.turn[rows] = np.where(seen, smoothed, self.turn[rows])
        self.last[rows] = decided_deg
        shift = np.rint(self.turn[rows] / self.step).astype(int)
        joint = belief.reshape(len(rows), self.n_angles, self.n_positions)
        out = np.stack([np.roll(b, s, axis=0) for b, s in zip(joint, shift, strict=True)])
        return out.reshape(belief.shape)
