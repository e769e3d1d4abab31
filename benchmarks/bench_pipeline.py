"""The pipeline's start-up cost: stages forked from the stage launcher against fresh
interpreters (`tactcli pipeline --start fork|fresh`).

The quick study (24 stages, pipelines/quick.toml) is run from scratch each way, in
turn, three times; medians of its wall time and of its CPU time (the pipeline and every
stage, from the children's rusage) are printed, with the fresh start as the reference.
"""

from __future__ import annotations

import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import report

ROOT = Path(__file__).resolve().parents[1]


def one_run(work: Path, start: str) -> tuple[float, float]:
    """Wall and CPU seconds of the quick study from nothing, started `start`."""
    for folder in ("data", "reports"):
        shutil.rmtree(work / folder, ignore_errors=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "tactcli", "pipeline", "pipelines/quick.toml", "--start", start],
        cwd=work,
        check=True,
        stdout=subprocess.DEVNULL,
        env={**os.environ, "TACTCLI_COMPILE_NOTICE": "0"},
    )
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return wall, cpu


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "pipelines").mkdir()
        for name in ("quick.toml", "paper.toml"):
            shutil.copy(ROOT / "pipelines" / name, work / "pipelines" / name)
        runs: dict[str, list[tuple[float, float]]] = {"fork": [], "fresh": []}
        for _ in range(3):
            for start in runs:  # in turn, so a busy spell falls on both
                runs[start].append(one_run(work, start))
    med = {s: tuple(statistics.median(r[i] for r in runs[s]) for i in (0, 1)) for s in runs}
    print("the quick study (24 stages), medians of 3; the fresh start is the reference")
    for start in ("fork", "fresh"):
        report(f"  --start {start}: wall", med[start][0])
        report(f"  --start {start}: CPU (pipeline and stages)", med[start][1])
    print(f"{'    ratio, wall':<58} {med['fresh'][0] / med['fork'][0]:10.2f} x")
    print(f"{'    ratio, CPU':<58} {med['fresh'][1] / med['fork'][1]:10.2f} x")


if __name__ == "__main__":
    main()
