"""Timing helpers for the benchmark scripts: medians over repeats, on a shared machine."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from pathlib import Path


def median_seconds(fn: Callable[[], object], repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def report(name: str, seconds: float, bar: float | None = None, unit: str = "s") -> None:
    scale = {"s": 1.0, "ms": 1e3, "us": 1e6}[unit]
    verdict = ""
    if bar is not None:
        verdict = f"  (bar {bar * scale:.3g} {unit}: {'met' if seconds <= bar else 'MISSED'})"
    print(f"{name:<58} {seconds * scale:10.3f} {unit}{verdict}")


def paper_study(d: Path) -> None:
    """The paper's grid in folder d: train.h5 (seed 1), test.h5 (seed 2), model.h5."""
    from tactcli.collect.run import CollectConfig
    from tactcli.collect.run import run as collect
    from tactcli.train.run import TrainConfig
    from tactcli.train.run import run as train

    collect(CollectConfig(out=d / "train.h5"))
    collect(CollectConfig(out=d / "test.h5", seed=2))
    train(TrainConfig(d / "train.h5", d / "model.h5"))
