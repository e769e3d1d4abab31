"""Contour following: the control layer's functions, the engine on toy models, the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from tactcli.cli import app
from tactcli.evidence import draws
from tactcli.explore import control
from tactcli.explore.control import Prediction, Strategy
from tactcli.explore.engine import follow
from tactcli.explore.metrics import contour_metrics, corners, edge_points
from tactcli.explore.run import random_starts
from tactcli.explore.sources import ReplaySource
from tactcli.explore.trace import FollowParams
from tactcli.paper import CIRCLE_RADIUS_MM as PAPER_CIRCLE_RADIUS_MM
from tactcli.perception.active import BeliefOnMove
from tactcli.shapes.library import load_shape
from tests.helpers import ctrl_c_heard

from .helpers import follow_circle, noisy_bank, perfect_bank

runner = CliRunner()


@pytest.mark.parametrize("shape", ["square", "star"])
def test_perfect_replay_goes_round_corners(shape: str) -> None:
    """Perfectly informative taps on outlines with corners: beyond a convex corner the true
    angle turns with the distance field, so the fingertip follows the corner round and
    every loop closes with no angle error (compiled and vectorised alike)."""
    outline = load_shape(shape)
    src = ReplaySource(outline, perfect_bank(), draws.key(5))
    start = random_starts(outline, 4, 1, (-2.0, 2.0))
    for use_compiled in (False, True):
        p = FollowParams(threshold=np.full(4, 0.9), max_decisions=200, compiled=use_compiled)
        tr = follow(src, start, p)
        assert np.all(tr.closed)
        assert np.nanmax(tr.angle_error) == 0.0


def test_forward_model_shifts_by_exactly_one_class() -> None:
    belief = np.zeros(72 * 18)
    belief[3 * 18 + 7] = 0.6
    belief[71 * 18 + 2] = 0.4
    out = control.forward_shift(belief, 72, 18, 1)
    assert out[4 * 18 + 7] == 0.6 and out[0 * 18 + 2] == 0.4  # wraps round 360 deg
    assert out.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(control.forward_shift(out, 72, 18, -1), belief)


def test_strategy_mixtures_and_moves() -> None:
    p = np.array([0.7, 0.3, 0.0, 0.0])
    np.testing.assert_allclose(control.weighted_prior(p, 0.5), [0.475, 0.275, 0.125, 0.125])
    q = np.array([0.0, 0.0, 1.0, 0.0])
    np.testing.assert_allclose(control.weighted_posterior(p, q, 0.25), [0.175, 0.075, 0.75, 0])
    np.testing.assert_allclose(
        control.exploratory_move(np.array([90.0]), 2.0), [[0.0, 2.0]], atol=1e-12
    )
    # Edge angle 90 deg: the outward normal points along +x.
    np.testing.assert_allclose(
        control.normal_move(np.array([90.0]), np.array([1.5])), [[1.5, 0.0]], atol=1e-12
    )


def test_perfect_model_replay_follows_the_circle_exactly_and_closes() -> None:
    tr = follow_circle(perfect_bank(), Strategy.none, 0.0, 0.9)
    assert np.all(tr.closed)
    assert np.nanmax(tr.angle_error) == 0.0 and np.nanmax(tr.position_error) == 0.0
    # Every decision takes one tap, so no repositioning: the fingertip keeps (and, stepping
    # along chords, slowly widens) its start offset x0, needing at least pi (R + x0) steps.
    r = np.hypot(*tr.start.T)
    assert np.all(np.abs(r - PAPER_CIRCLE_RADIUS_MM) <= 8.5)
    assert np.all(tr.n_decisions >= np.pi * r - 2)


@pytest.mark.parametrize("strategy", [Strategy.weighted_prior, Strategy.weighted_posterior])
@pytest.mark.parametrize("theta", [0.0, 0.6])
def test_alpha_zero_reproduces_none(strategy: Strategy, theta: float) -> None:
    bank = noisy_bank()
    a = follow_circle(bank, Strategy.none, 0.0, theta)
    b = follow_circle(bank, strategy, 0.0, theta)
    for f in ("angle_dec", "position_dec", "taps", "position", "n_decisions"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


def test_weighted_prior_alpha_one_decides_from_the_prior_after_the_first_decision() -> None:
    tr = follow_circle(noisy_bank(), Strategy.weighted_prior, 1.0, 0.6)
    for i in range(len(tr.start)):
        k = int(tr.n_decisions[i])
        assert tr.taps[i, 0] >= 1
        assert np.all(tr.taps[i, 1:k] == 0)  # no new data after the first decision
        # ... and each later decision is the previous one turned by the forward model.
        np.testing.assert_allclose(np.diff(tr.angle_dec[i, :k]) % 360.0, 5.0)


def test_both_strategies_beat_none_with_an_exact_forward_model() -> None:
    """On the paper's circle the forward model is exact, so past decisions help (Sec. 4.2):
    with weak taps, the weighted prior and the weighted posterior carrying a joint belief
    (`mixture`, `posterior`) halve `none`'s angle error. The `angle` reading spreads the
    positions flat at each decision, so it gives up the position belief that `none` carries
    through the moves (the motion step) and gains less."""
    bank = noisy_bank(3)
    none = contour_metrics(follow_circle(bank, Strategy.none, 0.0, 0.6, n=10))
    cases = [(Strategy.weighted_posterior, 0.7, Prediction.mixture)]
    cases += [(Strategy.weighted_prior, 0.5, p) for p in Prediction]
    for strategy, alpha, prediction in cases:
        m = contour_metrics(follow_circle(bank, strategy, alpha, 0.6, n=10, prediction=prediction))
        bound = 1.0 if prediction is Prediction.angle else 0.5
        assert m.angle_error_deg.mean() < bound * none.angle_error_deg.mean(), prediction


def test_a_carried_mixture_follows_the_moves_only_with_the_motion_step() -> None:
    """With decisive taps, eq. 13's mixture carried forward (`mixture`) weighs its own
    prediction against the taps: the true class reaches at most (1 - alpha) + alpha
    P_fwd(true). Without the motion step (`keep`, tactcli 0.1.0) that prediction stays at
    the position class the fingertip has left, so it locks in 15-20 deg off; with it
    (`shift`) the prediction is where the fingertip is and the mixture follows, if
    less closely than the posterior carried forward (`posterior`, the default), which
    follows the taps as `none` does (docs/exploration.md, the readings of eqs. 11-14)."""
    bank = noisy_bank(3)
    rows = np.arange(len(bank.log_lik))
    bank.log_lik[rows, rows // 2] += 8.0  # +12 nats for a tap's own class: decisive

    def error(strategy: Strategy, alpha: float, p: Prediction, on_move: BeliefOnMove) -> float:
        circle = load_shape("circle")
        src = ReplaySource(circle, bank, draws.key(5))
        params = FollowParams(
            strategy=strategy,
            alpha=np.full(10, alpha),
            threshold=np.full(10, 0.6),
            fixation_class=9,
            max_decisions=120,
            prediction=p,
            belief_on_move=on_move,
        )
        tr = follow(src, random_starts(circle, 10, 1, (-8.5, 8.5)), params)
        return float(contour_metrics(tr).angle_error_deg.mean())

    wp = Strategy.weighted_posterior
    assert error(Strategy.none, 0.0, Prediction.posterior, BeliefOnMove.shift) < 0.5
    assert error(wp, 0.9, Prediction.mixture, BeliefOnMove.keep) > 10.0
    mixture = error(wp, 0.9, Prediction.mixture, BeliefOnMove.shift)
    for p in (Prediction.posterior, Prediction.angle):
        assert error(wp, 0.9, p, BeliefOnMove.shift) < min(1.5, mixture), p
    assert mixture < 2.0


def test_live_sim_on_the_square_reports_its_corners(
    small_data: dict[str, Path], tmp_path: Path
) -> None:
    """On the square every corner turns the edge by 90 deg; live-sim finds them."""
    from tactcli.collect.grid import GridConfig
    from tactcli.collect.run import CollectConfig
    from tactcli.collect.run import run as collect
    from tactcli.explore.run import ExploreConfig, run
    from tactcli.train.run import TrainConfig
    from tactcli.train.run import run as train

    grid = GridConfig(angle_step_deg=10.0, n_angles=36)
    collect(CollectConfig(out=tmp_path / "t.h5", grid=grid))
    train(TrainConfig(tmp_path / "t.h5", tmp_path / "m.h5"))
    r = run(
        ExploreConfig(
            model=tmp_path / "m.h5",
            out=tmp_path / "sq.h5",
            live="sim",
            shape="square",
            strategy=Strategy.weighted_prior,
            alpha=0.5,
            threshold=0.8,
            delta_deg=0.0,
            seed=0,
        )
    )
    tr = r.trace
    assert tr is not None and tr.closed[0]
    found = edge_points(tr, 0)[corners(tr, 0)]
    true = np.array([[20, 20], [-20, 20], [-20, -20], [20, -20]], dtype=float)
    near = [np.min(np.hypot(*(found - c).T)) < 6.0 for c in true]
    assert sum(near) >= 3 and len(found) <= 6, (found, near)
    with h5py.File(tmp_path / "sq.h5") as f:
        assert f["runs/corners"].shape[1] == 4 and len(f["runs/corners"]) >= 3


def test_explore_cli_replay_writes_the_metrics(small_data: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "e.h5"
    res = runner.invoke(
        app,
        [
            "explore",
            "--model",
            str(small_data["model"]),
            "--replay",
            str(small_data["test"]),
            "--strategy",
            "weighted-posterior",
            "--alpha",
            "0.5",
            "--delta",
            "30",
            "--contours",
            "3",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    with h5py.File(out) as f:
        assert f.attrs["tactcli_format"] == "exploration"
        for name in (
            "angle_error_deg",
            "position_error_mm",
            "taps_per_decision",
            "taps",
            "moves",
            "closed",
            "hausdorff_mm",
        ):
            assert f[f"metrics/{name}"].shape == (3,)
        assert f["runs/angle_dec_deg"].shape[0] == 3 and f["taps/log"].shape[1] == 5
        assert json.loads(f.attrs["options_json"])["strategy"] == "weighted-posterior"
    assert "angle error" in res.stdout and "mean over 3 contours" in res.stdout


def test_user_shapes_from_files(tmp_path: Path) -> None:
    (tmp_path / "tri.json").write_text(json.dumps({"vertices": [[0, 0], [30, 0], [0, 30]]}))
    (tmp_path / "tri.csv").write_text("x,y\n0,0\n30,0\n0,30\n")
    (tmp_path / "sq.svg").write_text(
        '<svg xmlns="http://www.w3.org/2000/svg"><path d="M 0 0 h 20 v 20 h -20 z"/></svg>'
    )
    (tmp_path / "blob.svg").write_text(
        '<svg><path d="M0,0 C10,-5 20,5 20,10 S10,25 0,20 Q-5,10 0,0 Z"/></svg>'
    )
    tri_j, tri_c = load_shape(str(tmp_path / "tri.json")), load_shape(str(tmp_path / "tri.csv"))
    assert tri_j.perimeter_mm == pytest.approx(60 + 30 * np.sqrt(2))
    np.testing.assert_allclose(tri_c.perimeter_mm, tri_j.perimeter_mm)
    assert load_shape(str(tmp_path / "sq.svg")).perimeter_mm == pytest.approx(80.0)
    blob = load_shape(str(tmp_path / "blob.svg"))
    assert blob.signed_distance(np.array([[10.0, 10.0]]))[0] < 0


def test_explore_bad_input_one_line_exit_2(small_data: dict[str, Path], tmp_path: Path) -> None:
    (tmp_path / "bad.json").write_text("{not json")
    (tmp_path / "cross.json").write_text(json.dumps([[0, 0], [30, 0], [30, 30], [10, -10]]))
    (tmp_path / "line.svg").write_text('<svg><line x1="0" y1="0" x2="10" y2="0"/></svg>')
    m = ["explore", "--model", str(small_data["model"]), "--out", str(tmp_path / "o.h5")]
    rp = ["--replay", str(small_data["test"])]
    cases = [
        (m, "either --replay"),
        ([*m, *rp, "--live", "sim"], "either --replay"),
        ([*m, *rp, "--alpha", "1.5"], "--alpha"),
        ([*m, *rp, "--threshold", "1"], "--threshold"),
        ([*m, *rp, "--shape", "hexagon"], "unknown shape"),
        ([*m, *rp, "--shape", str(tmp_path / "bad.json")], "cannot read the shape"),
        ([*m, *rp, "--shape", str(tmp_path / "cross.json")], "crosses itself"),
        ([*m, *rp, "--shape", str(tmp_path / "line.svg")], "no closed shape"),
        ([*m, *rp, "--step", "0"], "--step"),
        ([*m, "--live", "sim", "--sweep"], "--sweep replays"),
        ([*m, *rp, "--resume"], "--resume continues an interrupted --sweep"),
        ([*m, *rp, "--sim-profile", "ideal"], "--sim-profile chooses the simulated finger"),
        ([*m, "--live", "sim", "--sim-profile", "rubber"], "neither a profile"),
    ]
    for args, words in cases:
        res = runner.invoke(app, args)
        assert res.exit_code == 2, (args, res.output)
        assert len(res.stderr.strip().splitlines()) == 1 and words in res.stderr, res.stderr
    assert not (tmp_path / "o.h5").exists()
    # Choices typer checks itself: exit 2, the bad value named.
    res = runner.invoke(app, [*m, *rp, "--prediction", "hunch"])
    assert res.exit_code == 2 and "hunch" in res.output


def test_interrupted_sweep_resumes_to_the_same_tables(
    small_data: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tactcli.errors import OutputExistsError, UsageError
    from tactcli.explore import sweep as explore_sweep
    from tactcli.explore.sweep import SweepConfig, partial_path
    from tactcli.formats import exploration

    base = dict(
        model=small_data["model"],
        replay=small_data["test"],
        contours=3,
        alphas=(0.0, 0.5),
        thresholds=(0.2, 0.9),
        delta_deg=30.0,
        chunk_cells=1,
    )
    whole = tmp_path / "whole.h5"
    explore_sweep.run(SweepConfig(out=whole, **base))  # type: ignore[arg-type]
    out = tmp_path / "cut.h5"
    calls = [0]

    def stop(done: int, total: int) -> None:
        calls[0] += 1
        if calls[0] == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        explore_sweep.run(SweepConfig(out=out, **base), progress=stop)  # type: ignore[arg-type]
    assert partial_path(out).exists() and not out.exists()
    with pytest.raises(OutputExistsError, match="--resume"):
        explore_sweep.run(SweepConfig(out=out, **base))  # type: ignore[arg-type]
    with pytest.raises(UsageError, match="contours differs"):
        explore_sweep.run(SweepConfig(out=out, resume=True, **{**base, "contours": 4}))  # type: ignore[arg-type]
    r = explore_sweep.run(SweepConfig(out=out, resume=True, **base))  # type: ignore[arg-type]
    # every chunk that finished before the stop was kept, not only whole batches
    assert r.summary["chunks_resumed"] == 5 and not partial_path(out).exists()
    _, a = exploration.read(whole)
    _, b = exploration.read(out)
    for g in a:
        for k in a[g]:
            np.testing.assert_array_equal(a[g][k], b[g][k], err_msg=f"{g}/{k}")
    with pytest.raises(UsageError, match="already complete"):
        explore_sweep.run(SweepConfig(out=out, resume=True, **base))  # type: ignore[arg-type]


def test_ctrl_c_during_a_sweep_says_how_to_resume(
    small_data: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import tactcli.cli.explore as cli_explore

    def interrupted(*_: object, **__: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_explore, "sweep_run", interrupted)
    out = tmp_path / "s.h5"
    m, t = str(small_data["model"]), str(small_data["test"])
    res = runner.invoke(app, ["explore", "--model", m, "--replay", t, "--sweep", "--out", str(out)])
    assert res.exit_code == 130
    assert f"{out}.partial" in res.stderr and "--resume" in res.stderr


def test_live_sim_taps_with_the_finger_the_model_was_trained_on(
    small_data: dict[str, Path], tmp_path: Path
) -> None:
    """The model keeps its training simulator; a live-sim run taps with it, records it,
    and `--sim-profile` swaps it."""
    with h5py.File(small_data["model"]) as f:
        trained = json.loads(f.attrs["simulator_json"])
    base = ["explore", "--model", str(small_data["model"]), "--live", "sim"]
    base += ["--shape", "circle-2cm", "--max-decisions", "3", "--delta", "30"]
    runs = {}
    for name, extra in (("same", []), ("ideal", ["--sim-profile", "ideal"])):
        out = tmp_path / f"{name}.h5"
        res = runner.invoke(app, [*base, *extra, "--out", str(out)])
        assert res.exit_code == 0, res.output
        with h5py.File(out) as f:
            runs[name] = json.loads(f.attrs["rig_json"])["simulator"]
    assert runs["same"] == trained and trained["profile"] == "calibrated"
    assert runs["ideal"]["model"] == "ideal" and runs["ideal"]["profile"] == "ideal"


@pytest.mark.parametrize("evidence", ["mean", "taxel-sum", "sum"])
def test_alpha_zero_reproduces_none_under_every_normalisation(
    small_data: dict[str, Path], tmp_path: Path, evidence: str
) -> None:
    """Eq. 2's normalisation changes how fast beliefs move, never what alpha = 0 means:
    each strategy at alpha 0 replays exactly the decisions of `none` (every reading)."""
    model = tmp_path / "m.h5"
    res = runner.invoke(
        app, ["train", str(small_data["train"]), "--evidence", evidence, "--out", str(model)]
    )
    assert res.exit_code == 0, res.output
    base = ["explore", "--model", str(model), "--replay", str(small_data["test"])]
    base += ["--delta", "30", "--contours", "3", "--threshold", "0.8", "--max-decisions", "25"]
    runs = {}
    for name, extra in (
        ("none", []),
        ("prior", ["--strategy", "weighted-prior", "--alpha", "0"]),
        ("posterior", ["--strategy", "weighted-posterior", "--alpha", "0"]),
        (
            "mixture",
            ["--strategy", "weighted-posterior", "--alpha", "0", "--prediction", "mixture"],
        ),
    ):
        out = tmp_path / f"{name}.h5"
        assert runner.invoke(app, [*base, *extra, "--out", str(out)]).exit_code == 0
        with h5py.File(out) as f:
            runs[name] = {k: f["runs"][k][()] for k in ("angle_dec_deg", "taps", "position")}
    for name in ("prior", "posterior", "mixture"):
        for k, v in runs["none"].items():
            np.testing.assert_array_equal(runs[name][k], v, err_msg=f"{name} {k}")


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGKILL"])
def test_a_stopped_sweep_resumes_bit_exact(
    small_data: dict[str, Path], tmp_path: Path, sig: str
) -> None:
    """kill mid-sweep, once a chunk has finished (its progress line says so). SIGTERM (a
    batch system's stop) ends it as Ctrl-C does, with its checkpoint written; SIGKILL:
    the last checkpoint survives whole. Either way --resume ends with the uninterrupted
    tables."""
    import os
    import signal
    import subprocess
    import sys

    import h5py

    from tactcli.formats import exploration
    from tactcli.pipeline import progress

    args = [
        "explore", "--model", str(small_data["model"]), "--replay", str(small_data["test"]),
        "--sweep", "--contours", "500", "--alphas", "0,0.3,0.6,0.9", "--thresholds",
        "0.2,0.5,0.9", "--chunk-cells", "1",
    ]  # fmt: skip
    whole = tmp_path / "whole.h5"
    assert runner.invoke(app, [*args, "--out", str(whole)]).exit_code == 0
    out = tmp_path / "cut.h5"
    part = out.with_name(out.name + ".partial")
    proc = subprocess.Popen(
        [sys.executable, "-m", "tactcli", *args, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=ctrl_c_heard,
        env={**os.environ, progress.ENV: progress.LINES},  # progress as lines on stderr
    )
    assert proc.stderr is not None
    seen: list[str] = []
    for line in proc.stderr:  # the sweep runs: wait until its first chunk (of 12) is done
        seen.append(line)
        got = progress.parse_line(line)
        if got is not None and got[0] > 0:
            assert got[0] < got[1], "the sweep ended before it could be stopped"
            break
    os.kill(proc.pid, getattr(signal, sig))
    _, rest = proc.communicate(timeout=120)
    err = "".join(seen) + rest

    def checkpoint_readable() -> bool:
        try:
            with h5py.File(part, "r") as f:
                return "identity" in f.attrs
        except OSError:
            return False

    assert not out.exists() and "Traceback" not in err
    if sig == "SIGTERM":
        assert proc.returncode == 130, err
        assert "--resume" in err and checkpoint_readable()
        with h5py.File(part, "r") as f:
            assert len(f) >= 1  # the finished chunk was kept
    res = runner.invoke(app, [*args, "--out", str(out), "--resume"])
    assert res.exit_code == 0, res.output
    _, a = exploration.read(whole)
    _, b = exploration.read(out)
    for g in a:
        for k in a[g]:
            np.testing.assert_array_equal(a[g][k], b[g][k], err_msg=f"{g}/{k}")


def test_lost_reasons_are_a_list_of_strings_one_a_contour(
    small_data: dict[str, Path], tmp_path: Path
) -> None:
    import h5py

    from tactcli.formats import exploration

    out = tmp_path / "r.h5"
    args = ["explore", "--model", str(small_data["model"]), "--replay", str(small_data["test"])]
    res = runner.invoke(app, [*args, "--passive", "--contours", "4", "--out", str(out)])
    assert res.exit_code == 0, res.output
    with h5py.File(out) as f:
        assert f.attrs["lost_reasons"].shape == (4,)  # an array in the file, not JSON text
    reasons = exploration.read(out)[0]["lost_reasons"]
    assert isinstance(reasons, list) and len(reasons) == 4
    assert all(isinstance(r, str) for r in reasons)
