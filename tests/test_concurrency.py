"""A second process on a running job's output, and kill -9 at random points.

A concurrent `collect --force` or `--resume` is refused with the running job's process
id and the job's file comes out whole; collections killed again and again resume to
exactly the taps of an uninterrupted run.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
from typer.testing import CliRunner

from tactcli.cli import app
from tactcli.collect.run import CollectConfig, partial_path, run
from tactcli.formats import dataset
from tests.conftest import SMALL_GRID, SMALL_GRID_ARGS
from tests.helpers import kill_at_random, partial_count

runner = CliRunner()
GRID = SMALL_GRID_ARGS


def _collect(out: Path, *extra: str, pace: str = "0.004") -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", "tactcli", "collect", "--out", str(out), "--seed", "5", *GRID,
         "--sim-tap-seconds", pace, *extra],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )  # fmt: skip


def test_a_second_writer_is_refused_and_the_job_survives(tmp_path: Path) -> None:
    out = tmp_path / "c.h5"
    part = partial_path(out)
    job = _collect(out)
    deadline = time.time() + 60
    while (
        partial_count(part, "taps_complete") < 90 and job.poll() is None and time.time() < deadline
    ):
        time.sleep(0.02)
    assert job.poll() is None, "the job finished before the second writer came"
    for extra in (["--force"], ["--resume"], []):
        res = runner.invoke(app, ["collect", "--out", str(out), "--seed", "5", *GRID, *extra])
        assert res.exit_code == 2, res.output
        assert f"being written by process {job.pid}" in res.stderr, res.stderr
    res = runner.invoke(app, ["info", str(part)])
    assert res.exit_code == 2 and f"being written by process {job.pid}" in res.stderr
    assert job.wait(timeout=120) == 0
    whole = tmp_path / "w.h5"
    run(CollectConfig(out=whole, grid=SMALL_GRID, seed=5))
    np.testing.assert_array_equal(dataset.read(out).taps, dataset.read(whole).taps)
    assert not Path(str(out) + ".lock").exists()


def test_collect_killed_at_random_points_resumes_bit_exact(tmp_path: Path) -> None:
    """Killed -9 again and again, a collection resumes to the uninterrupted taps: a kill
    that tears the HDF5 file's own metadata leaves the journal, which the resume
    rebuilds the file from."""
    out = tmp_path / "k.h5"
    part = partial_path(out)
    rng = np.random.default_rng(7)
    journal = Path(str(out) + ".journal")
    kills = kill_at_random(
        lambda: _collect(out, *(["--resume"] if part.exists() else []), pace="0.002"),
        8,
        rng,
        (0.0, 1.0),
        working=lambda: part.exists() or journal.exists(),  # the run has begun writing
    )
    if not out.exists():
        again = ["--resume"] if part.exists() else []
        res = runner.invoke(app, ["collect", "--out", str(out), "--seed", "5", *GRID, *again])
        assert res.exit_code == 0, res.output
    assert kills >= 2
    whole = tmp_path / "w.h5"
    run(CollectConfig(out=whole, grid=SMALL_GRID, seed=5))
    a, b = dataset.read(out), dataset.read(whole)
    np.testing.assert_array_equal(a.taps, b.taps)
    np.testing.assert_array_equal(a.position_mm, b.position_mm)
    with h5py.File(out, "r") as f:
        assert "taxels" in f and bool(f.attrs["complete"])
