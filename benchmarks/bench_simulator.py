"""Simulating the paper's 6,480-tap grid (bar: 30 s), against a tap-at-a-time loop; and
a live tap's signed distances on a 720-vertex outline, against a scan of every segment."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from _common import median_seconds, report

from tactcli.collect.run import CollectConfig, run
from tactcli.paper import CIRCLE_RADIUS_MM as PAPER_CIRCLE_RADIUS_MM
from tactcli.sensor.simulator import TapSimulator
from tactcli.shapes import Circle
from tactcli.shapes.library import load_shape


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
    tape = load_shape("tape-holder")
    pts = tape.edge_point(30.0) + sim.footprint  # one tap's skin points
    tape.signed_distance(pts)  # compile
    fast = median_seconds(lambda: tape.signed_distance(pts), repeats=51)
    scan = median_seconds(lambda: tape._project(pts)[0].min(axis=1), repeats=21)
    report(f"tape holder: signed distance of a tap's {len(pts)} skin points", fast, unit="ms")
    report("tape holder: the same, scanning every segment (plain reference)", scan, unit="ms")
    print(f"{'ratio scan / compiled':<58} {scan / fast:10.1f} x")


if __name__ == "__main__":
    main()
