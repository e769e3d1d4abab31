"""Stopping a long run cleanly: SIGTERM taken as Ctrl-C, so both checkpoint and tidy up."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType


@contextlib.contextmanager
def interrupt_on_sigterm() -> Iterator[None]:
    """For the block, SIGTERM raises KeyboardInterrupt in the main thread: a run stopped by
    `kill` (or a batch system) saves its checkpoint, lifts the finger and closes its
    devices exactly as Ctrl-C does. Elsewhere than the main thread it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)
