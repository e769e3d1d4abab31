"""A simulated fingertip with one dead taxel: a sensor plug-in for tactcli.

A taxel whose capacitance read-out has failed reads a constant, here `level` counts
(the MTB's no-load reading is near 240; a broken trace reads 0). Everything else is
tactcli's simulator, so a model trained on this sensor can be compared tap for tap with
one trained on the intact fingertip. It is found through the `tactcli.rigs` entry point
as `dead-taxel`, or as `tactcli_gated.sensor:DeadTaxelRig`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tactcli.robot.sim import SimRig


class DeadTaxelRig(SimRig):
    """tactcli's simulated rig, with taxel `taxel` stuck at `level` counts."""

    name = "sim-dead-taxel"
    sensor = "icub-fingertip-sim, one dead taxel"

    def __init__(self, *, taxel: int = 6, level: int = 0, **sim_keywords: object) -> None:
        super().__init__(**sim_keywords)  # type: ignore[arg-type]
        if not 0 <= taxel < self.n_taxels:
            raise ValueError(f"taxel must be 0..{self.n_taxels - 1}")
        if not 0 <= level <= 255:
            raise ValueError("level must be 0..255 (8-bit counts)")
        self.taxel, self.level = int(taxel), int(level)

    def _taps_at(self, xy: np.ndarray, rngs: Sequence[np.random.Generator]) -> np.ndarray:
        taps = super()._taps_at(xy, rngs)
        taps[:, :, self.taxel] = self.level
        return taps

    def describe(self) -> dict[str, object]:
        return {**super().describe(), "dead_taxel": self.taxel, "dead_level": self.level}
