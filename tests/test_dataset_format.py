"""The dataset format: round trip, and one clear error for each kind of bad file."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from tactcli.errors import FormatError
from tactcli.formats import dataset

from .helpers import toy


def test_round_trip(tmp_path: Path) -> None:
    ds = toy()
    dataset.write(tmp_path / "d.h5", ds)
    back = dataset.read(tmp_path / "d.h5")
    np.testing.assert_array_equal(back.taps, ds.taps)
    np.testing.assert_array_equal(back.class_index, ds.class_index)
    assert back.sensor == "toy" and back.sample_rate_hz == 50.0
    with h5py.File(tmp_path / "d.h5") as f:
        assert f.attrs["tactcli_format"] == "dataset" and f.attrs["format_version"] == 1
        assert f["taps"].dtype == np.uint8
        assert f["position_mm"].attrs["units"] == "mm"


def _break(path: Path, how: str) -> None:
    with h5py.File(path, "a") as f:
        if how == "missing":
            del f["position_class"]
        elif how == "dtype":
            del f["angle_class"]
            f["angle_class"] = np.array(["a"] * f["taps"].shape[0], dtype="S1")
        elif how == "shape":
            del f["angle_deg"]
            f["angle_deg"] = np.zeros(3)
        elif how == "nan":
            x = f["position_mm"][()]
            x[0] = np.nan
            f["position_mm"][...] = x
        elif how == "version":
            f.attrs["format_version"] = 99
        elif how == "format":
            f.attrs["tactcli_format"] = "model"
        elif how == "class_range":
            x = f["angle_class"][()]
            x[0] = 7
            f["angle_class"][...] = x


@pytest.mark.parametrize(
    ("how", "message"),
    [
        ("missing", "position_class"),
        ("dtype", "angle_class"),
        ("shape", "angle_deg"),
        ("nan", "NaN"),
        ("version", "newer"),
        ("format", "'model' file"),
        ("class_range", "outside"),
    ],
)
def test_bad_files_name_the_field(tmp_path: Path, how: str, message: str) -> None:
    p = tmp_path / "d.h5"
    dataset.write(p, toy())
    _break(p, how)
    with pytest.raises(FormatError, match=message):
        dataset.read(p)


def test_not_hdf5(tmp_path: Path) -> None:
    p = tmp_path / "x.h5"
    p.write_text("hello")
    with pytest.raises(FormatError, match="not a readable HDF5"):
        dataset.read(p)


def test_files_record_a_rerunnable_command_and_the_source_commit(tmp_path: Path) -> None:
    import shlex
    import subprocess
    import sys

    import h5py

    out = tmp_path / "a b.h5"  # a space: the recorded command must quote it
    cmd = [sys.executable, "-m", "tactcli", "collect", "--out", str(out), "--n-angles", "1"]
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    with h5py.File(out) as f:
        command = str(f.attrs["command"])
        commit = str(f.attrs["git_commit"])
    assert shlex.split(command) == ["tactcli", *cmd[3:]]
    head = subprocess.run(
        ["git", "-C", str(Path(__file__).parent), "rev-parse", "HEAD"],
        capture_output=True,
        text=True,
    )
    if head.returncode == 0:  # run from a checkout: the commit, +dirty for local edits
        assert commit.removesuffix("+dirty") == head.stdout.strip()
    else:
        assert commit == ""
