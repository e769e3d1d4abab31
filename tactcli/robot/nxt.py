"""The paper's LEGO NXT z axis: one motor driving the fingertip up and down, homed
against a touch sensor at the top of its travel.

tactcli speaks the NXT's direct commands (the LEGO MINDSTORMS NXT Bluetooth Developer
Kit's appendix 2) itself, over the brick's Bluetooth serial port (`/dev/rfcomm0` after
`rfcomm bind`), each telegram framed by its 2-byte little-endian length as the
Bluetooth link carries it. A z axis needs five commands, so there is no dependency on
nxt-python (GPL-3, which sends the same bytes), and the lowest layer, the bytes on the
port, is what the tests emulate (`robot.emulators.FakeNxt`).

Heights follow the Grbl z axis's convention: 0 at the contact height (the object's
top), negative pressed into it. Homing drives up until the touch sensor closes and
calls that rotation `home_mm` above contact; a move is a tacho-limited turn, awaited
until the motor reports itself idle at its target, so a tap never opens on a finger
still moving. The brick adds each tacho limit to its last goal (the firmware's
d_output.c), so each limited turn first puts that goal where the motor stands.
"""

from __future__ import annotations

import struct
import time
from dataclasses import dataclass, replace

from tactcli.errors import RunError, UsageError
from tactcli.robot.serial_line import TermiosError, Watch

# Direct-command telegram types and opcodes.
DIRECT = 0x00  # a direct command, reply required
REPLY = 0x02
SET_OUTPUT_STATE = 0x04
SET_INPUT_MODE = 0x05
GET_OUTPUT_STATE = 0x06
GET_INPUT_VALUES = 0x07
RESET_MOTOR_POSITION = 0x0A
# Output modes, regulation and run states.
MOTOR_ON, BRAKE, REGULATED = 0x01, 0x02, 0x04
REGULATION_SPEED = 0x01
RUN_IDLE, RUN_RUNNING = 0x00, 0x20
# The touch sensor: a switch read as a boolean.
SWITCH, BOOLEAN_MODE = 0x01, 0x20

#: GETOUTPUTSTATE's reply after type and opcode: status, port, power, mode, regulation,
#: turn ratio, run state, tacho limit, tacho count, block tacho count, rotation count.
OUTPUT_STATE = struct.Struct("<BBbBBbBIiii")
#: GETINPUTVALUES's: status, port, valid, calibrated, type, mode, raw, normalised,
#: scaled, calibrated value.
INPUT_VALUES = struct.Struct("<BBBBBBHHhh")


@dataclass(frozen=True)
class NxtConfig:
    """An NXT z axis: which motor and touch sensor, and how the build moves."""

    mm_per_degree: float  # z travel per motor degree, signed: positive when turning up
    home_mm: float  # the touch switch's height above the contact height, mm
    motor_port: int = 0  # A
    touch_port: int = 0  # sensor port 1
    power: int = 30  # of 100: slow, as the paper's axis moved
    tolerance_deg: int = 3  # the firmware brakes within a few degrees of a tacho limit
    home_travel_mm: float = 60.0  # give up homing after this much travel up
    timeout_s: float = 10.0

    def check(self) -> None:
        if not self.mm_per_degree or not abs(self.mm_per_degree) <= 1.0:
            raise UsageError(
                f"--nxt-mm-per-degree {self.mm_per_degree:g} is not a z travel per motor "
                "degree; turn the motor a known angle, measure the travel and give it "
                "(negative if the motor turns the other way to go up)"
            )
        if not 0.0 < self.home_mm <= 100.0:
            raise UsageError(
                f"--nxt-home-height {self.home_mm:g} mm is not the touch switch's height "
                "above the object (0..100 mm); home the axis, jog down to contact and "
                "give the distance"
            )


class NxtLink:
    """The brick's Bluetooth serial port, one direct command at a time."""

    def __init__(self, port: str, timeout_s: float = 2.0) -> None:
        import serial

        self.timeout_s = timeout_s
        try:
            self.port = serial.serial_for_url(port, timeout=timeout_s)
        except (serial.SerialException, ValueError, OSError, TermiosError) as e:
            raise UsageError(f"cannot open the NXT port {port} ({e}); check --z-port") from e

    def request(self, opcode: int, payload: bytes) -> bytes:
        """Send a direct command and return its reply after the status byte, or one
        line naming a refusal or a silent brick."""
        import serial

        telegram = bytes((DIRECT, opcode)) + payload
        try:
            self.port.write(struct.pack("<H", len(telegram)) + telegram)
            head = self.port.read(2)
            size = struct.unpack("<H", head)[0] if len(head) == 2 else 0
            reply = self.port.read(size) if size else b""
        except (serial.SerialException, OSError) as e:
            raise RunError(
                f"the NXT port was disconnected ({e}); the taps collected so far are kept: "
                "reconnect and --resume"
            ) from e
        if len(reply) < 3 or reply[0] != REPLY or reply[1] != opcode or len(reply) != size:
            raise RunError(
                f"no reply from the NXT brick to command 0x{opcode:02x} within "
                f"{self.timeout_s:g} s; check the Bluetooth link (--z-port)"
            )
        if reply[2] != 0:
            raise RunError(
                f"the NXT brick refused command 0x{opcode:02x} (status 0x{reply[2]:02x})"
            )
        return reply[2:]

    def close(self) -> None:
        self.port.close()


class NxtZ:
    """The z axis on an NXT motor: press, retract and report height as `GrblZ` does."""

    def __init__(
        self,
        link: NxtLink,
        cfg: NxtConfig,
        depth_mm: float = 2.0,
        clearance_mm: float = 5.0,
    ) -> None:
        cfg.check()
        self.link, self.cfg = link, cfg
        self.depth_mm = depth_mm
        self.clearance_mm = clearance_mm
        self.homed = False

    # The brick's commands.
    def _output(self, power: int, mode: int, run: int, limit: int) -> None:
        """SETOUTPUTSTATE. A tacho limit is relative to the brick's last goal, not to
        where the motor stands (the firmware adds each limit to its goal, d_output.c),
        and no direct command resets that goal; so a limited turn is preceded by
        `_goal_here`, and the limit, taken from the current position, means what it
        says however the last turn ended (cut short at the switch, overshot, stopped)."""
        if limit:
            self._goal_here()
        self._send_output(power, mode, run, limit)

    def _goal_here(self) -> None:
        """Make the brick's goal its current tacho count: a turn without a limit, while
        it runs, keeps the goal at the count (dOutputTachoLimitControl). It is sent at
        power 1, unregulated, upward: too little to turn the gears, and never down; then
        the motor is braked where it stands, and the goal stays there."""
        up = 1 if self.cfg.mm_per_degree > 0 else -1
        self._send_output(up, MOTOR_ON | BRAKE, RUN_RUNNING, 0)
        self._send_output(0, MOTOR_ON | BRAKE, RUN_IDLE, 0)

    def _send_output(self, power: int, mode: int, run: int, limit: int) -> None:
        reg = REGULATION_SPEED if mode & REGULATED else 0
        self.link.request(
            SET_OUTPUT_STATE,
            struct.pack("<BbBBbBI", self.cfg.motor_port, power, mode, reg, 0, run, limit),
        )

    def _state(self) -> tuple[int, int]:
        """(run state, rotation count in degrees since homing)."""
        fields = OUTPUT_STATE.unpack(
            self.link.request(GET_OUTPUT_STATE, bytes((self.cfg.motor_port,)))
        )
        return fields[6], fields[10]

    def touching(self) -> bool:
        """Whether the home switch is closed."""
        values = INPUT_VALUES.unpack(
            self.link.request(GET_INPUT_VALUES, bytes((self.cfg.touch_port,)))
        )
        return bool(values[2]) and values[8] != 0

    def off(self) -> None:
        """Motor off (coasting): what every exit leaves the axis in."""
        self._output(0, 0, RUN_IDLE, 0)

    # The axis.
    def home(self) -> None:
        """Drive up until the touch switch closes; that rotation is `home_mm` above
        contact. Refused, motor off, after `home_travel_mm` without the switch."""
        c = self.cfg
        self.link.request(SET_INPUT_MODE, bytes((c.touch_port, SWITCH, BOOLEAN_MODE)))
        up = c.power if c.mm_per_degree > 0 else -c.power
        limit = round(c.home_travel_mm / abs(c.mm_per_degree))
        if not self.touching():
            self._output(up, MOTOR_ON | REGULATED, RUN_RUNNING, limit)
            deadline = time.monotonic() + c.timeout_s
            while not self.touching():
                run, _ = self._state()
                if run == RUN_IDLE or time.monotonic() > deadline:
                    self.off()
                    raise RunError(
                        f"the NXT z axis travelled {c.home_travel_mm:g} mm up without closing "
                        f"the touch switch on port {c.touch_port + 1}; check the switch"
                    )
                time.sleep(0.01)
            self._output(0, MOTOR_ON | BRAKE, RUN_IDLE, 0)  # stop on the switch
        self.link.request(RESET_MOTOR_POSITION, bytes((c.motor_port, 0)))  # absolute: 0 here
        self.homed = True

    def _height(self, rotation: int) -> float:
        return self.cfg.home_mm + rotation * self.cfg.mm_per_degree

    def height(self) -> float:
        """Where the axis is, mm above the contact height (negative: pressed)."""
        return self._height(self._state()[1])

    def move_to(self, z_mm: float, watch: Watch | None = None) -> None:
        """A tacho-limited turn to `z_mm`, returning once the motor is idle there.
        `watch` sees the height at every poll of the turn (10 ms); when it says stop, the
        motor is braked where it stands and its reason raised (RunError): the caller
        lifts, as with a Grbl axis."""
        if not self.homed:
            raise RunError(
                "the NXT z axis was asked to move before it was homed to its touch "
                "switch; start the command again, which homes it first"
            )
        c = self.cfg
        target = round((z_mm - c.home_mm) / c.mm_per_degree)
        _, now = self._state()
        if abs(target - now) <= c.tolerance_deg:
            return
        power = c.power if target > now else -c.power
        self._output(power, MOTOR_ON | BRAKE | REGULATED, RUN_RUNNING, abs(target - now))
        deadline = time.monotonic() + c.timeout_s
        while True:
            run, now = self._state()
            if run == RUN_IDLE and abs(target - now) <= c.tolerance_deg:
                return
            if watch is not None and (why := watch((0.0, 0.0, self._height(now)))) is not None:
                self._output(0, MOTOR_ON | BRAKE, RUN_IDLE, 0)  # held where it stands
                raise RunError(why)
            if time.monotonic() > deadline:
                self.off()
                raise RunError(
                    f"the NXT z axis did not reach {z_mm:g} mm within {c.timeout_s:g} s "
                    f"(at {self._height(now):.2f} mm); check the build"
                )
            time.sleep(0.01)

    def zero_here(self) -> None:
        """Make the current height the contact height (z = 0): the touch switch's height
        above contact (`home_mm`) becomes what this position says it is."""
        self.cfg = replace(self.cfg, home_mm=self.cfg.home_mm - self.height())

    def press(self, watch: Watch | None = None) -> None:
        """Press to the depth; `watch` (the reflex on the skin) sees each height on the
        way down and can hold the press part way."""
        self.move_to(-self.depth_mm, watch)

    def retract(self) -> None:
        self.move_to(self.clearance_mm)

    def lift_now(self) -> None:
        """The retract for a fault or Ctrl-C: the brick queues no moves (a new output
        state replaces the last), so it is the retract itself."""
        self.retract()

    def close(self) -> None:
        try:
            self.off()
        finally:
            self.link.close()
