"""What a user reads: summaries with counts and units, notes on silent no-ops, profiles
shown with units, and a closed pipe that is no error."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from tactcli import paper
from tactcli.cli import app

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[1]


def test_info_piped_into_head_exits_0_and_says_nothing(
    small_data: dict[str, Path], tmp_path: Path
) -> None:
    import h5py

    big = tmp_path / "big.h5"  # more output than a pipe holds, so the writer meets EPIPE
    with h5py.File(big, "w") as f:
        f.attrs["tactcli_format"] = "dataset"
        f.attrs["note"] = "tap " * 100_000
    for args in (
        ["info", str(big)],
        ["info", "--json", str(big)],
        ["info", str(small_data["train"])],
    ):
        p = subprocess.Popen(
            [sys.executable, "-m", "tactcli", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        assert p.stdout is not None and p.stderr is not None
        first = p.stdout.readline()
        p.stdout.close()  # as `head -1` does: the rest of the output has no reader
        err = p.stderr.read().decode()
        p.stderr.close()
        assert p.wait(timeout=120) == 0, err
        assert first and err == ""


def test_info_shows_an_attribute_that_is_not_text_instead_of_refusing_the_file(
    small_data: dict[str, Path], tmp_path: Path
) -> None:
    """A valid file whose attribute holds bytes that are not UTF-8 (another program's
    note): `info` shows them escaped; `--json` is strict JSON, a NaN (an attribute's, or
    in JSON text one holds) given as null."""
    import json
    import shutil

    import h5py

    f5 = tmp_path / "m.h5"
    shutil.copy(small_data["model"], f5)
    with h5py.File(f5, "a") as f:
        f.attrs["note"] = np.bytes_(b"\xff\xfe")
        f.attrs["gap"] = float("nan")  # JSON has no NaN: null
        f.attrs["gaps_json"] = '{"a": NaN, "b": [1.0, Infinity]}'
    res = runner.invoke(app, ["info", str(f5)])
    assert res.exit_code == 0, res.output
    assert "\\xff\\xfe" in res.stdout
    res = runner.invoke(app, ["info", "--json", str(f5)])
    assert res.exit_code == 0

    def strict(c: str) -> None:
        raise ValueError(f"not JSON: {c}")

    attrs = json.loads(res.stdout, parse_constant=strict)["attributes"]
    assert "note" in attrs and attrs["gap"] is None
    assert attrs["gaps_json"] == {"a": None, "b": [1.0, None]}


def test_info_and_sim_profiles_show_profile_values_with_units() -> None:
    res = runner.invoke(app, ["info", str(ROOT / "tactcli" / "sensor" / "calibrated.toml")])
    assert res.exit_code == 0, res.output
    assert "simulator profile" in res.stdout
    assert "3.452 mm" in res.stdout and "2.057 counts" in res.stdout and "1.655 deg" in res.stdout
    assert "objective_sha256" in res.stdout
    res = runner.invoke(app, ["sim", "profiles"], env={"COLUMNS": "200"})
    assert res.exit_code == 0
    assert "press_depth_mm=3.452 mm" in res.stdout
    assert "3.4518218929917786" not in res.stdout


def test_info_tells_a_pipeline_and_an_objective_from_a_profile_and_each_json_parses() -> None:
    """Each of tactcli's TOML files is shown as what it is (a pipeline's stages, an
    objective's searched bounds), and `--json` is JSON for each."""
    import json

    pipe = ROOT / "pipelines" / "paper.toml"
    res = runner.invoke(app, ["info", str(pipe)], env={"COLUMNS": "200"})
    assert res.exit_code == 0, res.output
    assert "pipeline 'paper'" in res.stdout and "collect-train" in res.stdout
    assert "not a simulator parameter" not in res.output
    got = json.loads(runner.invoke(app, ["info", "--json", str(pipe)]).stdout)
    assert got["format"] == "pipeline" and got["stages"][0]["name"] == "collect-train"
    assert got["params"]["contours"] == "1500"
    obj = ROOT / "tactcli" / "calibrate" / "objectives" / "paper-sec41.toml"
    res = runner.invoke(app, ["info", str(obj)], env={"COLUMNS": "200"})
    assert res.exit_code == 0, res.output
    assert "calibration objective" in res.stdout and "press_depth_mm" in res.stdout
    assert "simulator profile" not in res.stdout
    got = json.loads(runner.invoke(app, ["info", "--json", str(obj)]).stdout)
    assert got["format"] == "calibration objective" and "press_depth_mm" in got["bounds"]
    prof = ROOT / "tactcli" / "sensor" / "calibrated.toml"
    got = json.loads(runner.invoke(app, ["info", "--json", str(prof)]).stdout)
    assert got["format"] == "simulator profile"


def test_explore_says_how_many_contours_and_when_alpha_0_is_the_plain_loop(
    small_data: dict[str, Path], tmp_path: Path
) -> None:
    base = ["explore", "--model", str(small_data["model"]), "--replay", str(small_data["test"])]
    res = runner.invoke(
        app,
        [*base, "--strategy", "weighted-prior", "--contours", "3", "--out", str(tmp_path / "a.h5")],
    )
    assert res.exit_code == 0, res.output
    assert "mean over 3 contours" in res.stdout and "closed the loop" in res.stdout
    assert "e+0" not in res.stdout
    assert "with --alpha 0 is the plain loop" in res.stderr
    res = runner.invoke(
        app,
        [*base, "--strategy", "weighted-prior", "--alpha", "0.5", "--out", str(tmp_path / "b.h5")],
    )
    assert "plain loop" not in res.stderr and "mean over 1 contour" in res.stdout


def test_a_sweep_names_its_best_cells_and_warns_on_one_contour(
    small_data: dict[str, Path], tmp_path: Path
) -> None:
    base = ["explore", "--model", str(small_data["model"]), "--replay", str(small_data["test"]),
            "--sweep", "--alphas", "0,0.5", "--thresholds", "0.5,0.9"]  # fmt: skip
    res = runner.invoke(app, [*base, "--contours", "1", "--out", str(tmp_path / "a.h5")])
    assert res.exit_code == 0, res.output
    assert "gives no standard errors" in res.stderr
    assert "a sweep of 1 contour a cell" in res.stdout
    res = runner.invoke(app, [*base, "--contours", "3", "--out", str(tmp_path / "b.h5")])
    assert "standard errors" not in res.stderr
    best = [line for line in res.stdout.splitlines() if line.strip().startswith("best ")]
    assert len(best) == 4
    prior = next(line for line in best if "weighted-prior" in line)
    assert "α 0.5" in prior and "±" in prior  # alpha 0 is the plain loop, not a best


def test_the_live_table_gives_the_total_and_the_time_left() -> None:
    import time

    import numpy as np
    from rich.console import Console

    from tactcli.cli.explore import _status
    from tactcli.explore.trace import Trace

    tr = Trace.empty(np.zeros((2, 2)), 10)
    tr.n_decisions[:] = 3
    tr.progress_mm[:] = [36.0, 72.0]
    console = Console(record=True, width=120)
    console.print(_status(2, tr, 144.0, time.monotonic() - 10.0))
    text = console.export_text()
    assert "36 of 144 mm" in text and "72 of 144 mm" in text
    assert "decision 3, about 30 s left" in text  # the slowest contour: a quarter in 10 s


def test_help_groups_the_options_in_panels_and_fits_80_columns() -> None:
    import re

    panels = {
        "collect": ("Grid", "Simulator", "Rig (real hardware)", "Skin on CAN", "Safety and faults"),
        "explore": ("Run", "Algorithm", "Sweep", "Rig (real hardware)", "Skin on CAN"),
        "evaluate": ("Algorithm", "Monte Carlo", "Output"),
    }
    for command, names in panels.items():
        res = runner.invoke(app, [command, "--help"], env={"COLUMNS": "80"})
        assert res.exit_code == 0
        for name in names:
            assert f"╭─ {name} ─" in res.stdout, (command, name)
        assert max(len(line) for line in res.stdout.splitlines()) <= 80
        assert not re.search(r"--[a-z-]+…", res.stdout), command  # no option name cut
        assert "--install-completion" not in res.stdout
    res = runner.invoke(app, ["plot", "--help"], env={"COLUMNS": "80"})
    assert "evaluation (evaluate)" in res.stdout and "sweep (explore --sweep)" in res.stdout


def test_plot_animate_draws_a_frame_a_decision(small_data: dict[str, Path], tmp_path: Path) -> None:
    from PIL import Image

    runs = tmp_path / "runs.h5"
    res = runner.invoke(
        app,
        ["explore", "--model", str(small_data["model"]), "--live", "sim", "--shape", "circle-2cm",
         "--threshold", "0.8", "--max-decisions", "14", "--out", str(runs)],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    import h5py

    with h5py.File(runs) as f:
        n = int(f["runs/n_decisions"][0])
    gif = tmp_path / "run.gif"
    res = runner.invoke(app, ["plot", "animate", str(runs), "--out", str(gif)])
    assert res.exit_code == 0, res.output
    with Image.open(gif) as im:
        assert im.n_frames == n and im.size[0] > 300 and im.size[1] > 300
        im.seek(n - 1)
        last = np.asarray(im.convert("RGB"))
        im.seek(0)
        first = np.asarray(im.convert("RGB"))
    assert not np.array_equal(first, last)  # the path grows, the fingertip moves


def test_long_runs_say_their_cost_once_their_checks_have_passed(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from tactcli.cli import costs

    assert costs.workers("local") == 1 and costs.workers("processes:2") == 2
    assert costs.workers("dask:tcp://127.0.0.1:8786") is None
    costs.sweep(1500, 21 * (2 + 2 * 21), "processes:2")  # the paper's sweep: ~6 min
    costs.sweep(10, 4, "local")  # seconds: nothing said
    costs.calibrate(216, 3, 2000, 2)
    costs.hardware_collect(6480)
    err = capsys.readouterr().err.splitlines()
    assert err == [
        "note: 1,386,000 replayed contours: about 6 min on a 2-core machine like the reference one",
        "note: 216 candidates of 3 seed pair(s): about 32 min on a 2-core machine like the "
        "reference one",
        f"note: 6,480 taps at ~{paper.SECONDS_PER_TAP:g} s a tap: about "
        f"{costs.duration(6480 * paper.SECONDS_PER_TAP)} on a 2-core machine like the "
        "reference one",
    ]
    seen: list[tuple[int, int]] = []
    report = costs.first_said(lambda d, t: seen.append((d, t)), lambda: seen.append((-1, -1)))
    report(0, 4)
    report(1, 4)
    assert seen == [(-1, -1), (0, 4), (1, 4)]  # said once, before the first report


def test_messages_name_and_count_things_in_english() -> None:
    from tactcli.words import article, count

    assert article("evaluation") == "an evaluation"
    assert article("'exploration'") == "an 'exploration'"
    assert article("sweep") == "a sweep"
    assert article("'model'") == "a 'model'"
    assert article("ExampleRig") == "an ExampleRig"
    assert count(1, "decision") == "1 decision"
    assert count(0, "tap") == "0 taps" and count(3, "contour") == "3 contours"
