"""Simulating the paper's 6,480-tap grid (bar: 30 s), against a tap-at-a-time loop."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from _common import median_seconds, report

from tactcli.collect.run import PAPER_CIRCLE_RADIUS_MM, CollectConfig, run
from tactcli.sensor.simulator import TapSimulator
from tactcli.shapes import Circle


def main() -> None:
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "grid.h5"
        full = median_seconds(lambda: run(CollectConfig(out=out, force=True)), repeats=3)
    report("collect: full 72 x 90 grid to HDF5 (median of 3)", full, bar=30.0)
    sim = TapSimulator()
    circle = Circle(PAPER_CIRCLE_RADIUS_MM)
    run_fx = sim.run_effects(1)
    xy = circle.edge_point(0.0) + np.linspace(-9, 9, 90)[:, None] * np.array([0.0, -1.0])
    rng = np.random.default_rng(0)
    row = median_seconds(lambda: sim.simulate(circle, xy, rng, run_fx), repeats=9)
    plain = (
        median_seconds(
            lambda: [sim.simulate(circle, p[None], rng, run_fx) for p in xy[:30]], repeats=3
        )
        * 3
    )
    report("simulate one angle row of 90 taps, batched", row)
    report("simulate one angle row, one tap per call (plain reference)", plain)
    print(f"{'ratio plain / batched':<58} {plain / row:10.1f} x")


if __name__ == "__main__":
    main()
