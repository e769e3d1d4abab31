"""The iCub skin CAN protocol of the MTB boards, as pure functions and a reassembler.

Facts (project hardware notes, from the robotology firmware sources):
- Periodic skin data: standard 11-bit ID `(class << 8) | (board << 4) | triangle`,
  class 0x4 (PERIODIC_SKIN). Hand boards sit at address 14, so fingertips arrive as
  0x4E0 + t, t = 0..4 for index, middle, ring, little, thumb.
- One 12-taxel reading is two 8-byte frames: A = [0x40, t0..t6] and
  B = [0xC0, t7..t11, oor_hi, oor_lo_err]; the 12-bit out-of-range mask is
  (oor_hi << 4) | (oor_lo_err >> 4) and the low nibble holds error bits (bit 0 no
  ack, bit 1 not connected). The two diagnostics bytes are there only when B has 8 bytes.
- Raw values fall from the no-load level (about 240) as pressure rises; host
  software reports pressure as 255 - raw - baseline.
- Polling commands to a board use ID 0x200 | board: SET_BRD_CFG 0x4D
  [0x4D, skin_type, period_ms, noload], SET_TRIANG_CFG 0x50 [0x50, t_start, t_end,
  shift, enabled, cdc_offset_lo, cdc_offset_hi], SET_TXMODE 0x07 [0x07, 0] to start.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

PERIODIC_SKIN = 0x4
LEGACY_SKIN = 0x3
POLLING = 0x2
HAND_BOARD = 14
N_TAXELS = 12
FRAME_A = 0x40
FRAME_B = 0xC0
SET_BRD_CFG = 0x4D
SET_TRIANG_CFG = 0x50
SET_TXMODE = 0x07
NOLOAD = 0xF0
ERR_NO_ACK = 0x1
ERR_NOT_CONNECTED = 0x2


class ProtocolError(ValueError):
    """A frame that is not valid skin data."""


def skin_id(board: int, triangle: int, klass: int = PERIODIC_SKIN) -> int:
    if not (0 <= board < 16 and 0 <= triangle < 16):
        raise ValueError("board and triangle are 4-bit addresses (0-15)")
    return (klass << 8) | (board << 4) | triangle


def split_id(arbitration_id: int) -> tuple[int, int, int]:
    """(class, board, triangle) of a standard 11-bit skin ID."""
    return (arbitration_id >> 8) & 0x7, (arbitration_id >> 4) & 0xF, arbitration_id & 0xF


def encode_reading(
    raw: Iterable[int], out_of_range: int = 0, error_bits: int = 0, diagnostics: bool = True
) -> tuple[bytes, bytes]:
    """The two frames' data of one 12-taxel reading (raw convention)."""
    r = [int(v) for v in raw]
    if len(r) != N_TAXELS or any(not 0 <= v <= 255 for v in r):
        raise ValueError("a reading is 12 raw values in 0..255")
    a = bytes([FRAME_A, *r[:7]])
    b = bytes([FRAME_B, *r[7:]])
    if diagnostics:
        b += bytes([(out_of_range >> 4) & 0xFF, ((out_of_range & 0xF) << 4) | (error_bits & 0xF)])
    return a, b


@dataclass(frozen=True)
class Reading:
    """One reassembled 12-taxel reading of one (board, triangle)."""

    timestamp: float
    board: int
    triangle: int
    raw: tuple[int, ...]  # 12 values, raw convention (falls with pressure)
    out_of_range: int = 0  # 12-bit mask
    error_bits: int = 0

    def out_of_range_mask(self) -> np.ndarray:
        return np.array([(self.out_of_range >> k) & 1 == 1 for k in range(N_TAXELS)])


#: Frames A and B of one reading leave the board back to back, and the next period's a
#: whole period later (20 ms at 50 Hz); partners are paired within half the period (s),
#: the midpoint. An adapter that stamps frames as the host reads them (slcan) spreads a
#: reading's two by the host's delay between reads: several ms on a loaded machine.
MAX_PAIR_GAP_S = 0.010


def pair_gap_s(period_s: float) -> float:
    """The pairing window for a board sending a reading every `period_s`: half of it."""
    return 0.5 * period_s


@dataclass
class Reassembler:
    """Pairs frames A and B per (class, board, triangle), in either order (the MTB's
    transmit buffer is a stack, so B can leave first), consecutive for their key and
    within `max_gap_s` (half the period) of each other: two frames from different
    periods never make a reading when the host keeps up, and a legacy
    frame never completes a periodic one. Never emits half a reading.

    Faults are counted, not raised: a frame whose partner never came (a B without its A,
    an A without its B), frames of the wrong length or header.
    """

    classes: tuple[int, ...] = (PERIODIC_SKIN, LEGACY_SKIN)
    max_gap_s: float = MAX_PAIR_GAP_S
    pending: dict[tuple[int, int, int], tuple[float, bytes]] = field(default_factory=dict)
    faults: dict[str, int] = field(
        default_factory=lambda: {"garbled": 0, "missing_frame_a": 0, "missing_frame_b": 0}
    )

    def feed(
        self,
        arbitration_id: int,
        data: bytes | bytearray,
        timestamp: float,
        is_extended_id: bool = False,
    ) -> Reading | None:
        if is_extended_id:
            return None
        klass, board, tri = split_id(arbitration_id)
        if klass not in self.classes:
            return None  # not skin data (polling replies, other boards' traffic)
        key = (klass, board, tri)
        data = bytes(data)
        if not data or data[0] not in (FRAME_A, FRAME_B):
            self.faults["garbled"] += 1
            return None
        if len(data) != 8 and not (data[0] == FRAME_B and len(data) == 6):
            self.faults["garbled"] += 1
            if data[0] == FRAME_B:
                self.pending.pop(key, None)
            return None
        first = self.pending.pop(key, None)
        if first is not None:
            ts, other = first
            if other[0] != data[0] and abs(timestamp - ts) <= self.max_gap_s:
                a, b = (other, data) if other[0] == FRAME_A else (data, other)
                return _reading(ts if other[0] == FRAME_A else timestamp, board, tri, a, b)
            # the earlier frame's partner never came
            self.faults["missing_frame_b" if other[0] == FRAME_A else "missing_frame_a"] += 1
        self.pending[key] = (timestamp, data)
        return None

    def waiting_since(self, board: int, triangle: int) -> float | None:
        """The stamp of the latest frame of (board, triangle) still waiting for its
        partner, or None."""
        stamps = [ts for (_, b, t), (ts, _) in self.pending.items() if (b, t) == (board, triangle)]
        return max(stamps) if stamps else None

    def finish(self) -> None:
        """The end of the stream: a frame still waiting for its partner counts as a fault."""
        for _, data in self.pending.values():
            self.faults["missing_frame_b" if data[0] == FRAME_A else "missing_frame_a"] += 1
        self.pending.clear()


def _reading(ts: float, board: int, tri: int, a: bytes, b: bytes) -> Reading:
    """The reading frames A and B carry (B's diagnostics bytes only when it has 8)."""
    raw = tuple(a[1:8]) + tuple(b[1:6])
    oor = err = 0
    if len(b) == 8:
        oor = (b[6] << 4) | (b[7] >> 4)
        err = b[7] & 0xF
    return Reading(ts, board, tri, raw, oor, err)


def pressure_from_raw(raw: np.ndarray, baseline: np.ndarray) -> np.ndarray:
    """Host convention: 255 - raw - baseline, clipped to 0..255 (0 = no load)."""
    p = 255.0 - np.asarray(raw, dtype=np.float64) - np.asarray(baseline, dtype=np.float64)
    return np.asarray(np.clip(np.rint(p), 0, 255).astype(np.uint8))


def raw_from_pressure(pressure: np.ndarray, noload: int = NOLOAD) -> np.ndarray:
    """The MTB's raw output for a pressure in counts: the value falls from no-load."""
    return np.asarray(
        np.clip(noload - np.asarray(pressure, dtype=np.int64), 0, 255).astype(np.uint8)
    )


def board_config_commands(
    board: int,
    period_ms: int = 20,
    noload: int = NOLOAD,
    triangles: tuple[int, int] = (0, 4),
    shift: int = 0,
    cdc_offset: int = 0x2000,
) -> list[tuple[int, bytes]]:
    """The polling commands that set up a board and start transmission: (ID, data) pairs.
    The defaults are the iCub fingertip's own set-up (no shift, CDC offset 0x2000), four
    times as sensitive as a shift of 2."""
    cid = (POLLING << 8) | board
    return [
        (cid, bytes([SET_BRD_CFG, 1, period_ms, noload])),  # skin type 1: palm/fingertip
        (
            cid,
            bytes(
                [
                    SET_TRIANG_CFG,
                    triangles[0],
                    triangles[1],
                    shift,
                    1,
                    cdc_offset & 0xFF,
                    (cdc_offset >> 8) & 0xFF,
                ]
            ),
        ),
        (cid, bytes([SET_TXMODE, 0])),
    ]
