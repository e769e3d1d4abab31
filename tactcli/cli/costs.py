"""What the long commands cost, said when they start: each figure is a single core's
time for one unit of work, measured in `make reproduce` on the reference machine
(2 cores, 2026-12-21), and scaled by the run's own counts and workers."""

from __future__ import annotations

from collections.abc import Callable

from tactcli import paper
from tactcli.cli.common import console

#: A replayed contour in the sweep (1,386,000 contours took 361 s on 2 workers).
SWEEP_CONTOUR_S = 5.2e-4
#: A live simulated contour in the shape benchmark (49 cells x 16 contours, 276 s, 2 workers).
BENCHMARK_CONTOUR_S = 0.70
#: One calibration candidate's seed pair at 2,000 trials (216 x 3 pairs, 1,916 s, 2 workers).
CALIBRATE_PAIR_S = 5.9
#: Said only for runs expected to take at least this long.
LONG_S = 60.0


def workers(executor: str) -> int | None:
    """Workers an `--executor` spec runs (None: a dask cluster's, unknown here)."""
    import os

    name, _, arg = executor.partition(":")
    if name == "local":
        return 1
    if name == "processes":
        return int(arg) if arg else os.cpu_count() or 1
    return None


def duration(seconds: float) -> str:
    if seconds >= 5400:
        return f"{seconds / 3600:.1f} h"
    if seconds >= 90:
        return f"{seconds / 60:.0f} min"
    return f"{seconds:.0f} s"


def announce(seconds: float | None, what: str) -> None:
    """One line on stderr before a long run: what it does and about how long it takes."""
    if seconds is None or seconds < LONG_S:
        return
    console.print(
        f"note: {what}: about {duration(seconds)} on a 2-core machine like the reference one"
    )


Progress = Callable[[int, int], None]


def first_said(progress: Progress, say: Callable[[], None]) -> Progress:
    """`progress`, saying `say()` first: at the run's first report, after its checks, so
    a refused run stays one line."""
    said = [False]

    def report(done: int, total: int) -> None:
        if not said[0]:
            said[0] = True
            say()
        progress(done, total)

    return report


def sweep(contours: int, cells: int, executor: str) -> None:
    n = workers(executor)
    total = contours * cells
    announce(None if n is None else total * SWEEP_CONTOUR_S / n, f"{total:,} replayed contours")


def benchmark(contours: int, cells: int, executor: str) -> None:
    n = workers(executor)
    total = contours * cells
    announce(None if n is None else total * BENCHMARK_CONTOUR_S / n, f"{total:,} live contours")


def calibrate(candidates: int, pairs: int, trials: int, workers_: int) -> None:
    per = CALIBRATE_PAIR_S * pairs * max(trials, 1) / 2000
    announce(candidates * per / workers_, f"{candidates} candidates of {pairs} seed pair(s)")


def hardware_collect(taps: int) -> None:
    announce(taps * paper.SECONDS_PER_TAP, f"{taps:,} taps at ~{paper.SECONDS_PER_TAP:g} s a tap")
