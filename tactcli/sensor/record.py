"""Raw recording of the skin's bus: every frame to a python-can log, nothing sent.

A recording is the bench's ground truth: `sensor decode` turns it into readings and
`--can-interface log --can-channel FILE` replays it through the same sensor code. It
ends after `seconds` or `frames`, or on Ctrl-C, which is how a recording is usually
stopped; the log is written beside its name and renamed into place when it ends.
"""

from __future__ import annotations

import time
from pathlib import Path

from tactcli.formats.common import atomic_path
from tactcli.sensor.can_sensor import CanConfig, open_bus, receive


def record_frames(cfg: CanConfig, out: Path, seconds: float = 0.0, frames: int = 0) -> int:
    """Log the bus's frames to `out` until `seconds` (0: no limit) or `frames` (0: no
    limit) or Ctrl-C; returns how many were written."""
    import can

    bus = open_bus(cfg)
    n = 0
    try:
        with atomic_path(out, suffix=out.suffix) as tmp:
            logger = can.Logger(str(tmp))
            try:
                end = time.monotonic() + seconds if seconds else None
                while (not frames or n < frames) and (end is None or time.monotonic() < end):
                    msg = receive(bus, 0.1, "the bus")
                    if msg is not None:
                        logger(msg)
                        n += 1
            except KeyboardInterrupt:
                pass  # the usual end of a recording
            finally:
                logger.stop()
    finally:
        bus.shutdown()
    return n
