"""`evaluate` end to end on small real files, and its errors."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import h5py
import numpy as np
from typer.testing import CliRunner

from tactcli.cli import app
from tactcli.evaluate.run import EvaluateConfig, run
from tactcli.formats import evaluation

runner = CliRunner()


def test_evaluate_writes_results_and_active_beats_passive(
    small_data: dict[str, Path], tmp_path: Path
) -> None:
    out = tmp_path / "ev.h5"
    res = runner.invoke(
        app,
        [
            "evaluate",
            str(small_data["test"]),
            "--model",
            str(small_data["model"]),
            "--out",
            str(out),
            "--trials",
            "400",
            "--thresholds",
            "0,0.3,0.9",
            "--csv",
            str(tmp_path / "ev.csv"),
        ],
    )
    assert res.exit_code == 0, res.output
    ev = evaluation.read(out)
    p, a = ev.modes["passive"], ev.modes["active"]
    np.testing.assert_allclose(p.thresholds, [0, 0.3, 0.9])
    assert np.all(p.summary["decision_taps"][0] == 1.0)
    assert a.summary["angle_error_deg"][2] < p.summary["angle_error_deg"][2]
    assert p.per_class["per_class_angle_error_deg"].shape == (3, 12, 18)
    assert p.per_class["per_class_trials"][0].sum() == 400
    with h5py.File(out) as f:
        for mode in ("passive", "active"):
            for name in ("thresholds", "angle_error_deg", "position_error_mm", "decision_taps"):
                assert f"{mode}/{name}" in f
        assert f.attrs["input_model_sha256"] and f.attrs["fixation_class"] == ev.fixation_class
    with open(tmp_path / "ev.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6 and rows[0]["mode"] == "passive"
    assert "best angle error" in res.stdout


def test_seed_reproduces_and_fixation_option(small_data: dict[str, Path], tmp_path: Path) -> None:
    def go(name: str, **kw: object) -> evaluation.EvaluationFile:
        cfg = EvaluateConfig(
            small_data["test"],
            small_data["model"],
            tmp_path / name,
            thresholds=(0.5,),
            trials=300,
            **kw,
        )  # type: ignore[arg-type]
        return run(cfg).file

    a, b = go("a.h5", seed=3), go("b.h5", seed=3, batch=50)
    for mode in ("passive", "active"):
        for k, v in a.modes[mode].summary.items():
            np.testing.assert_array_equal(v, b.modes[mode].summary[k])
    c = go("c.h5", seed=3, fixation_mm=-3.2)
    assert c.fixation_class == 5 and c.fixation_mm == -3.5
    d = go("d.h5", seed=3, independent_thresholds=True)
    assert d.modes["passive"].summary["angle_error_deg"].shape == (1,)


def test_evaluate_bad_input(small_data: dict[str, Path], tmp_path: Path) -> None:
    other = tmp_path / "other.h5"
    shutil.copy(small_data["model"], other)
    with h5py.File(other, "a") as f:
        ll = f["log_likelihood"][()]
        del f["log_likelihood"]
        f["log_likelihood"] = ll[:, :, :6]
    from tactcli.collect.grid import GridConfig
    from tactcli.collect.run import CollectConfig
    from tactcli.collect.run import run as collect
    from tactcli.train.run import TrainConfig
    from tactcli.train.run import run as train

    collect(CollectConfig(out=tmp_path / "g3.h5", grid=GridConfig(angle_step_deg=30, n_angles=3)))
    train(TrainConfig(tmp_path / "g3.h5", tmp_path / "m3.h5"))
    base = ["evaluate", str(small_data["test"]), "--out", str(tmp_path / "x.h5")]
    m = ["--model", str(small_data["model"])]
    cases = [
        ([*base, *m, "--thresholds", "0.5,1.0"], "outside [0, 1)"),
        ([*base, *m, "--thresholds", "a,b"], "numbers"),
        ([*base, *m, "--fixation", "30"], "off the grid"),
        ([*base, "--model", str(other)], "taxels"),
        ([*base, "--model", str(tmp_path / "m3.h5")], "the model has 3 x 18"),
        ([*base, "--model", str(small_data["train"])], "'dataset' file"),
    ]
    for args, words in cases:
        res = runner.invoke(app, args)
        assert res.exit_code == 2, (args, res.output)
        assert len(res.stderr.strip().splitlines()) == 1 and words in res.stderr, res.stderr
    assert not (tmp_path / "x.h5").exists()


def test_module_entry_point_runs_as_subprocess(small_data: dict[str, Path], tmp_path: Path) -> None:
    import subprocess
    import sys

    p = subprocess.run(
        [sys.executable, "-m", "tactcli", "info", str(small_data["model"])],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 0 and "format model" in p.stdout
    p = subprocess.run(
        [sys.executable, "-m", "tactcli", "info", str(tmp_path / "none.h5")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2 and p.stderr.startswith("error:") and "Traceback" not in p.stderr
