"""The collection journal: every committed tap survives a kill -9, whatever it does to
the HDF5 `.partial`, and a record cut short by the kill reads as absent."""

from __future__ import annotations

import os
from pathlib import Path

import h5py
import numpy as np
from typer.testing import CliRunner

from tactcli.cli import app
from tactcli.collect.run import CollectConfig, partial_path, run
from tactcli.formats import dataset, journal

from .conftest import SMALL_GRID, SMALL_GRID_ARGS

runner = CliRunner()
GRID_ARGS = SMALL_GRID_ARGS


def _head() -> journal.Head:
    return journal.Head(
        2, 3, 4, np.array([0.0, 5.0]), np.array([-1.0, 1.0]), {"seed": 7, "v": np.arange(3)}
    )


def _block(first: int, n: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(first)
    return (
        rng.integers(0, 255, (n, 2, 3), dtype=np.uint8),
        np.full(n, 5.0 * first),
        np.linspace(-1, 1, n),
        np.full(n, first, dtype=np.int64),
        np.arange(n, dtype=np.int64),
    )


def _journal_of_three(path: Path) -> list[tuple[np.ndarray, ...]]:
    j = journal.Journal.create(path, _head())
    blocks = [_block(0, 4), _block(4, 4), _block(8, 2)]
    for first, b in zip((0, 4, 8), blocks, strict=True):
        j.append(first, b)
    j.close()
    return blocks


def test_blocks_read_back_with_their_head(tmp_path: Path) -> None:
    path = tmp_path / "a.journal"
    blocks = _journal_of_three(path)
    got = journal.read(path)
    assert got is not None and got.n_taps == 10
    for i in range(5):
        np.testing.assert_array_equal(got.arrays[i], np.concatenate([b[i] for b in blocks]))
    assert got.head.attrs["seed"] == 7
    np.testing.assert_array_equal(got.head.attrs["v"], np.arange(3))  # arrays stay arrays
    assert got.head.attrs["v"].dtype == np.arange(3).dtype


def test_a_record_cut_short_or_corrupted_reads_as_absent(tmp_path: Path) -> None:
    path = tmp_path / "a.journal"
    _journal_of_three(path)
    whole = path.read_bytes()
    two = journal.read(path)
    assert two is not None
    # every cut inside the last record keeps the first two blocks exactly
    last_start = len(whole) - (12 + 16 + 2 * 6 + 4 * 2 * 8)
    for cut in range(last_start, len(whole)):
        path.write_bytes(whole[:cut])
        got = journal.read(path)
        assert got is not None and got.n_taps == 8, cut
    flipped = bytearray(whole)
    flipped[-3] ^= 0xFF
    path.write_bytes(bytes(flipped))
    got = journal.read(path)
    assert got is not None and got.n_taps == 8
    path.write_bytes(whole[:20])  # the head itself cut short: nothing to resume from
    assert journal.read(path) is None
    assert journal.read(tmp_path / "missing.journal") is None


def _resume(out: Path, seed: str) -> None:
    res = runner.invoke(app, ["collect", "--out", str(out), "--seed", seed, *GRID_ARGS, "--resume"])
    assert res.exit_code == 0, res.output


def test_a_partial_beyond_reading_is_rebuilt_from_the_journal(tmp_path: Path) -> None:
    out = tmp_path / "m.h5"
    part = partial_path(out)
    run(CollectConfig(out=out, grid=SMALL_GRID, seed=4), stop_after_rows=5)
    with h5py.File(part, "r") as f:
        options = f.attrs["options_json"]
    size = part.stat().st_size
    part.write_bytes(os.urandom(size))  # the HDF5 superblock and metadata gone
    _resume(out, "4")
    whole = tmp_path / "w.h5"
    run(CollectConfig(out=whole, grid=SMALL_GRID, seed=4))
    a, b = dataset.read(out), dataset.read(whole)
    for name in ("taps", "angle_deg", "position_mm", "angle_class", "position_class"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    with h5py.File(out) as f:
        assert f.attrs["options_json"] == options and bool(f.attrs["complete"])
        assert "taxels" in f
    assert not journal.journal_path(out).exists()  # a finished run leaves no journal


def test_a_journal_cut_mid_block_re_taps_that_block(tmp_path: Path) -> None:
    out = tmp_path / "c.h5"
    run(CollectConfig(out=out, grid=SMALL_GRID, seed=8), stop_after_rows=4)
    jp = journal.journal_path(out)
    data = jp.read_bytes()
    jp.write_bytes(data[: len(data) - 100])  # the kill landed inside the last block's record
    partial_path(out).write_bytes(b"")  # and the HDF5 file with it
    kept = journal.read(jp)
    assert kept is not None and kept.n_taps == 3 * SMALL_GRID.taps_per_row
    _resume(out, "8")
    whole = tmp_path / "w.h5"
    run(CollectConfig(out=whole, grid=SMALL_GRID, seed=8))
    np.testing.assert_array_equal(dataset.read(out).taps, dataset.read(whole).taps)


def test_the_journal_keeps_the_users_umask(tmp_path: Path) -> None:
    old = os.umask(0o027)
    try:
        out = tmp_path / "u.h5"
        run(CollectConfig(out=out, grid=SMALL_GRID, seed=1), stop_after_rows=1)
        assert journal.journal_path(out).stat().st_mode & 0o777 == 0o640
    finally:
        os.umask(old)
