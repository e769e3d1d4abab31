"""A collection run's journal: every committed block of taps, crash-safe, beside OUT.partial.

HDF5 is not crash-safe: a kill -9 in the middle of a write can tear the file's own
metadata, and the `.partial` it leaves cannot be opened. The journal is an append-only
file of checksummed records (a head with what the file needs, then one record per
committed block), synced before the block counts as committed. A kill can only cut
its last record short, which reads as absent; so a resume always finds every committed
tap, in the `.partial` or, when that is beyond reading, here (`collect.run` rebuilds the
file from it).
"""

from __future__ import annotations

import json
import os
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

MAGIC = b"TCJ1"
#: Each record: payload length, CRC-32 of the payload, then the payload.
_RECORD = struct.Struct("<QI")
#: A block record's payload starts with its first tap's index and its tap count.
_BLOCK = struct.Struct("<qq")
#: The fields of a block after the taps: (name, dtype) in the dataset's order.
_FIELDS = (
    ("angle_deg", np.float64),
    ("position_mm", np.float64),
    ("angle_class", np.int64),
    ("position_class", np.int64),
)


def journal_path(out: Path) -> Path:
    return out.with_name(out.name + ".journal")


def _plain(value: Any) -> Any:
    """An attribute value as JSON holds it (numpy scalars made plain, arrays tagged)."""
    if isinstance(value, np.ndarray):
        return {"array": value.tolist(), "dtype": value.dtype.str}
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, bytes):
        return value.decode()
    return value


def _restored(value: Any) -> Any:
    """An attribute value back from `_plain`."""
    if isinstance(value, dict) and set(value) == {"array", "dtype"}:
        return np.asarray(value["array"], dtype=np.dtype(value["dtype"]))
    return value


@dataclass
class Head:
    """What a rebuilt `.partial` needs besides the taps."""

    n_samples: int
    n_taxels: int
    taps_per_row: int
    class_angle_deg: np.ndarray
    class_position_mm: np.ndarray
    attrs: dict[str, Any]

    def to_bytes(self) -> bytes:
        doc = {
            "n_samples": self.n_samples,
            "n_taxels": self.n_taxels,
            "taps_per_row": self.taps_per_row,
            "class_angle_deg": np.asarray(self.class_angle_deg, dtype=np.float64).tolist(),
            "class_position_mm": np.asarray(self.class_position_mm, dtype=np.float64).tolist(),
            "attrs": {k: _plain(v) for k, v in self.attrs.items()},
        }
        return json.dumps(doc).encode()

    @classmethod
    def from_bytes(cls, data: bytes) -> Head:
        doc = json.loads(data.decode())
        return cls(
            int(doc["n_samples"]),
            int(doc["n_taxels"]),
            int(doc["taps_per_row"]),
            np.asarray(doc["class_angle_deg"], dtype=np.float64),
            np.asarray(doc["class_position_mm"], dtype=np.float64),
            {k: _restored(v) for k, v in doc["attrs"].items()},
        )


@dataclass
class Contents:
    """A journal as read back: its head and the committed taps, in order."""

    head: Head
    arrays: tuple[np.ndarray, ...]  # taps, angle_deg, position_mm, angle_class, position_class

    @property
    def n_taps(self) -> int:
        return int(self.arrays[0].shape[0])


def _record(payload: bytes) -> bytes:
    return _RECORD.pack(len(payload), zlib.crc32(payload)) + payload


def _write_synced(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]
    os.fsync(fd)


class Journal:
    """Appends committed blocks; `create` starts a run's journal, `rewrite` a resumed one's."""

    def __init__(self, path: Path, fd: int, head: Head) -> None:
        self.path, self._fd, self.head = path, fd, head

    @classmethod
    def create(cls, path: Path, head: Head) -> Journal:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        _write_synced(fd, MAGIC + _record(head.to_bytes()))
        return cls(path, fd, head)

    @classmethod
    def rewrite(cls, path: Path, head: Head, arrays: tuple[np.ndarray, ...]) -> Journal:
        """A journal holding `head` and the taps so far as one block, put in place
        atomically (a resume starts each run's journal afresh from what it kept)."""
        tmp = path.with_name(path.name + ".new")
        j = cls.create(tmp, head)
        if len(arrays[0]):
            j.append(0, arrays)
        os.replace(tmp, path)
        j.path = path
        return j

    def append(self, first: int, arrays: tuple[np.ndarray, ...]) -> None:
        """Commit one block (taps, then the fields in the dataset's order), synced."""
        taps = np.ascontiguousarray(arrays[0], dtype=np.uint8)
        parts = [_BLOCK.pack(first, taps.shape[0]), taps.tobytes()]
        for (_, dtype), values in zip(_FIELDS, arrays[1:], strict=True):
            parts.append(np.ascontiguousarray(values, dtype=dtype).tobytes())
        _write_synced(self._fd, _record(b"".join(parts)))

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


def read(path: Path) -> Contents | None:
    """The journal's head and every whole block from tap 0 on; None without a whole head.
    A record cut short or failing its checksum ends the journal (a kill mid-append)."""
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        return None
    if not data.startswith(MAGIC):
        return None
    pos = len(MAGIC)
    records: list[bytes] = []
    while pos + _RECORD.size <= len(data):
        size, crc = _RECORD.unpack_from(data, pos)
        start, stop = pos + _RECORD.size, pos + _RECORD.size + size
        if stop > len(data) or zlib.crc32(data[start:stop]) != crc:
            break
        records.append(data[start:stop])
        pos = stop
    if not records:
        return None
    head = Head.from_bytes(records[0])
    per_tap = head.n_samples * head.n_taxels
    blocks: list[tuple[np.ndarray, ...]] = []
    expected = 0
    for payload in records[1:]:
        first, n = _BLOCK.unpack_from(payload, 0)
        if first != expected:
            break  # not contiguous from tap 0: stop at the last block that is
        off = _BLOCK.size
        taps = np.frombuffer(payload, np.uint8, n * per_tap, off)
        off += n * per_tap
        fields: list[np.ndarray] = []
        for _, dtype in _FIELDS:
            fields.append(np.frombuffer(payload, dtype, n, off))
            off += n * np.dtype(dtype).itemsize
        blocks.append((taps.reshape(n, head.n_samples, head.n_taxels), *fields))
        expected += n
    empty: list[np.ndarray] = [np.zeros((0, head.n_samples, head.n_taxels), np.uint8)]
    empty += [np.zeros(0, dtype) for _, dtype in _FIELDS]
    arrays = tuple(np.concatenate([b[i] for b in blocks]) if blocks else empty[i] for i in range(5))
    return Contents(head, arrays)
