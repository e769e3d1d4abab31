"""`tactcli export` and `tactcli import`: pandas reads every kind of file in one line, and
a grid written out and read back in is the same dataset."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from tactcli.cli import app
from tactcli.formats import dataset

runner = CliRunner()


def _cli(*args: object) -> str:
    res = runner.invoke(app, [str(a) for a in args])
    assert res.exit_code == 0, (args, res.output)
    return res.output


@pytest.fixture(scope="module")
def results(
    small_data: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("interop")
    m, t = small_data["model"], small_data["test"]
    _cli(
        "evaluate",
        t,
        "--model",
        m,
        "--out",
        d / "ev.h5",
        "--trials",
        "50",
        "--thresholds",
        "0.5,0.9",
    )
    _cli("explore", "--model", m, "--replay", t, "--contours", "3", "--out", d / "runs.h5")
    _cli("explore", "--model", m, "--replay", t, "--sweep", "--contours", "2", "--alphas", "0,0.5",
         "--thresholds", "0.5,0.9", "--out", d / "sweep.h5")  # fmt: skip
    return {"ev": d / "ev.h5", "runs": d / "runs.h5", "sweep": d / "sweep.h5", **small_data}


def test_every_kind_exports_to_a_table_pandas_reads(
    results: dict[str, Path], tmp_path: Path
) -> None:
    ds = dataset.read(results["train"])
    _cli("export", results["train"], "--to", "csv", "--out", tmp_path / "taps.csv")
    taps = pd.read_csv(tmp_path / "taps.csv")
    assert taps.shape == (len(ds.taps), 5 + 100 * 12)
    assert (taps["s050_t03"].to_numpy() == ds.taps[:, 50, 3]).all()
    _cli("export", results["ev"], "--to", "parquet", "--out", tmp_path / "ev.parquet")
    ev = pd.read_parquet(tmp_path / "ev.parquet")
    assert set(ev["mode"]) == {"passive", "active"} and len(ev) == 4
    _cli("export", results["runs"], "--to", "csv", "--out", tmp_path / "dec.csv")
    _cli(
        "export", results["runs"], "--to", "csv", "--table", "metrics", "--out", tmp_path / "m.csv"
    )
    dec, met = pd.read_csv(tmp_path / "dec.csv"), pd.read_csv(tmp_path / "m.csv")
    assert len(met) == 3 and sorted(set(dec["contour"])) == [0, 1, 2]
    means = dec.groupby("contour")["taps"].sum().to_numpy()
    np.testing.assert_array_equal(means, met["taps"].to_numpy())
    _cli("export", results["sweep"], "--to", "parquet", "--out", tmp_path / "s.parquet")
    cells = pd.read_parquet(tmp_path / "s.parquet")
    assert set(cells["strategy"]) == {"passive", "active", "weighted-prior", "weighted-posterior"}
    assert len(cells) == 2 + 2 + 4 + 4


def test_a_grid_exported_and_imported_is_the_same_dataset(
    results: dict[str, Path], tmp_path: Path
) -> None:
    src = dataset.read(results["train"])
    _cli("export", results["train"], "--to", "csv", "--out", tmp_path / "g.csv")
    _cli("export", results["train"], "--to", "npz", "--out", tmp_path / "g.npz")
    for f in ("g.csv", "g.npz"):
        _cli("import", tmp_path / f, "--out", tmp_path / f"{f}.h5", "--sensor", "lab-finger")
        back = dataset.read(tmp_path / f"{f}.h5")
        np.testing.assert_array_equal(back.taps, src.taps)
        np.testing.assert_array_equal(back.angle_class, src.angle_class)
        np.testing.assert_array_equal(back.position_class, src.position_class)
        np.testing.assert_allclose(back.class_angle_deg, src.class_angle_deg)
        np.testing.assert_allclose(back.class_position_mm, src.class_position_mm)
        assert back.sensor == "lab-finger" and back.source == f"import:{f}"
    # A grid from elsewhere: plain arrays, every distinct angle and position a class.
    rng = np.random.default_rng(0)
    ang, pos = np.repeat([0.0, 90.0], 6), np.tile([-1.0, 0.0, 1.0], 4)
    np.savez(tmp_path / "lab.npz", taps=rng.integers(0, 200, (12, 20, 12)), angle_deg=ang,
             position_mm=pos)  # fmt: skip
    _cli("import", tmp_path / "lab.npz", "--out", tmp_path / "lab.h5", "--sample-rate", "100")
    lab = dataset.read(tmp_path / "lab.h5")
    assert (lab.n_angles, lab.n_positions, lab.sample_rate_hz) == (2, 3, 100.0)
    _cli("train", tmp_path / "lab.h5", "--out", tmp_path / "lab_model.h5")
