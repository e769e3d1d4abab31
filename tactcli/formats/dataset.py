"""Format 'dataset' version 1: a grid of taps with their poses and classes.

Written by `tactcli collect`, read by `train`, `evaluate` and `explore --replay`.
The writer appends a block of taps at a time and flushes, so an interrupted
collection leaves a readable file of committed taps that `--resume` continues; the
run's journal (formats/journal.py) holds them too, for a file a kill tore.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from tactcli.errors import FormatError
from tactcli.formats.common import (
    attr_float,
    attr_str,
    open_h5,
    read_array,
    write_attrs,
)
from tactcli.formats.journal import Head

FORMAT = "dataset"
VERSION = 1


@dataclass
class Dataset:
    """A tapping grid in memory. `taps` is (n_taps, n_samples, n_taxels)."""

    taps: np.ndarray
    angle_deg: np.ndarray
    position_mm: np.ndarray
    angle_class: np.ndarray
    position_class: np.ndarray
    class_angle_deg: np.ndarray
    class_position_mm: np.ndarray
    sample_rate_hz: float = 50.0
    sensor: str = "unknown"
    source: str = "unknown"
    attrs: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None

    @property
    def n_angles(self) -> int:
        return len(self.class_angle_deg)

    @property
    def n_positions(self) -> int:
        return len(self.class_position_mm)

    @property
    def n_classes(self) -> int:
        return self.n_angles * self.n_positions

    @property
    def class_index(self) -> np.ndarray:
        """Flat class index of each tap: angle_class * n_positions + position_class."""
        return np.asarray(self.angle_class * self.n_positions + self.position_class)

    def taps_by_class(self) -> tuple[np.ndarray, np.ndarray]:
        """(order, starts): tap indices sorted by class and each class's start in `order`."""
        idx = self.class_index
        order = np.argsort(idx, kind="stable")
        starts = np.searchsorted(idx[order], np.arange(self.n_classes + 1))
        return order, starts


def read(path: str | Path, *, partial_ok: bool = False) -> Dataset:
    """Read and validate a dataset file; errors name the field at fault. An unfinished
    collect (`complete` False) is refused unless `partial_ok`."""
    with open_h5(path, FORMAT, VERSION) as f:
        taps = read_array(f, "taps", ndim=3, kind="uif")
        n = taps.shape[0]
        if n == 0:
            raise FormatError(f"{Path(path).name}: 'taps' holds no taps")
        angle_deg = read_array(f, "angle_deg", ndim=1, kind="if", shape=(n,))
        position_mm = read_array(f, "position_mm", ndim=1, kind="if", shape=(n,))
        angle_class = read_array(f, "angle_class", ndim=1, kind="iu", shape=(n,)).astype(np.int64)
        position_class = read_array(f, "position_class", ndim=1, kind="iu", shape=(n,)).astype(
            np.int64
        )
        class_angle = read_array(f, "classes/angle_deg", ndim=1, kind="if").astype(np.float64)
        class_pos = read_array(f, "classes/position_mm", ndim=1, kind="if").astype(np.float64)
        for name, cls, limit in (
            ("angle_class", angle_class, len(class_angle)),
            ("position_class", position_class, len(class_pos)),
        ):
            if cls.min() < 0 or cls.max() >= limit:
                raise FormatError(
                    f"{Path(path).name}: '{name}' has values outside 0..{limit - 1} "
                    f"(the number of class centres in classes/)"
                )
        if taps.dtype.kind == "f" and not np.all(np.isfinite(taps)):
            raise FormatError(f"{Path(path).name}: 'taps' holds NaN or infinite values")
        _check_taps(Path(path).name, taps, f)
        for name, centres in (("angle_deg", class_angle), ("position_mm", class_pos)):
            if len(centres) > 1 and not np.all(np.diff(centres) > 0):
                raise FormatError(
                    f"{Path(path).name}: 'classes/{name}' is not strictly increasing; class "
                    "centres run from the lowest to the highest (write them sorted)"
                )
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        if not partial_ok and not bool(attrs.get("complete", True)):
            raise FormatError(
                f"{Path(path).name}: an unfinished collect (complete = False); finish it "
                "with `tactcli collect --resume`, or use the finished file"
            )
        return Dataset(
            taps=taps,
            angle_deg=angle_deg.astype(np.float64),
            position_mm=position_mm.astype(np.float64),
            angle_class=angle_class,
            position_class=position_class,
            class_angle_deg=class_angle,
            class_position_mm=class_pos,
            sample_rate_hz=attr_float(f, "sample_rate_hz"),
            sensor=attr_str(f, "sensor"),
            source=attr_str(f, "source"),
            attrs=attrs,
            path=Path(path),
        )


#: The largest reading a tap may hold: a 32-bit converter's full scale. Beyond it the
#: histogram's bins (eq. 1), spread over the data's range, would hold every real reading
#: in one bin.
MAX_READING = float(2**32)


def _check_taps(src: str, taps: np.ndarray, f: h5py.File) -> None:
    """Readings are loads (0 = no load) within a converter's range, one a taxel the file's
    geometry (`taxels/`) lists."""
    if taps.dtype.kind != "u":
        lo, hi = float(taps.min()), float(taps.max())
        if lo < 0:
            raise FormatError(
                f"{src}: 'taps' holds negative readings (lowest {lo:.4g}); taps are loads with "
                "0 = no load: subtract the no-load baseline and clip at 0"
            )
        if hi > MAX_READING:
            raise FormatError(
                f"{src}: 'taps' holds a reading of {hi:.4g}, past a 32-bit converter's "
                f"{MAX_READING:.4g}; check the file's units"
            )
    geometry = f.get("taxels/position_mm")
    if (
        isinstance(geometry, h5py.Dataset)
        and geometry.ndim >= 1
        and geometry.shape[0] != taps.shape[2]
    ):
        raise FormatError(
            f"{src}: 'taps' has {taps.shape[2]} taxels but 'taxels/position_mm' lists "
            f"{geometry.shape[0]}; one of the two is damaged"
        )


def write(path: str | Path, ds: Dataset) -> None:
    """Write a whole dataset at once (tests, conversions); use DatasetWriter for collection."""
    from tactcli.formats.common import atomic_h5

    with atomic_h5(path) as f:
        _create(
            f,
            ds.taps.shape[1],
            ds.taps.shape[2],
            ds.class_angle_deg,
            ds.class_position_mm,
            {
                "sample_rate_hz": ds.sample_rate_hz,
                "sensor": ds.sensor,
                "source": ds.source,
                **ds.attrs,
            },
            len(ds.taps),
        )
        _append(f, ds.taps, ds.angle_deg, ds.position_mm, ds.angle_class, ds.position_class)
        f.attrs["complete"] = True


_UNITS = {
    "taps": (
        "counts",
        "8-bit taxel pressure, 0 = no load, rises with pressure; axes (tap, sample, taxel)",
    ),
    "angle_deg": (
        "deg",
        "edge angle at the tap: direction of the edge tangent, "
        "counter-clockwise from +x, object on the left",
    ),
    "position_mm": (
        "mm",
        "signed distance of the fingertip centre from the edge along the "
        "outward normal: negative over the object, positive off it",
    ),
    "angle_class": ("", "index into classes/angle_deg"),
    "position_class": ("", "index into classes/position_mm"),
}


def _create(
    f: h5py.File,
    n_samples: int,
    n_taxels: int,
    class_angle: np.ndarray,
    class_pos: np.ndarray,
    attrs: dict[str, Any],
    chunk_taps: int,
) -> None:
    f.attrs["tactcli_format"] = FORMAT
    f.attrs["format_version"] = VERSION
    write_attrs(f, attrs)
    f.attrs["complete"] = False
    chunk = max(1, min(chunk_taps, 256))
    f.create_dataset(
        "taps",
        shape=(0, n_samples, n_taxels),
        maxshape=(None, n_samples, n_taxels),
        dtype=np.uint8,
        chunks=(chunk, n_samples, n_taxels),
        compression="gzip",
        compression_opts=4,
        shuffle=True,
    )
    for name, dtype in (
        ("angle_deg", np.float64),
        ("position_mm", np.float64),
        ("angle_class", np.int64),
        ("position_class", np.int64),
    ):
        f.create_dataset(
            name,
            shape=(0,),
            maxshape=(None,),
            dtype=dtype,
            chunks=(max(chunk, 64),),
            compression="gzip",
        )
    for name, (unit, desc) in _UNITS.items():
        f[name].attrs["units"] = unit
        f[name].attrs["description"] = desc
    g = f.create_group("classes")
    g.create_dataset("angle_deg", data=np.asarray(class_angle, dtype=np.float64))
    g.create_dataset("position_mm", data=np.asarray(class_pos, dtype=np.float64))
    g["angle_deg"].attrs["units"] = "deg"
    g["position_mm"].attrs["units"] = "mm"


#: The datasets a collection run appends to, tap by tap.
APPENDED = ("taps", "angle_deg", "position_mm", "angle_class", "position_class")
#: Root attributes that count a run's progress (set afresh by a writer).
_PROGRESS = ("rows_complete", "taps_complete", "complete")


def _append(
    f: h5py.File,
    taps: np.ndarray,
    angle: np.ndarray,
    pos: np.ndarray,
    aclass: np.ndarray,
    pclass: np.ndarray,
) -> None:
    n0 = f["taps"].shape[0]
    n1 = n0 + len(taps)
    for name, data in zip(APPENDED, (taps, angle, pos, aclass, pclass), strict=True):
        ds = f[name]
        ds.resize(n1, axis=0)
        ds[n0:n1] = data


def _taps_complete(f: h5py.File, taps_per_row: int) -> int:
    """Taps committed (flushed with their flag); a file written before tap-level commits
    counts whole rows."""
    if "taps_complete" in f.attrs:
        return int(f.attrs["taps_complete"])
    return int(f.attrs.get("rows_complete", 0)) * taps_per_row


def _readable_prefix(f: h5py.File, n: int) -> int:
    """How many of the first `n` taps every appended dataset can still be read for."""
    good = n
    for name in APPENDED:
        d = f[name]
        step = d.chunks[0] if d.chunks else max(n, 1)
        k = 0
        while k < min(good, d.shape[0]):
            stop = min(k + step, good)
            try:
                d[k:stop]
            except (OSError, RuntimeError, ValueError):  # a chunk torn by a kill
                break
            k = stop
        good = min(good, k)
    return good


def recover(path: str | Path, taps_per_row: int) -> int:
    """Make an interrupted run's file appendable again and return the taps it keeps.

    HDF5 is not crash-safe: a kill -9 in the middle of a write can leave the chunk being
    written unreadable, and the next append (which reads that chunk back) would fail.
    Then the committed taps that still read back are copied into a fresh file, so a
    resume re-taps from there (taps are keyed by their index: the result is the same).
    """
    p = Path(path)
    tmp = p.with_name(p.name + ".recovering")
    try:
        with h5py.File(p, "r") as f:
            n = min(_taps_complete(f, taps_per_row), *(f[name].shape[0] for name in APPENDED))
            k = _readable_prefix(f, n)
            if k == n:
                return int(n)
            arrays = tuple(f[name][:k] for name in APPENDED)
            _write_fresh(tmp, head_of(f, taps_per_row), arrays, f.get("taxels"))
    except (OSError, KeyError) as e:
        tmp.unlink(missing_ok=True)
        raise FormatError(
            f"{p} was damaged beyond reading when its run stopped; start again with --force"
        ) from e
    os.replace(tmp, p)
    return k


def head_of(f: h5py.File, taps_per_row: int) -> Head:
    """What a journal keeps of a run's file besides its taps (`formats.journal`)."""
    shape = f["taps"].shape
    return Head(
        n_samples=int(shape[1]),
        n_taxels=int(shape[2]),
        taps_per_row=taps_per_row,
        class_angle_deg=f["classes/angle_deg"][()],
        class_position_mm=f["classes/position_mm"][()],
        attrs={a: f.attrs[a] for a in f.attrs if a not in _PROGRESS},
    )


def rebuild(path: str | Path, head: Head, arrays: tuple[np.ndarray, ...]) -> None:
    """Write an interrupted run's file afresh from its journal: the head and the taps
    committed, put in place atomically (the taxels group is the caller's)."""
    p = Path(path)
    tmp = p.with_name(p.name + ".rebuilding")
    _write_fresh(tmp, head, arrays)
    os.replace(tmp, p)


def _write_fresh(
    path: Path, head: Head, arrays: tuple[np.ndarray, ...], taxels: h5py.Group | None = None
) -> None:
    """A run's file from scratch: the head, the taps committed and, when given, a copy
    of the taxels group whole (datasets, units, attributes)."""
    w = DatasetWriter.create(
        path,
        n_samples=head.n_samples,
        n_taxels=head.n_taxels,
        class_angle_deg=head.class_angle_deg,
        class_position_mm=head.class_position_mm,
        attrs=head.attrs,
        taps_per_row=head.taps_per_row,
    )
    try:
        if len(arrays[0]):
            w.append(*arrays)
        if taxels is not None:
            taxels.file.copy(taxels, w.f)
    finally:
        w.close()


class DatasetWriter:
    """Appends taps to a dataset file in blocks (a whole row on the simulator, one tap on
    hardware), flushing after each so a fault loses at most the block in flight."""

    def __init__(self, f: h5py.File, taps_per_row: int) -> None:
        self.f = f
        self.taps_per_row = taps_per_row

    @classmethod
    def create(
        cls,
        path: str | Path,
        *,
        n_samples: int,
        n_taxels: int,
        class_angle_deg: np.ndarray,
        class_position_mm: np.ndarray,
        attrs: dict[str, Any],
        taps_per_row: int,
    ) -> DatasetWriter:
        f = h5py.File(path, "w")
        _create(f, n_samples, n_taxels, class_angle_deg, class_position_mm, attrs, taps_per_row)
        f.attrs["rows_complete"] = 0
        f.attrs["taps_complete"] = 0
        f.flush()
        return cls(f, taps_per_row)

    @classmethod
    def reopen(cls, path: str | Path, taps_per_row: int) -> DatasetWriter:
        return cls(h5py.File(path, "a"), taps_per_row)

    @property
    def rows_complete(self) -> int:
        return int(self.f.attrs.get("rows_complete", 0))

    @property
    def taps_complete(self) -> int:
        return _taps_complete(self.f, self.taps_per_row)

    @property
    def n_taps(self) -> int:
        return int(self.f["taps"].shape[0])

    def committed(self) -> tuple[np.ndarray, ...]:
        """The committed taps and their fields, in the order `append` takes them."""
        n = self.taps_complete
        return tuple(self.f[name][:n] for name in APPENDED)

    def truncate(self, n_taps: int) -> None:
        """Drop taps past `n_taps` (a row interrupted between resize and flag)."""
        for name in APPENDED:
            self.f[name].resize(n_taps, axis=0)

    def append(
        self,
        taps: np.ndarray,
        angle_deg: np.ndarray,
        position_mm: np.ndarray,
        angle_class: np.ndarray,
        position_class: np.ndarray,
    ) -> None:
        """Commit a block of taps: data first, then the flags that count it."""
        _append(self.f, taps, angle_deg, position_mm, angle_class, position_class)
        done = self.taps_complete + len(taps)
        self.f.attrs["taps_complete"] = done
        self.f.attrs["rows_complete"] = done // self.taps_per_row
        self.f.flush()

    def finish(self, attrs: dict[str, Any]) -> None:
        write_attrs(self.f, attrs)
        self.f.attrs["complete"] = True
        self.f.flush()

    def close(self) -> None:
        if self.f.id.valid:
            self.f.close()
