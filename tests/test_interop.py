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


def _yarp_log(path: Path, bumps: list[int], txtime: bool = False) -> np.ndarray:
    """A yarpdatadumper data.log as the tool documents it: "[pck id] [stamp] values", here
    a hand port's 192 values a line at 50 Hz, the middle fingertip (values 12-23) pressed
    at each sample index in `bumps` for 60 samples."""
    n = 40 + 130 * len(bumps)
    hand = np.zeros((n, 192))
    for b in bumps:
        ramp = np.concatenate([np.linspace(0, 120, 20), np.full(30, 120), np.linspace(120, 0, 10)])
        hand[b : b + 60, 12:24] = ramp[:, None] * np.linspace(0.5, 1.0, 12)[None, :]
    with path.open("w") as f:
        for i, row in enumerate(hand):
            t = 1000.0 + i * 0.02
            stamps = f"{t:.3f} {t + 0.001:.3f}" if txtime else f"{t:.3f}"
            f.write(f"{i} {stamps} " + " ".join(f"{v:.0f}" for v in row) + "\n")
    return hand


def test_a_yarp_skin_log_with_its_poses_becomes_a_dataset(tmp_path: Path) -> None:
    bumps = [20, 150, 280, 410]
    hand = _yarp_log(tmp_path / "data.log", bumps)
    (tmp_path / "poses.csv").write_text("angle_deg,position_mm\n0,-1\n0,1\n90,-1\n90,1\n")
    _cli("import", tmp_path / "data.log", "--poses", tmp_path / "poses.csv", "--first-taxel",
         "12", "--sensor", "icub-middle", "--out", tmp_path / "y.h5")  # fmt: skip
    ds = dataset.read(tmp_path / "y.h5")
    assert ds.taps.shape == (4, 100, 12) and ds.sample_rate_hz == pytest.approx(50.0)
    logged = np.rint(hand[:, 12:24])  # the log holds whole counts
    onset = int(np.argmax(logged.max(axis=1) >= 10))  # the first sample at 10 counts or more
    np.testing.assert_array_equal(ds.taps[0], logged[onset - 5 : onset + 95])
    assert (ds.n_angles, ds.n_positions) == (2, 2) and ds.sensor == "icub-middle"
    # Dumped with --txTime: two stamps a line.
    _yarp_log(tmp_path / "tx.log", bumps, txtime=True)
    _cli("import", tmp_path / "tx.log", "--poses", tmp_path / "poses.csv", "--first-taxel",
         "12", "--yarp-stamps", "2", "--out", tmp_path / "tx.h5")  # fmt: skip
    np.testing.assert_array_equal(dataset.read(tmp_path / "tx.h5").taps, ds.taps)
    # Fewer poses than taps: one line that names both counts.
    (tmp_path / "three.csv").write_text("angle_deg,position_mm\n0,-1\n0,1\n90,-1\n")
    res = runner.invoke(app, ["import", str(tmp_path / "data.log"), "--poses",
                              str(tmp_path / "three.csv"), "--first-taxel", "12",
                              "--out", str(tmp_path / "z.h5")])  # fmt: skip
    assert res.exit_code == 2 and "holds 4 taps" in res.stderr and "3 poses" in res.stderr
    assert not (tmp_path / "z.h5").exists()
