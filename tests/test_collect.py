"""`collect`: the grid in the file, nothing lost on interruption, and its CLI."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
from typer.testing import CliRunner

from tactcli.cli import app
from tactcli.collect.grid import GridConfig
from tactcli.collect.run import CollectConfig, partial_path, run
from tactcli.formats import dataset

from .conftest import SMALL_GRID, SMALL_GRID_ARGS
from .helpers import partial_count

runner = CliRunner()


def test_full_grid_layout(small_data: dict[str, Path]) -> None:
    ds = dataset.read(small_data["train"])
    assert ds.taps.shape == (12 * 90, 100, 12)
    assert ds.n_positions == 18 and ds.n_angles == 12
    np.testing.assert_allclose(ds.class_position_mm, np.arange(-8.5, 9.0, 1.0))
    assert np.bincount(ds.class_index).tolist() == [5] * ds.n_classes
    np.testing.assert_allclose(ds.position_mm[:5], [-8.9, -8.7, -8.5, -8.3, -8.1])
    assert bool(ds.attrs["complete"]) and ds.attrs["seed"] == 1


def test_second_seed_is_an_independent_run(small_data: dict[str, Path]) -> None:
    a = dataset.read(small_data["train"]).taps
    b = dataset.read(small_data["test"]).taps
    assert not np.array_equal(a, b)
    # ... of the same sensor: the class means agree closely.
    assert np.abs(a.astype(float).mean(0) - b.astype(float).mean(0)).max() < 3.0


def test_interrupted_then_resumed_equals_uninterrupted(tmp_path: Path) -> None:
    grid = GridConfig(angle_step_deg=45.0, n_angles=8)
    whole = tmp_path / "whole.h5"
    run(CollectConfig(out=whole, grid=grid, seed=5))
    part_out = tmp_path / "part.h5"
    r = run(CollectConfig(out=part_out, grid=grid, seed=5), stop_after_rows=3)
    assert r.path == partial_path(part_out) and not part_out.exists()
    kept = dataset.read(
        r.path, partial_ok=True
    )  # the partial file is readable and holds the completed rows
    assert kept.taps.shape[0] == 3 * 90 and not bool(kept.attrs["complete"])
    run(CollectConfig(out=part_out, grid=grid, seed=5, resume=True))
    a, b = dataset.read(whole), dataset.read(part_out)
    np.testing.assert_array_equal(a.taps, b.taps)
    np.testing.assert_array_equal(a.class_index, b.class_index)
    assert not partial_path(part_out).exists()


def test_killed_process_leaves_a_resumable_file(tmp_path: Path) -> None:
    out = tmp_path / "k.h5"
    args = [
        sys.executable,
        "-m",
        "tactcli",
        "collect",
        "--out",
        str(out),
        "--n-angles",
        "72",
        "--angle-step",
        "5",
        "--seed",
        "3",
    ]
    proc = subprocess.Popen(
        [*args, "--sim-tap-seconds", "0.004"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    part = partial_path(out)
    deadline = time.time() + 120
    while (
        partial_count(part, "rows_complete") < 3 and proc.poll() is None and time.time() < deadline
    ):
        time.sleep(0.02)  # kill once three rows are flushed, however fast the machine
    assert proc.poll() is None, "collect finished before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not out.exists()
    kept = dataset.read(part, partial_ok=True)
    assert 0 < kept.taps.shape[0] < 72 * 90
    res = runner.invoke(app, ["collect", "--out", str(out), "--seed", "3", "--resume"])
    assert res.exit_code == 0, res.output
    whole = tmp_path / "w.h5"
    run(CollectConfig(out=whole, seed=3))
    np.testing.assert_array_equal(dataset.read(out).taps, dataset.read(whole).taps)


def test_resume_with_other_options_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "r.h5"
    run(CollectConfig(out=out, grid=SMALL_GRID, seed=1), stop_after_rows=1)
    res = runner.invoke(
        app,
        ["collect", "--out", str(out), "--seed", "9", "--resume", *SMALL_GRID_ARGS],
    )
    assert res.exit_code == 2
    assert "seed" in res.stderr and "differs" in res.stderr


def test_a_refused_resume_changes_no_file_and_opens_no_device(tmp_path: Path) -> None:
    """The option check reads the interrupted run without touching it, before the rig
    opens: the partial file and its journal stay byte for byte, and a robot named by
    the refused command is never spoken to."""
    from tactcli.formats import journal
    from tactcli.robot.emulators import FakeGrbl

    out = tmp_path / "r.h5"
    run(CollectConfig(out=out, grid=SMALL_GRID, seed=1), stop_after_rows=1)
    part, jpath = out.with_name(out.name + ".partial"), journal.journal_path(out)
    before = part.read_bytes(), jpath.read_bytes()
    grbl = FakeGrbl()
    try:
        res = runner.invoke(
            app,
            ["collect", "--out", str(out), "--seed", "1", "--resume", *SMALL_GRID_ARGS,
             "--robot", "grbl", "--port", grbl.port, "--sensor", "sim"],
        )  # fmt: skip
        assert res.exit_code == 2 and "differs" in res.stderr, res.output
        assert grbl.resets == 0 and grbl.log == []  # the port was never opened
    finally:
        grbl.close()
    assert (part.read_bytes(), jpath.read_bytes()) == before


def test_cli_writes_and_info_reads(tmp_path: Path) -> None:
    out = tmp_path / "c.h5"
    res = runner.invoke(app, ["collect", "--out", str(out), "--n-angles", "3"])
    assert res.exit_code == 0, res.output
    assert "270 taps" in res.stdout
    res = runner.invoke(app, ["info", str(out)])
    assert res.exit_code == 0
    assert "format dataset" in res.stdout and "3 angles" in res.stdout
    res = runner.invoke(app, ["info", str(out), "--json"])
    assert res.exit_code == 0
    doc = json.loads(res.stdout)
    assert doc["format"] == "dataset" and doc["attributes"]["seed"] == 1
    assert doc["attributes"]["options_json"]["grid"]["n_angles"] == 3  # parsed, not a string
    taps = next(d for d in doc["datasets"] if d["name"] == "taps")
    assert taps["shape"] == [270, 100, 12] and taps["dtype"] == "uint8"


def test_cli_bad_options_one_line_exit_2(tmp_path: Path) -> None:
    existing = tmp_path / "e.h5"
    existing.write_bytes(b"keep me")
    cases = [
        (["--out", str(existing)], "--force"),
        (["--out", str(tmp_path / "a.h5"), "--n-angles", "0"], "--n-angles"),
        (["--out", str(tmp_path / "a.h5"), "--position-step", "20"], "larger than"),
        (["--out", str(tmp_path / "a.h5"), "--taps-per-class", "7"], "split"),
        (["--out", "/proc/nope/a.h5"], "choose another --out"),
        (["--out", str(tmp_path / "a.h5"), "--robot", "nope"], "not one of 'sim', 'rcx', 'grbl'"),
        (["--out", str(tmp_path / "b.h5"), "--resume"], "no interrupted run"),
    ]
    for args, words in cases:
        res = runner.invoke(app, ["collect", *args])
        assert res.exit_code == 2, (args, res.output)
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and words in lines[0], (args, res.stderr)
        assert "Traceback" not in res.output
    assert existing.read_bytes() == b"keep me"
    assert not (tmp_path / "a.h5").exists()


def test_a_chunk_torn_by_a_kill_is_re_tapped_on_resume(tmp_path: Path) -> None:
    """HDF5 is not crash-safe: a kill -9 mid-write can leave a chunk that no longer
    decompresses. Resume keeps the taps before it, re-taps the rest, and ends bit-exact."""
    out = tmp_path / "t.h5"
    part = partial_path(out)
    run(CollectConfig(out=out, grid=SMALL_GRID, seed=6), stop_after_rows=5)
    with h5py.File(part, "r") as f:
        d = f["taps"]
        n_chunks = d.id.get_num_chunks()
        last = d.id.get_chunk_info(n_chunks - 1)
        chunk_taps = d.chunks[0]
    raw = bytearray(part.read_bytes())
    raw[last.byte_offset : last.byte_offset + last.size] = b"\x00" * last.size
    part.write_bytes(bytes(raw))
    kept = dataset.recover(part, SMALL_GRID.taps_per_row)
    assert kept == (n_chunks - 1) * chunk_taps < 5 * SMALL_GRID.taps_per_row
    res = runner.invoke(
        app,
        ["collect", "--out", str(out), "--seed", "6", *SMALL_GRID_ARGS, "--resume"],
    )
    assert res.exit_code == 0, res.output
    whole = tmp_path / "w.h5"
    run(CollectConfig(out=whole, grid=SMALL_GRID, seed=6))
    np.testing.assert_array_equal(dataset.read(out).taps, dataset.read(whole).taps)
    with h5py.File(out) as f:
        assert "taxels" in f
