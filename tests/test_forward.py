"""The adaptive forward model: the filter, the kernel, and contour following with it."""

from __future__ import annotations

import numpy as np
import pytest

from tactcli.explore import control, forward
from tactcli.explore.control import Strategy

from .helpers import follow_circle, noisy_bank, perfect_bank


def test_kernel_with_no_spread_is_the_fixed_shift() -> None:
    rng = np.random.default_rng(0)
    b = rng.dirichlet(np.ones(72 * 18), size=3)
    fixed = control.forward_shift(b, 72, 18, 1)
    moved = forward.gaussian_shift(b, 72, 18, np.full(3, 5.0), np.full(3, 0.1), 5.0)
    np.testing.assert_allclose(moved, fixed, atol=1e-9)
    wide = forward.gaussian_shift(b, 72, 18, np.full(3, 5.0), np.full(3, 20.0), 5.0)
    np.testing.assert_allclose(wide.sum(axis=1), 1.0)
    assert wide.min() >= 0 and wide.max() < fixed.max()  # spread out


def test_filter_learns_the_turn_and_a_corner_is_a_jump_not_a_rate() -> None:
    prm = forward.AdaptiveParams(p0_deg2=100.0)
    r, p = np.zeros(2), np.full(2, prm.p0_deg2)
    for _ in range(30):
        r, p, nu = forward.kalman_turn(r, p, np.array([5.0, 0.0]), prm)
    np.testing.assert_allclose(r, [5.0, 0.0], atol=0.05)
    assert np.all(np.abs(nu) < 0.1)
    r2, p2, nu = forward.kalman_turn(r, p, np.array([5.0, 90.0]), prm)  # a corner on contour 2
    assert abs(nu[1]) > 80 and abs(nu[0]) < 0.1
    assert r2[1] == r[1] and p2[1] == p[1]  # gated: a corner turns once, it is not a rate
    s = forward.prediction_spread(p2, nu, prm, 5.0)
    assert s[0] < 1.0  # a learnt turn: about as sharp as the fixed shift
    assert s[1] > 30.0  # after the corner the prediction is wide


def _run(bank, forward_model: str, alpha: float, theta: float, n: int = 6, p0: float = 4.0):  # type: ignore[no-untyped-def]
    from tactcli.evidence import draws
    from tactcli.explore.engine import follow
    from tactcli.explore.run import random_starts
    from tactcli.explore.sources import ReplaySource
    from tactcli.explore.trace import FollowParams
    from tactcli.shapes.library import load_shape

    circle = load_shape("circle")
    src = ReplaySource(circle, bank, draws.key(5))
    start = random_starts(circle, n, 1, (-8.5, 8.5))
    p = FollowParams(
        strategy=Strategy.weighted_posterior,
        alpha=np.full(n, alpha),
        threshold=np.full(n, theta),
        fixation_class=9,
        max_decisions=120,
        forward=forward_model,
        adaptive=forward.AdaptiveParams(p0_deg2=p0),
    )
    return follow(src, start, p)


def test_adaptive_learns_the_turn_the_fixed_model_gets_wrong_off_radius() -> None:
    """Perfect taps, weighted posterior: off the nominal radius one 2 mm step turns less
    than 5 deg, so the fixed shift misleads the decisions; the adaptive one learns it."""
    fixed = _run(perfect_bank(), "fixed", 0.7, 0.9)
    adaptive = _run(perfect_bank(), "adaptive", 0.7, 0.9, p0=100.0)  # unsure of Delta
    assert np.all(fixed.closed) and np.all(adaptive.closed)
    assert np.nanmax(fixed.angle_error) > 0.0
    assert np.nanmean(adaptive.angle_error) < np.nanmean(fixed.angle_error)


def test_fixed_forward_is_the_default_and_unchanged() -> None:
    a = follow_circle(noisy_bank(3), Strategy.weighted_posterior, 0.7, 0.6)
    b = _run(noisy_bank(3), "fixed", 0.7, 0.6)
    np.testing.assert_array_equal(a.angle_dec, b.angle_dec)


def test_oracle_shifts_by_the_true_turn_and_only_with_the_outline() -> None:
    """Weighted prior at alpha = 1 decides from the prediction alone after its first
    decision: along the square's straight side the true turn is 0, so the oracle keeps
    every decision on the side's angle while the fixed model turns 5 deg a step."""
    from tactcli.evidence import draws
    from tactcli.explore.engine import follow
    from tactcli.explore.sources import ReplaySource
    from tactcli.explore.trace import FollowParams
    from tactcli.shapes.library import load_shape

    square = load_shape("square")  # 40 mm side; the bottom side runs along +x at angle 0
    src = ReplaySource(square, perfect_bank(), draws.key(5))
    start = np.array([[-14.0, -20.0], [-12.0, -20.0]])
    runs = {}
    for model in ("fixed", "oracle"):
        p = FollowParams(
            strategy=Strategy.weighted_prior,
            alpha=np.ones(2),
            threshold=np.full(2, 0.9),
            max_decisions=8,
            forward=model,
        )
        runs[model] = follow(src, start, p)
    oracle, fixed = runs["oracle"], runs["fixed"]
    np.testing.assert_array_equal(oracle.angle_dec, 0.0)
    assert np.all(oracle.taps[:, 1:] == 0)  # decided from the prior, no taps
    np.testing.assert_array_equal(fixed.angle_dec[0], np.arange(8) * 5.0)


def test_oracle_needs_the_true_outline(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from tactcli.errors import UsageError
    from tactcli.explore.run import ExploreConfig, validate

    with pytest.raises(UsageError, match="oracle"):
        validate(
            ExploreConfig(
                model=tmp_path / "m.h5", out=tmp_path / "o.h5", live="rcx", forward="oracle"
            )
        )
    validate(
        ExploreConfig(model=tmp_path / "m.h5", out=tmp_path / "o.h5", live="sim", forward="oracle")
    )
