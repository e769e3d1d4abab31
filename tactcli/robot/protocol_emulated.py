"""pyserial's handler for `emulated://N`: an emulated controller's in-process port.

`serial.serial_for_url("emulated://N")` (what every tactcli driver opens a port with)
finds this module once `tactcli.robot` is on `serial.protocol_handler_packages`, which
robot/emulators.py arranges. Writes go straight to the controller (robot/emulators.py,
`direct=True`), which answers into its outbox; reads take from the outbox, waiting up
to the port's timeout as a serial port does.
"""

from __future__ import annotations

import time
from typing import Any

from serial.serialutil import PortNotOpenError, SerialBase, SerialException


class Serial(SerialBase):  # type: ignore[misc]  # pyserial is untyped
    """An in-process port on an emulated controller (a pty's behaviour, without the pty)."""

    def open(self) -> None:
        from tactcli.robot.emulators import DIRECT

        if self._port is None:
            raise SerialException("Port must be configured before it can be used.")
        try:
            self._device = DIRECT[int(str(self._port).split("://", 1)[1])]
        except (KeyError, ValueError, IndexError) as e:
            raise SerialException(f"no emulated controller at {self._port}") from e
        self.is_open = True

    def close(self) -> None:
        self.is_open = False

    def _reconfigure_port(self) -> None:
        """Nothing to configure: the emulated line takes any baud rate and framing."""

    def _live(self) -> Any:
        if not self.is_open:
            raise PortNotOpenError()
        device = self._device
        if not device.connected:
            raise SerialException("the emulated controller disconnected")
        return device

    @property
    def in_waiting(self) -> int:
        return len(self._live().outbox)

    def read(self, size: int = 1) -> bytes:
        device = self._live()
        deadline = None if self._timeout is None else time.monotonic() + self._timeout
        with device.said:
            while not device.outbox and device.connected:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    break
                device.said.wait(left)
            data = bytes(device.outbox[:size])
            del device.outbox[:size]
        return data

    def write(self, data: bytes) -> int:
        self._live().feed(bytes(data))
        return len(data)

    def reset_input_buffer(self) -> None:
        device = self._live()
        with device.said:
            device.outbox.clear()

    def reset_output_buffer(self) -> None:
        """Nothing is buffered on the way out: writes reach the controller at once."""

    def flush(self) -> None:
        """Writes reach the controller at once."""
