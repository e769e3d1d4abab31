"""Replay scores that show drift: the unclamped offset and the clamped fraction."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from tactcli.explore.control import Strategy
from tactcli.explore.metrics import contour_metrics, drift
from tactcli.explore.trace import Trace
from tactcli.paper import CIRCLE_RADIUS_MM
from tactcli.shapes.library import load_shape

from .helpers import follow_circle, noisy_bank, perfect_bank

CLASSES_MM = np.linspace(-8.5, 8.5, 18)  # centres 1 mm apart: the range is +-9 mm


def _trace(radii: list[float], decided_mm: list[float]) -> Trace:
    """One contour on the paper's circle whose decisions sit at the given radii (the
    fingertip's signed distance is radius - R, outward positive)."""
    tr = Trace.empty(np.zeros((1, 2)), len(radii))
    w = np.radians(np.linspace(0.0, 90.0, len(radii)))
    r = np.asarray(radii)
    tr.position[0] = np.column_stack([r * np.cos(w), r * np.sin(w)])
    tr.position_dec[0] = decided_mm
    tr.n_decisions[0] = len(radii)
    return tr


def test_drift_measures_the_true_offset_and_the_decisions_beyond_the_range() -> None:
    circle = load_shape("circle")
    sd_sign = np.sign(circle.signed_distance(np.array([[CIRCLE_RADIUS_MM + 1.0, 0.0]])))[0]
    radii = [CIRCLE_RADIUS_MM + sd_sign * d for d in (0.0, 3.0, 12.0, -20.0)]
    tr = _trace(radii, [0.0, 3.0, 8.5, -8.5])
    err, frac = drift(tr, circle, CLASSES_MM)
    # |0-0|, |3-3|, |8.5-12|, |-8.5+20|: only the two beyond +-9 mm are off, and clamped
    np.testing.assert_allclose(err, [(3.5 + 11.5) / 4], atol=1e-9)
    np.testing.assert_allclose(frac, [0.5])
    # a decision just inside the range's edge (8.9 mm) is not clamped
    tr = _trace([CIRCLE_RADIUS_MM + sd_sign * 8.9], [8.5])
    assert drift(tr, circle, CLASSES_MM)[1][0] == 0.0


def test_perfect_taps_are_off_by_the_class_width_until_the_fingertip_leaves_the_range() -> None:
    """Perfect taps decide in one tap, so the fingertip never repositions: it keeps its
    start offset and widens it along the chords. Inside the range the class width is all
    the true offset adds; a contour that starts near an end leaves the range, and its
    offset error grows while its class error stays 0."""
    circle = load_shape("circle")
    bank = perfect_bank()
    m = contour_metrics(
        follow_circle(bank, Strategy.none, 0.0, 0.9), circle, bank.class_position_mm
    )
    half = 0.5 * float(np.median(np.diff(bank.class_position_mm)))
    assert np.all(m.position_error_mm == 0.0)  # scored against its own class
    inside = m.clamped_fraction == 0.0
    assert inside.any() and (~inside).any()
    assert np.all(m.offset_error_mm[inside] <= half + 1e-9)
    assert np.all(m.offset_error_mm[~inside] > half)


def test_passive_replay_drifts_beyond_what_its_class_error_shows() -> None:
    """Without repositioning a noisy fingertip wanders off the edge; replay clamps it to
    the end class, so the class error stays bounded while the true offset grows."""
    circle = load_shape("circle")
    bank = noisy_bank(3)
    tr = follow_circle(bank, Strategy.none, 0.0, 0.6, n=10, active=False)
    m = contour_metrics(tr, circle, bank.class_position_mm)
    assert np.nanmean(m.clamped_fraction) > 0.0
    assert np.nanmean(m.offset_error_mm) > np.nanmean(m.position_error_mm)
    assert np.nanmax(m.position_error_mm) <= np.ptp(bank.class_position_mm)
    a = contour_metrics(
        follow_circle(bank, Strategy.none, 0.0, 0.6, n=10), circle, bank.class_position_mm
    )
    assert np.nanmean(a.clamped_fraction) < np.nanmean(m.clamped_fraction)


def test_the_runs_file_and_the_sweep_record_the_drift(
    small_data: dict[str, Path], tmp_path: Path
) -> None:
    from typer.testing import CliRunner

    from tactcli.cli import app

    runner = CliRunner()
    out = tmp_path / "e.h5"
    res = runner.invoke(
        app,
        ["explore", "--replay", str(small_data["test"]), "--model", str(small_data["model"]),
         "--passive", "--contours", "4", "--out", str(out)],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "offset from the edge (unclamped)" in res.stdout
    assert "decisions beyond the data range" in res.stdout
    with h5py.File(out) as f:
        off, pos = f["metrics/offset_error_mm"][()], f["metrics/position_error_mm"][()]
        frac = f["metrics/clamped_fraction"][()]
        assert f["metrics/offset_error_mm"].attrs["units"] == "mm"
    assert off.shape == pos.shape == (4,) and np.all((frac >= 0) & (frac <= 1))
    sweep = tmp_path / "s.h5"
    res = runner.invoke(
        app,
        ["explore", "--replay", str(small_data["test"]), "--model", str(small_data["model"]),
         "--sweep", "--alphas", "0,0.5", "--thresholds", "0.3,0.9", "--contours", "3",
         "--out", str(sweep)],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    with h5py.File(sweep) as f:
        for mode in ("passive", "active"):
            g = f[f"sweep/{mode}"]
            assert g["offset_error_mm"].shape == g["position_error_mm"].shape == (1, 2)
            assert np.all(np.isfinite(g["offset_error_mm"][()]))
            c = g["clamped_fraction"][()]
            assert np.all((c >= 0) & (c <= 1))
