"""Where contour following gets its evidence: replayed test taps or a live rig.

A source turns fingertip positions into likelihood rows over the model's classes
(eq. 2, as exp(L - max L) so the engine can multiply beliefs without exp) and
says what the truth is there.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from tactcli.evidence import draws
from tactcli.evidence.bank import EvidenceBank
from tactcli.perception import classes
from tactcli.perception.model import HistogramModel
from tactcli.robot.rig import Rig
from tactcli.shapes.outline import Outline


class TapSource(ABC):
    def __init__(
        self, outline: Outline, class_angle_deg: np.ndarray, class_position_mm: np.ndarray
    ) -> None:
        self.outline = outline
        self.class_angle_deg = class_angle_deg
        self.class_position_mm = class_position_mm
        self.n_angles = len(class_angle_deg)
        self.n_positions = len(class_position_mm)
        self.angle_step = float(np.median(np.diff(class_angle_deg))) if self.n_angles > 1 else 360.0

    def geometry(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """True local edge angle (deg) and signed distance (mm) at fingertip positions."""
        _, angle = self.outline.nearest(pos)
        return angle, self.outline.signed_distance(pos)

    def nearest_class(self, angle: np.ndarray, sd: np.ndarray) -> np.ndarray:
        """Class whose centres are nearest (position clamped to the recorded range)."""
        return classes.nearest_classes(angle, sd, self.class_angle_deg, self.class_position_mm)

    #: Repositioning direction: "true" moves along the real edge normal (off-line
    #: replay, as in `evaluate`); "perceived" along the normal of the last decided
    #: angle (or the current MAP angle before the first decision), as a robot must.
    reposition = "perceived"

    def close(self) -> None:
        """Release the devices behind the source (a live rig's ports and bus)."""
        return None

    @abstractmethod
    def truth(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The angle (deg) and position (mm) a decision at `pos` is scored against."""

    @abstractmethod
    def evidence(self, pos: np.ndarray, ids: np.ndarray, step: int) -> np.ndarray:
        """Likelihood rows (n, n_classes), each scaled to a maximum of 1, of one tap at each pos."""


class ReplaySource(TapSource):
    """Taps drawn from a recorded test set at the class nearest the true geometry.

    As in the paper's off-line validation, positions beyond the recorded range are
    clamped to it, so the contour cannot be lost. Decisions are scored against the
    drawn class's centres.
    """

    reposition = "true"

    def __init__(self, outline: Outline, bank: EvidenceBank, key: int) -> None:
        super().__init__(outline, bank.class_angle_deg, bank.class_position_mm)
        # Only the ratios and the tap index are kept: the source travels to sweep workers.
        # float32 halves what each tap reads (and ships); 1e-7 relative is far below the
        # histogram model's own uncertainty. Rows are the bank's, position-major (class
        # (a, p) at p * n_angles + a), the layout the compiled loop runs along; `evidence`
        # turns its few rows back to the model's order.
        self.ratios = bank.ratios.astype(np.float32)
        self.order, self.starts, self.counts = bank.order, bank.starts, bank.counts
        self.key = key

    def truth(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = self.nearest_class(*self.geometry(pos))
        return self.class_angle_deg[c // self.n_positions], self.class_position_mm[
            c % self.n_positions
        ]

    def evidence(self, pos: np.ndarray, ids: np.ndarray, step: int) -> np.ndarray:
        c = self.nearest_class(*self.geometry(pos))
        j = draws.integers(self.key, ids, step, 1, self.counts[c])
        rows = self.ratios[self.order[self.starts[c] + j]]
        return np.asarray(
            rows.reshape(-1, self.n_positions, self.n_angles).transpose(0, 2, 1).reshape(len(c), -1)
        )


class LiveSource(TapSource):
    """Taps made at the exact pose on a rig (the simulator, or hardware), scored by a model.

    Decisions are scored against the outline's true local angle and signed distance.
    """

    def __init__(self, outline: Outline, rig: Rig, model: HistogramModel, run_seed: int) -> None:
        super().__init__(outline, model.class_angle_deg, model.class_position_mm)
        self.rig = rig
        self.model = model
        self.run_seed = run_seed
        self.count: dict[int, int] = {}  # taps made so far, per contour
        self.last_taps: np.ndarray | None = None  # the last call's raw readings

    def truth(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.geometry(pos)

    def close(self) -> None:
        self.rig.close()

    def evidence(self, pos: np.ndarray, ids: np.ndarray, step: int) -> np.ndarray:
        # A tap's key is (run seed, its index in the contour), as a collection run's
        # taps are keyed; an emulated rig tapping one pose at a time uses the same keys.
        rngs = []
        for i in ids:
            k = self.count.get(int(i), 0)
            self.count[int(i)] = k + 1
            rngs.append(np.random.default_rng([self.run_seed, 2, int(i) * 1_000_000 + k]))
        taps = self.rig.taps_at(pos, rngs)
        self.last_taps = taps
        ll = self.model.log_likelihood(taps)
        return np.asarray(np.exp(ll - ll.max(axis=1, keepdims=True)))
