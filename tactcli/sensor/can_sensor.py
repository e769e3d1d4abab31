"""The iCub fingertip read over CAN with python-can: readings, baseline, taps.

Any python-can interface works (`interface`, `channel`, `bitrate`, or a python-can
config file). Every frame received can also go to a CAN log (.blf, .asc, ...) beside
the dataset, so a run can be decoded again later (`tactcli sensor decode`).
"""

from __future__ import annotations

import itertools
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np

from tactcli.errors import RunError, UsageError
from tactcli.sensor import skin_can

#: Below this pressure (counts) on every taxel a reading is taken as no load.
DRIFT_TOUCH_COUNTS = 6


class OutOfRange(StrEnum):
    """What a taxel flagged out of range below its window does to a tap (`--out-of-range`).
    A taxel flagged at the top of the scale (raw 0: pressed past the 8-bit range) is a
    full-scale reading and always kept; the reflex watches those (robot/reflex.py)."""

    refuse = "refuse"  # refuse the tap, naming the triangle and taxels (the default)
    keep = "keep"  # keep the tap (a fingertip with a known dead taxel), count it in the file


#: A taxel whose no-load readings sit more than this far below the board's no-load level
#: is loaded: a calibration that sees one is refused.
BASELINE_TOLERANCE_COUNTS = 20


@dataclass(frozen=True)
class CanConfig:
    """The skin's bus. An interface, channel or bitrate left None is python-can's own
    configuration (CAN_INTERFACE, CAN_CHANNEL, CAN_BITRATE or a can.ini)."""

    interface: str | None = "virtual"
    channel: str | None = "tactcli"
    bitrate: int | None = 1_000_000
    board: int = skin_can.HAND_BOARD
    triangle: int = 0  # 0..4: index, middle, ring, little, thumb
    period_s: float = 0.02  # 50 Hz, as the paper samples
    #: send SET_BRD_CFG / SET_TRIANG_CFG / SET_TXMODE first: True always, False never,
    #: None (the default) unless the board already streams this fingertip at the period
    #: (a board a running robot has set up is left as it is)
    configure: bool | None = None
    noload: int = skin_can.NOLOAD
    log: Path | None = None  # write every received frame here (.blf, .asc, ...)
    stall_s: float | None = None  # no reading for this long is a stalled bus
    #: Drift compensation (0: off): each unloaded reading between taps moves the baseline
    #: this fraction of the way to itself, as the iCub's skinManager tracks it.
    drift_rate: float = 0.0
    #: A reading is unloaded when no taxel reads above this pressure (counts).
    drift_touch_counts: int = DRIFT_TOUCH_COUNTS
    out_of_range: OutOfRange = OutOfRange.refuse


#: How far the board's measured period may stray from the configured one (a fraction).
PERIOD_TOLERANCE = 0.2
#: How many periods the sensor listens, with `configure` None, for a board that already
#: streams the fingertip, and how many of its readings at the period say that it does.
LISTEN_PERIODS = 8
STREAMING_READINGS = 4

#: The standard CAN id of the markers tactcli writes into its own logs (class 7: no skin
#: board sends it, and the skin decoder passes it over): one before the session's first
#: frame, and one where each tap's press begins, after the frames dropped before it.
MARKER_ID = 0x7FF
SESSION_MARK = b"tactcli\x01"
TAP_MARK = b"tactcli\x02"


def marker(kind: bytes, timestamp: float) -> Any:
    import can

    return can.Message(
        timestamp=timestamp, arbitration_id=MARKER_ID, data=kind, is_extended_id=False
    )


def _is_mark(msg: Any, kind: bytes) -> bool:
    return bool(
        msg.arbitration_id == MARKER_ID and not msg.is_extended_id and bytes(msg.data) == kind
    )


class LogBus:
    """A recorded CAN log (any python-can format) read back as a bus, frame by frame.

    `--can-interface log --can-channel FILE` replays a session through the same sensor
    code; the end of the log is a silent bus. A log tactcli wrote while collecting or
    exploring holds a marker where each tap began, so the frames that run dropped
    before a tap are dropped again here (what is "queued now" is what precedes the next
    marker), and the run replays tap for tap. In a log without markers (`sensor record`,
    another program's) nothing is ever queued: frames are read in order.
    """

    def __init__(self, path: str | Path) -> None:
        import can

        p = Path(path)
        if not p.exists():
            raise UsageError(f"CAN log {p} does not exist; give --can-channel LOGFILE")
        try:
            self._reader = can.LogReader(str(p))
        except (ValueError, OSError) as e:
            raise UsageError(f"cannot read the CAN log {p} ({e}); give a python-can log") from e
        self._messages = iter(self._reader)
        self.channel_info = f"log {p}"
        self._ahead: Any = next(self._messages, None)
        self.marked = self._ahead is not None and _is_mark(self._ahead, SESSION_MARK)
        if self.marked:
            self._ahead = next(self._messages, None)

    def _take(self) -> Any:
        msg, self._ahead = self._ahead, next(self._messages, None)
        return msg

    def recv(self, timeout: float | None = None) -> Any:
        """The next frame (a log answers at once, or not at all). `timeout=0` asks what is
        queued now: in a marked log the frames before the next tap marker, which ends
        them; in an unmarked one, nothing."""
        if timeout == 0.0:
            if not self.marked or self._ahead is None:
                return None
            msg = self._take()
            return None if _is_mark(msg, TAP_MARK) else msg
        while (msg := self._take()) is not None:
            if msg.arbitration_id != MARKER_ID:
                return msg
        return None

    def send(self, msg: Any) -> None:
        return None  # nobody listens on a recording

    def shutdown(self) -> None:
        self._reader.stop()


def open_bus(cfg: CanConfig) -> Any:
    import can

    if cfg.interface == "log":
        if cfg.channel is None:
            raise UsageError("--can-interface log needs --can-channel LOGFILE")
        return LogBus(cfg.channel)
    given: dict[str, Any] = {
        "interface": cfg.interface,
        "channel": cfg.channel,
        "bitrate": cfg.bitrate,
    }
    try:
        return can.Bus(**{k: v for k, v in given.items() if v is not None})
    except (can.CanError, ValueError, ImportError, OSError) as e:
        if cfg.interface is None and isinstance(e, can.CanInterfaceNotImplementedError):
            raise UsageError(
                "no CAN interface given and python-can has no configuration; give "
                "--can-interface and --can-channel (or set CAN_INTERFACE, CAN_CHANNEL)"
            ) from e
        raise UsageError(
            f"cannot open CAN interface {cfg.interface!r} channel {cfg.channel!r} "
            f"({e}); check --can-interface and --can-channel"
        ) from e


def receive(bus: Any, timeout: float, what: str) -> Any:
    """`bus.recv`, with an adapter's failure (unplugged, driver error) as one line."""
    import can

    try:
        return bus.recv(timeout=timeout)
    except (can.CanError, OSError, ValueError) as e:
        raise RunError(
            f"the CAN adapter failed while reading {what} ({type(e).__name__}: {e}); "
            "check the adapter and its cable, then --resume"
        ) from e


class CanSensor:
    """Reads one fingertip (board, triangle) and turns raw readings into pressure taps."""

    def __init__(self, cfg: CanConfig, bus: Any | None = None) -> None:
        self.cfg = cfg
        self.bus = bus if bus is not None else open_bus(cfg)
        self.reassembler = skin_can.Reassembler(max_gap_s=skin_can.pair_gap_s(cfg.period_s))
        self.baseline = np.full(skin_can.N_TAXELS, 255.0 - cfg.noload)
        self.drift_updates = 0  # unloaded readings the baseline has tracked
        self.saturated_readings = 0  # readings with a taxel at the top of the scale
        self.out_of_range_readings = 0  # readings kept with a taxel below its window
        self.logger: Any = None
        self._last_ts: float | None = None  # the last logged frame's time (markers take it)
        self._heard: deque[Any] = deque()  # frames heard while listening, read first
        #: readings the reflex has seen during a press, the tap's first (`during_press`)
        self._seen: list[np.ndarray] = []
        if cfg.log is not None:
            import can

            self.logger = can.Logger(str(cfg.log))
        #: whether tactcli set the board up (False: it streamed already, or was told not to)
        self.configured = False
        # a recorded log is replayed as it was heard: nothing to listen for first
        auto = cfg.configure is None
        if cfg.configure or (auto and (cfg.interface == "log" or not self.already_streaming())):
            self.configure()
            self.configured = True

    def _receive(self, timeout: float) -> Any:
        """The next frame: those heard while listening first, then the bus's."""
        if self._heard:
            return self._heard.popleft()
        return receive(self.bus, timeout, self._what)

    def already_streaming(self) -> bool:
        """Whether the board already sends this fingertip's readings at the configured
        period (a running robot's board, set up by its own software), from LISTEN_PERIODS
        periods of listening. What is heard is kept: the readings that follow read it."""
        pairs = skin_can.Reassembler(max_gap_s=skin_can.pair_gap_s(self.cfg.period_s))
        stamps: list[float] = []
        deadline = time.monotonic() + LISTEN_PERIODS * self.cfg.period_s
        while (left := deadline - time.monotonic()) > 0:
            msg = receive(self.bus, left, self._what)
            if msg is None:
                break
            self._heard.append(msg)
            r = pairs.feed(msg.arbitration_id, msg.data, msg.timestamp, msg.is_extended_id)
            if r is not None and (r.board, r.triangle) == (self.cfg.board, self.cfg.triangle):
                stamps.append(r.timestamp)
        if len(stamps) < STREAMING_READINGS:
            return False
        period = float(np.median(np.diff(stamps)))
        return abs(period - self.cfg.period_s) <= PERIOD_TOLERANCE * self.cfg.period_s

    def _log(self, msg: Any) -> None:
        """Log a received frame; a session's first is preceded by its session marker."""
        if self.logger is None:
            return
        if self._last_ts is None:
            self.logger(marker(SESSION_MARK, msg.timestamp))
        self.logger(msg)
        self._last_ts = msg.timestamp

    def _reading(self, msg: Any) -> skin_can.Reading | None:
        """The reading a frame completes, if it is this fingertip's."""
        r = self.reassembler.feed(msg.arbitration_id, msg.data, msg.timestamp, msg.is_extended_id)
        if r is not None and r.board == self.cfg.board and r.triangle == self.cfg.triangle:
            return r
        return None

    @property
    def _what(self) -> str:
        return f"board {self.cfg.board} triangle {self.cfg.triangle}"

    @property
    def stall_s(self) -> float:
        return self.cfg.stall_s if self.cfg.stall_s is not None else 5 * self.cfg.period_s + 0.1

    def configure(self) -> None:
        import can

        for cid, data in skin_can.board_config_commands(
            self.cfg.board, round(1e3 * self.cfg.period_s), self.cfg.noload
        ):
            self.bus.send(can.Message(arbitration_id=cid, data=data, is_extended_id=False))

    def read_reading(self) -> skin_can.Reading:
        """The next complete reading of this fingertip; a silent bus is an error."""
        deadline = time.monotonic() + self.stall_s
        while True:
            left = deadline - time.monotonic()
            msg = self._receive(max(left, 0.0)) if left > 0 else None
            if msg is None:
                raise RunError(
                    f"CAN bus stalled: no reading from {self._what} for {self.stall_s:.2f} s; "
                    "check the cable, bitrate and that the board transmits (--can-configure)"
                )
            self._log(msg)
            if (r := self._reading(msg)) is not None:
                _refuse_if_faulted(r)
                self._check_range(r)
                return r

    def _check_range(self, r: skin_can.Reading) -> None:
        """The out-of-range rule (OutOfRange): full-scale taxels are counted; a taxel below
        its window refuses the tap unless the rule keeps it."""
        if not r.out_of_range:
            return
        full, below = out_of_range_taxels(r)
        self.saturated_readings += bool(full)
        if not below:
            return
        if self.cfg.out_of_range is OutOfRange.keep:
            self.out_of_range_readings += 1
            return
        raw = ", ".join(str(r.raw[k]) for k in below)
        raise RunError(
            f"{self._what} taxel{'s' if len(below) > 1 else ''} "
            f"{', '.join(map(str, below))} read out of range below the window (raw {raw}): "
            "it cannot sense a press, so the tap was refused; check the taxel and the "
            "board's CDC offset (--can-configure sets the fingertip's own), or keep such "
            "taps with --out-of-range keep, then --resume"
        )

    @property
    def period_s(self) -> float:
        """The board's configured reading period, s."""
        return self.cfg.period_s

    def start_tap(self, rng: object = None) -> None:
        """A tap starts with the press: readings queued before now are dropped (`flush`).
        `rng` is the simulated skin's (sim_skin.py); a real skin has its own noise."""
        del rng
        self.flush()
        self._seen.clear()
        if self.logger is not None and self._last_ts is not None:
            self.logger(marker(TAP_MARK, self._last_ts))  # where the replay's tap begins

    def describe(self) -> dict[str, object]:
        """What a file's provenance records about the skin."""
        c = self.cfg
        return {
            "sensor": "can",
            "board_configured": self.configured,
            "drift_updates": self.drift_updates,
            "can_interface": c.interface,
            "can_channel": c.channel,
            "board": c.board,
            "triangle": c.triangle,
            "baseline": self.baseline.tolist(),
            "can_log": str(c.log) if c.log else None,
            "drift_rate": c.drift_rate,
            "drift_touch_counts": c.drift_touch_counts,
            "out_of_range": c.out_of_range.value,
            "saturated_readings": self.saturated_readings,
            "out_of_range_readings": self.out_of_range_readings,
            "frame_faults": dict(self.reassembler.faults),
        }

    def flush(self) -> None:
        """Drop readings queued before now (a tap starts with the press), logging them;
        with drift compensation on, the unloaded ones update the baseline first."""
        while (msg := self._receive(0.0)) is not None:
            self._log(msg)
            if self.cfg.drift_rate > 0.0 and (r := self._reading(msg)) is not None:
                faulted = r.error_bits or r.out_of_range  # a flag says the value is not a level
                self.track_drift(np.asarray(r.raw, dtype=np.float64), faulted)
        self.reassembler.pending.clear()

    def track_drift(self, raw: np.ndarray, faulted: int = 0) -> bool:
        """Move the baseline toward an unloaded reading's own (255 - raw) by `drift_rate`;
        a loaded or faulted reading (error or out-of-range bits) is left out. Returns
        whether it was used."""
        if (
            faulted
            or skin_can.pressure_from_raw(raw, self.baseline).max() > self.cfg.drift_touch_counts
        ):
            return False
        rate = self.cfg.drift_rate
        self.baseline = (1.0 - rate) * self.baseline + rate * (255.0 - raw)
        self.drift_updates += 1
        return True

    def calibrate(self, n: int = 50) -> np.ndarray:
        """Baseline = mean of 255 - raw at no load, as the robot's skin software does.
        The readings' timestamps check the board's period against the one the files
        record (`check_period`), and a baseline that reads a load is refused: a finger
        pressed at calibration would be taken for no load, blinding the reflex to every
        press."""
        readings = [self.read_reading() for _ in range(n)]
        self.check_period([r.timestamp for r in readings])
        raw = np.array([r.raw for r in readings], dtype=np.float64)
        mean = raw.mean(axis=0)
        loaded = np.flatnonzero(mean < self.cfg.noload - BASELINE_TOLERANCE_COUNTS)
        if loaded.size:
            worst = float(self.cfg.noload - mean.min())
            raise RunError(
                f"{self._what} reads a load at calibration: taxel(s) "
                f"{', '.join(str(int(k)) for k in loaded)} up to {worst:.0f} counts below "
                f"the no-load level {self.cfg.noload}; the finger may be pressed: lift it "
                "clear of the object and start again"
            )
        self.baseline = np.asarray(255.0 - mean)
        return self.baseline

    def check_period(self, timestamps: list[float]) -> None:
        """Refuse a board whose readings come at another period than `cfg.period_s` (the
        sample rate every dataset records) by more than PERIOD_TOLERANCE."""
        steps = np.diff(np.asarray(timestamps, dtype=np.float64))
        if len(steps) < 2:
            return
        got, want = float(np.median(steps)), self.cfg.period_s
        if not abs(got - want) <= PERIOD_TOLERANCE * want:
            raise RunError(
                f"{self._what} sends a reading every "
                f"{1e3 * got:.1f} ms, but the data would record {1 / want:g} Hz "
                f"({1e3 * want:g} ms); set the board's period (--can-configure)"
            )

    def during_press(self, xy: np.ndarray, z_mm: float, press_mm: float) -> np.ndarray | None:
        """The readings that have arrived since the last look, as pressure counts (k, 12),
        or None: the reflex tests them while the press is under way. Nothing is waited
        for but the partner of a frame already read (at most the pairing window, half a
        period), so a look that falls between a reading's two frames does not split it.
        They stay the tap's (the next `pressures` gives them first), so the tap is the
        same readings whether or not they were looked at. The pose is the simulated
        skin's business; a real one reads what it feels. A recorded log (`--can-interface
        log`) is not watched: what had arrived at a moment of the press is not in it (its
        markers say only where each tap began), and its taps are tested as they are read."""
        del xy, z_mm, press_mm
        if isinstance(self.bus, LogBus):
            return None
        new = []
        while True:
            msg = self._receive(0.0)
            if msg is None and (msg := self._partner()) is None:
                break
            self._log(msg)
            if (r := self._reading(msg)) is not None:
                _refuse_if_faulted(r)
                self._check_range(r)
                new.append(skin_can.pressure_from_raw(np.array(r.raw), self.baseline))
        self._seen.extend(new)
        return np.array(new) if new else None

    def _partner(self) -> Any:
        """The frame completing this fingertip's half-read reading, waited for within the
        pairing window from its first frame's stamp; None if no frame waits for one."""
        first = self.reassembler.waiting_since(self.cfg.board, self.cfg.triangle)
        if first is None:
            return None
        left = self.reassembler.max_gap_s - (time.time() - first)
        return self._receive(left) if left > 0 else None

    def pressures(self, n: int | None = None) -> Iterator[np.ndarray]:
        """The next n readings (forever when None) as pressure counts (12,) uint8: first
        those the reflex saw during the press, then as they arrive."""
        for _ in itertools.count() if n is None else range(n):
            if self._seen:
                yield self._seen.pop(0)
                continue
            yield skin_can.pressure_from_raw(np.array(self.read_reading().raw), self.baseline)

    def read_tap(self, n_samples: int = 100) -> np.ndarray:
        """One tap: the next n_samples readings as pressure counts (n_samples, 12) uint8."""
        return np.array(list(self.pressures(n_samples)), dtype=np.uint8)

    def close(self) -> None:
        if self.logger is not None:
            self.logger.stop()
        self.bus.shutdown()


def _refuse_if_faulted(r: skin_can.Reading) -> None:
    """A reading whose board says the triangle does not answer is never a tap: a
    disconnected fingertip would otherwise give silent zero taps."""
    bad = r.error_bits & (skin_can.ERR_NO_ACK | skin_can.ERR_NOT_CONNECTED)
    if bad:
        what = "is not connected" if bad & skin_can.ERR_NOT_CONNECTED else "does not acknowledge"
        raise RunError(
            f"board {r.board} triangle {r.triangle} {what} (error bits 0x{r.error_bits:x}); "
            "the tap was refused: check the fingertip's cable, then --resume"
        )


def out_of_range_taxels(r: skin_can.Reading) -> tuple[list[int], list[int]]:
    """The taxels a reading flags out of range: (at the top of the pressure scale, raw 0:
    pressed past the 8-bit range; below the window, raw above 0: the capacitance under
    the board's CDC offset, so the taxel reads no press whatever it is pressed)."""
    flagged = [k for k in range(skin_can.N_TAXELS) if (r.out_of_range >> k) & 1]
    return [k for k in flagged if r.raw[k] == 0], [k for k in flagged if r.raw[k] != 0]


class VirtualMTB:
    """An emulated MTB board on python-can's in-process `virtual` bus.

    It publishes readings as the real board does (two frames each, raw convention)
    and applies the polling commands it receives. Faults can be injected per reading.
    """

    def __init__(
        self,
        channel: str,
        board: int = skin_can.HAND_BOARD,
        triangle: int = 0,
        noload: int = skin_can.NOLOAD,
    ) -> None:
        import can

        # The readings keep the emulated board's own clock, as a real adapter stamps them.
        self.bus = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
        self.board = board
        self.triangle = triangle
        self.noload = noload
        self.transmitting = True
        self.config: dict[str, bytes] = {}
        self.time = 0.0
        # A baseline that drifts, as a capacitive skin's does over hours: each reading
        # reads this many counts more pressure than the last (0: no drift).
        self.drift_per_reading = 0.0
        self.drift = 0.0
        #: Taxels whose capacitance sits under the CDC offset in every reading (dead taxels).
        self.below_window: set[int] = set()
        #: Called with each publish's readings (each a list of (id, data) frames), for an
        #: adapter that streams them (sensor/slcan_adapter.py).
        self.on_publish: Callable[[list[list[tuple[int, bytes]]]], None] | None = None

    def poll_commands(self) -> None:
        """Apply polling commands sent to this board (SET_BRD_CFG sets the no-load level)."""
        while (msg := self.bus.recv(timeout=0.0)) is not None:
            self.command(msg.arbitration_id, bytes(msg.data))

    def command(self, arbitration_id: int, data: bytes) -> None:
        """Apply one frame from the host, if it is a polling command to this board."""
        if arbitration_id != (skin_can.POLLING << 8) | self.board or not data:
            return
        cmd = data[0]
        self.config[hex(cmd)] = data
        if cmd == skin_can.SET_BRD_CFG and len(data) >= 4:
            self.noload = data[3]
        if cmd == skin_can.SET_TXMODE:
            self.transmitting = True

    def publish(
        self,
        pressure: np.ndarray,
        period_s: float = 0.02,
        drop_frame_b: set[int] | None = None,
        garble: set[int] | None = None,
        stop_after: int | None = None,
        error_bits: int = 0,
        b_first: set[int] | None = None,
        below_window: set[int] | None = None,
    ) -> None:
        """Send readings for pressures (n, 12) in counts; faults by reading index, and
        frame B sent before A for the readings in `b_first` (the board's stack order).
        The taxels in `below_window` read as a capacitance under the CDC offset does:
        raw 255 with their out-of-range bit (the board saturates both ends, 0 and 255)."""
        import can

        self.poll_commands()
        cid = skin_can.skin_id(self.board, self.triangle)
        p = np.asarray(pressure, dtype=np.float64)
        if self.drift_per_reading:
            steps = self.drift + self.drift_per_reading * np.arange(1, len(p) + 1)
            self.drift = float(steps[-1]) if len(p) else self.drift
            p = np.rint(p + steps[:, None])
        raw = self._raw(p, self.below_window | (below_window or set()))
        burst: list[list[tuple[int, bytes]]] = []  # each reading's frames, for on_publish
        for i, r in enumerate(raw):
            if stop_after is not None and i >= stop_after:
                break
            a, b = self._encoded(r, error_bits)
            if garble and i in garble:
                a = bytes([0x13]) + a[1:]
            frames = [a] if drop_frame_b and i in drop_frame_b else [a, b]
            if b_first and i in b_first:
                frames.reverse()
            for data in frames:
                self.bus.send(
                    can.Message(
                        timestamp=self.time, arbitration_id=cid, data=data, is_extended_id=False
                    )
                )
            burst.append([(cid, data) for data in frames])
            self.time += period_s
        if self.on_publish is not None:
            self.on_publish(burst)

    def idle(self, n: int) -> None:
        self.publish(np.zeros((n, skin_can.N_TAXELS)))

    def idle_frames(self) -> list[tuple[int, bytes]]:
        """One no-load reading's frames, (id, data) each, as the board would send it."""
        raw = self._raw(np.zeros((1, skin_can.N_TAXELS)), self.below_window)[0]
        cid = skin_can.skin_id(self.board, self.triangle)
        return [(cid, data) for data in self._encoded(raw, 0)]

    def _raw(self, pressure: np.ndarray, below_window: set[int]) -> np.ndarray:
        """The raw readings (n, 12) for pressures, the taxels `below_window` at 255."""
        raw = skin_can.raw_from_pressure(pressure, self.noload)
        if below_window:
            raw[:, sorted(below_window)] = 255
        return raw

    @staticmethod
    def _encoded(raw: np.ndarray, error_bits: int) -> tuple[bytes, bytes]:
        """A reading's two frames, the taxels the board saturated (0, 255) flagged out of
        range."""
        oor = sum(1 << k for k, v in enumerate(raw) if v in (0, 255))
        return skin_can.encode_reading(raw, oor, error_bits)

    def close(self) -> None:
        self.bus.shutdown()
