"""Clean-up that Ctrl-C cannot cut short: the lift after a fault or an interrupt.

A second Ctrl-C while the finger is being lifted would otherwise abort the lift and
leave the finger pressed into the object. Inside `shielded`, the first two presses
are refused with a line saying so; the third interrupts, after saying what it leaves.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

#: Ctrl-C presses refused inside a shielded block; the next one interrupts it.
REFUSED_PRESSES = 2


@contextmanager
def shielded(what: str) -> Iterator[None]:
    """Run the block with SIGINT and SIGTERM deferred (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    presses = [0]

    def refuse(signum: int, frame: FrameType | None) -> None:
        presses[0] += 1
        if presses[0] > REFUSED_PRESSES:
            print(
                f"tactcli: {what} abandoned at your request; the finger may still be "
                "pressed into the object: lift it by hand",
                file=sys.stderr,
            )
            raise KeyboardInterrupt
        left = REFUSED_PRESSES + 1 - presses[0]
        print(
            f"tactcli: {what}, please wait (Ctrl-C {left} more time{'s' if left > 1 else ''} "
            "abandons it and may leave the finger pressed)",
            file=sys.stderr,
        )

    old = {s: signal.signal(s, refuse) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
