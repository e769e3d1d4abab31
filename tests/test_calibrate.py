"""`tactcli sim calibrate`: it recovers known simulator parameters from a recorded grid,
resumes an interrupted search to the same result, and refuses bad objective files."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from tactcli.calibrate import sec41
from tactcli.cli import app
from tactcli.collect.grid import GridConfig
from tactcli.collect.run import CollectConfig
from tactcli.collect.run import run as collect
from tactcli.sensor import profiles
from tests.helpers import wait_until

runner = CliRunner()
#: Four edge angles a quarter turn apart: a grid that simulates in a tenth of a second.
TINY = GridConfig(angle_step_deg=90.0, n_angles=4)
TRUE = {"edge_gain": 3.0, "stiffness_counts_per_mm": 90.0}


def _objective(tmp: Path, recorded: Path, method: str, **opt: int) -> Path:
    p = tmp / "objective.toml"
    extra = "".join(f"{k} = {v}\n" for k, v in opt.items())
    p.write_text(
        "[objective]\n"
        'kind = "dataset"\n'
        f'dataset = "{recorded.name}"\n'
        "seeds = [7, 8]\n"  # not the recorded run's seed: a new run of the same finger
        '[simulator]\nbase = "geometric"\n'
        "[search]\n"
        "edge_gain = [0.5, 8.0]\n"
        "stiffness_counts_per_mm = [40.0, 140.0]\n"
        f'[optimiser]\nmethod = "{method}"\nworkers = 1\n{extra}'
    )
    return p


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A grid tapped by a finger whose edge gain and stiffness are off the defaults."""
    d = tmp_path_factory.mktemp("recorded")
    sim = profiles.with_values(profiles.GEOMETRIC, TRUE, "test")
    collect(CollectConfig(out=d / "rig.h5", grid=TINY, seed=5, sim=sim))
    return d / "rig.h5"


def test_calibrate_recovers_the_parameters_of_a_recorded_grid(
    recorded: Path, tmp_path: Path
) -> None:
    (tmp_path / recorded.name).symlink_to(recorded)
    obj = _objective(tmp_path, recorded, "nelder-mead", maxiter=11, popsize=3)
    out = tmp_path / "fitted.toml"
    res = runner.invoke(app, ["sim", "calibrate", str(obj), "--out", str(out)])
    assert res.exit_code == 0, res.output
    fitted = profiles.load(str(out))
    start = profiles.GEOMETRIC
    for name, want in TRUE.items():
        got = getattr(fitted, name)
        assert abs(got - want) < 0.1 * want, (name, got, want)
        assert abs(got - want) < 0.5 * abs(getattr(start, name) - want)  # it moved there
    assert fitted.profile == "objective" and "loss" in out.read_text()
    log = (tmp_path / "fitted.log.jsonl").read_text().splitlines()
    assert json.loads(log[0])["objective_sha256"]
    assert len(log) - 1 <= 6 * 12  # the budget: max(popsize x dims, 5) x (maxiter + 1)
    # The profile drives collect as a named one does.
    again = runner.invoke(
        app,
        [
            "collect",
            "--out",
            str(tmp_path / "again.h5"),
            "--sim-profile",
            str(out),
            "--n-angles",
            "4",
            "--angle-step",
            "90",
        ],
    )
    assert again.exit_code == 0, again.output


def test_an_interrupted_search_resumes_to_the_same_profile(recorded: Path, tmp_path: Path) -> None:
    (tmp_path / recorded.name).symlink_to(recorded)
    obj = _objective(tmp_path, recorded, "differential-evolution", maxiter=2, popsize=3, seed=4)
    whole = tmp_path / "whole.toml"
    assert runner.invoke(app, ["sim", "calibrate", str(obj), "--out", str(whole)]).exit_code == 0
    lines = (tmp_path / "whole.log.jsonl").read_text().splitlines()
    cut = tmp_path / "cut.log.jsonl"  # killed after four candidates, a fifth half written
    cut.write_text("\n".join(lines[:5]) + "\n" + lines[5][:40])
    part = tmp_path / "part.toml"
    args = ["sim", "calibrate", str(obj), "--out", str(part), "--log", str(cut)]
    res = runner.invoke(app, [*args, "--resume"])
    assert res.exit_code == 0, res.output
    assert f"({len(lines) - 5} measured now)" in " ".join(res.stdout.split())
    assert part.read_text() == whole.read_text()
    # Without --resume an existing log is kept, and the message says what to do.
    part.unlink()
    res = runner.invoke(app, args)
    assert res.exit_code == 2 and "--resume" in res.stderr
    resumed = cut.read_text().splitlines()  # the cut line dropped, every candidate once
    assert len(resumed) == len(lines) and all(json.loads(x) for x in resumed)
    assert not part.exists()


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("[objective]\nkind = 'paper'\n", "objective kind 'paper'"),
        ("[search]\nspeed = [1, 2]\n", "[search] speed is not a real-valued"),
        ("[search]\nedge_gain = [2, 1]\n", "low < high"),
        ("[search]\npress_control = [0, 1]\n", "is not a real-valued"),
        ('[search]\n"centre_mm[2]" = [-18, -8]\n', "centre_mm[2] is not a real-valued"),
        ('[search]\n"edge_gain[0]" = [1, 2]\n', "edge_gain[0] is not a real-valued"),
        ("[objective]\nseeds = [1, 1]\n[search]\nedge_gain = [1, 2]\n", "must differ"),
        (
            "[objective]\nseed_pairs = [[1, 2], [2, 3]]\n[search]\nedge_gain = [1, 2]\n",
            "no seed in two pairs",
        ),
        ("[objective]\nseed_pairs = []\n[search]\nedge_gain = [1, 2]\n", "list of [train"),
        (
            "[objective]\nseeds = [1, 2]\nseed_pairs = [[3, 4]]\n[search]\nedge_gain = [1, 2]\n",
            "not both",
        ),
        ("[objective]\nratio_weight = -1\n[search]\nedge_gain = [1, 2]\n", "ratio_weight"),
        ("[optimiser]\nworkers = 100000\n[search]\nedge_gain = [1, 2]\n", "or fewer"),
        ("[search]\nsample_noise_counts = [-1.0, 2.0]\n", "every low bound"),
        ("[search]\nedge_gain = [1.0, inf]\n", "finite"),
        ("[objective]\ntrials = 'many'\n[search]\nedge_gain = [1, 2]\n", "trials must be a whole"),
        ("[objective]\nseeds = ['a', 2]\n[search]\nedge_gain = [1, 2]\n", "two run seeds"),
        ("[objective]\nseeds = [-1, 2]\n[search]\nedge_gain = [1, 2]\n", "0 or more"),
        ("[targets]\np2_angle_deg = 'x'\n[search]\nedge_gain = [1, 2]\n", "finite number"),
        ("[optimiser]\nseed = 'x'\n[search]\nedge_gain = [1, 2]\n", "whole number"),
        ("[objective]\nepsilon = 5\n[search]\nedge_gain = [1, 2]\n", "epsilon"),
        ("[simulator]\nwarp = 1.0\n[search]\nedge_gain = [1, 2]\n", "'warp' is not a simulator"),
        ("[objective]\nkind = 'dataset'\n[search]\nedge_gain = [1, 2]\n", "needs dataset"),
        ("[optimiser]\nmethod = 'grid'\n[search]\nedge_gain = [1, 2]\n", "method 'grid'"),
        ("[search]\n", "names no parameter"),
        ("[search\n", "not valid TOML"),
    ],
)
def test_bad_objective_files_one_line_exit_2(tmp_path: Path, text: str, words: str) -> None:
    obj = tmp_path / "bad.toml"
    obj.write_text(text)
    out = tmp_path / "p.toml"
    res = runner.invoke(app, ["sim", "calibrate", str(obj), "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert words in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert not out.exists() and not (tmp_path / "p.log.jsonl").exists()


def test_one_entry_of_a_tuple_field_can_be_searched(tmp_path: Path) -> None:
    """`centre_mm[0]` (where the tapped line sits along the pad) is searched like a float
    field; the other entry keeps the base's value, and the profile file reads back."""
    from tactcli.calibrate import objective, search
    from tactcli.sensor import profiles

    obj_path = tmp_path / "o.toml"
    obj_path.write_text('[search]\n"centre_mm[0]" = [-18, -8]\nedge_gain = [1, 2]\n')
    obj = objective.load(obj_path)
    assert obj.start["centre_mm[0]"] == obj.base.centre_mm[0]
    sim = obj.candidate({"centre_mm[0]": -15.5, "edge_gain": 1.25})
    assert sim.centre_mm == (-15.5, obj.base.centre_mm[1]) and sim.edge_gain == 1.25
    text = search.profile_toml(
        obj,
        {"centre_mm[0]": -15.5, "edge_gain": 1.25},
        {"loss": 1.0, "candidates": 1, "statistics": {}},
    )
    prof = tmp_path / "p.toml"
    prof.write_text(text)
    back = profiles.load(str(prof))
    assert back.centre_mm == (-15.5, obj.base.centre_mm[1]) and back.edge_gain == 1.25


def test_missing_objective_and_profile_errors(tmp_path: Path) -> None:
    res = runner.invoke(app, ["sim", "calibrate", str(tmp_path / "no.toml"), "--out", "x.toml"])
    assert res.exit_code == 2 and "does not exist" in res.stderr
    res = runner.invoke(
        app, ["collect", "--out", str(tmp_path / "d.h5"), "--sim-profile", "rubber"]
    )
    assert res.exit_code == 2 and "neither a profile" in res.stderr
    bad = tmp_path / "bad-profile.toml"
    bad.write_text("[simulator]\nedge_gain = 'high'\n")
    res = runner.invoke(
        app, ["collect", "--out", str(tmp_path / "d.h5"), "--sim-profile", str(bad)]
    )
    assert res.exit_code == 2 and "edge_gain must be a number" in res.stderr


def test_sec41_statistics_verdicts_and_loss() -> None:
    at_paper = sec41.PAPER
    assert sec41.loss(at_paper) == pytest.approx(0.0)
    assert all(sec41.verdicts(at_paper).values())
    off = sec41.Sec41(3.7 * 1.5, 3.0, 12.2, 0.8, 3.3, 0.2, 9.0, 0.9)
    v = sec41.verdicts(off)
    assert not v["p1_angle_deg"] and not v["p1_class_mm"] and not v["p4_taps"]
    assert v["p2_angle_deg"] and v["p3_position_mm"]
    assert sec41.loss(off) > 1.0


def test_sim_profiles_lists_every_profile() -> None:
    res = runner.invoke(app, ["sim", "profiles"])
    assert res.exit_code == 0
    for name in profiles.PROFILES:
        assert name in res.stdout
    assert "(default)" in res.stdout


def test_the_default_profile_is_the_shipped_objectives_result() -> None:
    """The calibrated profile is the file `tactcli sim calibrate` wrote from the shipped
    objective: its hash matches that objective, and every searched parameter sits
    inside the objective's bounds."""
    import tomllib

    from tactcli.calibrate import objective

    obj = objective.load(Path(sec41.__file__).with_name("objectives") / "paper-sec41.toml")
    fitted = tomllib.loads(profiles.CALIBRATED_FILE.read_text())
    assert fitted["calibration"]["objective_sha256"] == obj.sha256
    cal = profiles.PROFILES["calibrated"]
    assert cal.profile == "calibrated" and cal.press_control == "force"
    for key, (lo, hi) in obj.bounds.items():
        name, i = objective.split_name(key)  # "centre_mm[0]": one entry of a tuple
        value = getattr(cal, name) if i is None else getattr(cal, name)[i]
        written = fitted["simulator"][name] if i is None else fitted["simulator"][name][i]
        assert lo <= value <= hi, key
        assert value == written, key


def test_the_0_1_profile_is_its_own_objectives_result() -> None:
    """tactcli 0.1.0's default stays a named profile (`calibrated-0.1`), and the file it
    came from is the objective kept beside it: a researcher can still compare with it,
    or fit it again."""
    import tomllib

    from tactcli.calibrate import objective

    obj = objective.load(Path(sec41.__file__).with_name("objectives") / "paper-sec41-0.1.toml")
    fitted = tomllib.loads(profiles.CALIBRATED_0_1_FILE.read_text())
    assert fitted["calibration"]["objective_sha256"] == obj.sha256
    old = profiles.PROFILES["calibrated-0.1"]
    assert old.profile == "calibrated-0.1" and old.run_object_offset_mm == pytest.approx(
        0.2197, abs=1e-4
    )
    assert old != profiles.PROFILES["calibrated"]


def test_a_fit_over_seed_pairs_takes_the_mean_and_reports_the_spread() -> None:
    """Each figure is averaged over the pairs and its spread is the pairs' standard
    deviation; one pair is the pair itself, bit for bit (the shipped objective's fit)."""
    a = sec41.Sec41(3.0, 0.5, 12.0, 0.8, 3.0, 0.2, 5.0, 0.9, 4.0)
    b = sec41.Sec41(4.0, 1.5, 14.0, 0.6, 4.0, 0.4, 7.0, 0.7, 1.5)
    mean, sd = sec41.mean_and_spread([a, b])
    assert mean.p2_position_mm == pytest.approx(0.7) and mean.position_ratio == pytest.approx(2.75)
    assert sd["p3_position_mm"] == pytest.approx(np.std([0.2, 0.4], ddof=1))
    one, sd1 = sec41.mean_and_spread([b])
    assert one == b and all(v == 0.0 for v in sd1.values())
    # The ratio target: met at 2.5 and above, and its loss term is 1 at 2.5, 0 at 4.
    assert sec41.verdicts(a)["position_ratio"] and not sec41.verdicts(b)["position_ratio"]
    at = sec41.loss(replace(a, position_ratio=2.5), ratio_weight=1.0)
    assert at - sec41.loss(a, ratio_weight=1.0) == pytest.approx(1.0)
    assert sec41.loss(a, ratio_weight=0.0) == sec41.loss(replace(a, position_ratio=1.0))


def test_the_seed_pairs_objective_loads_three_independent_pairs() -> None:
    from tactcli.calibrate import objective

    obj = objective.load(Path(sec41.__file__).with_name("objectives") / "paper-sec41.toml")
    assert obj.seed_pairs == ((1, 2), (3, 4), (5, 6)) and obj.ratio_weight == 1.0
    # every run-to-run and repeatability term has a physical bound: the robot's ~20 um
    assert obj.bounds["run_object_offset_mm"][1] <= 0.03
    assert obj.bounds["xy_repeatability_mm"][1] <= 0.03


def _children(pid: int) -> list[int]:
    """The processes whose parent is `pid` (from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        if int(stat.rpartition(")")[2].split()[1]) == pid:
            out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rpartition(")")[2].split()[0]
    except OSError:
        return False
    return state != "Z"


def _dispositions(pid: int) -> tuple[bool, bool]:
    """(SIGINT ignored, SIGTERM caught) for a process, from /proc/PID/status."""
    masks = {}
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        key, _, value = line.partition(":")
        if key in ("SigIgn", "SigCgt"):
            masks[key] = int(value.strip(), 16)
    return bool(masks["SigIgn"] >> (2 - 1) & 1), bool(masks["SigCgt"] >> (15 - 1) & 1)


def test_sigterm_stops_a_calibration_and_its_workers(tmp_path: Path) -> None:
    """SIGTERM (timeout, systemd) to `sim calibrate`: the search stops as on Ctrl-C, its
    pool's workers are terminated with it (none left running under init), and the log
    keeps what was measured for --resume."""
    import signal
    import subprocess
    import sys
    import time

    obj = tmp_path / "o.toml"
    obj.write_text(
        "[objective]\nseeds = [1, 2]\ntrials = 50\n"
        '[simulator]\nbase = "geometric"\n[search]\nedge_gain = [0.5, 8.0]\n'
        "[optimiser]\nmaxiter = 3\npopsize = 4\nworkers = 2\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-m", "tactcli", "sim", "calibrate", str(obj), "--out",
         str(tmp_path / "p.toml")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        while proc.poll() is None and len(_children(proc.pid)) < 2:  # the workers are up
            time.sleep(0.02)
        workers = _children(proc.pid)
        assert len(workers) >= 2, proc.communicate()
        # each worker takes SIGTERM at its default (it dies at once when the search stops
        # it) and ignores SIGINT (a terminal's Ctrl-C stops the search, which stops them)
        wait_until(lambda: all(_dispositions(w) == (True, False) for w in workers),
                   what="the workers' signal dispositions")  # fmt: skip
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 130, err
        gone_by = time.monotonic() + 60  # terminated, not orphaned: a state, bounded
        while any(_alive(w) for w in workers) and time.monotonic() < gone_by:
            time.sleep(0.02)
        assert not [w for w in workers if _alive(w)], "workers outlived the search"
        assert (tmp_path / "p.log.jsonl").exists() and not (tmp_path / "p.toml").exists()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
