"""The simulated rig: a perfect Cartesian robot over the tap simulator."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from tactcli.robot.rig import Rig
from tactcli.sensor.profiles import make_simulator
from tactcli.sensor.simulator import RunEffects, SimConfig
from tactcli.shapes.outline import Outline


class SimRig(Rig):
    """Taps a simulated outline; run-to-run effects come from `run_seed`."""

    name = "sim"

    def __init__(
        self,
        outline: Outline,
        run_seed: int,
        sim: SimConfig | None = None,
        tap_seconds: float = 0.0,
    ) -> None:
        self.tap_seconds = tap_seconds
        self.simulator = make_simulator(sim)
        self.outline = outline
        self.run_seed = run_seed
        self.run: RunEffects = self.simulator.run_effects(run_seed)
        self.n_samples = self.simulator.cfg.n_samples
        self.sample_rate_hz = self.simulator.cfg.sample_rate_hz

    def rerun(self, run_seed: int) -> None:
        """Start another run on the same fingertip: the run-to-run effects of `run_seed`,
        as a new rig with that seed would have (its taxel weights are kept, not rebuilt)."""
        self.run_seed = run_seed
        self.run = self.simulator.run_effects(run_seed)

    def _taps_at(self, xy: np.ndarray, rngs: Sequence[np.random.Generator]) -> np.ndarray:
        if self.tap_seconds > 0:  # pace like a real rig (demos, interruption tests)
            time.sleep(self.tap_seconds * len(xy))
        # Poses at the robot's resolution (1 um), as a controller receives them.
        return self.simulator.simulate(self.outline, np.round(xy, 3), rngs, self.run)

    def describe(self) -> dict[str, object]:
        return {
            "robot": self.name,
            "simulator": self.simulator.cfg.to_dict(),
            "run_effects": self.run.to_dict(),
        }
