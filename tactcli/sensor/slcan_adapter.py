"""An SLCAN (Lawicel ASCII) USB-CAN adapter on a pseudo-terminal: the emulated skin,
reachable from another shell.

python-can's `slcan` interface opens the pty as it opens a CANable or USBtin adapter
(`--can-interface slcan --can-channel /dev/pts/N`). Behind it is the emulated MTB
(robot/emulated.py joins it to the simulated object). The adapter streams the board to
the host as a board streams: one reading every period, in real time. What the board
publishes (a tap when the finger presses, no-load readings when it lifts) replaces what
was left of the last burst, the latest state first; with nothing new, the no-load
reading repeats. So, as on a real rig, a tap's window holds whatever the board sent
after the driver dropped the queue, and python-can stamps each frame when it arrives.
Frames the host sends (the MTB's polling commands) go onto the channel.
"""

from __future__ import annotations

import contextlib
import os
import select
import threading
import time
import tty
from collections import deque
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from tactcli.sensor.can_sensor import VirtualMTB

#: The frames of one reading, as (arbitration id, data) pairs.
Frames = list[tuple[int, bytes]]


def encode(arbitration_id: int, data: bytes, extended: bool = False) -> bytes:
    """One SLCAN frame line: t (standard) or T (extended), id, length, data in hex."""
    head = f"T{arbitration_id:08X}" if extended else f"t{arbitration_id:03X}"
    return f"{head}{len(data)}{data.hex().upper()}\r".encode()


def decode(line: str) -> tuple[int, bytes, bool] | None:
    """A host's frame line (t or T) as (id, data, extended), or None for a command."""
    try:
        if line[:1] == "t":
            n = int(line[4])
            return int(line[1:4], 16), bytes.fromhex(line[5 : 5 + 2 * n]), False
        if line[:1] == "T":
            n = int(line[9])
            return int(line[1:9], 16), bytes.fromhex(line[10 : 10 + 2 * n]), True
    except (ValueError, IndexError):
        return None
    return None


class SlcanAdapter(threading.Thread):
    """The adapter: a pty speaking SLCAN, in front of the emulated board `mtb`."""

    def __init__(self, mtb: VirtualMTB, period_s: float) -> None:
        super().__init__(daemon=True)
        self.mtb = mtb
        self.period_s = period_s
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.port = os.ttyname(self._slave)
        self.opened = False  # the host sent O (open): frames flow
        self.sent_readings = 0
        self._feed: deque[Frames] = deque()
        self._lock = threading.Lock()
        self._halt = threading.Event()
        mtb.on_publish = self._published
        self.start()

    def _published(self, burst: list[Frames]) -> None:
        """What the board just published replaces what is left of the last burst."""
        with self._lock:
            self._feed = deque(burst)

    def _next(self) -> Frames:
        with self._lock:
            return self._feed.popleft() if self._feed else self.mtb.idle_frames()

    def _host(self, line: str) -> bytes:
        """Answer a host line: frames go to the board (z: sent), commands are taken."""
        frame = decode(line)
        if frame is not None:
            cid, data, _ = frame
            self.mtb.command(cid, data)
            return b"z\r"
        if line[:1] in ("O", "L"):
            self.opened = True
        elif line[:1] == "C":
            self.opened = False
        return b"\r"

    def run(self) -> None:
        buf = b""
        due = time.monotonic()
        while not self._halt.is_set():
            wait = max(0.0, min(due - time.monotonic(), 0.005))
            r, _, _ = select.select([self.master], [], [], wait)
            try:
                if r:
                    buf += os.read(self.master, 1024)
                while b"\r" in buf:
                    line, buf = buf.split(b"\r", 1)
                    if line:
                        os.write(self.master, self._host(line.decode(errors="replace")))
                now = time.monotonic()
                if now >= due:
                    due = max(due + self.period_s, now - self.period_s)  # no catch-up burst
                    if self.opened:
                        reading = self._next()
                        os.write(self.master, b"".join(encode(c, d) for c, d in reading))
                        self.sent_readings += 1
            except OSError:  # the host closed the port
                time.sleep(0.01)

    def close(self) -> None:
        self._halt.set()
        self.join(timeout=1)
        self.mtb.on_publish = None
        for fd in (self.master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)
