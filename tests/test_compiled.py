"""The compiled replay loop takes the same decisions as the vectorised engine."""

from __future__ import annotations

import numpy as np
import pytest

from tactcli.evidence import draws
from tactcli.explore import compiled
from tactcli.explore.control import Prediction, Strategy, prediction_source
from tactcli.explore.engine import follow
from tactcli.explore.run import random_starts
from tactcli.explore.sources import ReplaySource
from tactcli.explore.trace import FollowParams
from tactcli.shapes.library import load_shape

from .helpers import noisy_bank

CASES = [
    ("circle", Strategy.none, 0.0, True, Prediction.mixture),
    ("circle", Strategy.none, 0.0, False, Prediction.mixture),
    # decides from the prior after one decision
    ("circle", Strategy.weighted_prior, 1.0, True, Prediction.mixture),
    ("circle", Strategy.weighted_prior, 1.0, True, Prediction.angle),
    ("circle", Strategy.weighted_posterior, 0.9, True, Prediction.mixture),
    ("circle", Strategy.weighted_posterior, 0.9, True, Prediction.posterior),
    ("circle", Strategy.weighted_posterior, 0.9, True, Prediction.angle),
    ("square", Strategy.weighted_prior, 0.6, True, Prediction.mixture),
    ("square", Strategy.weighted_prior, 0.6, True, Prediction.angle),
    # concave: the ray cast's sign
    ("tape-holder", Strategy.weighted_posterior, 0.5, True, Prediction.mixture),
    ("square", Strategy.weighted_posterior, 0.7, True, Prediction.posterior),
    ("square", Strategy.weighted_posterior, 0.7, True, Prediction.angle),
]


@pytest.mark.parametrize(("shape", "strategy", "alpha", "active", "prediction"), CASES)
def test_compiled_equals_vectorised(
    shape: str, strategy: Strategy, alpha: float, active: bool, prediction: Prediction
) -> None:
    outline = load_shape(shape)
    src = ReplaySource(outline, noisy_bank(2), draws.key(3, 7))
    n = 8
    start = random_starts(outline, n, 4, (-8.5, 8.5))
    ids = np.arange(100, 100 + n)

    def params(use_compiled: bool) -> FollowParams:
        return FollowParams(
            strategy=strategy,
            alpha=np.full(n, alpha),
            threshold=np.linspace(0.3, 0.95, n),
            active=active,
            fixation_class=9,
            max_taps=20,
            max_decisions=90,
            lost_mm=6.0 if not active else None,
            compiled=use_compiled,
            prediction=prediction,
        )

    plain = follow(src, start, params(False), ids=ids)
    fast = follow(src, start, params(True), ids=ids)
    assert plain.n_decisions.sum() > 0
    for name in ("angle_dec", "position_dec", "angle_true", "position_true"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(plain, name), err_msg=name)
    for name in ("taps", "n_decisions", "moves", "closed", "lost"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(plain, name), err_msg=name)
    np.testing.assert_allclose(fast.position, plain.position, atol=1e-9)
    # the compiled loop keeps beliefs in float32 (fpu.py): agreement to float32's precision
    np.testing.assert_allclose(fast.belief, plain.belief, rtol=2e-5)
    np.testing.assert_allclose(fast.progress_mm, plain.progress_mm, atol=1e-9)


def _splitmix_reference(key: int, trial: int, step: int, stream: int, n: int) -> int:
    """The draw written out in Python integers: splitmix64's finaliser, twice."""
    m64 = (1 << 64) - 1

    def mix(z: int) -> int:
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & m64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & m64
        return z ^ (z >> 31)

    z = (trial * 0x9E3779B97F4A7C15 + step * 0xD1B54A32D192ED03 + stream * 0xABC98388FB8FAC03) & m64
    u = (mix(mix(z) ^ key) >> 11) / 2.0**53
    return min(int(u * n), n - 1)


def test_draws_equal_the_counter_hash_written_out_one_by_one_and_batched() -> None:
    key = draws.key(9, 7)
    trials = np.array([0, 1, 17, 2**40, 2**63 - 1])
    n = np.array([5, 3, 1, 1000, 7])
    want = [
        _splitmix_reference(key, int(t), 123, 1, int(m)) for t, m in zip(trials, n, strict=True)
    ]
    got_one = [
        draws.index_one(np.uint64(key), t, 123, 1, m) for t, m in zip(trials, n, strict=True)
    ]
    np.testing.assert_array_equal(got_one, want)
    np.testing.assert_array_equal(draws.integers(key, trials, 123, 1, n), want)
    # a batch's draws do not depend on its shape
    grid = draws.integers(key, trials.reshape(1, -1), 123, 1, n.reshape(1, -1))
    np.testing.assert_array_equal(grid[0], want)


def test_outline_arrays_know_circles_and_polygons_only() -> None:
    assert compiled.outline_arrays(load_shape("circle"))[0] == compiled.CIRCLE  # type: ignore[index]
    square = load_shape("square")
    sq = compiled.outline_arrays(square)
    assert sq is not None and sq.kind == compiled.POLYGON and sq.polygon.a.shape == (4, 2)
    assert sq.perimeter == square.perimeter_mm
    assert sq.polygon.arc0[-1] + sq.polygon.length[-1] == pytest.approx(square.perimeter_mm)
    assert compiled.outline_arrays(load_shape("circle")).polygon.a.shape == (0, 2)  # type: ignore[union-attr]


def test_decisions_from_the_prior_alone_keep_turning_by_the_shift() -> None:
    """At threshold 0 the weighted prior decides every step from eq. 11's prior, whose
    argmax is the last decision shifted by one class for any alpha > 0, however flat
    (1 - alpha)^k has made it."""
    outline = load_shape("circle")
    src = ReplaySource(outline, noisy_bank(2), draws.key(3, 7))
    n = 3
    params = FollowParams(
        strategy=Strategy.weighted_prior,
        alpha=np.full(n, 0.05),
        threshold=np.zeros(n),
        max_decisions=60,
    )
    tr = follow(src, random_starts(outline, n, 4, (-8.5, 8.5)), params, ids=np.arange(n))
    assert np.all(tr.taps[:, 0] == 1) and np.all(tr.taps[:, 1:] == 0)
    turn = (np.diff(tr.angle_dec[:, :60], axis=1) + 180.0) % 360.0 - 180.0
    np.testing.assert_array_equal(turn, 5.0)


def test_the_readings_of_eq_12_shift_what_they_say() -> None:
    """mixture shifts the decided belief, posterior the active posterior, angle that
    posterior's angle marginal spread flat over positions; the shift itself is eq. 12."""
    rng = np.random.default_rng(0)
    n_a, n_p = 6, 4
    decided = rng.dirichlet(np.ones(n_a * n_p), size=2)
    post = rng.dirichlet(np.ones(n_a * n_p), size=2)
    src = prediction_source(decided, post, n_a, n_p, Prediction.mixture)
    np.testing.assert_array_equal(src, decided)
    np.testing.assert_array_equal(
        prediction_source(decided, post, n_a, n_p, Prediction.posterior), post
    )
    flat = prediction_source(decided, post, n_a, n_p, Prediction.angle).reshape(2, n_a, n_p)
    np.testing.assert_allclose(flat.sum(-1), post.reshape(2, n_a, n_p).sum(-1))
    np.testing.assert_allclose(flat, flat[..., :1] * np.ones(n_p))  # no position information


@pytest.mark.parametrize("name", ["circle", "circle-2cm", "square", "star", "tape-holder"])
def test_compiled_geometry_equals_the_outlines_own(name: str) -> None:
    """The compiled loop's per-point geometry against Outline's vectorised methods, on
    points scattered about the edge, corners and concave notches included."""
    outline = load_shape(name)
    arrays = compiled.outline_arrays(outline)
    assert arrays is not None
    kind, circle, polygon, _ = arrays
    rng = np.random.default_rng(3)
    edge = outline.boundary(400)
    pts = edge + rng.normal(0.0, 3.0, edge.shape)
    got = np.array([compiled._geometry(kind, circle, polygon, x, y) for x, y in pts])
    _, angle = outline.nearest(pts)
    np.testing.assert_allclose(got[:, 1], outline.signed_distance(pts), atol=1e-9)
    da = (got[:, 0] - angle + 180.0) % 360.0 - 180.0
    np.testing.assert_allclose(da, 0.0, atol=1e-7)
    arc = outline.arc_position(pts)
    gap = (got[:, 2] - arc + 0.5 * outline.perimeter_mm) % outline.perimeter_mm
    np.testing.assert_allclose(gap - 0.5 * outline.perimeter_mm, 0.0, atol=1e-7)


def test_compiled_equals_vectorised_on_a_non_uniform_grid() -> None:
    """Class centres unevenly spaced, in angle and in position: the compiled loop searches
    for the nearest class instead of indexing, and still takes the engine's decisions."""
    from dataclasses import replace

    from tactcli.perception.classes import is_uniform

    rng = np.random.default_rng(11)
    base = noisy_bank(4)
    angles = np.sort((base.class_angle_deg + rng.uniform(-1.5, 1.5, 72)) % 360.0)
    steps = rng.uniform(0.6, 1.4, 17)
    positions = np.concatenate([[0.0], np.cumsum(steps)])
    positions -= positions.mean()
    bank = replace(base, class_angle_deg=angles, class_position_mm=positions)
    assert not is_uniform(angles, 360.0) and not is_uniform(positions, None)
    outline = load_shape("circle")
    src = ReplaySource(outline, bank, draws.key(8))
    n = 6
    start = random_starts(outline, n, 2, (-8.0, 8.0))
    runs = [
        follow(
            src,
            start,
            FollowParams(
                strategy=Strategy.weighted_posterior,
                alpha=np.full(n, 0.6),
                threshold=np.linspace(0.4, 0.9, n),
                max_taps=15,
                max_decisions=60,
                compiled=use_compiled,
            ),
            ids=np.arange(n),
        )
        for use_compiled in (False, True)
    ]
    plain, fast = runs
    assert plain.n_decisions.sum() > 0
    for name in ("angle_dec", "position_dec", "angle_true", "position_true", "taps"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(plain, name), err_msg=name)
