"""The Bayes core (eqs. 3-9) and the Monte Carlo against definitions and toy models."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from tactcli.evaluate.montecarlo import TrialResults, run_batched
from tactcli.evaluate.reference import run_plain, run_trials
from tactcli.evidence import draws
from tactcli.evidence.bank import EvidenceBank
from tactcli.formats import model as model_file
from tactcli.perception import active, bayes, decision


def test_update_equals_brute_force_bayes() -> None:
    rng = np.random.default_rng(0)
    prior = rng.dirichlet(np.ones(6))
    lik = rng.uniform(0.01, 1.0, 6)
    want = prior * lik / np.sum(prior * lik)  # eqs. 3-4
    got = np.exp(bayes.update(np.log(prior), np.log(lik)))
    np.testing.assert_allclose(got, want, rtol=1e-12)


@settings(max_examples=200, deadline=None)
@given(
    arrays(np.float64, (3, 24), elements=st.floats(-1e6, 1e3)),
    arrays(np.float64, (3, 24), elements=st.floats(-1e6, 1e3)),
)
def test_beliefs_stay_normalised_and_finite(prior: np.ndarray, lik: np.ndarray) -> None:
    post = bayes.update(bayes.log_normalize(prior), lik)
    assert np.all(np.isfinite(post))
    p = np.exp(post)
    np.testing.assert_allclose(p.sum(axis=-1), 1.0, rtol=1e-9)
    ab, pb = bayes.marginals(p, 4, 6)
    np.testing.assert_allclose(ab.sum(-1), 1.0, rtol=1e-9)
    np.testing.assert_allclose(pb.sum(-1), 1.0, rtol=1e-9)


def test_marginals_and_decisions() -> None:
    p = np.zeros(12)
    p[2 * 3 + 1] = 0.7  # angle 2, position 1
    p[0] = 0.3
    ab, pb = bayes.marginals(p, 4, 3)
    np.testing.assert_allclose(ab, [0.3, 0, 0.7, 0])
    np.testing.assert_allclose(pb, [0.3, 0.7, 0])
    assert decision.crossed(ab, 0.69) and not decision.crossed(ab, 0.7)
    assert decision.map_class(ab) == 2
    np.testing.assert_allclose(
        decision.circular_error_deg(np.array([355.0]), np.array([5.0])), [10.0]
    )


def test_active_policy() -> None:
    np.testing.assert_allclose(active.move_mm(0.5, np.array([-3.5, 2.5])), [4.0, -2.0])
    moved = active.reposition_class(np.array([0, 17, 5]), np.array([2, 10, 5]), 9, 18)
    assert moved.tolist() == [7, 16, 9]
    assert active.reposition_class(np.array([1]), np.array([17]), 9, 18).tolist() == [0]


def toy_bank(
    n_angles: int = 6, n_positions: int = 5, taps_per_class: int = 3, informative: bool = True
) -> EvidenceBank:
    """Taps that identify their class exactly (or not at all)."""
    n = n_angles * n_positions
    cls = np.repeat(np.arange(n), taps_per_class)
    if informative:
        ll = np.full((len(cls), n), -50.0)
        ll[np.arange(len(cls)), cls] = 0.0
    else:
        ll = np.zeros((len(cls), n))
    order = np.argsort(cls, kind="stable")
    starts = np.searchsorted(cls[order], np.arange(n + 1))
    return EvidenceBank(
        ll,
        order,
        starts,
        n_angles,
        n_positions,
        np.arange(n_angles) * 60.0,
        np.arange(n_positions) - 2.0,
    )


@pytest.mark.parametrize("run_trials", [run_batched, run_trials], ids=["compiled", "numpy"])
def test_threshold_zero_stops_after_one_tap(run_trials: Callable[..., TrialResults]) -> None:
    bank = toy_bank(informative=False)
    r = run_trials(bank, np.arange(200), np.array([0.0]), "passive", 20, 2, draws.key(1))
    assert np.all(r.decision_taps == 1)


@pytest.mark.parametrize("run_trials", [run_batched, run_trials], ids=["compiled", "numpy"])
def test_perfect_toy_model_is_exact_and_active_reaches_fixation(
    run_trials: Callable[..., TrialResults],
) -> None:
    bank = toy_bank()
    th = np.array([0.0, 0.5, 0.99])
    for mode in ("passive", "active"):
        r = run_trials(bank, np.arange(300), th, mode, 10, 2, draws.key(2))
        assert np.all(r.angle_error_deg == 0) and np.all(r.position_error_mm == 0)
        assert np.all(r.decision_taps == 1)


@pytest.mark.parametrize("run_trials", [run_batched, run_trials], ids=["compiled", "numpy"])
def test_active_moves_reach_fixation_in_one_step(run_trials: Callable[..., TrialResults]) -> None:
    """With decisive taps x_loc is the true position, so one move lands on the fixation."""
    bank = toy_bank()
    bank.log_lik[bank.log_lik < 0] = -3.0  # MAP right after one tap, belief below 0.999
    ids = np.arange(200)
    r = run_trials(bank, ids, np.array([0.999]), "active", 2, 2, draws.key(4))
    assert np.all(r.decision_taps[:, 0] == 2) and np.all(r.capped)
    # After tap 2 at the fixation, the position belief is split between the start and the
    # fixation class; the error is measured against the current true class, the fixation.
    p_first = r.true_class % 5
    d = np.abs(bank.class_position_mm[p_first] - bank.class_position_mm[2])
    assert np.all(np.isin(np.round(r.position_error_mm[:, 0], 9), np.round([0.0, *d], 9)))
    started_off = p_first != 2
    assert np.all(r.position_error_mm[started_off, 0] <= d[started_off] + 1e-12)
    # Passive trials never move: their decided position is the starting one.
    rp = run_trials(bank, ids, np.array([0.999]), "passive", 2, 2, draws.key(4))
    assert np.all(rp.position_error_mm == 0)


def test_seeded_runs_reproduce_and_ignore_batch_size() -> None:
    rng = np.random.default_rng(5)
    bank = toy_bank()
    bank.log_lik[:] = rng.normal(-5, 2, bank.log_lik.shape)
    th = np.array([0.1, 0.5, 0.9])
    a = run_batched(bank, np.arange(257), th, "active", 15, 2, draws.key(9), batch=257)
    b = run_batched(bank, np.arange(257), th, "active", 15, 2, draws.key(9), batch=16)
    c = run_batched(bank, np.arange(257), th, "active", 15, 2, draws.key(10), batch=16)
    for f in ("angle_error_deg", "position_error_mm", "decision_taps", "capped"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert not np.array_equal(a.decision_taps, c.decision_taps)


@pytest.mark.parametrize("evidence_sd", [1.5, 6.0, 40.0])
def test_compiled_trials_equal_the_numpy_reference_bit_for_bit(evidence_sd: float) -> None:
    """The kernel on likelihood ratios and the reference on log beliefs take the same
    decisions, down to the last bit of each error, weak evidence to overwhelming."""
    rng = np.random.default_rng(7)
    bank = toy_bank()
    bank.log_lik[:] = rng.normal(-5, evidence_sd, bank.log_lik.shape)
    th = np.array([0.0, 0.3, 0.6, 0.9, 0.99])
    for mode in ("passive", "active"):
        a = run_batched(bank, np.arange(400), th, mode, 20, 2, draws.key(12))
        b = run_trials(bank, np.arange(400), th, mode, 20, 2, draws.key(12))
        for f in ("true_class", "angle_error_deg", "position_error_mm", "decision_taps", "capped"):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f"{mode} {f}")


def test_batched_equals_plain_per_trial_loop() -> None:
    rng = np.random.default_rng(6)
    bank = toy_bank()
    bank.log_lik[:] = rng.normal(-5, 1.5, bank.log_lik.shape)
    th = np.array([0.2, 0.6, 0.95])
    for mode in ("passive", "active"):
        r = run_batched(bank, np.arange(60), th, mode, 12, 2, draws.key(11), batch=7)
        for i in range(60):
            for j, t in enumerate(th):
                ae, pe, taps, cap = run_plain(bank, i, float(t), mode, 12, 2, draws.key(11))
                assert r.decision_taps[i, j] == taps
                assert r.capped[i, j] == cap
                assert r.angle_error_deg[i, j] == ae
                assert abs(r.position_error_mm[i, j] - pe) < 1e-12


def test_perceiver_matches_the_pure_functions(small_data: dict) -> None:  # type: ignore[type-arg]
    from tactcli.formats import dataset
    from tactcli.perception.perceiver import Perceiver

    model = model_file.load(small_data["model"])
    taps = dataset.read(small_data["test"]).taps[400:404]
    p = Perceiver(model, threshold=0.999, fixation_mm=0.5)
    log_post = bayes.flat_log_prior(model.n_classes)
    for i, tap in enumerate(taps):
        step = p.observe(tap)
        log_post = bayes.update(log_post, model.log_likelihood(tap[None])[0])
        ab, pb = bayes.marginals(np.exp(log_post), model.n_angles, model.n_positions)
        np.testing.assert_allclose(step.angle_belief, ab)
        assert step.taps == i + 1
        x_loc = model.class_position_mm[pb.argmax()]
        assert step.position_mm == x_loc
        assert step.move_mm == (0.0 if step.decided else 0.5 - x_loc)
