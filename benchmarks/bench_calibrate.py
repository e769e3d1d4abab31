"""One candidate of the paper-sec41 calibration objective (bar: 10 s): two collects of the
paper's grid, train, and evaluate at 2,000 trials a threshold, as `tactcli sim calibrate`
measures every candidate; beside it, the same candidate's collects on the previous
(sample-by-sample) simulator, as a ratio."""

from __future__ import annotations

import tempfile
from pathlib import Path
from unittest import mock

from _common import median_seconds, report

from tactcli.calibrate import candidate
from tactcli.calibrate.objective import load
from tactcli.collect.run import CollectConfig
from tactcli.collect.run import run as collect
from tactcli.sensor import profiles
from tactcli.sensor.reference import ReferenceTapSimulator

OBJECTIVE = Path(candidate.__file__).parent / "objectives" / "paper-sec41.toml"


def main() -> None:
    obj = load(OBJECTIVE)
    values = obj.start
    candidate.measure(obj, values)  # kernels loaded
    whole = median_seconds(lambda: candidate.measure(obj, values), repeats=3)
    report("one paper-sec41 candidate (2 collects, train, evaluate)", whole, bar=10.0)
    sim = obj.candidate(values)
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "g.h5"
        new = median_seconds(lambda: collect(CollectConfig(out=out, sim=sim, force=True)), 3)
        with mock.patch.object(profiles, "TapSimulator", ReferenceTapSimulator):
            old = median_seconds(lambda: collect(CollectConfig(out=out, sim=sim, force=True)), 1)
    report("  of which one collect, compiled tap", new)
    report("  one collect, previous tap (sample by sample)", old)
    print(f"{'  ratio previous / compiled':<58} {old / new:10.1f} x")


if __name__ == "__main__":
    main()
