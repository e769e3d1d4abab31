"""A tapping rig: a robot that places the fingertip and a sensor that reads a tap.

The public `taps_at` owns argument checks and workspace limits; a backend
implements only `_taps_at`. The simulator taps whole rows at once; hardware
backends (a later stage) move and tap one pose at a time behind the same call.
Backends are found by name in `BACKENDS` and imported lazily.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np

from tactcli.errors import UsageError

#: Robot name -> "module:factory". The factory takes keyword options and returns a Rig.
BACKENDS: dict[str, str] = {
    "sim": "tactcli.robot.sim:SimRig",
    "rcx": "tactcli.robot.hardware:hardware_rig",  # Yamaha RCX XY robot + Grbl z axis
    "grbl": "tactcli.robot.hardware:hardware_rig",  # a Grbl gantry (XY and z)
}


class Rig(ABC):
    """Places the fingertip at world x-y positions (mm) and taps there."""

    name: str = "rig"
    #: Workspace limits (xmin, xmax, ymin, ymax) in mm.
    limits: tuple[float, float, float, float] = (-1e9, 1e9, -1e9, 1e9)
    n_samples: int = 100
    n_taxels: int = 12
    sample_rate_hz: float = 50.0

    def taps_at(self, xy: np.ndarray, rngs: Sequence[np.random.Generator]) -> np.ndarray:
        """Taps (n, n_samples, n_taxels) uint8 at positions xy (n, 2), in order.

        `rngs`, one per tap, drive any simulated randomness (real hardware ignores
        them), so each tap depends only on its own key.
        """
        pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        xmin, xmax, ymin, ymax = self.limits
        bad = (pts[:, 0] < xmin) | (pts[:, 0] > xmax) | (pts[:, 1] < ymin) | (pts[:, 1] > ymax)
        if bad.any():
            p = pts[np.argmax(bad)]
            raise UsageError(
                f"pose ({p[0]:.2f}, {p[1]:.2f}) mm is outside the {self.name} workspace "
                f"x {xmin}..{xmax}, y {ymin}..{ymax}; move the object or shrink the grid"
            )
        taps = self._taps_at(pts, rngs)
        if taps.shape != (len(pts), self.n_samples, self.n_taxels):
            raise RuntimeError(f"{self.name} returned taps of shape {taps.shape}")
        return taps

    @abstractmethod
    def _taps_at(self, xy: np.ndarray, rngs: Sequence[np.random.Generator]) -> np.ndarray:
        """Backend core: tap at each position, in order."""

    def describe(self) -> dict[str, object]:
        """What to record in a file's provenance about this rig."""
        return {"robot": self.name}

    def close(self) -> None:
        """Release devices (serial ports, CAN buses); the simulator holds none."""
        return None


def make_rig(name: str, **options: object) -> Rig:
    """Build the rig backend called `name`, importing it only now."""
    if name not in BACKENDS:
        raise UsageError(f"unknown robot '{name}'; choose one of: {', '.join(sorted(BACKENDS))}")
    module, factory = BACKENDS[name].split(":")
    try:
        mod = importlib.import_module(module)
    except ImportError as e:
        raise UsageError(f"robot '{name}' needs a package that is not installed ({e.name})") from e
    rig: Rig = getattr(mod, factory)(**options)
    return rig
