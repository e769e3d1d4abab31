"""Decode a CAN log of skin frames (any python-can format) into readings, to HDF5.

Format 'skin-readings' version 1: datasets `readings` (n, 12) uint8 in the raw
convention, `timestamps` (n,) float64 s, `board`, `triangle` (n,) int64,
`out_of_range` (n, 12) bool, `error_bits` (n,) int64; root attributes count the
frames that could not be assembled.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tactcli.errors import FormatError, UsageError
from tactcli.formats.common import atomic_h5, provenance_attrs
from tactcli.sensor import skin_can

FORMAT = "skin-readings"
VERSION = 1


@dataclass
class Decoded:
    readings: np.ndarray
    timestamps: np.ndarray
    board: np.ndarray
    triangle: np.ndarray
    out_of_range: np.ndarray
    error_bits: np.ndarray
    faults: dict[str, int]


def _readers() -> dict[str, tuple[Any, str]]:
    """python-can's reader per log suffix, and the mode its file is opened in."""
    import can

    return {
        ".asc": (can.ASCReader, "r"),
        ".blf": (can.BLFReader, "rb"),
        ".csv": (can.CSVReader, "r"),
        ".log": (can.CanutilsLogReader, "r"),
        ".trc": (can.TRCReader, "r"),
    }


def _messages(p: Path) -> Iterator[Any]:
    """The log's messages; any failure of python-can's parsers (a damaged or truncated
    .blf, a garbled .asc) becomes one FormatError naming the file. The file is opened
    here, so it is closed whatever the parser does."""
    readers = _readers()
    suffix = p.suffix.lower()
    if suffix not in readers:
        raise UsageError(
            f"{p}: unknown CAN log format {suffix or '(no suffix)'}; give a python-can log "
            f"({', '.join(readers)})"
        )
    reader_type, mode = readers[suffix]
    try:
        with open(p, mode) as fh:
            yield from reader_type(file=fh)
    except Exception as e:  # python-can's readers raise their own, zlib's and struct's errors
        why = " ".join(str(e).split())[:120] or type(e).__name__
        raise FormatError(
            f"cannot read the CAN log {p} ({type(e).__name__}: {why}); give an undamaged "
            f"python-can log ({', '.join(readers)})"
        ) from e


class _Count(logging.Handler):
    """Counts what python-can's log readers warn about (a damaged BLF container they
    skip, say), so a decode reports it as a fault instead of printing lines."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.n = 0

    def emit(self, record: logging.LogRecord) -> None:
        self.n += 1


@contextlib.contextmanager
def _counting_reader_warnings() -> Iterator[_Count]:
    log = logging.getLogger("can")
    handler, propagate = _Count(), log.propagate
    log.addHandler(handler)
    log.propagate = False
    try:
        yield handler
    finally:
        log.removeHandler(handler)
        log.propagate = propagate


def decode_log(path: str | Path) -> Decoded:
    p = Path(path)
    if not p.exists():
        raise UsageError(f"{p} does not exist; give a CAN log ({', '.join(_readers())})")
    if p.is_dir():
        raise UsageError(f"{p} is a folder; give a CAN log ({', '.join(_readers())})")
    if not p.is_file():  # a FIFO would block the read forever
        raise UsageError(
            f"{p} is not a regular file (a pipe or a device); give a CAN log "
            f"({', '.join(_readers())})"
        )
    rs = skin_can.Reassembler()
    out: list[skin_can.Reading] = []
    frames = 0
    with _counting_reader_warnings() as warned:
        for msg in _messages(p):
            frames += 1
            if msg.is_error_frame or msg.is_remote_frame:
                continue
            r = rs.feed(msg.arbitration_id, msg.data, msg.timestamp, msg.is_extended_id)
            if r is not None:
                out.append(r)
    rs.finish()  # frames left waiting at the end of the log never found their partner
    if warned.n:
        rs.faults["reader_warnings"] = warned.n  # parts of the log the reader skipped
    if not out:
        raise FormatError(
            f"{p} holds no skin readings ({frames} CAN frames, none a complete skin "
            "reading); give a log recorded on the skin's bus"
        )
    n = len(out)
    return Decoded(
        readings=np.array([r.raw for r in out], dtype=np.uint8).reshape(n, skin_can.N_TAXELS),
        timestamps=np.array([r.timestamp for r in out], dtype=np.float64),
        board=np.array([r.board for r in out], dtype=np.int64),
        triangle=np.array([r.triangle for r in out], dtype=np.int64),
        out_of_range=np.array([r.out_of_range_mask() for r in out], dtype=bool).reshape(
            n, skin_can.N_TAXELS
        ),
        error_bits=np.array([r.error_bits for r in out], dtype=np.int64),
        faults=dict(rs.faults),
    )


def write(path: str | Path, d: Decoded, source: Path) -> None:
    with atomic_h5(path) as f:
        f.attrs["tactcli_format"] = FORMAT
        f.attrs["format_version"] = VERSION
        for k, v in provenance_attrs({}, {"log": source}).items():
            f.attrs[k] = v
        for k, v in d.faults.items():
            f.attrs[f"faults_{k}"] = v
        f.attrs["convention"] = "raw MTB values: fall from the no-load level as pressure rises"
        for name in ("readings", "timestamps", "board", "triangle", "out_of_range", "error_bits"):
            f.create_dataset(name, data=getattr(d, name))
        f["timestamps"].attrs["units"] = "s"
        f["readings"].attrs["units"] = "counts (raw: fall from the no-load level)"
