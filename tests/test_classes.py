"""The class lookup, against a numpy brute force, on uniform and non-uniform grids."""

from __future__ import annotations

import numpy as np
import pytest

from tactcli.perception.classes import is_uniform, nearest_class, nearest_classes


def _brute(angle: np.ndarray, sd: np.ndarray, ca: np.ndarray, cp: np.ndarray) -> np.ndarray:
    da = np.abs((angle[:, None] - ca[None, :] + 180.0) % 360.0 - 180.0)
    return np.argmin(da, axis=1) * len(cp) + np.argmin(np.abs(sd[:, None] - cp[None, :]), axis=1)


@pytest.mark.parametrize("seed", range(5))
def test_search_equals_brute_force_on_non_uniform_grids(seed: int) -> None:
    rng = np.random.default_rng(seed)
    ca = np.sort(rng.uniform(0, 360, rng.integers(1, 40)))
    cp = np.sort(rng.uniform(-10, 10, rng.integers(1, 25)))
    angle = rng.uniform(-720, 720, 2000)
    sd = rng.uniform(-15, 15, 2000)
    assert not is_uniform(ca, 360.0) or len(ca) == 1
    np.testing.assert_array_equal(nearest_classes(angle, sd, ca, cp), _brute(angle, sd, ca, cp))


@pytest.mark.parametrize(("n_a", "n_p", "step_p"), [(72, 18, 1.0), (36, 10, 0.5), (1, 1, 1.0)])
def test_indexed_lookup_equals_the_search_on_uniform_grids(
    n_a: int, n_p: int, step_p: float
) -> None:
    rng = np.random.default_rng(n_a)
    ca = np.arange(n_a) * (360.0 / n_a)
    cp = (np.arange(n_p) - (n_p - 1) / 2) * step_p
    assert is_uniform(ca, 360.0) and is_uniform(cp, None)
    angle = rng.uniform(-400, 400, 3000)
    sd = rng.uniform(-2 * n_p, 2 * n_p, 3000)
    indexed = [nearest_class(a, s, ca, cp, True) for a, s in zip(angle, sd, strict=True)]
    np.testing.assert_array_equal(indexed, nearest_classes(angle, sd, ca, cp))
    # off the grid the position clamps to the end classes
    far = nearest_classes(np.zeros(2), np.array([-1e3, 1e3]), ca, cp)
    assert list(far % n_p) == [0, n_p - 1]


def test_is_uniform_needs_even_increasing_centres_covering_the_circle() -> None:
    assert is_uniform(np.arange(72) * 5.0, 360.0)
    assert not is_uniform(np.arange(70) * 5.0, 360.0)  # leaves a gap on the circle
    assert not is_uniform(np.array([0.0, 1.0, 3.0]), None)
    assert not is_uniform(np.array([2.0, 1.0, 0.0]), None)
