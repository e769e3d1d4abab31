"""A whole rig emulated: fake controllers on pseudo-terminals and a virtual MTB board.

The world behind them is the tap simulator. When the z axis presses, the board
publishes the simulated tap at the robot's current pose, keyed as a simulated
collection run keys its taps, so hardware-in-the-loop runs reproduce the plain
simulator exactly for the same seed (the robot moves at its 1 um resolution). A press
deeper than the nominal 2 mm loads the skin harder (`sim_skin.PressedFinger`).
"""

from __future__ import annotations

import numpy as np

from tactcli.robot.emulators import (
    NXT_MM_PER_DEGREE,
    NXT_SWITCH_DEG,
    FakeGrbl,
    FakeNxt,
    FakeRCX,
    emulated_nxt,
)
from tactcli.sensor.can_sensor import VirtualMTB
from tactcli.sensor.sim_skin import PressedFinger
from tactcli.sensor.simulator import SimConfig
from tactcli.shapes.outline import Outline


class EmulatedRig:
    """Ports and a CAN channel that behave like the paper's rig on the simulated object."""

    def __init__(
        self,
        outline: Outline,
        run_seed: int,
        channel: str,
        robot: str = "rcx",
        object_xy: tuple[float, float] = (300.0, 150.0),
        sim: SimConfig | None = None,
        idle_readings: int = 50,
        seconds_per_mm: float = 0.0,
        drift_per_reading: float = 0.0,
        contact_z: float = 0.0,
        nxt_home_mm: float | None = None,
    ) -> None:
        self.outline = outline
        self.seed = run_seed
        self.object_xy = np.asarray(object_xy, dtype=np.float64)
        self.finger = PressedFinger(sim, run_seed)
        # One throwaway tap loads the simulator's compiled kernels now: a board answers in
        # real time, and a first press that waited on them would stream no-load readings
        # through the tap's window.
        self.finger.tap(outline, outline.edge_point(0.0), 2.0, np.random.default_rng(0))
        self.idle_readings = idle_readings
        self.contact_z = contact_z  # the object's top, in the z axis's machine coordinates
        self.taps = 0
        self.mtb = VirtualMTB(channel)
        self.mtb.drift_per_reading = drift_per_reading  # the skin's baseline drifting
        # the Grbl axes take this long per mm (0: at once), answering G4 P0 only when done
        self.z: FakeGrbl | FakeNxt
        if nxt_home_mm is None:
            self.z = FakeGrbl(on_move=self._z_moved, seconds_per_mm=seconds_per_mm)
        else:  # the paper's NXT z axis: its touch switch nxt_home_mm above the object's top
            self.nxt_home_mm = nxt_home_mm
            self.z = emulated_nxt(seconds_per_mm, on_stop=self._nxt_stopped)
            self._nxt_z = self._nxt_height(0.0)
        self.xy: FakeGrbl | FakeRCX
        if robot != "grbl":
            self.xy = FakeRCX()
        elif isinstance(self.z, FakeGrbl):
            self.xy = self.z  # a gantry: x, y and z on one controller
        else:  # a gantry's x-y, with the NXT z axis on its own port
            self.xy = FakeGrbl(seconds_per_mm=seconds_per_mm)
        self.port = self.xy.port
        self.z_port = None if self.z is self.xy else self.z.port

    def _nxt_height(self, angle: float) -> float:
        """The NXT axis's z in the world (the object's top at `contact_z`)."""
        return self.contact_z + self.nxt_home_mm + (angle - NXT_SWITCH_DEG) * NXT_MM_PER_DEGREE

    def _nxt_stopped(self, angle: float) -> None:
        z = self._nxt_height(angle)
        self._z_moved([0.0, 0.0, self._nxt_z], [0.0, 0.0, z])
        self._nxt_z = z

    def _z_moved(self, old: list[float], new: list[float]) -> None:
        """A move has ended: the board streams what the skin now feels. (A real board
        streams all the time; here each move that ends publishes the next readings.)"""
        if new[2] == old[2] and new[2] < self.contact_z:
            return  # an x-y move with the finger down: no new tap
        if new[2] < self.contact_z:  # pressed onto the object: the board sends the tap
            xy = np.array(self.xy.physical()[:2]) - self.object_xy
            rng = np.random.default_rng([self.seed, 2, self.taps])
            tap = self.finger.tap(self.outline, xy, self.contact_z - new[2], rng)
            self.taps += 1
            self.mtb.publish(tap.astype(np.int64))
        else:  # lifted: readings at no load
            self.mtb.idle(self.idle_readings)

    def close(self) -> None:
        self.xy.close()
        if self.z is not self.xy:
            self.z.close()
        self.mtb.close()

    def __enter__(self) -> EmulatedRig:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
