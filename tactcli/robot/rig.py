"""A tapping rig: a robot that places the fingertip and a sensor that reads a tap.

The public `taps_at` owns argument checks and workspace limits; a backend
implements only `_taps_at`. The simulator taps whole rows at once; hardware
backends (a later stage) move and tap one pose at a time behind the same call.
Backends are registered in `BACKENDS`, each with the config its hardware takes,
and imported lazily.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from tactcli.errors import UsageError


class Robot(StrEnum):
    """The rig backends: `collect --robot`, `explore --live`."""

    sim = "sim"  # the built-in contact simulator
    rcx = "rcx"  # a Yamaha RCX x-y robot with a Grbl z axis (the paper's rig)
    grbl = "grbl"  # a Grbl gantry, x-y and z


@dataclass(frozen=True)
class Backend:
    """Where a backend lives: its factory (keyword options -> Rig) and the dataclass of
    the hardware options it takes (None: the simulator, configured by its profile)."""

    factory: str  # "module:callable"
    config: str | None = None  # "module:dataclass"


BACKENDS: dict[Robot, Backend] = {
    Robot.sim: Backend("tactcli.robot.sim:SimRig"),
    Robot.rcx: Backend("tactcli.robot.hardware:hardware_rig", "tactcli.robot.hardware:RcxConfig"),
    Robot.grbl: Backend("tactcli.robot.hardware:hardware_rig", "tactcli.robot.hardware:GrblConfig"),
}


def _load(path: str, robot: Robot) -> Any:
    module, name = path.split(":")
    try:
        mod = importlib.import_module(module)
    except ImportError as e:
        raise UsageError(f"robot '{robot}' needs a package that is not installed ({e.name})") from e
    return getattr(mod, name)


def robot_named(name: str) -> Robot:
    """The backend called `name`, or one line naming the choices."""
    try:
        return Robot(name)
    except ValueError:
        raise UsageError(
            f"unknown robot '{name}'; choose one of: {', '.join(r.value for r in Robot)}"
        ) from None


def config_type(robot: Robot | str) -> type | None:
    """The hardware config dataclass registered with a backend (None for the simulator)."""
    r = robot_named(str(robot))
    path = BACKENDS[r].config
    return None if path is None else _load(path, r)


class Rig(ABC):
    """Places the fingertip at world x-y positions (mm) and taps there."""

    name: str = "rig"
    #: Workspace limits (xmin, xmax, ymin, ymax) in mm.
    limits: tuple[float, float, float, float] = (-1e9, 1e9, -1e9, 1e9)
    n_samples: int = 100
    n_taxels: int = 12
    sample_rate_hz: float = 50.0
    #: Taps per `taps_at` call when collecting: None taps a whole row at once (the
    #: simulator); a rig that moves tap by tap says 1, so a fault loses one tap at most.
    taps_per_call: int | None = None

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


def make_rig(name: Robot | str, **options: object) -> Rig:
    """Build the rig backend called `name`, importing it only now."""
    r = robot_named(str(name))
    rig: Rig = _load(BACKENDS[r].factory, r)(**options)
    return rig
