"""The tap simulator as a real robot's skin: `--sensor sim` with `--robot rcx|grbl`.

Each tap reads the pose the robot reports (x-y from the robot, depth from the z
axis) and answers with the simulated tap there, or no-load readings while the finger
is up. A gantry can so run a whole `collect` or `explore --live` with no fingertip on
it: the motion, limits, retracts and resumes are the real ones, and the taps are the
simulator's, keyed by the run seed and tap index as a simulated run keys them, so a
run on an emulated controller reproduces `--robot sim` exactly.

The press follows the z axis: the simulator's taps stand for the rig's nominal press
(2 mm below contact), and a press deeper or shallower scales the simulator's own press
in proportion (`pressed`), so an over-press loads more taxels harder and the
protective reflex can be rehearsed (robot/reflex.py).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace

import numpy as np

from tactcli.errors import RunError
from tactcli.sensor.fingertip import N_TAXELS
from tactcli.sensor.profiles import make_simulator
from tactcli.sensor.simulator import SimConfig, TapSimulator
from tactcli.shapes.outline import Outline

#: The pose a robot reports, object frame: x, y (mm) and z (mm, negative when pressed).
Pose = Callable[[], tuple[float, float, float]]

#: The press (mm below contact) the simulator's taps stand for: the rig's --press-depth default.
NOMINAL_PRESS_MM = 2.0
#: A reported depth this close to the nominal is the nominal press: the simulator models the
#: z axis's repeatability itself (0.06 mm), and an NXT axis stops within a few degrees.
PRESS_TOLERANCE_MM = 0.1


def pressed(cfg: SimConfig, depth_mm: float) -> SimConfig:
    """The simulator pressed `depth_mm` below contact: its press depth (with force control,
    the depth of the flat press its force target is) and its deepest press scaled by
    depth / NOMINAL_PRESS_MM; the nominal press is `cfg` itself."""
    if abs(depth_mm - NOMINAL_PRESS_MM) <= PRESS_TOLERANCE_MM:
        return cfg
    k = depth_mm / NOMINAL_PRESS_MM
    return replace(cfg, press_depth_mm=cfg.press_depth_mm * k, max_depth_mm=cfg.max_depth_mm * k)


class PressedFinger:
    """The simulated finger at any press depth: one simulator per depth met, all with the
    nominal simulator's run effects (a run's offsets do not depend on the press)."""

    def __init__(self, sim: SimConfig | None, run_seed: int) -> None:
        self.nominal = make_simulator(sim)
        self.run = self.nominal.run_effects(run_seed)
        self._at: dict[float, TapSimulator] = {}

    def at(self, depth_mm: float) -> TapSimulator:
        cfg = pressed(self.nominal.cfg, depth_mm)
        if cfg is self.nominal.cfg:
            return self.nominal
        if depth_mm not in self._at:
            self._at[depth_mm] = make_simulator(cfg)
        return self._at[depth_mm]

    def tap(
        self, outline: Outline, xy: np.ndarray, depth_mm: float, rng: np.random.Generator
    ) -> np.ndarray:
        """One tap (n_samples, 12) at xy (2,), `depth_mm` below contact."""
        taps = self.at(depth_mm).simulate(outline, np.asarray(xy)[None], [rng], self.run)
        return np.asarray(taps[0])


@dataclass(frozen=True)
class SimSkinConfig:
    """The simulated object and fingertip behind `--sensor sim`."""

    outline: Outline
    run_seed: int
    sim: SimConfig | None = None


class SimSkin:
    """The sensor interface of `CanSensor` (calibrate, start_tap, pressures, close) over
    the tap simulator at the robot's reported pose."""

    def __init__(self, cfg: SimSkinConfig, pose: Pose) -> None:
        self.cfg = cfg
        self.pose = pose
        self.finger = PressedFinger(cfg.sim, cfg.run_seed)
        self.simulator = self.finger.nominal
        self.period_s = 1.0 / self.simulator.cfg.sample_rate_hz
        self.n_samples = self.simulator.cfg.n_samples
        self.baseline = np.zeros(N_TAXELS)
        self._rng: np.random.Generator | None = None

    def calibrate(self, n: int = 50) -> np.ndarray:
        """No baseline to measure; refuses a finger that is down (as a real skin's
        baseline would read the press as no load)."""
        del n
        if self.pose()[2] < 0.0:
            raise RunError("the z axis reports the finger pressed at calibration; retract it")
        return self.baseline

    def start_tap(self, rng: np.random.Generator | None = None) -> None:
        """The next tap's random stream (a simulated run's key for this tap)."""
        self._rng = rng

    def pressures(self, n: int | None = None) -> Iterator[np.ndarray]:
        """The tap at the reported pose, reading by reading (n at most the simulator's
        samples); zeros while the finger is up."""
        for block in self.pressure_blocks(n):
            yield from block

    def pressure_blocks(self, n: int | None = None) -> Iterator[np.ndarray]:
        """`pressures` as the simulator makes them: the whole tap (n, 12) at once, so a rig
        can test its reflex on all the readings in one step."""
        count = self.n_samples if n is None else n
        if count > self.n_samples:
            raise RunError(f"the simulated skin gives {self.n_samples} readings a tap, not {n}")
        x, y, z = self.pose()
        if z < 0.0:
            rng = self._rng if self._rng is not None else np.random.default_rng()
            tap = self.finger.tap(self.cfg.outline, np.array([x, y]), -z, rng)
        else:
            tap = np.zeros((self.n_samples, N_TAXELS), dtype=np.uint8)
        self._rng = None
        yield tap[:count]

    def during_press(self, xy: np.ndarray, z_mm: float, press_mm: float) -> np.ndarray | None:
        """What the skin reads with the finger at `z_mm` on its way down to `press_mm`
        below contact over xy (object frame): the finger pressed to `press_mm` (the one
        the tap will use), held part way, noise-free; None above contact."""
        if z_mm >= 0.0 or press_mm <= 0.0:
            return None
        sim = self.finger.at(press_mm)
        part = sim.cfg.press_depth_mm * min(-z_mm / press_mm, 1.0)
        return sim.held_reading(self.cfg.outline, xy, part, self.finger.run)

    def describe(self) -> dict[str, object]:
        return {
            "sensor": "sim",
            "simulator": self.simulator.cfg.to_dict(),
            "run_effects": self.finger.run.to_dict(),
        }

    def close(self) -> None:
        return None
