"""Contour following speed.

Bars: one live-sim loop round the 4 cm circle <= 5 s; the paper's full replay sweep
(21 alpha x 21 theta x 5,000 contours x 2 strategies, plus passive and active over
theta) <= 15 min. The sweep is timed on a slice and extrapolated per contour-cell.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
from _common import median_seconds, paper_study, report

from tactcli.explore.control import Strategy
from tactcli.explore.run import ExploreConfig, run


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
        report(
            "live-sim loop round the 4 cm circle (median of 3)",
            median_seconds(lambda: run(live), repeats=3),
            bar=5.0,
        )
        alphas, thetas, n = (0.0, 0.5, 0.9, 0.99), (0.05, 0.5, 0.9, 0.99), 200
        sweep = ExploreConfig(
            model=d / "model.h5",
            out=d / "sweep.h5",
            replay=d / "test.h5",
            sweep=True,
            contours=n,
            alphas=alphas,
            thresholds=thetas,
            force=True,
        )
        t = time.perf_counter()
        r = run(sweep)
        took = time.perf_counter() - t
        import h5py

        with h5py.File(d / "sweep.h5") as f:
            per_decision = np.concatenate(
                [
                    f[f"sweep/{name}/taps_per_decision"][()].ravel()
                    for name in ("passive", "active", "weighted-prior", "weighted-posterior")
                ]
            )
    cells = 2 * len(thetas) + 2 * len(alphas) * len(thetas)
    per = took / (cells * n)
    report(f"sweep slice: {cells} cells x {n} contours", took)
    for k, v in r.summary.items():
        print(f"  {k:<56} {v:>10}")
    taps = 72 * float(per_decision.mean())  # a loop of the paper's circle: 72 decisions
    report("  per contour-cell", per, unit="ms")
    print(f"{'  taps per contour-cell (72 decisions x mean taps)':<58} {taps:10.0f}")
    report("  per tap", per / taps, unit="us")
    full_cells = 2 * 21 + 2 * 21 * 21
    full = per * full_cells * 5000
    report(f"paper sweep extrapolated ({full_cells} cells x 5,000 contours)", full, bar=900.0)
    print(f"{'  = hours, one process':<58} {full / 3600:10.1f} h")


if __name__ == "__main__":
    main()
