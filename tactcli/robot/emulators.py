"""Fake RCX and Grbl controllers on a pseudo-terminal, for tests and demos.

Each runs in a thread on the master side of a pty; the robot code opens the slave
path like a real serial port. The fake moves a simulated fingertip and can be told
to misbehave: refuse a command, raise an alarm, fall silent, or disconnect.
"""

from __future__ import annotations

import contextlib
import os
import re
import select
import termios
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field


@dataclass
class Faults:
    refuse: set[str] = field(default_factory=set)  # command prefixes answered NG / error:N
    silent_after_moves: int | None = None  # stop answering after this many moves
    alarm_after_moves: int | None = None  # Grbl: send ALARM:1 after this many moves
    locked_at_start: bool = False  # Grbl: homing enabled, so it starts locked in alarm
    disconnect_after_moves: int | None = None  # close the port at the command after this many moves


class FakeController(threading.Thread):
    terminator = b"\n"

    def __init__(self, faults: Faults | None = None) -> None:
        super().__init__(daemon=True)
        self.master, slave = os.openpty()
        self.port = os.ttyname(slave)
        self._slave = slave
        self.faults = faults or Faults()
        self.position = [0.0, 0.0, 0.0]
        self.moves = 0
        self.log: list[str] = []
        self.heard: list[tuple[float, str]] = []  # each command with when it came
        self._halt = threading.Event()
        self.start()

    def reply(self, text: str) -> None:
        os.write(self.master, text.encode() + self.terminator)

    def handle(self, line: str) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    #: Whether `!` is a real-time feed hold (Grbl), not part of a line.
    realtime_hold = False

    def soft_reset(self) -> None:
        """A real-time reset byte: controllers that do not know it ignore it."""

    def feed_hold(self) -> None:
        """A real-time feed hold (Grbl's `!`)."""

    def run(self) -> None:
        buf = b""
        while not self._halt.is_set():
            r, _, _ = select.select([self.master], [], [], 0.02)
            self._forget_parity()  # as soon as a client has spoken, not only when idle
            if not r:
                continue
            try:
                buf += os.read(self.master, 1024)
            except OSError:
                return
            if self.realtime_hold and b"!" in buf:  # a feed hold: real-time, picked out
                buf = buf.replace(b"!", b"")
                self.heard.append((time.monotonic(), "! (feed hold)"))
                self.feed_hold()
            if b"\x18" in buf:  # a soft reset (Ctrl-X): a real-time byte, no line
                buf = buf.rpartition(b"\x18")[2]  # what came before it is dropped, as Grbl does
                self.heard.append((time.monotonic(), "Ctrl-X (soft reset)"))
                self.soft_reset()
            while self.terminator in buf:
                raw, buf = buf.split(self.terminator, 1)
                line = raw.decode(errors="replace").strip()
                if not line:
                    continue
                self.log.append(line)
                self.heard.append((time.monotonic(), line))
                f = self.faults
                if f.silent_after_moves is not None and self.moves >= f.silent_after_moves:
                    continue
                if f.disconnect_after_moves is not None and self.moves >= f.disconnect_after_moves:
                    # the link drops as the next command comes: every answer sent before
                    # it has arrived (closing right after an answer would race its read)
                    os.close(self.master)
                    os.close(self._slave)
                    return
                self.handle(line)

    def _forget_parity(self) -> None:
        """A pty keeps no parity: it drops PARENB but keeps the PARODD an RCX client set
        (8O1), and the next client's open is then refused (EINVAL). The emulated port
        forgets it whenever it wakes (a client's bytes or an idle 20 ms), so a client that
        opens the port the moment the previous one closed it is not refused."""
        with contextlib.suppress(OSError, termios.error):
            attrs = termios.tcgetattr(self._slave)
            if attrs[2] & termios.PARODD and not attrs[2] & termios.PARENB:
                attrs[2] &= ~termios.PARODD
                termios.tcsetattr(self._slave, termios.TCSANOW, attrs)

    def close(self) -> None:
        self._halt.set()
        self.join(timeout=1)
        for fd in (self.master, self._slave):
            with contextlib.suppress(OSError):  # already closed by a disconnect fault
                os.close(fd)


class FakeRCX(FakeController):
    terminator = b"\r\n"
    #: What the emulated RCX says after NG to a refused command: an error line, as the
    #: controller names its error (code and message; the text here is the emulator's).
    refusal_line = "4.201:Soft limit over (emulated)"

    def handle(self, line: str) -> None:
        if any(line.startswith(p) for p in self.faults.refuse):
            self.reply("NG")
            self.reply(self.refusal_line)
            return
        if line.startswith("@MOVE"):
            m = re.match(r"@MOVE P,\s*([-\d.]+)\s+([-\d.]+)", line)
            if not m:
                self.reply("NG")
                return
            self.position[:2] = [float(m.group(1)), float(m.group(2))]
            self.moves += 1
            self.reply("OK")
        elif line.startswith("@?WHRXY"):
            x, y, z = self.position
            self.reply(f"{x:.3f} {y:.3f} {z:.3f} 0.000 0.000 0.000")
            self.reply("OK")
        elif line.startswith("@"):
            self.reply("OK")
        else:
            self.reply("NG")


class FakeGrbl(FakeController):
    terminator = b"\n"
    realtime_hold = True

    def __init__(
        self,
        faults: Faults | None = None,
        on_move: Callable[[list[float], list[float]], None] | None = None,
        seconds_per_mm: float = 0.0,
        ok_before_status: bool = False,
    ) -> None:
        self.on_move = on_move  # called with (old, new) position as a move ends
        # `?` is real-time: its status report and the `ok` to the line's end may come in
        # either order on a real Grbl.
        self.ok_before_status = ok_before_status
        # As Grbl: `ok` to a G1 once it is planned; the axes reach the target this long per
        # mm later, and `G4 P0` is answered only then (0: moves end at once).
        self.seconds_per_mm = seconds_per_mm
        self._done_at = 0.0
        self._goal = [0.0, 0.0, 0.0]
        self._moving = 0  # moves planned and not yet ended
        self._still = threading.Condition()
        self.resets = 0
        self.holds = 0
        self._held = False  # a feed hold has stopped the axes; a soft reset clears it
        self._timers: list[threading.Timer] = []
        # The work offset (one coordinate system, G54): moves are given in work
        # coordinates, machine = work + offset, and `position` is the machine's.
        self.wco = [0.0, 0.0, 0.0]
        self.report_wpos = False  # $10=0: reports give WPos, not MPos
        self._wco_due = True  # as Grbl: WCO in the first report, after a change, every 10th
        self._reports = 0
        self.sends_wco = True  # False: a firmware that never reports its work offset
        super().__init__(faults)

    def _finish(self, old: list[float], new: list[float]) -> None:
        self.position = list(new)
        if self.on_move is not None:
            self.on_move(old, list(new))
        with self._still:
            self._moving = max(self._moving - 1, 0)  # a hold may have dropped it already
            self._still.notify_all()

    def _drop_planned(self) -> None:
        """Moves planned and not yet ended stop where they stand (here: where the last
        ended move left the axes) and leave the planner."""
        for t in self._timers:
            t.cancel()
        self._timers.clear()
        with self._still:
            self._moving = 0
            self._still.notify_all()
        self._goal = list(self.position)
        self._done_at = 0.0

    def feed_hold(self) -> None:
        """As Grbl: the axes decelerate to a stop and hold, keeping their position."""
        self.holds += 1
        self._drop_planned()
        self._held = True

    def soft_reset(self) -> None:
        """As Grbl: the planner is flushed and the banner printed; a reset while the axes
        were moving (no feed hold first) loses the position, so Grbl starts in alarm and
        asks to be homed, as it also does when homing is enabled."""
        lost = self._moving > 0 and not self._held
        self.resets += 1
        self._drop_planned()
        self._held = False
        self._wco_due = True
        self.reply("")
        self.reply("Grbl 1.1h ['$' for help]")
        if self.faults.locked_at_start or lost:
            self.reply("[MSG:'$H'|'$X' to unlock]")

    def handle(self, line: str) -> None:
        if line == "?":  # Run while a planned move has not ended, as Grbl reports it
            state = "Hold:0" if self._held else "Run" if self._moving else "Idle"
            work = [m - o for m, o in zip(self.position, self.wco, strict=True)]
            kind, (x, y, z) = ("WPos", work) if self.report_wpos else ("MPos", self.position)
            status = f"<{state}|{kind}:{x:.3f},{y:.3f},{z:.3f}|FS:0,0"
            self._reports += 1
            if self.sends_wco and (self._wco_due or self._reports % 10 == 0):
                status += "|WCO:" + ",".join(f"{o:.3f}" for o in self.wco)
                self._wco_due = False
            status += ">"
            for text in ("ok", status) if self.ok_before_status else (status, "ok"):
                self.reply(text)
            return
        if line == "!":
            return
        if any(line.startswith(p) for p in self.faults.refuse):
            self.reply("error:22")
            return
        if line.startswith("G4"):  # a dwell: answered once every planned move has ended
            with self._still:
                self._still.wait_for(lambda: self._moving == 0)
            self.reply("ok")
            return
        # set the work offset: of G54 (P1), the only system here, which is also the active (P0)
        if (g10 := re.match(r"G10 ?L(2|20) ?P[01]", line)) is not None:
            for axis, i in (("X", 0), ("Y", 1), ("Z", 2)):
                if m := re.search(axis + r"([-\d.]+)", line[g10.end() :]):
                    v = float(m.group(1))  # L2: the offset itself; L20: here is v
                    self.wco[i] = v if g10.group(1) == "2" else self.position[i] - v
            self._wco_due = True
            self.reply("ok")
            return
        if line.startswith(("G0", "G1")):
            old = list(self._goal)
            for axis, i in (("X", 0), ("Y", 1), ("Z", 2)):
                m = re.search(axis + r"([-\d.]+)", line)
                if m:
                    self._goal[i] = float(m.group(1)) + self.wco[i]  # work to machine
            new = list(self._goal)
            self.moves += 1
            dist = sum((a - b) ** 2 for a, b in zip(old, new, strict=True)) ** 0.5
            delay = dist * self.seconds_per_mm
            with self._still:
                self._moving += 1
            if delay <= 0.0:
                self._finish(old, new)
            else:
                start = max(self._done_at, time.monotonic())
                self._done_at = start + delay
                timer = threading.Timer(self._done_at - time.monotonic(), self._finish, (old, new))
                self._timers = [t for t in self._timers if t.is_alive()] + [timer]
                timer.start()
            if (
                self.faults.alarm_after_moves is not None
                and self.moves >= self.faults.alarm_after_moves
            ):
                self.reply("ALARM:1")
                return
            self.reply("ok")
        elif line.startswith(("G21", "G90", "$")):
            self.reply("ok")
        else:
            self.reply("error:20")


#: The direct commands a z axis sends, by opcode, as the NXT documentation names them.
NXT_COMMANDS = {
    0x04: "SETOUTPUTSTATE",
    0x05: "SETINPUTMODE",
    0x06: "GETOUTPUTSTATE",
    0x07: "GETINPUTVALUES",
    0x0A: "RESETMOTORPOSITION",
}


class FakeNxt(threading.Thread):
    """A LEGO NXT brick on a pseudo-terminal, as its Bluetooth serial port carries it:
    length-framed direct commands for one motor on a z axis and a touch switch.

    The motor turns `deg_per_s_per_power` degrees a second per unit of power and stops
    `overshoot_deg` past a tacho limit, as the firmware brakes; the switch closes once
    the motor has turned `switch_deg` up from where the brick started, and sits at the
    top of the travel: the carriage stops against it.
    """

    def __init__(
        self,
        switch_deg: float = 400.0,
        deg_per_s_per_power: float = 10.0,
        overshoot_deg: int = 1,
        silent: bool = False,
        on_stop: Callable[[float], None] | None = None,
    ) -> None:
        super().__init__(daemon=True)
        # called with the motor's angle when a poll first finds a turn ended (before the
        # poll is answered), as a world behind the axis needs to know where it stopped
        self.on_stop = on_stop
        self._stop_seen = True
        self.master, self._slave = os.openpty()
        import tty

        tty.setraw(self._slave)
        self.port = os.ttyname(self._slave)
        self.switch_deg = switch_deg
        self.rate = deg_per_s_per_power
        self.overshoot = overshoot_deg
        self.silent = silent
        self.log: list[int] = []  # opcodes received
        self.heard: list[tuple[float, str]] = []  # each command, named, with when it came
        self.moves = 0  # turns started
        self._zero = 0.0  # where the rotation count was reset
        self._lock = threading.Lock()
        self._from, self._t0, self._speed, self._limit = 0.0, time.monotonic(), 0.0, 0.0
        self.powered = False
        self._halt = threading.Event()
        self.start()

    def angle(self) -> float:
        """The motor's absolute angle, degrees up from where the brick started."""
        with self._lock:
            turned = self._speed * (time.monotonic() - self._t0)
            if self._limit and abs(turned) >= self._limit:
                turned = (self._limit + self.overshoot) * (1 if self._speed > 0 else -1)
            return min(self._from + turned, self.switch_deg)

    def _running(self) -> bool:
        with self._lock:
            if self._speed == 0.0:
                return False
            if not self._limit:
                return True
            return abs(self._speed * (time.monotonic() - self._t0)) < self._limit

    def _set(self, power: int, run: int, limit: int) -> None:
        here = self.angle()
        with self._lock:
            self._from, self._t0 = here, time.monotonic()
            self._speed = self.rate * power if run == 0x20 else 0.0
            self._limit = float(limit)
        self.powered = power != 0 and run == 0x20
        self.moves += self.powered
        self._stop_seen = False

    def _answer(self, telegram: bytes) -> bytes:
        import struct

        opcode = telegram[1]
        self.log.append(opcode)
        self.heard.append(
            (
                time.monotonic(),
                NXT_COMMANDS.get(opcode, f"0x{opcode:02x}") + " " + telegram[2:].hex(),
            )
        )
        if opcode == 0x04:  # SETOUTPUTSTATE
            _, power, _, _, _, run, limit = struct.unpack("<BbBBbBI", telegram[2:13])
            self._set(power, run, limit)
            return b""
        if opcode == 0x06:  # GETOUTPUTSTATE
            running = self._running()
            run = 0x20 if running else 0x00
            if not running and not self._stop_seen:
                self._stop_seen = True
                if self.on_stop is not None:
                    self.on_stop(self.angle())
            rot = round(self.angle() - self._zero)
            return struct.pack("<BbBBbBIiii", 0, 0, 0, 0, 0, run, 0, rot, rot, rot)
        if opcode == 0x07:  # GETINPUTVALUES: the switch, as a boolean
            pressed = self.angle() >= self.switch_deg
            return struct.pack("<BBBBBHHhh", 0, 1, 0, 0x01, 0x20, 0, 0, int(pressed), 0)
        if opcode == 0x0A:  # RESETMOTORPOSITION (absolute)
            self._zero = self.angle()
            return b""
        return b""  # SETINPUTMODE and the rest: accepted

    def run(self) -> None:
        import struct

        buf = b""
        while not self._halt.is_set():
            r, _, _ = select.select([self.master], [], [], 0.02)
            if not r:
                continue
            try:
                buf += os.read(self.master, 1024)
            except OSError:
                return
            while len(buf) >= 2 and len(buf) >= 2 + struct.unpack("<H", buf[:2])[0]:
                size = struct.unpack("<H", buf[:2])[0]
                telegram, buf = buf[2 : 2 + size], buf[2 + size :]
                data = self._answer(telegram)
                if self.silent:
                    continue
                reply = bytes((0x02, telegram[1], 0)) + data
                os.write(self.master, struct.pack("<H", len(reply)) + reply)

    def close(self) -> None:
        self._halt.set()
        self.join(timeout=1)
        for fd in (self.master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)


#: The emulated NXT build: 0.02 mm a motor degree, its switch 5 mm above the object, and
#: 400 degrees up from where the brick starts.
NXT_MM_PER_DEGREE = 0.02
NXT_HOME_MM = 5.0
NXT_SWITCH_DEG = 400.0


def emulated_nxt(
    seconds_per_mm: float = 0.0, on_stop: Callable[[float], None] | None = None
) -> FakeNxt:
    """The emulated NXT build, its motor taking `seconds_per_mm` per mm at the driver's
    30 % power (0: near at once)."""
    rate = 1.0 / (seconds_per_mm * NXT_MM_PER_DEGREE * 30) if seconds_per_mm else 2000.0
    return FakeNxt(switch_deg=NXT_SWITCH_DEG, deg_per_s_per_power=rate, on_stop=on_stop)


@dataclass
class Controllers:
    """A robot's emulated controllers: its x-y (or gantry) controller, and its z axis
    when that has a port of its own."""

    xy: FakeController
    z: FakeController | FakeNxt | None

    def all(self) -> list[FakeController | FakeNxt]:
        return [self.xy] if self.z is None else [self.xy, self.z]

    def close(self) -> None:
        for device in self.all():
            device.close()


def controllers(
    robot: str,
    nxt: bool = False,
    own_z_port: bool = False,
    seconds_per_mm: float = 0.0,
    locked: bool = False,
) -> Controllers:
    """The emulated controllers of a `robot` ("grbl" or "rcx"): an RCX always has a z
    axis of its own, a Grbl gantry when `own_z_port`; `nxt` makes it the NXT. The axes
    take `seconds_per_mm` per mm of travel (an NXT at the driver's 30 % power)."""

    def grbl() -> FakeGrbl:
        return FakeGrbl(Faults(locked_at_start=locked), seconds_per_mm=seconds_per_mm)

    xy: FakeController = grbl() if robot == "grbl" else FakeRCX()
    z: FakeController | FakeNxt | None = None
    if nxt:
        z = emulated_nxt(seconds_per_mm)
    elif robot == "rcx" or own_z_port:
        z = grbl()
    return Controllers(xy, z)
