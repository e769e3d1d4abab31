"""Scaling a replay sweep: 1 and 2 workers on this 2-core machine, and the cost of a chunk.

The same sweep (results identical on every executor) runs locally, on a process pool
of 1 and 2 workers and on a Dask LocalCluster of 1 and 2 workers; then the evaluate
Monte Carlo with tiny and large chunks shows the per-chunk overhead.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from _common import paper_study, report

from tactcli.evaluate.run import EvaluateConfig
from tactcli.evaluate.run import run as evaluate
from tactcli.explore.sweep import SweepConfig
from tactcli.explore.sweep import run as run_sweep


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        paper_study(d)
        times = {}
        for ex in ("local", "processes:1", "processes:2", "dask"):
            cfg = SweepConfig(
                model=d / "model.h5",
                out=d / "s.h5",
                replay=d / "test.h5",
                contours=300,
                alphas=(0.0, 0.5, 0.9),
                thresholds=(0.2, 0.5, 0.9),
                chunk_cells=2,
                executor=ex,
                force=True,
            )
            t = time.perf_counter()
            run_sweep(cfg)
            times[ex] = time.perf_counter() - t
            report(f"sweep 24 cells x 300 contours, --executor {ex}", times[ex])
        print(
            f"{'speed-up, processes 2 workers over 1':<58} "
            f"{times['processes:1'] / times['processes:2']:10.2f} x"
        )
        print(
            f"{'speed-up, processes:2 over local':<58} "
            f"{times['local'] / times['processes:2']:10.2f} x"
        )
        print("  (dask: 2 workers, including the LocalCluster start-up)")
        for chunk in (25, 250, 2500):
            cfg = EvaluateConfig(
                d / "test.h5",
                d / "model.h5",
                d / "e.h5",
                trials=2500,
                thresholds=(0.5, 0.9),
                chunk=chunk,
                executor="processes:2",
                force=True,
            )
            t = time.perf_counter()
            evaluate(cfg)
            took = time.perf_counter() - t
            n_chunks = 2 * -(-2500 // chunk)
            report(f"evaluate 2,500 trials x 2 modes, chunk {chunk} ({n_chunks} tasks)", took)


if __name__ == "__main__":
    main()
