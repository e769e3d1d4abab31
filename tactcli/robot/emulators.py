"""Fake RCX and Grbl controllers on a pseudo-terminal, for tests and demos.

Each runs in a thread on the master side of a pty; the robot code opens the slave
path like a real serial port. The fake moves a simulated fingertip and can be told
to misbehave: refuse a command, raise an alarm, fall silent, or disconnect.

`direct=True` puts a controller on an in-process port instead (`emulated://N`, opened
through pyserial like any port, robot/protocol_emulated.py): what the client writes is
handled in the client's thread, so a rehearsal of tens of thousands of lines (`rig dry-run`)
spends no time in the pty and the threads' hand-offs. A Grbl line that would block (a
dwell behind a move) still goes to the line worker, so it blocks as Grbl's does.
"""

from __future__ import annotations

import collections
import contextlib
import errno
import itertools
import os
import re
import select
import termios
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import serial


@dataclass
class Faults:
    refuse: set[str] = field(default_factory=set)  # command prefixes answered NG / error:N
    silent_after_moves: int | None = None  # stop answering after this many moves
    alarm_after_moves: int | None = None  # Grbl: send ALARM:1 after this many moves
    locked_at_start: bool = False  # Grbl: homing enabled, so it starts locked in alarm
    disconnect_after_moves: int | None = None  # close the port at the command after this many moves
    #: Grbl on an Uno-class board: opening the port resets it (DTR), so its machine
    #: position restarts at 0 wherever the axes are, and it boots before it listens
    reset_on_open: bool = False
    #: the axes stop this far short of a move's target though it was answered as done
    #: (a servo that lost its following, a carriage that met an obstacle), mm along x
    short_by_mm: float = 0.0


if "tactcli.robot" not in serial.protocol_handler_packages:
    serial.protocol_handler_packages.append("tactcli.robot")  # emulated://N

#: The controllers on in-process ports, by the number in their `emulated://N` name.
DIRECT: dict[int, FakeController] = {}
_direct_ids = itertools.count(1)


class FakeController(threading.Thread):
    terminator = b"\n"

    def __init__(self, faults: Faults | None = None, direct: bool = False) -> None:
        super().__init__(daemon=True)
        self.direct = direct
        #: what the controller has said to an in-process port and the port has not read
        self.outbox = bytearray()
        self.said = threading.Condition()
        self._inbuf = b""
        self.connected = True
        if direct:
            self.master, slave = -1, -1
            n = next(_direct_ids)
            DIRECT[n] = self
            self.port = f"emulated://{n}"
        else:
            self.master, slave = os.openpty()
            self.port = os.ttyname(slave)
        self._slave = slave
        self.faults = faults or Faults()
        self.position = [0.0, 0.0, 0.0]
        #: where machine 0 is in the world: a hard reset moves it to wherever the axes are
        self.origin = [0.0, 0.0, 0.0]
        # Seeing a client open the port: with no end of the pty open but a client's, the
        # master reads EIO until one opens it.
        self._client = False
        self._booting_until = 0.0
        if self.faults.reset_on_open:
            os.close(slave)
            self._slave = -1
        self.moves = 0
        self.log: list[str] = []
        self.heard: list[tuple[float, str]] = []  # each command with when it came
        self._halt = threading.Event()
        self._write_lock = threading.Lock()
        if not direct:
            self.start()

    def reply(self, text: str) -> None:
        # whole lines, from whichever thread answers; a port closed under a late answer
        if self.direct:
            with self.said:
                self.outbox += text.encode() + self.terminator
                self.said.notify_all()
            return
        with self._write_lock, contextlib.suppress(OSError):
            os.write(self.master, text.encode() + self.terminator)

    def feed(self, chunk: bytes) -> None:
        """Bytes from the client: real-time bytes acted on at once (before the lines the
        same chunk ends), wherever they came in a line; lines as they end."""
        if self.realtime and any(bytes([c]) in chunk for c in self.realtime):
            for byte in chunk:
                if byte in self.realtime:
                    self.realtime_byte(byte)
            chunk = chunk.translate(None, self.realtime)
        self._inbuf += chunk
        while self.terminator in self._inbuf:
            raw, self._inbuf = self._inbuf.split(self.terminator, 1)
            self.take_line(raw.decode(errors="replace").strip())

    def handle(self, line: str) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    #: Grbl's real-time commands: single bytes its serial interrupt picks out of the
    #: stream wherever they come, acted on at once even while a line (a G4 dwell) blocks
    #: the line protocol. Empty: a controller that reads lines only.
    realtime: bytes = b""

    def realtime_byte(self, byte: int) -> None:
        """One real-time command byte (a controller with `realtime` overrides this)."""

    def take_line(self, line: str) -> None:
        """A complete line: handled in the reader thread (a controller whose line
        protocol can block, as Grbl's, queues it for a worker instead)."""
        self.process_line(line)

    def process_line(self, line: str) -> None:
        if not line:
            return
        self.log.append(line)
        self.heard.append((time.monotonic(), line))
        f = self.faults
        if f.silent_after_moves is not None and self.moves >= f.silent_after_moves:
            return
        if f.disconnect_after_moves is not None and self.moves >= f.disconnect_after_moves:
            # the link drops as the next command comes: every answer sent before it has
            # arrived (closing right after an answer would race its read)
            self.disconnect()
            return
        self.handle(line)

    def physical(self) -> list[float]:
        """Where the axes are in the world (machine position plus the machine origin)."""
        return [p + o for p, o in zip(self.position, self.origin, strict=True)]

    def port_opened(self) -> None:
        """A client has opened the port (seen only with `Faults.reset_on_open`)."""

    def disconnect(self) -> None:
        with self.said:  # an in-process port reads and writes no more; a waiting read ends
            self.connected = False
            self.said.notify_all()
        with contextlib.suppress(OSError):
            os.close(self.master)
        with contextlib.suppress(OSError):
            os.close(self._slave)
        self._halt.set()

    def run(self) -> None:
        while not self._halt.is_set():
            try:
                r, _, _ = select.select([self.master], [], [], 0.02)
            except (OSError, ValueError):
                return  # the port was closed (a disconnect fault)
            self._forget_parity()  # as soon as a client has spoken, not only when idle
            if not r:
                if self.faults.reset_on_open and not self._client:
                    self._client = True  # opened, and nothing said yet
                    self.port_opened()
                continue
            try:
                chunk = os.read(self.master, 1024)
            except OSError as e:
                if e.errno == errno.EIO and self.faults.reset_on_open:
                    self._client = False  # no client has the port open
                    time.sleep(0.005)
                    continue
                return
            if self.faults.reset_on_open and not self._client:
                self._client = True
                self.port_opened()
            if time.monotonic() < self._booting_until:
                continue  # a board still booting (its bootloader) hears nothing
            self.feed(chunk)

    def _forget_parity(self) -> None:
        """A pty keeps no parity: it drops PARENB but keeps the PARODD an RCX client set
        (8O1), and the next client's open is then refused (EINVAL). The emulated port
        forgets it whenever it wakes (a client's bytes or an idle 20 ms), so a client that
        opens the port the moment the previous one closed it is not refused."""
        if self._slave < 0:
            return  # the port is the client's alone (Faults.reset_on_open): 8N1 needs none
        with contextlib.suppress(OSError, termios.error):
            attrs = termios.tcgetattr(self._slave)
            if attrs[2] & termios.PARODD and not attrs[2] & termios.PARENB:
                attrs[2] &= ~termios.PARODD
                termios.tcsetattr(self._slave, termios.TCSANOW, attrs)

    def close(self) -> None:
        self._halt.set()
        if self.is_alive():
            self.join(timeout=1)
        if self.direct:
            DIRECT.pop(int(self.port.rsplit("/", 1)[1]), None)
        for fd in (self.master, self._slave):
            with contextlib.suppress(OSError):  # already closed by a disconnect fault
                if fd >= 0:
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
            self.position[:2] = [float(m.group(1)) - self.faults.short_by_mm, float(m.group(2))]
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


@dataclass
class _Segment:
    """One planned move, machine coordinates; `start` is set when the axes begin it."""

    old: list[float]
    new: list[float]
    duration: float
    start: float | None = None
    timer: threading.Timer | None = None

    def at(self, t: float) -> list[float]:
        if self.start is None or self.duration <= 0.0:
            return list(self.old)
        f = min(max((t - self.start) / self.duration, 0.0), 1.0)
        return [a + f * (b - a) for a, b in zip(self.old, self.new, strict=True)]


#: A status report queued behind the lines before it (FakeGrbl's `ok_before_status`).
STATUS_AFTER_LINES = "\x00status"

#: A board that resets when its port opens boots for this long before it listens, s.
BOOT_S = 0.1
#: Where homing leaves the machine position: pulled off each switch by $27 = 1 mm.
HOMED_MPOS = (-1.0, -1.0, -1.0)

#: How long the emulated axes take to decelerate to rest after a feed hold (Hold:1).
DECELERATE_S = 0.05


class FakeGrbl(FakeController):
    """Grbl 1.1 as its source behaves, at its strictest where tactcli depends on it:

    - `?`, `!`, `~` and Ctrl-X are real-time bytes, acted on at once wherever they come,
      even while a line blocks the line protocol; a status report carries no `ok` (the
      newline a client sends after `?` is an empty line, answered `ok` in line order);
    - `ok` to a G1 once it is planned; `G4` blocks the line protocol until the planner
      has run empty (a held move keeps it from emptying);
    - a feed hold decelerates (`Hold:1`), then rests (`Hold:0`) keeping the planned moves
      (`~` resumes them); a soft reset flushes the planner and every line not yet
      processed (a waiting `G4` is never answered); a reset while the axes move (`Run`,
      `Hold:1`) loses the position: `ALARM:3`, and it starts locked;
    - in alarm every G-code line is refused (`error:9`) until `$X` unlocks or `$H` homes;
    - `$$` lists the settings, `$N=V` sets one; with soft limits on (`$20=1`) a move
      whose machine target leaves [-$13x, 0] (Grbl's travel check, HOMING_FORCE_SET_ORIGIN
      off as shipped) is never planned: a reset, `ALARM:2`, locked.
    """

    terminator = b"\n"
    realtime = b"?!~\x18"

    def __init__(
        self,
        faults: Faults | None = None,
        on_move: Callable[[list[float], list[float]], None] | None = None,
        seconds_per_mm: float = 0.0,
        ok_before_status: bool = False,
        direct: bool = False,
    ) -> None:
        self.on_move = on_move  # called with (old, new) position as a move ends (or holds)
        # the `ok` to a `?` line's newline first, before its status (a line that came
        # before the query in the stream is answered first)
        self.ok_before_status = ok_before_status
        self.seconds_per_mm = seconds_per_mm  # 0: moves end at once
        self._lock = threading.RLock()
        self._still = threading.Condition(self._lock)
        self._plan: list[_Segment] = []  # planned and not ended; the first may be under way
        self._goal = [0.0, 0.0, 0.0]  # where the last planned move ends (machine)
        self.state = "Idle"  # Idle | Run | Hold:1 | Hold:0 | Alarm
        self._epoch = 0  # bumped by every reset: a line queued or waiting before it is dropped
        self._relative = False  # G91
        self.resets = 0
        self.hard_resets = 0
        self.holds = 0
        # The work offset (one coordinate system, G54): moves are given in work
        # coordinates, machine = work + offset, and `position` is the machine's.
        self.wco = [0.0, 0.0, 0.0]
        self.report_wpos = False  # $10=0: reports give WPos, not MPos
        self._wco_due = True  # as Grbl: WCO in the first report, after a change, every 10th
        self._reports = 0
        self.sends_wco = True  # False: a firmware that never reports its work offset
        # Grbl's settings as `$$` lists them ($N=value), those tactcli reads: soft limits
        # ($20), homing ($22) and each axis's travel ($130-$132, mm). Grbl's defaults.
        self.settings: dict[int, float] = {20: 0, 22: 0, 130: 200.0, 131: 200.0, 132: 200.0}
        # lines waiting for the line protocol, taken by the worker under the lock
        self._lines: collections.deque[tuple[int, str]] = collections.deque()
        self._line_came = threading.Condition(self._lock)
        self._busy = False  # the worker is processing a line (it may block, as G4 does)
        super().__init__(faults, direct)
        self.state = "Alarm" if self.faults.locked_at_start else "Idle"
        self._worker = threading.Thread(target=self._work, daemon=True)
        self._worker.start()

    # -- the axes -------------------------------------------------------------------

    @property
    def moving(self) -> bool:
        return bool(self._plan)

    def live_position(self) -> list[float]:
        """Where the axes are now (machine), part way along a move under way."""
        with self._lock:
            if self._plan and self._plan[0].start is not None and self.state == "Run":
                return self._plan[0].at(time.monotonic())
            return list(self.position)

    def _begin_next(self) -> None:
        """Start the first planned move if the axes are free to run it."""
        if self.state not in ("Idle", "Run") or not self._plan or self._plan[0].start is not None:
            if not self._plan and self.state == "Run":
                self.state = "Idle"
            return
        seg = self._plan[0]
        seg.start = time.monotonic()
        self.state = "Run"
        if seg.duration <= 0.0:
            self._end(seg)
            return
        seg.timer = threading.Timer(seg.duration, self._end, (seg,))
        seg.timer.daemon = True
        seg.timer.start()

    def _end(self, seg: _Segment) -> None:
        with self._lock:
            if not self._plan or self._plan[0] is not seg or self.state != "Run":
                return  # held or flushed meanwhile
            self._plan.pop(0)
            self.position = list(seg.new)
            if self.on_move is not None:
                self.on_move(self._world(seg.old), self._world(seg.new))
            if not self._plan:
                self.state = "Idle"
            self._begin_next()
            self._still.notify_all()

    def _flush(self) -> None:
        for seg in self._plan:
            if seg.timer is not None:
                seg.timer.cancel()
        self._plan.clear()
        self._goal = list(self.position)
        self._still.notify_all()

    def _world(self, machine: list[float]) -> list[float]:
        return [p + o for p, o in zip(machine, self.origin, strict=True)]

    def port_opened(self) -> None:
        """A hard reset (the board's DTR line): machine position 0 wherever the axes
        are, the planner and G92 gone, G54 (EEPROM) kept; the banner once it has booted;
        locked if homing is enabled."""
        with self._lock:
            self.origin = self.physical()
            self.position = [0.0, 0.0, 0.0]
            self.resets += 1
            self.hard_resets += 1
            self._epoch += 1
            self._flush()
            self._relative = False
            self._wco_due = True
            self.state = "Alarm" if self.faults.locked_at_start else "Idle"
            self._booting_until = time.monotonic() + BOOT_S

        def banner() -> None:
            self.reply("")
            self.reply("Grbl 1.1h ['$' for help]")
            if self.faults.locked_at_start:
                self.reply("[MSG:'$H'|'$X' to unlock]")

        t = threading.Timer(BOOT_S, banner)
        t.daemon = True
        t.start()

    # -- real-time commands -------------------------------------------------------------

    def realtime_byte(self, byte: int) -> None:
        c = bytes([byte])
        if c == b"?" and self.ok_before_status:
            self.take_line(STATUS_AFTER_LINES)  # reported once the lines before it are answered
        elif c == b"?":
            self._status()
        elif c == b"!":
            self.heard.append((time.monotonic(), "! (feed hold)"))
            self.feed_hold()
        elif c == b"~":
            self.heard.append((time.monotonic(), "~ (cycle start)"))
            self.cycle_start()
        else:
            self.heard.append((time.monotonic(), "Ctrl-X (soft reset)"))
            self.soft_reset()

    def _status(self) -> None:
        with self._lock:
            pos = self.live_position()
            work = [m - o for m, o in zip(pos, self.wco, strict=True)]
            kind, (x, y, z) = ("WPos", work) if self.report_wpos else ("MPos", pos)
            text = f"<{self.state}|{kind}:{x:.3f},{y:.3f},{z:.3f}|FS:0,0"
            self._reports += 1
            if self.sends_wco and (self._wco_due or self._reports % 10 == 0):
                text += "|WCO:" + ",".join(f"{o:.3f}" for o in self.wco)
                self._wco_due = False
            self.reply(text + ">")

    def feed_hold(self) -> None:
        """The axes decelerate to a stop (Hold:1), then rest (Hold:0), keeping every
        planned move; a hold with nothing moving changes nothing."""
        with self._lock:
            self.holds += 1
            if self.state != "Run":
                return
            seg = self._plan[0]
            if seg.timer is not None:
                seg.timer.cancel()
            here = seg.at(time.monotonic())
            rest = _Segment(here, list(seg.new), seg.duration * _remaining(seg, here))
            self._plan[0] = rest
            self.position = here
            if self.on_move is not None:
                self.on_move(self._world(seg.old), self._world(here))
            self.state = "Hold:1"
            epoch = self._epoch

        def rest_now() -> None:
            with self._lock:
                if self.state == "Hold:1" and self._epoch == epoch:
                    self.state = "Hold:0"

        t = threading.Timer(DECELERATE_S, rest_now)
        t.daemon = True
        t.start()

    def cycle_start(self) -> None:
        with self._lock:
            if self.state.startswith("Hold"):
                self.state = "Idle"
                self._begin_next()

    def soft_reset(self) -> None:
        """The planner and every unprocessed line are flushed and the banner printed; a
        reset while the axes move loses the position: ALARM:3, and Grbl starts locked,
        as it also does when homing is enabled."""
        with self._lock:
            lost = self.state in ("Run", "Hold:1")
            if lost:
                self.position = self.live_position()
            self.resets += 1
            self._epoch += 1
            self._flush()
            self._relative = False
            self._wco_due = True
            self._lines.clear()
            locked = lost or self.faults.locked_at_start or self.state == "Alarm"
            self.state = "Alarm" if locked else "Idle"
            if lost:
                self.reply("ALARM:3")
            self.reply("")
            self.reply("Grbl 1.1h ['$' for help]")
            if locked:
                self.reply("[MSG:'$H'|'$X' to unlock]")

    # -- the line protocol --------------------------------------------------------------

    def take_line(self, line: str) -> None:
        """Queue the line for the line protocol; on an in-process port, handle it at once
        in the client's thread when nothing is queued or under way and it cannot block
        (a dwell while moves are planned goes to the worker, which waits as Grbl does)."""
        with self._lock:
            inline = (
                self.direct
                and not self._busy
                and not self._lines
                and not (line.replace(" ", "").startswith("G4") and self._plan)
            )
            if inline:
                self._busy = True
            else:
                self._lines.append((self._epoch, line))
                self._line_came.notify()
        if inline:
            try:
                self._line(line)
            finally:
                with self._lock:
                    self._busy = False
                    self._line_came.notify()

    def _line(self, line: str) -> None:
        if line is STATUS_AFTER_LINES:
            self._status()
        elif not line:
            self.reply("ok")  # an empty line (the newline after `?`): for syncing
        else:
            self.process_line(line)

    def _work(self) -> None:
        while not self._halt.is_set():
            with self._lock:
                if not self._lines or self._busy:
                    self._line_came.wait(0.05)
                    continue
                epoch, line = self._lines.popleft()
                if epoch != self._epoch:
                    continue  # flushed by a reset
                self._busy = True
            try:
                self._line(line)
            finally:
                with self._lock:
                    self._busy = False

    def handle(self, line: str) -> None:
        if any(line.startswith(p) for p in self.faults.refuse):
            self.reply("error:22")
            return
        if line.startswith("$"):
            self._system(line)
            return
        if self.state == "Alarm":
            self.reply("error:9")  # G-code locked out during alarm or jog state
            return
        words = line.replace(" ", "")
        if words.startswith("G4"):  # a dwell: once the planner has run empty
            with self._lock:
                epoch = self._epoch
                self._still.wait_for(lambda: not self._plan or self._epoch != epoch)
                if self._epoch != epoch:
                    return  # a reset aborted it: never answered
                here = self._world(self.position)
            if self.on_move is not None:  # at rest: the world's skin streams what it feels
                self.on_move(here, list(here))
            self.reply("ok")
            return
        if (g10 := re.match(r"G10L(2|20)P[01]", words)) is not None:
            # set the work offset: of G54 (P1), the only system here, also the active (P0)
            for axis, i in (("X", 0), ("Y", 1), ("Z", 2)):
                if m := re.search(axis + r"([-\d.]+)", words[g10.end() :]):
                    v = float(m.group(1))  # L2: the offset itself; L20: here is v
                    self.wco[i] = v if g10.group(1) == "2" else self.position[i] - v
            self._wco_due = True
            self.reply("ok")
            return
        for mode in re.findall(r"G9[01]", words):
            self._relative = mode == "G91"
        if re.match(r"(G9[01])*G[01](?!\d)", words):
            self._plan_move(words)
            return
        if re.fullmatch(r"(G2[01]|G9[01])+", words):
            self.reply("ok")
        else:
            self.reply("error:20")

    def _plan_move(self, words: str) -> None:
        with self._lock:
            old = list(self._goal)
            target = list(old)
            for axis, i in (("X", 0), ("Y", 1), ("Z", 2)):
                m = re.search(axis + r"([-\d.]+)", words)
                if m:
                    v = float(m.group(1))
                    target[i] = old[i] + v if self._relative else v + self.wco[i]
            if self.settings[20] and any(
                not -self.settings[130 + i] <= target[i] <= 0 for i in range(3)
            ):  # limits_soft_check: a controlled stop, then a reset (the position kept)
                self.position = self.live_position()
                self._flush()
                self.state = "Alarm"
                self.reply("ALARM:2")
                self.reply("[MSG:Reset to continue]")
                return
            self._goal = target
            new = list(self._goal)
            self.moves += 1
            dist = sum((a - b) ** 2 for a, b in zip(old, new, strict=True)) ** 0.5
            self._plan.append(_Segment(old, new, dist * self.seconds_per_mm))
            self._begin_next()
        alarm_at = self.faults.alarm_after_moves
        if alarm_at is not None and self.moves >= alarm_at:
            with self._lock:  # a hard limit: motion killed at once, the position lost
                self.position = self.live_position()
                self.state = "Alarm"
                self._flush()
            self.reply("ALARM:1")
            return
        self.reply("ok")

    def _system(self, line: str) -> None:
        if line == "$X":
            with self._lock:
                if self.state == "Alarm":
                    self.state = "Idle"
                    self.reply("[MSG:Caution: Unlocked]")
            self.reply("ok")
        elif line == "$H":  # homing: to the switches, which fix the machine frame again
            with self._lock:
                self._flush()
                self.origin = [0.0, 0.0, 0.0]
                self.position = list(HOMED_MPOS)  # pulled off the switches (Grbl's $27)
                self._goal = list(HOMED_MPOS)
                self.state = "Idle"
            self.reply("ok")
        elif line == "$$":
            for n, v in sorted(self.settings.items()):
                self.reply(f"${n}={v:.3f}" if n >= 100 else f"${n}={int(v)}")
            self.reply("ok")
        elif (m := re.fullmatch(r"\$(\d+)=([-\d.]+)", line)) is not None:
            self.settings[int(m.group(1))] = float(m.group(2))
            self.reply("ok")
        else:
            self.reply("ok")


def _remaining(seg: _Segment, here: list[float]) -> float:
    """The share of a segment still to travel from `here`."""
    total = sum((a - b) ** 2 for a, b in zip(seg.old, seg.new, strict=True)) ** 0.5
    left = sum((a - b) ** 2 for a, b in zip(here, seg.new, strict=True)) ** 0.5
    return left / total if total > 0 else 0.0


#: The direct commands a z axis sends, by opcode, as the NXT documentation names them.
NXT_COMMANDS = {
    0x04: "SETOUTPUTSTATE",
    0x05: "SETINPUTMODE",
    0x06: "GETOUTPUTSTATE",
    0x07: "GETINPUTVALUES",
    0x0A: "RESETMOTORPOSITION",
}


#: The unregulated power below which the emulated NXT motor does not turn its gears.
STALL_POWER = 8


class FakeNxt(threading.Thread):
    """A LEGO NXT brick on a pseudo-terminal, as its Bluetooth serial port carries it:
    length-framed direct commands for one motor on a z axis and a touch switch.

    The motor turns `deg_per_s_per_power` degrees a second per unit of power. Its tacho
    limit follows the firmware's output driver (d_output.c, `dOutputSetTachoLimit` and
    `dOutputTachoLimitControl`):

    - the brick keeps one goal in tacho counts (`MotorTachoCountToRun`); each
      SETOUTPUTSTATE with a limit adds the limit to it, in the direction of its power,
      so a limit is relative to the last goal, not to where the motor stands;
    - a turn stops once the tacho count (counts since the brick started; no direct
      command resets it) reaches the goal in its direction, braking `overshoot_deg`
      past it, or at once if it stands there already;
    - a limit of 0 runs until told otherwise, and while such a turn runs the goal
      follows the count;
    - RESETMOTORPOSITION resets the rotation count (FALSE: absolute) or the block
      count (TRUE), never the tacho count or the goal (c_cmd.c).

    An unregulated power under STALL_POWER does not overcome the gears: the motor holds
    still, though the firmware counts it as a turn. The switch closes once the motor has
    turned `switch_deg` up from where the brick started, and sits at the top of the
    travel: the carriage stops against it.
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
        self._zero = 0.0  # the tacho count where the rotation count was reset
        self._block_zero = 0.0  # and where the block count was
        self._lock = threading.Lock()
        self._from, self._t0, self._speed = 0.0, time.monotonic(), 0.0
        self.goal = 0.0  # the firmware's MotorTachoCountToRun, tacho counts
        self._forever = True  # a limit of 0: no goal to stop at
        self._driving = False  # a power and the running state commanded
        self.powered = False
        self._halt = threading.Event()
        self._write_lock = threading.Lock()
        self.start()

    def _left(self) -> float:
        """Counts from where the turn began to the goal, in its direction (caller holds
        the lock; a limited turn)."""
        return (self.goal - self._from) * (1 if self._speed > 0 else -1)

    def _turned(self, now: float) -> float:
        """Counts turned since the last command, as the firmware's limit control stops
        it (caller holds the lock)."""
        turned = self._speed * (now - self._t0)
        if self._speed and not self._forever:
            left = self._left()
            if left <= 0:  # at or past the goal in this direction: stopped at once
                return 0.0
            if abs(turned) >= left:
                turned = (left + self.overshoot) * (1 if self._speed > 0 else -1)
        return turned

    def angle(self) -> float:
        """The motor's tacho count: degrees up from where the brick started."""
        with self._lock:
            return min(self._from + self._turned(time.monotonic()), self.switch_deg)

    def _running(self) -> bool:
        with self._lock:
            if self._speed == 0.0:
                return False
            if self._forever:
                return self._from + self._turned(time.monotonic()) < self.switch_deg or (
                    self._speed < 0
                )
            left = self._left()
            return left > 0 and abs(self._speed * (time.monotonic() - self._t0)) < left

    def _set(self, power: int, mode: int, run: int, limit: int) -> None:
        here = self.angle()
        with self._lock:
            if self._forever and self._driving:
                self.goal = here  # a turn without a limit: the goal followed the count
            self._driving = power != 0 and run == 0x20  # the firmware's target speed
            stalled = not mode & 0x04 and abs(power) < STALL_POWER
            self._from, self._t0 = here, time.monotonic()
            self._speed = self.rate * power if self._driving and not stalled else 0.0
            if limit == 0:
                self._forever = True
            else:  # dOutputSetTachoLimit: the new limit adds to the last goal
                self._forever = False
                self.goal += limit if power > 0 else -limit
        self.powered = self._driving
        self.moves += self._speed != 0.0
        self._stop_seen = False  # the next poll that finds it still reports a stop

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
            _, power, mode, _, _, run, limit = struct.unpack("<BbBBbBI", telegram[2:13])
            self._set(power, mode, run, limit)
            return b""
        if opcode == 0x06:  # GETOUTPUTSTATE
            running = self._running()
            run = 0x20 if running else 0x00
            if not running and not self._stop_seen:
                self._stop_seen = True
                if self.on_stop is not None:
                    self.on_stop(self.angle())
            count = self.angle()
            tacho, block, rot = (round(count - z) for z in (0.0, self._block_zero, self._zero))
            return struct.pack("<BbBBbBIiii", 0, 0, 0, 0, 0, run, 0, tacho, block, rot)
        if opcode == 0x07:  # GETINPUTVALUES: the switch, as a boolean
            pressed = self.angle() >= self.switch_deg
            return struct.pack("<BBBBBHHhh", 0, 1, 0, 0x01, 0x20, 0, 0, int(pressed), 0)
        if opcode == 0x0A:  # RESETMOTORPOSITION: TRUE the block count, FALSE the rotation's
            if telegram[3]:
                self._block_zero = self.angle()
            else:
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
    direct: bool = False,
) -> Controllers:
    """The emulated controllers of a `robot` ("grbl" or "rcx"): an RCX always has a z
    axis of its own, a Grbl gantry when `own_z_port`; `nxt` makes it the NXT. The axes
    take `seconds_per_mm` per mm of travel (an NXT at the driver's 30 % power)."""

    def grbl() -> FakeGrbl:
        faults = Faults(locked_at_start=locked)
        return FakeGrbl(faults, seconds_per_mm=seconds_per_mm, direct=direct)

    xy: FakeController = grbl() if robot == "grbl" else FakeRCX(direct=direct)
    z: FakeController | FakeNxt | None = None
    if nxt:
        z = emulated_nxt(seconds_per_mm)
    elif robot == "rcx" or own_z_port:
        z = grbl()
    return Controllers(xy, z)
