"""The compiled tap (sensor/contact.py) against its definition (sensor/reference.py), and
eq. 2 on the occupied bins against the dense product."""

from __future__ import annotations

import numpy as np
import pytest

from tactcli.collect.run import tap_generators
from tactcli.paper import CIRCLE_RADIUS_MM
from tactcli.perception import likelihood as lk
from tactcli.perception.model import HistogramModel
from tactcli.sensor.profiles import PROFILES, make_simulator
from tactcli.sensor.reference import ReferenceTapSimulator
from tactcli.shapes import Circle
from tactcli.shapes.library import load_shape

CIRCLE = Circle(CIRCLE_RADIUS_MM)
POSITIONS = np.repeat(np.linspace(-8.5, 8.5, 18), 5)  # the paper's 18 classes x 5 taps


def grid_taps(sim: object, angles: np.ndarray, seed: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Taps of collect's grid rows at these angles, with collect's own tap keys; and each
    tap's (angle row, position class)."""
    run = sim.run_effects(seed)  # type: ignore[attr-defined]
    rows = []
    for r, ang in enumerate(angles):
        edge = CIRCLE.edge_point(float(ang))
        nrm = np.radians(ang - 90.0)
        xy = edge + POSITIONS[:, None] * np.array([np.cos(nrm), np.sin(nrm)])
        gens = tap_generators(seed, r * len(POSITIONS), len(POSITIONS))
        rows.append(sim.simulate(CIRCLE, np.round(xy, 3), gens, run))  # type: ignore[attr-defined]
    cls = np.stack(
        [np.repeat(np.arange(len(angles)), len(POSITIONS)), np.tile(POSITIONS, len(angles))]
    )
    return np.concatenate(rows), cls


@pytest.mark.parametrize("profile", ["calibrated", "geometric"])
def test_compiled_taps_equal_the_reference_on_the_paper_grid(profile: str) -> None:
    """Every third angle row of the paper's grid (2,160 taps): per class and taxel the
    compiled taps' means and spreads equal the reference's within their standard errors;
    in fact the sums differ only in their last bits, so no count moves by more than one
    and almost none moves at all."""
    cfg = PROFILES[profile]
    angles = np.arange(0, 360, 15.0)
    fast, cls = grid_taps(make_simulator(cfg), angles)
    ref, _ = grid_taps(ReferenceTapSimulator(cfg), angles)
    diff = np.abs(fast.astype(int) - ref.astype(int))
    assert diff.max() <= 1
    assert np.mean(diff > 0) < 1e-5
    key = cls[0] * 100 + np.round(cls[1] * 10).astype(int)
    for k in np.unique(key)[::7]:
        a, b = fast[key == k].astype(float), ref[key == k].astype(float)
        se = np.sqrt((a.var(axis=0) + b.var(axis=0)) / len(a)) + 1e-9
        assert np.all(np.abs(a.mean(axis=0) - b.mean(axis=0)) <= 3 * se + 1e-12)
        assert np.all(np.abs(a.std(axis=0) - b.std(axis=0)) <= 3 * se + 1e-12)


@pytest.mark.parametrize("shape", ["tape-holder", "star", "square"])
def test_compiled_stress_and_force_equal_the_reference_on_polygons(shape: str) -> None:
    """On outlines with corners and concave parts, turned fingertips included: the same
    force depths and stress to rounding (the polygon's sign from its nearest feature
    against shapely's inside test, the cumulative sums against every sample's sum)."""
    outline = load_shape(shape)
    cfg = PROFILES["calibrated"]
    fast, ref = make_simulator(cfg), ReferenceTapSimulator(cfg)
    run = fast.run_effects(3)
    rng = np.random.default_rng(4)
    starts = outline.boundary(10)
    xy = starts + rng.normal(0.0, 4.0, starts.shape)
    yaw = rng.normal(0.0, 3.0, len(xy))
    depth = rng.uniform(1.0, 4.0, len(xy))
    load_f, in_f = fast.loads(outline, xy, run, yaw)
    load_r, in_r = ref.loads(outline, xy, run, yaw)
    np.testing.assert_array_equal(in_f, in_r)
    np.testing.assert_allclose(load_f, load_r, rtol=1e-14)
    np.testing.assert_array_equal(fast.force_depth(load_r, in_r), ref.force_depth(load_r, in_r))
    a = fast.pressure(outline, xy, depth, run, yaw)
    b = ref.pressure(outline, xy, depth, run, yaw)
    assert b.max() > 50  # the taps press
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)


def test_sparse_eq2_equals_the_dense_product_on_simulated_taps() -> None:
    """Eq. 2 on the bins a tap occupies equals the dense bin-count x log-table product to
    1e-12, under every normalisation, for one tap and for a bank."""
    sim = make_simulator()
    taps, cls = grid_taps(sim, np.arange(0, 360, 30.0), seed=1)
    pcls = np.round(cls[1] + 8.5).astype(int)
    n_cls = 12 * 18
    idx = cls[0].astype(np.int64) * 18 + pcls
    edges = lk.uniform_bin_edges(float(taps.min()), float(taps.max()), 100)
    log_p = lk.log_probabilities(lk.class_histograms(taps, idx, n_cls, edges), 0.01)
    table_t = np.ascontiguousarray(log_p.reshape(n_cls, -1).T)
    test, _ = grid_taps(sim, np.arange(0, 360, 30.0), seed=2)
    for ev in lk.Evidence:
        dense = lk.log_likelihood(test, log_p, edges, ev)
        sparse = lk.log_likelihood_few(test, table_t, edges, ev)
        np.testing.assert_allclose(sparse, dense, rtol=1e-12, atol=0)
        one = lk.log_likelihood_few(test[5:6], table_t, edges, ev)
        np.testing.assert_allclose(one[0], dense[5], rtol=1e-12, atol=0)
    model = HistogramModel(
        log_p=log_p.reshape(12, 18, 12, 100),
        edges=edges,
        class_angle_deg=np.arange(0, 360, 30.0),
        class_position_mm=np.linspace(-8.5, 8.5, 18),
        epsilon=0.01,
    )
    np.testing.assert_allclose(
        model.log_likelihood(test[:3]),
        lk.log_likelihood(test[:3], log_p, edges, model.evidence),
        rtol=1e-12,
    )
