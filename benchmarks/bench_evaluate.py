"""The default evaluate run (bar: 10 s, and >= 100x a per-trial loop) and one online step (1 ms)."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from _common import median_seconds, paper_study, report

from tactcli.evaluate.reference import run_plain
from tactcli.evaluate.run import EvaluateConfig, run
from tactcli.evidence import draws
from tactcli.evidence.bank import build_bank
from tactcli.formats import dataset
from tactcli.formats import model as model_file
from tactcli.perception.perceiver import Perceiver


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        paper_study(d)
        cfg = EvaluateConfig(d / "test.h5", d / "model.h5", d / "ev.h5", force=True)
        t_full = median_seconds(lambda: run(cfg), repeats=3)
        r = run(cfg)
        model = model_file.load(d / "model.h5")
        test = dataset.read(d / "test.h5")
        ind = EvaluateConfig(
            d / "test.h5",
            d / "model.h5",
            d / "ev2.h5",
            trials=1000,
            independent_thresholds=True,
            force=True,
        )
        t_ind = median_seconds(lambda: run(ind), repeats=1) * 10
    report("evaluate: 21 thresholds x 10,000 trials x 2 modes (median of 3)", t_full, bar=10.0)
    report("  same, separate draws per threshold (1,000 trials x 10)", t_ind)
    for k, v in r.timings.items():
        print(f"  {k:<56} {v:10.3f} s")
    bank = build_bank(model, test)
    fix = r.file.fixation_class
    # The plain loop: one trial at a time, one threshold at a time, from the definition.
    n = 100
    t = time.perf_counter()
    for mode in ("passive", "active"):
        for j, th in enumerate(cfg.thresholds):
            for i in range(n):
                run_plain(bank, i, th, mode, cfg.max_taps, fix, draws.key(0, j))
    plain_per_trial = (time.perf_counter() - t) / (2 * len(cfg.thresholds) * n)
    plain_full = plain_per_trial * 2 * len(cfg.thresholds) * cfg.trials
    report(f"plain per-trial loop, extrapolated from {n} trials per cell", plain_full)
    print(f"{'ratio plain / tactcli':<58} {plain_full / t_full:10.1f} x  (bar: 100 x)")
    print(
        f"{'ratio plain / tactcli, separate draws per threshold':<58} {plain_full / t_ind:10.1f} x"
    )
    p = Perceiver(model)
    tap = test.taps[:1]

    def step() -> None:
        p.reset()
        p.observe(tap[0])

    report(
        "online step: eq. 2 for one 12 x 100 tap, update, decision",
        median_seconds(step, repeats=101),
        bar=1e-3,
        unit="ms",
    )


if __name__ == "__main__":
    main()
