"""Shared fixtures: small real datasets and models written to temporary folders."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

# The suite checks stderr line by line: the one-time compile notice stays off here (its
# own test turns it on), in this process and the CLI subprocesses it starts.
os.environ["TACTCLI_COMPILE_NOTICE"] = "0"

from tactcli.collect.grid import GridConfig
from tactcli.collect.run import CollectConfig
from tactcli.collect.run import run as collect

#: A coarse grid (12 angles every 30 deg, the paper's 18 positions) that runs in a second.
SMALL_GRID = GridConfig(angle_step_deg=30.0, n_angles=12)
#: The same grid as collect's options.
SMALL_GRID_ARGS = ["--angle-step", "30", "--n-angles", "12"]


@pytest.fixture(scope="session")
def small_data(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("data")
    collect(CollectConfig(out=d / "train.h5", grid=SMALL_GRID, seed=1))
    collect(CollectConfig(out=d / "test.h5", grid=SMALL_GRID, seed=2))
    from tactcli.train.run import TrainConfig
    from tactcli.train.run import run as train

    train(TrainConfig(d / "train.h5", d / "model.h5"))
    return {"train": d / "train.h5", "test": d / "test.h5", "model": d / "model.h5", "dir": d}
