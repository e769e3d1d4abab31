"""Line-based serial request/acknowledge robots: Yamaha RCX and Grbl, on pyserial.

One request at a time: write a command line, read reply lines until the
controller acknowledges (RCX `OK`, Grbl `ok`) or refuses (RCX `NG`, Grbl
`error:N`). Grbl's `ALARM:N` can arrive unasked and stops the run. A silent
controller (no reply within the timeout) and a lost port are errors too; only
queries, which move nothing, are retried.
"""

from __future__ import annotations

import contextlib
import re
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from tactcli.errors import RunError, UsageError

#: What the OS raises for port settings it refuses (e.g. a parity a pty cannot keep).
TermiosError: type[Exception] = OSError  # Windows has no termios
with contextlib.suppress(ImportError):
    import termios

    TermiosError = termios.error


@dataclass(frozen=True)
class SerialSettings:
    baudrate: int
    bytesize: int = 8
    parity: str = "N"  # pyserial: "N", "E", "O"
    stopbits: float = 1
    terminator: bytes = b"\n"


class Dialect(ABC):
    """What one controller family says and answers."""

    name = "serial"
    settings = SerialSettings(115200)

    @abstractmethod
    def init_commands(self) -> list[str]: ...

    @abstractmethod
    def move(self, x_mm: float, y_mm: float, speed: float) -> str: ...

    @abstractmethod
    def position_query(self) -> str: ...

    @abstractmethod
    def parse_position(self, lines: list[str]) -> tuple[float, float, float] | None:
        """The position a query's reply gives, in the coordinates moves are sent in; None
        when the reply cannot give it yet (ask again)."""

    @abstractmethod
    def stop_commands(self) -> list[str]:
        """Commands that stop the axes safely (servo off, feed hold)."""

    def wait_command(self) -> str | None:
        """A command answered only once every move sent before it has ended (None: the
        controller answers a move itself only when it ends)."""
        return None

    def hold(self) -> bytes | None:
        """A real-time byte that stops the axes at once, before anything queued (None: the
        controller queues nothing: each move is answered when it ends)."""
        return None

    def held(self, status: str) -> bool:
        """Whether a status report says the axes have come to rest after `hold`."""
        return True

    def realtime_status(self) -> bytes | None:
        """A real-time byte answered by a status report at once, outside the line
        protocol, even while a line (a dwell) blocks it (None: none; query by line)."""
        return None

    def unlock(self) -> str | None:
        """The command that clears an alarm after a stop (None: the controller has none)."""
        return None

    def reset(self) -> tuple[bytes, str] | None:
        """What to send when the port opens and the banner the controller answers with
        (None: the controller needs no start-up)."""
        return None

    def locked(self, line: str) -> bool:
        """Whether a start-up line says the controller is locked until it is homed."""
        return False

    def is_ok(self, line: str) -> bool:
        return line.strip().upper() == "OK"

    def answered(self, lines: list[str]) -> bool:
        """Whether a query's reply lines hold its answer (the acknowledgement may come
        before the answer, as Grbl's `ok` to the line can precede its status report)."""
        return True

    def refusal(self, line: str) -> str | None:
        """The refusal in a reply line, or None."""
        return None

    def alarm(self, line: str) -> str | None:
        """An unasked alarm line, or None."""
        return None


class RCXDialect(Dialect):
    """Yamaha RCX controllers (the paper's XY robot): `@<cmd>` + CR LF, `OK` / `NG`, 9600 8O1."""

    name = "rcx"
    settings = SerialSettings(9600, 8, "O", 1, b"\r\n")

    def init_commands(self) -> list[str]:
        return ["@SERVO ON"]

    def move(self, x_mm: float, y_mm: float, speed: float) -> str:
        return f"@MOVE P, {x_mm:.3f} {y_mm:.3f} 0 0 0 0, S={round(speed)}"

    def position_query(self) -> str:
        return "@?WHRXY"

    def parse_position(self, lines: list[str]) -> tuple[float, float, float]:
        for line in lines:
            parts = line.replace(",", " ").split()
            try:
                vals = [float(p) for p in parts]
            except ValueError:
                continue
            if len(vals) >= 2:
                return vals[0], vals[1], vals[2] if len(vals) > 2 else 0.0
        raise RunError(
            f"the RCX position reply {lines!r} has no coordinates; check that --port is "
            "the RCX controller and its cable"
        )

    def stop_commands(self) -> list[str]:
        return ["@SERVO OFF"]

    def refusal(self, line: str) -> str | None:
        return line.strip() if line.strip().upper().startswith("NG") else None


XYZ = tuple[float, float, float]


@dataclass(frozen=True)
class GrblTravel:
    """What Grbl's settings (`$$`) say of where its axes may go: each axis's travel
    ($130-$132, mm), soft limits ($20) and homing ($22). Stock Grbl 1.1 checks a move's
    machine target against [-$13x, 0] (system_check_travel_limits, HOMING_FORCE_SET_ORIGIN
    off as shipped), a frame that homing fixes; without homing the machine position
    starts wherever the axes stood at power-on, and travel says nothing of it."""

    travel_mm: tuple[float, float, float]
    soft_limits: bool
    homing: bool

    @classmethod
    def parse(cls, lines: list[str]) -> GrblTravel:
        found: dict[int, float] = {}
        for line in lines:
            m = re.fullmatch(r"\$(\d+)=([-+\d.eE]+)\s*(\(.*\))?", line.strip())
            if m is not None:
                with contextlib.suppress(ValueError):
                    found[int(m.group(1))] = float(m.group(2))
        missing = [n for n in (20, 22, 130, 131, 132) if n not in found]
        if missing:
            raise RunError(
                f"the grbl controller's settings ($$) lack {', '.join(f'${n}' for n in missing)}; "
                "check its firmware version (Grbl 1.1)"
            )
        travel = (abs(found[130]), abs(found[131]), abs(found[132]))
        return cls(travel, bool(found[20]), bool(found[22]))

    @property
    def checked(self) -> bool:
        """Whether the machine frame is known to lie within the travel: soft limits on
        (Grbl itself would alarm past them), or homing on (the board homes before it moves)."""
        return self.soft_limits or self.homing

    def refusal(self, machine: XYZ, work: XYZ, axes: str) -> str | None:
        """One line if a move's machine target leaves the travel, naming the axis."""
        for i, axis in enumerate("xyz"):
            if axis in axes and not -self.travel_mm[i] - 1e-6 <= machine[i] <= 1e-6:
                return (
                    f"the move to {axis} {work[i]:.3f} mm is past grbl's travel on {axis}: "
                    f"machine {axis} {machine[i]:.3f} mm, outside -{self.travel_mm[i]:g}..0 "
                    f"(${130 + i} = {self.travel_mm[i]:g}, soft limits $20 = "
                    f"{int(self.soft_limits)}); nothing was sent: move the object or the "
                    "work zero within the travel"
                )
        return None


class GrblDialect(Dialect):
    """Grbl G-code gantries: one line per command, `ok` / `error:N`, `ALARM:N` unasked."""

    name = "grbl"
    settings = SerialSettings(115200, 8, "N", 1, b"\n")

    def init_commands(self) -> list[str]:
        return ["G21", "G90"]  # millimetres, absolute positions

    def move(self, x_mm: float, y_mm: float, speed: float) -> str:
        return f"G1 X{x_mm:.3f} Y{y_mm:.3f} F{speed * 60:.0f}"  # mm/min

    def move_z(self, z_mm: float, speed: float) -> str:
        return f"G1 Z{z_mm:.3f} F{speed * 60:.0f}"

    def position_query(self) -> str:
        return "?"

    def __init__(self) -> None:
        #: The last work coordinate offset Grbl reported (WCO: G54..G59 + G92 + tool
        #: length), kept as Grbl's interface documents, since not every report carries it.
        self.wco: tuple[float, float, float] | None = None
        #: Its travel and soft-limit settings, read by the set-up (`$$`).
        self.travel: GrblTravel | None = None

    def parse_position(self, lines: list[str]) -> tuple[float, float, float] | None:
        """The work position (what G1 moves to): WPos as reported, or MPos - WCO with
        the last WCO seen; None for an MPos report before any WCO (ask again)."""
        for line in lines:
            if not line.startswith("<"):
                continue
            fields = dict(f.split(":", 1) for f in line.strip("<>").split("|")[1:] if ":" in f)
            if "WCO" in fields:
                self.wco = _xyz(fields["WCO"], line)
            if "WPos" in fields:
                return _xyz(fields["WPos"], line)
            if "MPos" in fields:
                if self.wco is None:
                    return None
                m = _xyz(fields["MPos"], line)
                return m[0] - self.wco[0], m[1] - self.wco[1], m[2] - self.wco[2]
        raise RunError(
            f"the Grbl status reply {lines!r} has no MPos or WPos; check that --port is "
            "a Grbl 1.1 controller and its status mask ($10)"
        )

    def machine_frame(self, line: str) -> tuple[XYZ, XYZ] | None:
        """A status report's machine position and work offset (MPos, WCO), or None when
        the report carries no WCO (ask again)."""
        if not line.startswith("<"):
            return None
        fields = dict(f.split(":", 1) for f in line.strip("<>").split("|")[1:] if ":" in f)
        if "WCO" not in fields:
            return None
        wco = _xyz(fields["WCO"], line)
        if "MPos" in fields:
            return _xyz(fields["MPos"], line), wco
        if "WPos" in fields:
            w = _xyz(fields["WPos"], line)
            return (w[0] + wco[0], w[1] + wco[1], w[2] + wco[2]), wco
        return None

    def zero_z_here(self) -> str:
        """Make the current z the work zero of the active coordinate system (P0: G54
        unless the controller was told otherwise), as a touch-off does; Grbl keeps it."""
        return "G10 L20 P0 Z0"

    def stop_commands(self) -> list[str]:
        return ["!"]  # feed hold

    def wait_command(self) -> str | None:
        # Grbl answers `ok` to a move once it is planned; a zero dwell is answered only
        # when the planner has run empty, i.e. when the axes have stopped.
        return "G4 P0"

    def hold(self) -> bytes | None:
        return b"!"  # feed hold: decelerate to a stop, keeping the position

    def held(self, status: str) -> bool:
        # `Hold:0` once the hold is complete (`Hold:1` while decelerating); Idle if
        # nothing was moving; Alarm: the axes were stopped by the alarm itself
        return status.startswith(("<Hold:0", "<Idle", "<Alarm"))

    def realtime_status(self) -> bytes | None:
        return b"?"

    def unlock(self) -> str | None:
        return "$X"

    def reset(self) -> tuple[bytes, str] | None:
        # Opening the port resets many Grbl boards; a soft reset (Ctrl-X) makes every
        # start the same, and the banner says the firmware is listening. The first status
        # report after a reset carries the work offset again.
        self.wco = None
        return b"\x18", "Grbl "

    def locked(self, line: str) -> bool:
        return "'$H'|'$X' to unlock" in line  # homing enabled: alarm until homed

    def is_ok(self, line: str) -> bool:
        return line.strip() == "ok"

    def answered(self, lines: list[str]) -> bool:
        # `?` is a real-time command: the status report is sent on its own, while the
        # `ok` answers the empty line after it, in either order.
        return any(line.startswith("<") for line in lines)

    def refusal(self, line: str) -> str | None:
        return line.strip() if line.strip().startswith("error:") else None

    def alarm(self, line: str) -> str | None:
        return line.strip() if line.strip().startswith("ALARM:") else None


def _xyz(text: str, line: str) -> tuple[float, float, float]:
    try:
        x, y, z = (float(v) for v in text.split(",")[:3])
    except ValueError as e:
        raise RunError(f"the Grbl status report {line!r} has no x, y, z here: {text!r}") from e
    return x, y, z


DIALECTS: dict[str, type[Dialect]] = {"rcx": RCXDialect, "grbl": GrblDialect}

#: Grbl sends its work offset (WCO) at least once in this many status reports.
POSITION_QUERIES = 31


#: While a move is awaited, a real-time status poll this often (s) watches for a hold.
STATUS_POLL_S = 0.2
#: While a watched move (a press) is awaited, a status poll this often (s): one skin
#: reading at the skin's 50 Hz, so the watch sees each reading as the axis moves.
WATCH_POLL_S = 0.02

#: A watch on a move under way: called with each status report's work position (x, y,
#: z, mm), it returns why the move must stop (the axes are then held at once) or None.
Watch = Callable[[tuple[float, float, float]], str | None]

#: How long the first word of a controller is awaited (a Grbl's banner after a reset, a
#: boot after a reset-on-open included, ~1-2 s; an RCX's reply to its first command), s:
#: a wrong controller, port or baud rate is one line within 5 s of the command.
STARTUP_TIMEOUT_S = 3.5

#: A move's reply may take this many times its travel time at the commanded speed.
MOTION_MARGIN = 2.0

#: How long the lines that follow a banner (start-up messages) or a refusal (its error
#: line) are read, s.
FOLLOWING_LINES_S = 0.05


class LineDevice:
    """A serial controller spoken to one request at a time."""

    def __init__(
        self,
        port: str,
        dialect: Dialect,
        timeout_s: float = 5.0,
        retries: int = 2,
        locked_ok: bool = False,
    ) -> None:
        import serial

        self.dialect = dialect
        #: a controller that starts locked is accepted (to home it: `rig home`)
        self.locked_ok = locked_ok
        self.timeout_s = timeout_s
        self.retries = retries
        s = dialect.settings
        try:
            self.port = serial.serial_for_url(
                port,
                baudrate=s.baudrate,
                bytesize=s.bytesize,
                parity=s.parity,
                stopbits=s.stopbits,
                timeout=0.05,
            )
        except (serial.SerialException, ValueError, OSError, TermiosError) as e:
            raise UsageError(
                f"cannot open the {dialect.name} port {port} ({e}); check --port"
            ) from e
        self._buffer = b""
        try:
            self._start_up()
        except BaseException:
            self.port.close()  # a controller that will not start: the port is released
            raise

    def _start_up(self) -> None:
        """Reset the controller and wait for its banner before any command, then refuse
        one that starts locked in alarm (it must be homed first)."""
        following = self._reset("of a reset; check --port and the baud rate")
        if following is None:
            return
        for line in following:
            if self.dialect.locked(line) and not self.locked_ok:
                raise RunError(
                    f"the {self.dialect.name} controller starts locked in alarm ({line}); "
                    "home it ($H) or unlock it ($X) from a terminal, then start again"
                )

    def _reset(self, when_silent: str) -> list[str] | None:
        """The dialect's reset, its banner awaited: the lines that follow the banner
        (None: the controller needs no reset). No banner is one line, `when_silent`
        saying what the reset was for and what to check."""
        plan = self.dialect.reset()
        if plan is None:
            return None
        wake, banner = plan
        self._buffer = b""
        self.port.reset_input_buffer()  # whatever it said before the reset
        self.port.write(wake)
        wait = min(self.timeout_s, STARTUP_TIMEOUT_S)
        deadline = time.monotonic() + wait
        while (line := self._read_line(deadline)) is not None:
            if line.startswith(banner):
                break
        else:
            raise RunError(
                f"no {self.dialect.name} banner ({banner.strip()!r}) within "
                f"{wait:g} s {when_silent} ({self.dialect.settings.baudrate})"
            )
        soon = time.monotonic() + FOLLOWING_LINES_S  # the lines that follow the banner
        return [line for line in iter(lambda: self._read_line(soon), None) if line]

    def _read_line(self, deadline: float) -> str | None:
        import serial

        term = self.dialect.settings.terminator
        while term not in self._buffer:
            if time.monotonic() > deadline:
                return None
            try:
                chunk = self.port.read(max(1, self.port.in_waiting))  # no waiting on a full buffer
            except (serial.SerialException, OSError) as e:
                raise RunError(
                    f"the {self.dialect.name} port was disconnected ({e}); the taps "
                    "collected so far are kept: reconnect and --resume"
                ) from e
            self._buffer += chunk
        line, self._buffer = self._buffer.split(term, 1)
        return line.decode(errors="replace").strip()

    def abort(self) -> str:
        """Stop at once and drop every queued move, as Grbl documents for a safe stop: a
        feed hold (real-time), real-time status polls (no line, so none waits behind a
        blocked dwell) until the axes rest, then a soft reset, which at rest keeps the
        position; then the start-up again (banner), an unlock if the controller came up
        in alarm, and the dialect's set-up. Returns what was done, for the lift's message.
        A controller that queues nothing needs none of it."""
        hold = self.dialect.hold()
        if hold is None:
            return "nothing queued"
        self.port.write(hold)
        deadline = time.monotonic() + self.timeout_s
        rested = False
        while not rested and time.monotonic() < deadline:
            line = self.status(deadline, alarms=False)
            rested = line is not None and self.dialect.held(line)
            if not rested:
                time.sleep(0.01)
        following = self._reset("of the reset that stops the axes; check the cable") or []
        locked = any(self.dialect.locked(line) for line in following)
        done = "held, reset at rest" if rested else "reset without coming to rest"
        if locked and (cmd := self.dialect.unlock()) is not None:
            self.request(cmd)  # the lift must move: the position is kept, or was never sure
            done += ", alarm cleared"
        self.set_up()
        return done

    def set_up(self) -> None:
        """The dialect's set-up commands (units, absolute positions, servo on); a Grbl's
        travel and soft-limit settings are read, so moves past them are refused unsent."""
        for i, cmd in enumerate(self.dialect.init_commands()):
            # the first reply after the port opened is a controller's first word: a wrong
            # controller, port or baud rate says nothing, and is told within 5 s
            self.request(cmd, timeout_s=min(self.timeout_s, STARTUP_TIMEOUT_S) if i == 0 else None)
        if isinstance(self.dialect, GrblDialect):
            self.dialect.travel = GrblTravel.parse(self.request("$$"))

    def _frame(self) -> tuple[GrblTravel, XYZ] | None:
        """A Grbl's travel and work offset where soft limits or homing make its machine
        frame known, else None (other controllers check their own limits)."""
        if not isinstance(self.dialect, GrblDialect):
            return None
        travel = self.dialect.travel
        if travel is None or not travel.checked:
            return None
        if self.dialect.wco is None:
            self.position()  # a report that carries the work offset
        assert self.dialect.wco is not None
        return travel, self.dialect.wco

    def travel_refusal(
        self, x: float | None = None, y: float | None = None, z: float | None = None
    ) -> str | None:
        """Why a Grbl move to these work coordinates would pass the travel its settings
        give (one line), or None; checked before the move is sent."""
        frame = self._frame()
        if frame is None:
            return None
        travel, wco = frame
        given = (x, y, z)
        work = (x or 0.0, y or 0.0, z or 0.0)
        machine = (work[0] + wco[0], work[1] + wco[1], work[2] + wco[2])
        axes = "".join(a for a, v in zip("xyz", given, strict=True) if v is not None)
        return travel.refusal(machine, work, axes)

    def travel_box(self) -> tuple[float, float, float, float] | None:
        """The x-y work box (xmin, xmax, ymin, ymax) a Grbl's travel allows, or None."""
        frame = self._frame()
        if frame is None:
            return None
        (tx, ty, _), (wx, wy, _) = frame[0].travel_mm, frame[1]
        return (-tx - wx, -wx, -ty - wy, -wy)

    def top_z(self) -> float | None:
        """The highest work z the travel allows (machine z 0), or None if not known."""
        frame = self._frame()
        return None if frame is None else -frame[1][2]

    def check_travel(self, x: float | None = None, y: float | None = None) -> None:
        """Refuse an x-y move past a Grbl's travel before it is sent."""
        if (why := self.travel_refusal(x=x, y=y)) is not None:
            raise UsageError(why)

    def wait_until_still(self, expected_s: float = 0.0, watch: Watch | None = None) -> None:
        """Return only once every move sent has ended (a move is done before the next
        step): the dialect's wait command, where its moves are answered when planned.
        `expected_s`: how long the moves take, added to the reply timeout (a long move is
        not a silent controller). `watch` sees the position at every WATCH_POLL_S while
        the axes move; when it says stop, the axes are held at once and its reason raised
        (RunError): the caller lifts."""
        cmd = self.dialect.wait_command()
        if cmd is None:
            return
        timeout = self.timeout_s + MOTION_MARGIN * expected_s
        if self.dialect.realtime_status() is None:
            self.request(cmd, timeout_s=timeout)
            return
        self._wait_watching(cmd, timeout, watch)

    def _wait_watching(self, cmd: str, timeout: float, watch: Watch | None = None) -> None:
        """The wait command, with real-time status polls while it blocks: a hold or an
        alarm from outside (a pendant's feed hold, a limit switch) ends the wait at once
        with one line, instead of a timeout that blames the cable; each report's position
        goes to `watch`, which can stop the move."""
        self._send_line(cmd)
        query = self.dialect.realtime_status()
        assert query is not None
        every = STATUS_POLL_S if watch is None else WATCH_POLL_S
        deadline = time.monotonic() + timeout
        while True:
            poll = min(deadline, time.monotonic() + every)
            line = self._read_line(poll)
            if line is None:
                if time.monotonic() >= deadline:
                    raise RunError(
                        f"no reply from the {self.dialect.name} controller to {cmd!r} "
                        f"within {timeout:g} s; check the cable and baud rate "
                        f"({self.dialect.settings.baudrate})"
                    )
                self.port.write(query)
                continue
            if line.startswith("<"):
                if line.startswith("<Hold"):
                    raise RunError(
                        f"the {self.dialect.name} controller was put on hold (feed hold) "
                        "while a move was under way; the finger is lifted and the tap "
                        "dropped: release the hold and --resume"
                    )
                pos = self.dialect.parse_position([line]) if watch is not None else None
                if watch is not None and pos is not None and (why := watch(pos)) is not None:
                    hold = self.dialect.hold()
                    if hold is not None:
                        self.port.write(hold)  # at once, ahead of anything queued
                    raise RunError(why)
                continue
            self._raise_alarm(line, repr(cmd))
            if (refusal := self.dialect.refusal(line)) is not None:
                raise RunError(
                    f"the {self.dialect.name} controller refused {cmd!r}: {refusal}; "
                    "check the controller state"
                )
            if self.dialect.is_ok(line):
                return

    def move_timeout(self, distance_mm: float, speed_mm_s: float) -> float:
        """How long a move's reply may take: the timeout plus its travel at `speed_mm_s`
        with MOTION_MARGIN to spare (acceleration, a feed override)."""
        return self.timeout_s + MOTION_MARGIN * distance_mm / max(speed_mm_s, 1e-9)

    def request(
        self, command: str, *, query: bool = False, timeout_s: float | None = None
    ) -> list[str]:
        """Send a command and return the reply lines before its acknowledgement."""

        timeout = self.timeout_s if timeout_s is None else timeout_s
        attempts = self.retries + 1 if query else 1
        for attempt in range(attempts):
            self._send_line(command)
            deadline = time.monotonic() + timeout
            lines: list[str] = []
            acked = False
            while (line := self._read_line(deadline)) is not None:
                if not line:
                    continue
                self._raise_alarm(line, repr(command))
                if (refusal := self.dialect.refusal(line)) is not None:
                    # the error's own line (an RCX names its error after NG) comes with it
                    soon = time.monotonic() + FOLLOWING_LINES_S
                    while (more := self._read_line(soon)) is not None:
                        lines += [more] if more else []
                    why = f" ({'; '.join(lines)})" if lines else ""
                    raise RunError(
                        f"the {self.dialect.name} controller refused {command!r}: "
                        f"{refusal}{why}; check the workspace and the controller state"
                    )
                if self.dialect.is_ok(line):
                    acked = True
                else:
                    lines.append(line)
                if acked and (not query or self.dialect.answered(lines)):
                    return lines
            if attempt + 1 == attempts:
                raise RunError(
                    f"no reply from the {self.dialect.name} controller to {command!r} "
                    f"within {timeout:g} s; check the cable and baud rate "
                    f"({self.dialect.settings.baudrate})"
                )
        raise AssertionError("unreachable")

    def _send_line(self, command: str) -> None:
        """Write one command line; a lost port is one line that says what is kept."""
        import serial

        try:
            self.port.write(command.encode() + self.dialect.settings.terminator)
        except (serial.SerialException, OSError) as e:
            raise RunError(
                f"the {self.dialect.name} port was disconnected ({e}); the taps "
                "collected so far are kept: reconnect and --resume"
            ) from e

    def _raise_alarm(self, line: str, during: str) -> None:
        if (alarm := self.dialect.alarm(line)) is not None:
            raise RunError(
                f"the {self.dialect.name} controller raised {alarm} during "
                f"{during}; clear the alarm and home the axes"
            )

    def status(self, deadline: float, *, alarms: bool = True) -> str | None:
        """One real-time status report (None by the deadline): written as a byte, not a
        line, so no `ok` belongs to it and none it would wait for can be held up behind a
        dwell. Acknowledgements of earlier lines that arrive meanwhile are passed over;
        an alarm raises unless `alarms` is False (a stop in progress)."""
        import serial

        query = self.dialect.realtime_status()
        assert query is not None, "a controller with real-time status reports"
        try:
            self.port.write(query)
        except (serial.SerialException, OSError) as e:
            raise RunError(f"the {self.dialect.name} port was disconnected ({e})") from e
        while (line := self._read_line(deadline)) is not None:
            if line.startswith("<"):
                return line
            if alarms:
                self._raise_alarm(line, "a status query")
        return None

    def position(self) -> tuple[float, float, float]:
        """Where the axes are, in the coordinates moves are sent in (a Grbl MPos report
        waits for the work offset, which Grbl sends at least every 30 reports)."""
        for _ in range(POSITION_QUERIES):
            if self.dialect.realtime_status() is not None:
                line = None
                for _attempt in range(self.retries + 1):
                    line = self.status(time.monotonic() + self.timeout_s)
                    if line is not None:
                        break
                if line is None:
                    raise RunError(
                        f"no status report from the {self.dialect.name} controller within "
                        f"{self.timeout_s:g} s; check the cable and baud rate "
                        f"({self.dialect.settings.baudrate})"
                    )
                lines = [line]
            else:
                lines = self.request(self.dialect.position_query(), query=True)
            if (pos := self.dialect.parse_position(lines)) is not None:
                return pos
        raise RunError(
            f"the {self.dialect.name} controller sent no work offset (WCO) in "
            f"{POSITION_QUERIES} status reports; check its firmware version (Grbl 1.1)"
        )

    def check_not_reset(self) -> None:
        """Refuse a Grbl board whose machine position is back at 0 while a work zero is
        set: an Uno-class board resets when its port opens, restarting its machine
        position wherever the axes stand, so a zero (a touch-off's G54 offset, kept in
        EEPROM) set before it no longer marks the object's top. Homing, or a touch-off
        after the reset, makes the heights known again."""
        if not isinstance(self.dialect, GrblDialect):
            return
        for _ in range(POSITION_QUERIES):
            line = self.status(time.monotonic() + self.timeout_s)
            frame = None if line is None else self.dialect.machine_frame(line)
            if frame is None:
                continue
            mpos, wco = frame
            if all(abs(v) < 5e-4 for v in mpos) and any(abs(v) >= 5e-4 for v in wco):
                raise RunError(
                    f"the grbl board has reset (its machine position is back at 0 while a "
                    f"work zero is set, WCO {wco[0]:g}, {wco[1]:g}, {wco[2]:g}): the zero no "
                    "longer marks the object's top and nothing was moved; home the axes "
                    "(tactcli rig home) or touch off again (tactcli rig touch-off)"
                )
            return

    def close(self) -> None:
        self.port.close()


#: How far from its target a finished x-y move may end (robot mm): the RCX module's
#: repeatability (+-0.01 mm) and Grbl's reports at 3 decimals, with room to spare.
ARRIVAL_TOLERANCE_MM = 0.05


class CartesianRobot:
    """An XY (and optionally Z) robot behind a LineDevice, with workspace limits."""

    def __init__(
        self,
        device: LineDevice,
        limits: tuple[float, float, float, float] = (0.0, 650.0, 0.0, 300.0),
        speed: float = 20.0,
    ) -> None:
        self.device = device
        self.limits = limits
        self.limits_from = ""  # where the limits come from, for the refusal
        self.speed = speed
        self._at: tuple[float, float] | None = None  # where the last move ended
        device.set_up()
        if (box := device.travel_box()) is not None:  # a Grbl's own travel, in work mm
            self.limits = box
            self.limits_from = " (grbl's travel $130, $131 from the work zero)"

    def move_to(self, x_mm: float, y_mm: float) -> None:
        """Move and return once the axes have stopped there; the reply may take as long
        as the move does (its length at the speed, with a margin), not a fixed timeout."""
        xmin, xmax, ymin, ymax = self.limits
        if not (xmin <= x_mm <= xmax and ymin <= y_mm <= ymax):
            raise UsageError(
                f"the move to ({x_mm:.2f}, {y_mm:.2f}) mm (robot frame) is outside the "
                f"workspace x {xmin:g}..{xmax:g}, y {ymin:g}..{ymax:g} mm"
                f"{self.limits_from}; jog less, or "
                "place the object (--object-x, --object-y) so its grid fits"
            )
        self.device.check_travel(x=x_mm, y=y_mm)
        if self._at is None:  # not known: as long as the workspace's diagonal takes
            dist = float(np.hypot(xmax - xmin, ymax - ymin))
        else:
            dist = float(np.hypot(x_mm - self._at[0], y_mm - self._at[1]))
        took = self.device.move_timeout(dist, self.speed)
        self._at = None  # unknown until the move has been acknowledged and has ended
        self.device.request(self.device.dialect.move(x_mm, y_mm, self.speed), timeout_s=took)
        self.device.wait_until_still(dist / self.speed)
        self._check_arrival(x_mm, y_mm)
        self._at = (x_mm, y_mm)

    def _check_arrival(self, x_mm: float, y_mm: float) -> None:
        """The axes are where the move was to go, as the controller reports them once
        still: a move answered as done that ended elsewhere (a servo that lost its
        position, an obstacle) is one line, before any tap there."""
        x, y, _ = self.device.position()
        off = float(np.hypot(x - x_mm, y - y_mm))
        if off > ARRIVAL_TOLERANCE_MM:
            raise RunError(
                f"the {self.device.dialect.name} axes ended at ({x:.3f}, {y:.3f}) mm, "
                f"{off:.3f} mm from the move's target ({x_mm:.3f}, {y_mm:.3f}); the "
                "finger was lifted: check the axes for an obstacle or a servo alarm, "
                "home them and --resume"
            )

    def position(self) -> tuple[float, float, float]:
        return self.device.position()

    def stop(self) -> None:
        """Safe stop (Ctrl-C): servo off or feed hold; errors here are not raised."""
        for cmd in self.device.dialect.stop_commands():
            with contextlib.suppress(Exception):  # stopping must not fail on a broken port
                self.device.port.write(cmd.encode() + self.device.dialect.settings.terminator)

    def close(self) -> None:
        self.device.close()


def robot_from(port: str, dialect: str, **kw: Any) -> CartesianRobot:
    if dialect not in DIALECTS:
        raise UsageError(f"unknown robot dialect {dialect!r}; choose rcx or grbl")
    return CartesianRobot(LineDevice(port, DIALECTS[dialect]()), **kw)
