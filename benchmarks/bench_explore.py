"""Contour following speed.

Bars: one live-sim loop round the 4 cm circle <= 5 s; the paper's full replay sweep
(21 alpha x 21 theta x 5,000 contours x 2 strategies, plus passive and active over
theta) <= 15 min. The sweep is timed on the whole grid at 200 contours a cell and
extrapolated per contour-cell; the numpy engine beside it is the plain reference.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import h5py
import numpy as np
from _common import median_seconds, paper_study, report

from tactcli.explore.control import Strategy
from tactcli.explore.engine import follow
from tactcli.explore.run import ExploreConfig, _params, _source, random_starts, run
from tactcli.explore.sweep import SweepConfig
from tactcli.explore.sweep import run as run_sweep
from tactcli.formats import model as model_file
from tactcli.perception import active, kernel
from tactcli.shapes.library import load_shape


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        paper_study(d)
        live = ExploreConfig(
            model=d / "model.h5",
            out=d / "live.h5",
            live="sim",
            shape="circle-4cm",
            strategy=Strategy.weighted_posterior,
            alpha=0.5,
            threshold=0.85,
            force=True,
        )
        loop = median_seconds(lambda: run(live), repeats=3)
        report("live-sim loop round the 4 cm circle (median of 3)", loop, bar=5.0)
        # The loop's time follows its path (how many decisions, how many taps each); the
        # cost of one tap (simulate, eq. 2, update, decide) is what the code sets.
        trace = run(live).trace
        assert trace is not None
        taps = int(trace.taps.sum())
        report(
            f"  per tap ({taps} taps, {int(trace.n_decisions.sum())} decisions)",
            loop / taps,
            unit="ms",
        )
        # The live engine's motion step (16 contours' beliefs, one move each) compiled,
        # beside the einsum it replaced (the numpy reference, active.shift_positions).
        rng = np.random.default_rng(0)
        beliefs = rng.random((16, 72 * 18))
        moves = rng.integers(-3, 4, 16)
        kernel.shift_angle_major(beliefs, moves, 72, 18)
        new = median_seconds(lambda: kernel.shift_angle_major(beliefs, moves, 72, 18), 501)
        old = median_seconds(lambda: active.shift_positions(beliefs, moves, 72, 18), 501)
        report("  motion step, 16 beliefs: compiled", new, unit="ms")
        report("  motion step, 16 beliefs: einsum reference", old, unit="ms")
        print(f"{'    ratio':<58} {old / new:10.1f} x")
        # The paper's whole grid (21 alpha x 21 theta x 2 strategies, plus passive and
        # active over theta) at a few contours a cell, on both cores, as `make reproduce`.
        n = 200
        sweep = SweepConfig(
            model=d / "model.h5",
            out=d / "sweep.h5",
            replay=d / "test.h5",
            contours=n,
            executor="processes:2",
            force=True,
        )
        t = time.perf_counter()
        run_sweep(sweep)
        took = time.perf_counter() - t
        with h5py.File(d / "sweep.h5") as f:
            per_decision = np.concatenate(
                [
                    f[f"sweep/{name}/taps_per_decision"][()].ravel()
                    for name in ("passive", "active", "weighted-prior", "weighted-posterior")
                ]
            )
        cells = len(per_decision)
        per = took / (cells * n)
        report(f"paper grid: {cells} cells x {n} contours, 2 processes", took)
        report("  per contour-cell (wall)", per, unit="ms")
        print(f"{'  mean taps per decision over the grid':<58} {per_decision.mean():10.1f}")
        full = per * cells * 5000
        report(f"paper sweep extrapolated ({cells} cells x 5,000 contours)", full, bar=900.0)
        # Reference: the vectorised numpy engine on the same kind of cells, one process.
        model = model_file.load(d / "model.h5")
        outline = load_shape("circle")
        src = _source(sweep, model, outline)
        start = random_starts(outline, 20, 0, (-8.5, 8.5))
        a, th = np.repeat([0.5, 0.9], 20), np.repeat([0.5, 0.9], 20)
        timing = {}
        for compiled in (True, False):
            p = _params(sweep, model, outline, Strategy.weighted_posterior, a, th, True, False)
            p.compiled = compiled
            timing[compiled] = median_seconds(
                lambda p=p: follow(src, np.tile(start, (2, 1)), p, ids=np.arange(40)), repeats=3
            )
        report("one process, 40 contour-cells: compiled loop", timing[True])
        report("  same cells, numpy engine (reference)", timing[False])
        print(f"{'  ratio (reference / compiled)':<58} {timing[False] / timing[True]:10.1f} x")


if __name__ == "__main__":
    main()
