"""The gymnasium environment's speed: steps a second on one core.

Bar: >= 2,000 steps a second (tactcli/ContourFollow-v0 on the paper's circle, the
paper's grid, weighted prior alpha 0.7). Beside it, the plain reference: explore's own
live loop (`engine.follow`, one contour) tapping the same simulator, in taps a second;
the ratio says what stepping the loop one tap at a time through gymnasium costs.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import paper_study

import tactcli.envs as envs
from tactcli.explore.engine import follow
from tactcli.explore.run import ExploreConfig, _params, _source, random_starts
from tactcli.formats import model as model_file
from tactcli.shapes.library import load_shape

STEPS = 2_000
REPEATS = 5
BAR = 2_000.0


def env_rate(model: Path, action: str, observation: str) -> float:
    env = envs.ContourFollowEnv(
        model, action=action, observation=observation, strategy="weighted-prior", alpha=0.7
    )
    policy = envs.threshold_policy(0.85)
    move = np.array([1.0, 0.0], dtype=np.float32)
    env.reset(seed=0)
    rates = []
    for _ in range(REPEATS):
        t = time.perf_counter()
        for _ in range(STEPS):
            _, _, term, trunc, _ = env.step(policy(env) if action == "decide" else move)
            if term or trunc:
                env.reset()
        rates.append(STEPS / (time.perf_counter() - t))
    return statistics.median(rates)


def reference_rate(model: Path) -> float:
    """explore --live sim's loop on one contour, taps a second (median)."""
    m = model_file.load(model)
    outline = load_shape("circle")
    rates = []
    for seed in range(REPEATS):
        cfg = ExploreConfig(
            model=model, out=Path(""), live="sim", strategy="weighted-prior",  # type: ignore[arg-type]
            alpha=0.7, threshold=0.85, seed=seed,
        )  # fmt: skip
        src = _source(cfg, m, outline)
        start = random_starts(outline, 1, seed, (0.0, 0.0))
        p = _params(cfg, m, outline, cfg.strategy, np.full(1, 0.7), np.full(1, 0.85), True, False)
        t = time.perf_counter()
        tr = follow(src, start, p)
        rates.append(float(tr.taps.sum()) / (time.perf_counter() - t))
    return statistics.median(rates)


def main() -> None:
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        paper_study(d)
        model = d / "model.h5"
        ref = reference_rate(model)
        print(f"{'explore --live sim loop, one contour (reference)':<58} {ref:10.0f} taps/s")
        for action, obs in (("decide", "belief"), ("decide", "taps"), ("move", "belief")):
            r = env_rate(model, action, obs)
            verdict = "met" if r >= BAR else "MISSED"
            print(
                f"{f'env steps, action {action}, observation {obs}':<58} {r:10.0f} steps/s"
                f"  (bar {BAR:.0f}: {verdict}; {r / ref:.2f}x the reference)"
            )


if __name__ == "__main__":
    main()
