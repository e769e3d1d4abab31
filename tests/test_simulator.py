"""Physical sanity of the fingertip geometry and the tap simulator."""

from __future__ import annotations

import numpy as np
import pytest

from tactcli.paper import CIRCLE_RADIUS_MM as PAPER_CIRCLE_RADIUS_MM
from tactcli.sensor import fingertip
from tactcli.sensor.simulator import SimConfig, TapSimulator, press_profile
from tactcli.shapes import Circle

CIRCLE = Circle(PAPER_CIRCLE_RADIUS_MM)


def row(sim: TapSimulator, angle: float, positions: np.ndarray, seed: int = 0) -> np.ndarray:
    edge = CIRCLE.edge_point(angle)
    n = np.radians(angle - 90.0)
    xy = edge + positions[:, None] * np.array([np.cos(n), np.sin(n)])
    return sim.simulate(CIRCLE, xy, np.random.default_rng(seed), sim.run_effects(1))


@pytest.fixture(scope="module")
def sim() -> TapSimulator:
    return TapSimulator()


def test_geometry_matches_the_ftx2_table() -> None:
    assert fingertip.TAXEL_POSITIONS_MM.shape == (12, 3)
    norms = np.linalg.norm(fingertip.TAXEL_NORMALS, axis=1)
    np.testing.assert_allclose(norms, 1.0, atol=2e-3)
    # Taxels 1 and 6 face the pad (+y) on the 4.4 mm core.
    assert fingertip.TAXEL_POSITIONS_MM[1, 1] == pytest.approx(fingertip.CORE_RADIUS_MM)
    pts, _nrm, area = fingertip.outer_surface(0.5)
    r_cyl = np.hypot(pts[:, 1], pts[:, 2])
    on_cyl = pts[:, 0] > fingertip.TIP_CENTRE_X_MM
    np.testing.assert_allclose(r_cyl[on_cyl], fingertip.OUTER_RADIUS_MM, atol=1e-9)
    # Surface area of the cylinder part plus hemisphere.
    r = fingertip.OUTER_RADIUS_MM
    want = 2 * np.pi * r * (fingertip.BASE_X_MM - fingertip.TIP_CENTRE_X_MM) + 2 * np.pi * r * r
    assert area.sum() == pytest.approx(want, rel=0.02)


def test_press_profile_has_descend_press_hold_release() -> None:
    s = press_profile(SimConfig())
    assert s.shape == (100,)
    assert s[0] == 0.0 and s.max() == 1.0 and s[-1] == 0.0
    assert np.all(np.diff(s[: int(np.argmax(s))]) >= 0)


def test_full_contact_beats_edge_beats_air(sim: TapSimulator) -> None:
    taps = row(sim, 0.0, np.array([-8.0, 0.0, 8.0])).astype(float)
    total = taps.sum(axis=(1, 2))
    assert total[0] > total[1] > total[2]
    # Air: only offsets, noise and the occasional jerk.
    assert np.median(taps[2]) < 10


def test_response_changes_with_angle_and_position(sim: TapSimulator) -> None:
    pos = np.array([0.0])
    a = row(sim, 0.0, pos).astype(float).mean(axis=1)
    b = row(sim, 90.0, pos).astype(float).mean(axis=1)
    c = row(sim, 0.0, np.array([1.0])).astype(float).mean(axis=1)
    assert np.abs(a - b).max() > 10
    assert np.abs(a - c).max() > 10


def test_same_seed_same_taps_other_seed_differs(sim: TapSimulator) -> None:
    pos = np.linspace(-2, 2, 5)
    np.testing.assert_array_equal(row(sim, 30, pos, 3), row(sim, 30, pos, 3))
    assert not np.array_equal(row(sim, 30, pos, 3), row(sim, 30, pos, 4))


def test_output_is_8_bit_and_saturates() -> None:
    hard = TapSimulator(SimConfig(stiffness_counts_per_mm=2000.0))
    taps = row(hard, 0.0, np.array([-8.0]))
    assert taps.dtype == np.uint8
    assert taps.max() == 255


def test_sample_noise_matches_its_parameter() -> None:
    quiet = SimConfig(
        jerk_probability=0.0, sample_noise_counts=2.0, offset_counts=50.0, offset_spread_counts=0.0
    )
    sim = TapSimulator(quiet)
    taps = row(sim, 0.0, np.full(50, 9.0)).astype(float)  # air: offset plus noise only
    sd = taps.std(axis=(0, 1)).mean()
    assert 1.8 < sd < 2.2


def test_force_control_presses_a_partial_contact_deeper_to_the_same_force() -> None:
    """Sec. 3.2's pressure feedback: the z axis stops at the flat press's force, so a tap
    over the edge goes deeper than a full contact, never past the travel limit."""
    sim = TapSimulator(SimConfig(press_control="force", max_depth_mm=5.0))
    c = sim.cfg
    edge = CIRCLE.edge_point(0.0)
    n = np.radians(-90.0)
    positions = np.array([-8.0, 0.0, 3.0, 5.0, 20.0])  # full contact .. far in the air
    xy = edge + positions[:, None] * np.array([np.cos(n), np.sin(n)])
    pts = xy[:, None, :] + sim.footprint[None]
    sd = CIRCLE.signed_distance(pts)
    inside = sd < 0
    load = np.where(inside, 1.0 + c.edge_gain * np.exp(np.minimum(sd, 0) / c.edge_length_mm), 0)
    depth = sim.force_depth(load, inside)
    assert depth[0] == pytest.approx(c.press_depth_mm, abs=1e-3)  # flat: the nominal press
    assert c.press_depth_mm < depth[2] < depth[3] <= c.max_depth_mm  # less contact, deeper
    assert depth[-1] == c.max_depth_mm  # nothing to push against: the travel limit
    for i in (1, 2):  # below the limit the load is exactly the target force
        w = load[i] * sim.area
        force = np.sum(w * np.maximum(depth[i] - sim.height, 0.0))
        assert force == pytest.approx(sim.target_force, rel=1e-9)
    flat = TapSimulator(SimConfig())
    assert flat.target_force == pytest.approx(sim.target_force)
    with pytest.raises(ValueError, match="press_control"):
        TapSimulator(SimConfig(press_control="speed"))


def test_yaw_turns_the_finger_about_position_0() -> None:
    """A fingertip yawed on its mount (per run, or tap to tap) meets the edge at another
    angle: its taps change where the edge is under the pad, not in the air, and a whole
    turn gives back the unturned tap."""
    sim = TapSimulator()
    edge = CIRCLE.edge_point(0.0)
    n = np.radians(-90.0)
    positions = np.array([0.0, 30.0])  # over the edge, and far off the object
    xy = edge + positions[:, None] * np.array([np.cos(n), np.sin(n)])
    run = sim.run_effects(1)
    depth = np.full(2, sim.cfg.press_depth_mm)
    plain = sim.pressure(CIRCLE, xy, depth, run)
    turned = sim.pressure(CIRCLE, xy, depth, run, np.full(2, 10.0))
    whole = sim.pressure(CIRCLE, xy, depth, run, np.full(2, 360.0))
    assert np.abs(turned[0] - plain[0]).max() > 1.0
    assert np.all(turned[1] == 0) and np.all(plain[1] == 0)
    np.testing.assert_allclose(whole, plain, atol=1e-6)
    # The run's yaw is one draw per run seed; with no yaw set, none is drawn into the taps.
    yawed = TapSimulator(SimConfig(run_yaw_deg=2.0))
    assert yawed.run_effects(1).yaw_deg != 0.0 and sim.run_effects(1).yaw_deg == 0.0
    np.testing.assert_array_equal(yawed.run_effects(1).gain, run.gain)


def test_output_ceiling_is_the_skins_no_load_level_when_set() -> None:
    """A skin read over CAN reports at most its no-load level (out = NOLOAD - raw, 240):
    with `output_max_counts` set, no simulated sample exceeds it; unset, 8 bits do."""
    hard = SimConfig(stiffness_counts_per_mm=400.0)
    free = row(TapSimulator(hard), 0.0, np.linspace(-4, 4, 9))
    capped = row(
        TapSimulator(SimConfig(stiffness_counts_per_mm=400.0, output_max_counts=240.0)),
        0.0,
        np.linspace(-4, 4, 9),
    )
    assert free.max() == 255 and capped.max() == 240
    below = free < 240
    np.testing.assert_array_equal(capped[below], free[below])
