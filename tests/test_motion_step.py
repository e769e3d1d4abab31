"""Active perception's motion step: the belief moves with the fingertip's repositioning
(`--belief-on-move shift`), one kernel function every loop calls, held to numpy."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tactcli.collect.run import CollectConfig
from tactcli.collect.run import run as collect
from tactcli.evaluate.montecarlo import run_batched
from tactcli.evaluate.reference import run_plain, run_trials
from tactcli.evaluate.run import EvaluateConfig
from tactcli.evaluate.run import run as evaluate
from tactcli.evidence import draws
from tactcli.perception import active, kernel
from tactcli.perception.active import BeliefOnMove
from tactcli.sensor import profiles
from tactcli.train.run import TrainConfig
from tactcli.train.run import run as train

from .conftest import SMALL_GRID
from .test_perception import toy_bank

N_A, N_P = 4, 7


def _compiled(angle_major: np.ndarray, d: int, dtype: type = np.float64) -> np.ndarray:
    """The kernel's shift on an angle-major belief, through its position-major layout."""
    pm = np.ascontiguousarray(angle_major.reshape(N_A, N_P).T.astype(dtype)).ravel()
    kernel.shift_positions(pm, d, N_A)
    return pm.reshape(N_P, N_A).T.ravel()


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_an_in_range_shift_is_an_exact_permutation(dtype: type) -> None:
    rng = np.random.default_rng(1)
    for d in (-3, -1, 1, 2, 3):
        b = rng.random((N_A, N_P)).astype(dtype)
        # no mass where the move would carry it past an end
        b[:, N_P - d :] = 0.0 if d > 0 else b[:, N_P - d :]
        b[:, :-d] = 0.0 if d < 0 else b[:, :-d]
        b /= b.sum()
        want = np.roll(b, d, axis=1)
        np.testing.assert_array_equal(_compiled(b.ravel(), d, dtype), want.ravel())
        np.testing.assert_array_equal(active.shift_positions(b.ravel(), d, N_A, N_P), want.ravel())


def test_a_zero_move_keeps_the_belief_and_mass_is_kept_at_the_ends() -> None:
    rng = np.random.default_rng(2)
    b = rng.random(N_A * N_P)
    b /= b.sum()
    np.testing.assert_array_equal(_compiled(b, 0), b)
    for d in range(-9, 10):
        got = _compiled(b, d)
        ref = active.shift_positions(b, d, N_A, N_P)
        np.testing.assert_allclose(got, ref, rtol=1e-15, atol=0)
        assert got.sum() == pytest.approx(1.0, abs=1e-15)
        # the angle marginal is untouched: the move is along position only
        np.testing.assert_allclose(got.reshape(N_A, N_P).sum(1), b.reshape(N_A, N_P).sum(1))
        # the classes uncovered by the move are empty; the end it moved toward absorbs
        j = got.reshape(N_A, N_P)
        if d > 0:
            assert np.all(j[:, : min(d, N_P - 1)] == 0)
            np.testing.assert_allclose(
                j[:, -1], b.reshape(N_A, N_P)[:, max(N_P - 1 - d, 0) :].sum(1)
            )
        elif d < 0:
            assert np.all(j[:, max(N_P + d, 1) :] == 0)
    # per-row moves, as the vectorised engine shifts each contour by its own move
    rows = rng.random((3, N_A * N_P))
    moved = active.shift_positions(rows, np.array([0, 2, -1]), N_A, N_P)
    for i, d in enumerate((0, 2, -1)):
        np.testing.assert_allclose(moved[i], _compiled(rows[i], d), rtol=1e-15, atol=0)


def test_moves_of_zero_make_shift_and_keep_the_same_trials() -> None:
    """Evidence that always puts the fingertip at the fixation: every move is zero, so
    the motion step changes nothing, in the compiled loop and the numpy reference."""
    bank = toy_bank()
    lik = bank.log_lik.reshape(len(bank.log_lik), bank.n_angles, bank.n_positions)
    rng = np.random.default_rng(3)
    lik[:] = rng.normal(-5, 1.0, lik.shape)
    lik[:, :, 2] += 8.0  # the fixation class 2 is always the MAP position
    th = np.array([0.3, 0.9])
    for run in (run_batched, run_trials):
        a = run(bank, np.arange(200), th, "active", 12, 2, draws.key(5), on_move="shift")
        b = run(bank, np.arange(200), th, "active", 12, 2, draws.key(5), on_move="keep")
        for f in ("angle_error_deg", "position_error_mm", "decision_taps"):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


@pytest.mark.parametrize("evidence_sd", [1.5, 6.0])
def test_the_compiled_motion_step_equals_the_numpy_references(evidence_sd: float) -> None:
    rng = np.random.default_rng(8)
    bank = toy_bank()
    bank.log_lik[:] = rng.normal(-5, evidence_sd, bank.log_lik.shape)
    th = np.array([0.2, 0.6, 0.9, 0.99])
    a = run_batched(bank, np.arange(400), th, "active", 20, 2, draws.key(13), on_move="shift")
    b = run_trials(bank, np.arange(400), th, "active", 20, 2, draws.key(13), on_move="shift")
    k = run_batched(bank, np.arange(400), th, "active", 20, 2, draws.key(13), on_move="keep")
    for f in ("angle_error_deg", "position_error_mm", "decision_taps", "capped"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    assert not np.array_equal(a.position_error_mm, k.position_error_mm)  # it does act
    for i in range(0, 400, 20):  # and the one-trial loop written from the definition
        for j, t in enumerate(th):
            ae, pe, taps, cap = run_plain(bank, i, float(t), "active", 20, 2, draws.key(13))
            assert (a.decision_taps[i, j], a.capped[i, j]) == (taps, cap)
            assert a.angle_error_deg[i, j] == ae
            assert abs(a.position_error_mm[i, j] - pe) < 1e-12


def test_decisive_taps_land_the_belief_on_the_fixation_with_the_fingertip() -> None:
    """One decisive tap, one move to the fixation: with the motion step the belief
    moved there too, so the second tap's decision is exact (kept, it is split)."""
    bank = toy_bank()
    bank.log_lik[bank.log_lik < 0] = -3.0
    ids = np.arange(200)
    r = run_batched(bank, ids, np.array([0.999]), "active", 2, 2, draws.key(4), on_move="shift")
    k = run_batched(bank, ids, np.array([0.999]), "active", 2, 2, draws.key(4), on_move="keep")
    assert np.all(r.position_error_mm == 0)
    assert np.any(k.position_error_mm > 0)


@pytest.fixture(scope="module")
def ideal_data(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("ideal")
    sim = profiles.PROFILES["ideal"]
    collect(CollectConfig(out=d / "train.h5", grid=SMALL_GRID, seed=1, sim=sim))
    collect(CollectConfig(out=d / "test.h5", grid=SMALL_GRID, seed=2, sim=sim))
    train(TrainConfig(d / "train.h5", d / "model.h5"))
    return {"test": d / "test.h5", "model": d / "model.h5", "dir": d}


def test_on_the_ideal_profile_active_position_is_no_worse_than_passive(
    ideal_data: dict[str, Path],
) -> None:
    """Where the evidence is not in question, moving to the fixation can only help the
    position estimate, at every threshold, once the belief follows the moves."""
    th = (0.05, 0.3, 0.6, 0.9, 0.99)

    def go(on_move: BeliefOnMove) -> dict[str, np.ndarray]:
        cfg = EvaluateConfig(
            ideal_data["test"],
            ideal_data["model"],
            ideal_data["dir"] / f"ev-{on_move}.h5",
            thresholds=th,
            trials=600,
            belief_on_move=on_move,
        )
        f = evaluate(cfg).file
        assert json.loads(f.attrs["options_json"])["belief_on_move"] == on_move.value
        return {m: r.summary["position_error_mm"] for m, r in f.modes.items()}

    shift, keep = go(BeliefOnMove.shift), go(BeliefOnMove.keep)
    assert np.all(shift["active"] <= shift["passive"] + 1e-12), shift
    assert np.any(keep["active"] > keep["passive"]), keep  # the stale belief's cost


def test_the_online_perceiver_shifts_its_belief_by_the_move_it_was_told(
    small_data: dict[str, Path],
) -> None:
    from tactcli.formats import model as model_file
    from tactcli.perception.perceiver import Perceiver

    model = model_file.load(small_data["model"])
    p = Perceiver(model, threshold=0.999, fixation_mm=0.5)
    p.log_post = np.log(np.full(model.n_classes, 1e-12))
    p.log_post[3 * model.n_positions + 4] = 0.0  # angle class 3, position class 4
    before = p.posterior.reshape(model.n_angles, model.n_positions)
    step = float(np.median(np.diff(model.class_position_mm)))
    p.moved(3 * step)
    after = p.posterior.reshape(model.n_angles, model.n_positions)
    assert after[3].argmax() == 7
    np.testing.assert_allclose(after.sum(), 1.0)
    np.testing.assert_allclose(after[:, 3:-1], before[:, :-4])  # in range: a pure shift
    np.testing.assert_allclose(after[:, -1], before[:, -4:].sum(1))  # the end absorbs
    assert np.all(after[:, :3] == 0)  # uncovered


def test_the_engines_batched_motion_step_equals_the_numpy_reference_bit_for_bit() -> None:
    """kernel.shift_angle_major (the live engine's) against active.shift_positions (the
    einsum reference it replaced): the same bits, moves past either end included."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        m = int(rng.integers(1, 17))
        b = rng.random((m, 72 * 18))
        b /= b.sum(axis=1, keepdims=True)
        d = rng.integers(-20, 21, m)
        want = active.shift_positions(b, d, 72, 18)
        np.testing.assert_array_equal(kernel.shift_angle_major(b, d, 72, 18), want)
