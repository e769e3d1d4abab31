"""The protective reflex's rule against the simulated finger: it never stops a tap the
paper's grid takes at the nominal press, and it stops an over-press."""

from __future__ import annotations

import numpy as np
import pytest

from tactcli import paper
from tactcli.collect.run import tap_generators
from tactcli.errors import UsageError
from tactcli.robot.reflex import Reflex
from tactcli.sensor import profiles
from tactcli.sensor.sim_skin import NOMINAL_PRESS_MM, PressedFinger, pressed
from tactcli.shapes import Circle


def _grid_taps(depth_mm: float, every: int) -> np.ndarray:
    """Every `every`-th angle row of the paper's grid (5 deg x 18 positions x 5 taps)."""
    finger = PressedFinger(None, run_seed=3)
    circle = Circle(paper.CIRCLE_RADIUS_MM)
    positions = -9.0 + 0.2 * (np.arange(90) + 0.5)
    taps = []
    for row in range(0, 72, every):
        ang = 5.0 * row
        nrm = np.radians(ang - 90.0)
        xy = circle.edge_point(ang) + positions[:, None] * np.array([np.cos(nrm), np.sin(nrm)])
        sim = finger.at(depth_mm)
        taps.append(sim.simulate(circle, xy, tap_generators(3, 90 * row, 90), finger.run))
    return np.concatenate(taps)


def test_the_default_reflex_never_fires_on_the_nominal_grid_and_fires_on_an_over_press() -> None:
    reflex = Reflex()
    nominal = _grid_taps(NOMINAL_PRESS_MM, every=3)  # 2,160 taps
    fired = [reflex.fires(r) for tap in nominal for r in tap]
    assert not any(fired)
    # what the margin is: the most taxels at the limit at once stays below the rule's 5
    assert 2 <= max(reflex.loaded(r) for tap in nominal for r in tap) < reflex.taxels
    deep = _grid_taps(2 * NOMINAL_PRESS_MM, every=12)  # 540 taps, pressed 4 mm
    fires = np.mean([any(reflex.fires(r) for r in tap) for tap in deep])
    assert fires > 0.5


def test_a_whole_tap_fires_the_reflex_at_the_reading_one_at_a_time_would() -> None:
    """The simulated skin's tap is tested in one block (first_firing); a streamed skin's
    readings one by one (fires): on the same taps both stop at the same reading."""
    reflex = Reflex()
    deep = _grid_taps(2 * NOMINAL_PRESS_MM, every=24)  # 270 taps, most fire
    stops = [reflex.first_firing(tap) for tap in deep]
    streamed = [next((j for j, r in enumerate(tap) if reflex.fires(r)), None) for tap in deep]
    assert stops == streamed
    assert sum(s is not None for s in stops) > 100
    assert {s for s in stops if s is not None} != {0}  # not only the first reading


def test_the_nominal_press_is_the_simulator_itself() -> None:
    cfg = profiles.PROFILES[profiles.DEFAULT_PROFILE]
    assert pressed(cfg, NOMINAL_PRESS_MM) is cfg
    assert pressed(cfg, NOMINAL_PRESS_MM + 0.05) is cfg  # within an NXT's stopping error
    deep = pressed(cfg, 3.0)
    assert deep.press_depth_mm == pytest.approx(1.5 * cfg.press_depth_mm)
    assert deep.max_depth_mm == pytest.approx(1.5 * cfg.max_depth_mm)
    assert pressed(cfg, 1.0).press_depth_mm == pytest.approx(0.5 * cfg.press_depth_mm)


@pytest.mark.parametrize(
    ("reflex", "match"),
    [(Reflex(241, 5), "cannot fire"), (Reflex(0, 5), "cannot fire"), (Reflex(230, 13), "taxels")],
)
def test_a_reflex_that_cannot_fire_is_refused(reflex: Reflex, match: str) -> None:
    with pytest.raises(UsageError, match=match):
        reflex.check(decoded_max=240)
