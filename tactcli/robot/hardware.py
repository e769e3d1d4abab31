"""The real rig: a Cartesian robot places the fingertip, a z axis taps, the skin reads over CAN.

Behind the same `Rig` interface as the simulator, so `collect` and `explore --live`
drive hardware unchanged. Poses are in the object's frame; `object_xy` is where the
object's centre sits in the robot's frame.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import ClassVar

import numpy as np

from tactcli.errors import RunError, UsageError
from tactcli.robot.nxt import NxtConfig, NxtLink, NxtZ
from tactcli.robot.reflex import Reflex
from tactcli.robot.rig import Rig, Robot
from tactcli.robot.serial_line import CartesianRobot, GrblDialect, LineDevice, Watch
from tactcli.sensor.can_sensor import CanConfig, CanSensor
from tactcli.sensor.sim_skin import NOMINAL_PRESS_MM, Pose, SimSkin, SimSkinConfig

#: A lift that ends this close below the clearance has risen (the axis's resolution).
LIFT_TOLERANCE_MM = 0.01


class GrblZ:
    """A Grbl z axis: press to `depth_mm` below the contact height, retract to `clearance_mm`."""

    def __init__(
        self,
        device: LineDevice,
        depth_mm: float = 2.0,
        clearance_mm: float = 5.0,
        speed: float = 10.0,
    ) -> None:
        if not isinstance(device.dialect, GrblDialect):
            raise ValueError("the z axis speaks Grbl")
        self.device = device
        self.dialect: GrblDialect = device.dialect
        self.depth_mm = depth_mm
        self.clearance_mm = clearance_mm
        self.speed = speed
        self._at: float | None = None  # where the last move ended

    def move_to(self, z_mm: float, watch: Watch | None = None) -> None:
        """z to `z_mm` above the contact height, returning once it has stopped there
        (waiting as long as the move takes at the speed, with a margin); `watch` sees z
        as it moves and can stop it (`LineDevice.wait_until_still`)."""
        start = self.height() if self._at is None else self._at
        if (why := self.device.travel_refusal(z=z_mm)) is not None:
            top = self.device.top_z()
            if not (z_mm > start and top is not None and top > start):
                raise UsageError(why)  # nothing sent
            z_mm = top  # a lift is never refused: as high as the travel allows
        self._at = None
        self.device.request(self.dialect.move_z(z_mm, self.speed))
        self.device.wait_until_still(abs(z_mm - start) / self.speed, watch)
        self._at = z_mm

    def press(self, watch: Watch | None = None) -> None:
        """Press to the depth and return once z has stopped there; `watch` (the reflex on
        the skin) sees each position on the way down and can hold the press part way."""
        self.move_to(-self.depth_mm, watch)

    def retract(self) -> None:
        """Lift to the clearance and return once z is up (no XY move drags the finger)."""
        self.move_to(self.clearance_mm)

    def rise(self) -> None:
        """Up to the clearance if below it, never down: the opening move of a run, when
        the finger may be anywhere (pressed, or high above the object). Returns with the
        axes at rest, so the skin's no-load baseline is read on a finger that is still.
        A travel whose top is below the clearance is refused before anything moves."""
        top = self.device.top_z()
        if top is not None and top < self.clearance_mm:
            raise UsageError(
                f"grbl's z travel ends {top:.3f} mm above the contact height, below the "
                f"{self.clearance_mm:g} mm clearance a lift needs; nothing was moved: set the "
                "work zero lower in the travel ($132 and the touch-off)"
            )
        if self.height() < self.clearance_mm:
            self.move_to(self.clearance_mm)
        else:  # nothing to move, but nothing may still be moving either
            self.device.wait_until_still()

    def lift_now(self) -> None:
        """The retract for a fault or Ctrl-C: whatever is queued (a press still under way)
        is dropped first, then the finger lifts (only ever up) and the call returns once
        it is up; a finger that did not rise is an error that says where it is."""
        self._at = None
        how = self.device.abort()
        here = self.height()
        if here < self.clearance_mm:
            self.move_to(self.clearance_mm)
            here = self.height()
        if here < self.clearance_mm - LIFT_TOLERANCE_MM:
            raise RunError(
                f"the finger did not rise to the clearance ({how}): it is at z {here:+.3f} mm "
                "above contact; lift it by hand"
            )

    def height(self) -> float:
        """Where z reports itself, mm (negative: pressed below the contact height)."""
        return self.device.position()[2]

    def zero_here(self) -> None:
        """Make the current height the contact height (z = 0): Grbl's work offset, which
        it keeps across resets and power cycles."""
        self.device.request(self.dialect.zero_z_here())


class ZAxisKind(StrEnum):
    """The z axis that taps (`--z-axis`)."""

    grbl = "grbl"  # the gantry's own Grbl z, or a second Grbl board (--z-port)
    nxt = "nxt"  # the paper's LEGO NXT motor on --z-port, homed on a touch switch


class SensorKind(StrEnum):
    """The skin a real robot carries (`--sensor`)."""

    can = "can"  # the fingertip on its CAN bus
    sim = "sim"  # the simulator at the pose the robot reports (sensor/sim_skin.py)


@dataclass(frozen=True)
class HardwareConfig:
    """What a real rig needs: the robot's ports, the object's place, the skin's CAN bus.
    Each backend registers its own subclass (`robot.rig.BACKENDS`)."""

    robot: ClassVar[Robot]
    port: str = ""
    z_port: str | None = None  # the z axis's port: a second Grbl board, or the NXT brick
    object_xy: tuple[float, float] = (300.0, 150.0)
    press_depth_mm: float = NOMINAL_PRESS_MM
    can: CanConfig = field(default_factory=CanConfig)
    #: The simulated skin rehearses a rig with no fingertip on it.
    sensor: SensorKind = SensorKind.can
    z_axis: ZAxisKind = ZAxisKind.grbl
    nxt: NxtConfig | None = None  # the NXT build's travel and home (with --z-axis nxt)
    timeout_s: float = 5.0
    #: The deepest press z may make below the contact height, mm: twice the fingertip's
    #: ~2 mm foam dielectric (docs/hardware.md); deeper would crush the pad.
    max_press_mm: float = 4.0
    #: The protective reflex: a press that loads this many taxels this hard lifts at once.
    reflex: Reflex = field(default_factory=Reflex)

    def check(self) -> None:
        """One line naming a missing port or a press past the z limit, before any device
        opens or any command is sent."""
        if not self.port:
            raise UsageError(f"--robot {self.robot} needs --port (the robot's serial port)")
        if self.z_axis is ZAxisKind.nxt:
            if not self.z_port:
                raise UsageError("--z-axis nxt needs --z-port, the NXT brick's serial port")
            if self.nxt is None:
                raise UsageError(
                    "--z-axis nxt needs --nxt-mm-per-degree and --nxt-home-height, the "
                    "build's travel per motor degree and its home switch above the object"
                )
            self.nxt.check()
        if not 0.0 < self.press_depth_mm <= self.max_press_mm:
            raise UsageError(
                f"--press-depth {self.press_depth_mm:g} mm is past the z limit of "
                f"{self.max_press_mm:g} mm below contact; press less (the simulator's nominal "
                "press is 2 mm)"
            )
        self.reflex.check(self.can.noload)


@dataclass(frozen=True)
class RcxConfig(HardwareConfig):
    """A Yamaha RCX x-y robot on `port` with a z axis on `z_port` (the paper's rig: an NXT)."""

    robot: ClassVar[Robot] = Robot.rcx

    def check(self) -> None:
        super().check()
        if not self.z_port:
            raise UsageError("an RCX robot moves only x-y: give --z-port, the z axis's port")


@dataclass(frozen=True)
class GrblConfig(HardwareConfig):
    """A Grbl gantry on `port`, its own z axis unless `z_port` names another Grbl board."""

    robot: ClassVar[Robot] = Robot.grbl


#: What HardwareRig reads a tap from: the CAN skin, or the simulator at the robot's pose.
Skin = CanSensor | SimSkin
#: What taps: a Grbl z axis, or the paper's NXT motor.
ZAxis = GrblZ | NxtZ


class HardwareRig(Rig):
    """Move, press, read 100 readings at 50 Hz, retract: one tap per pose."""

    taps_per_call = 1

    def __init__(
        self,
        xy: CartesianRobot,
        z: ZAxis,
        sensor: Skin,
        object_xy: tuple[float, float] = (300.0, 150.0),
        name: str = "rcx",
        calibrate_readings: int = 50,
        reflex: Reflex | None = None,
    ) -> None:
        self.name = name
        self.reflex = reflex if reflex is not None else Reflex()  # lift at once if pressed hard
        self.xy, self.z, self.sensor = xy, z, sensor
        self.object_xy = np.asarray(object_xy, dtype=np.float64)
        xmin, xmax, ymin, ymax = xy.limits
        ox, oy = self.object_xy
        self.limits = (xmin - ox, xmax - ox, ymin - oy, ymax - oy)
        self.sample_rate_hz = 1.0 / sensor.period_s
        # up first, never down: an NXT axis has just homed on its switch above the object
        self.z.rise() if isinstance(self.z, GrblZ) else self.z.retract()
        self.sensor.calibrate(calibrate_readings)  # no load: the fingertip is up

    def _taps_at(self, xy: np.ndarray, rngs: Sequence[np.random.Generator]) -> np.ndarray:
        taps = []
        for (x, y), rng in zip(xy, rngs, strict=True):
            self.xy.move_to(float(self.object_xy[0] + x), float(self.object_xy[1] + y))
            self.sensor.start_tap(rng)  # real taps carry their own randomness; sim uses it
            tap = []
            try:
                self.z.press(self._press_watch(x, y))  # the reflex watches the descent
                for block in _reading_blocks(self.sensor, self.n_samples):
                    hot = self.reflex.first_firing(block)
                    if hot is not None:  # the reflex: lift at once
                        r = self.reflex
                        raise RunError(
                            f"the reflex fired: {r.loaded(block[hot])} taxels reached "
                            f"{r.counts} counts (limit {r.taxels} taxels) at ({x:.2f}, {y:.2f}) "
                            "mm; the finger was lifted and the tap dropped: reduce "
                            "--press-depth and --resume"
                        )
                    tap.append(block)
            except BaseException:  # the reflex, a fault, Ctrl-C mid-press: lift at once
                _lift(self.z)
                raise
            self.z.retract()  # away from the object after every contact
            taps.append(np.concatenate(tap).astype(np.uint8, copy=False))
        return np.stack(taps)

    def _press_watch(self, x: float, y: float) -> Watch:
        """The reflex during a press at (x, y) (object frame): what the skin gives at each
        reported depth on the way down (the CAN skin's readings that have arrived, which
        stay the tap's; the simulated skin's reading at that depth) is tested, and the
        first that fires holds the press there."""
        depth = self.z.depth_mm

        def watch(pos: tuple[float, float, float]) -> str | None:
            got = self.sensor.during_press(np.array([x, y]), pos[2], depth)
            if got is None:
                return None
            block = np.atleast_2d(got)
            hot = self.reflex.first_firing(block)
            if hot is None:
                return None
            r, p = self.reflex, block[hot]
            return (
                f"the reflex fired during the press: {r.loaded(p)} taxels reached "
                f"{r.counts} counts (limit {r.taxels} taxels) at ({x:.2f}, {y:.2f}) "
                f"mm, z {pos[2]:+.2f} mm; the press was held there, the finger "
                "lifted and the tap dropped: reduce --press-depth and --resume"
            )

        return watch

    def describe(self) -> dict[str, object]:
        return {
            "robot": self.name,
            "object_xy_mm": self.object_xy.tolist(),
            "press_depth_mm": self.z.depth_mm,
            **self.reflex.describe(),
            **self.sensor.describe(),
        }

    def close(self) -> None:
        _lift(self.z)  # Ctrl-C or a fault: lift the finger first
        self.xy.stop()
        self.xy.close()
        release(self.z, self.xy)
        self.sensor.close()


def _reading_blocks(sensor: Skin, n: int) -> Iterator[np.ndarray]:
    """A tap's readings in the blocks the skin gives them: the CAN skin one reading at a
    time, as they arrive (the reflex sees each at once); the simulated skin its whole tap."""
    if isinstance(sensor, SimSkin):
        yield from sensor.pressure_blocks(n)
        return
    for p in sensor.pressures(n):
        yield np.asarray(p)[None]


def open_axes(
    opts: HardwareConfig, undo: contextlib.ExitStack, trust_zero: bool = False
) -> tuple[CartesianRobot, ZAxis]:
    """Open the robot and its z axis (an NXT axis homes), registering with `undo` what
    puts them safe again: the finger lifted, the axes stopped (servo off, feed hold),
    the NXT's motor off, the ports closed, in that order. A Grbl board that has reset
    since its zero was set is refused before anything moves, unless `trust_zero` (the
    set-up commands that make the zero again: jog, touch-off)."""
    from tactcli.robot.serial_line import DIALECTS

    dev = LineDevice(opts.port, DIALECTS[opts.robot.value](), timeout_s=opts.timeout_s)
    undo.callback(dev.close)
    if not trust_zero:
        dev.check_not_reset()  # before anything moves, and before a lift is registered
    xy = CartesianRobot(dev)
    undo.callback(xy.stop)  # runs before the port closes (last in, first out)
    z: ZAxis
    if opts.z_axis is ZAxisKind.nxt:
        assert opts.nxt is not None and opts.z_port
        z = NxtZ(NxtLink(opts.z_port), opts.nxt, opts.press_depth_mm)
        undo.callback(z.close)  # motor off, port released
        undo.callback(_lift, z)
        z.home()  # up to the touch switch: the heights are known from here
    else:
        if not opts.z_port:
            zdev = dev
        else:
            zdev = LineDevice(opts.z_port, GrblDialect(), timeout_s=opts.timeout_s)
            undo.callback(zdev.close)
            if not trust_zero:
                zdev.check_not_reset()
            zdev.set_up()
        z = GrblZ(zdev, opts.press_depth_mm)
        undo.callback(_lift, z)
    return xy, z


def hardware_rig(opts: HardwareConfig, skin: SimSkinConfig | None = None) -> HardwareRig:
    """Open the robot, z axis and sensor named by the options (`skin`: the simulated
    object and fingertip for `--sensor sim`). If any step fails (a port that does not
    answer, a bus that will not open, a calibration that times out), what was opened is
    closed again: the finger lifted, the axes stopped (servo off, feed hold), ports and
    bus released."""
    opts.check()
    if opts.sensor is SensorKind.sim and skin is None:
        raise UsageError("--sensor sim needs a simulated object; use it with collect or explore")
    with contextlib.ExitStack() as undo:
        xy, z = open_axes(opts, undo)
        sensor = open_skin(opts, xy, z, skin, undo)
        rig = HardwareRig(xy, z, sensor, opts.object_xy, name=opts.robot.value, reflex=opts.reflex)
        undo.pop_all()  # opened whole: the rig's own close() takes over
    return rig


def open_skin(
    opts: HardwareConfig,
    xy: CartesianRobot,
    z: ZAxis,
    skin: SimSkinConfig | None,
    undo: contextlib.ExitStack,
) -> Skin:
    """The skin the options name (`skin`: the simulated object for `--sensor sim`), its
    close registered with `undo`."""
    sensor: Skin
    if opts.sensor is SensorKind.sim:
        assert skin is not None  # the callers check it before any port opens
        sensor = SimSkin(skin, _pose(xy, z, opts.object_xy))
    else:
        sensor = CanSensor(opts.can)
    undo.callback(sensor.close)
    return sensor


def _lift(z: ZAxis) -> None:
    """Retract at once, whatever state the axis is in: a Grbl axis drops its queued
    moves first (feed hold, soft reset), so no press still planned runs after the lift
    and no feed hold pauses it. Clean-up must not raise, but a lift that failed is said
    in one line on stderr, with where the finger was left if the axis can still say.
    Ctrl-C during the lift does not cut it short (the first two presses are refused)."""
    from tactcli.robot.shield import shielded

    with shielded("lifting the finger"):
        try:
            z.lift_now()
        except Exception as e:
            where = ""
            with contextlib.suppress(Exception):
                where = f"; it was last at z {z.height():+.3f} mm above contact"
            print(f"warning: the finger could not be lifted ({e}){where}", file=sys.stderr)


def release(z: ZAxis, xy: CartesianRobot) -> None:
    """Close the z axis's own port (an NXT's with its motor off), not a shared one."""
    if isinstance(z, NxtZ):
        z.close()
    elif z.device is not xy.device:
        z.device.close()


def _pose(xy: CartesianRobot, z: ZAxis, object_xy: tuple[float, float]) -> Pose:
    """The pose the robot reports, in the object's frame, with the z axis's height."""

    def pose() -> tuple[float, float, float]:
        x, y, z_xy = xy.position()
        shared = isinstance(z, GrblZ) and z.device is xy.device
        height = z_xy if shared else z.height()
        return x - object_xy[0], y - object_xy[1], height

    return pose
