"""Compile every kernel into numba's cache ahead of use: `python -m tactcli.warm`.

`make install` runs it, so the first real command after an install loads its kernels
instead of compiling them. It runs each stage once on a tiny study in a temporary folder
(a 4-angle grid, a few trials, two short contours), through the command line itself, so
every kernel is compiled for the argument types the stages really pass.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path


def commands(d: Path) -> list[list[str]]:
    """The tiny study, stage by stage."""
    grid = ["--angle-step", "90", "--n-angles", "4"]
    m, t = str(d / "model.h5"), str(d / "test.h5")
    live = ["explore", "--model", m, "--live", "sim", "--max-decisions", "3"]
    return [
        ["collect", "--out", str(d / "train.h5"), "--seed", "1", *grid],
        ["collect", "--out", t, "--seed", "2", *grid],
        ["train", str(d / "train.h5"), "--test", t, "--out", m],
        ["evaluate", t, "--model", m, "--out", str(d / "e.h5"), "--trials", "20"],
        ["explore", "--model", m, "--replay", t, "--out", str(d / "r.h5"), "--max-decisions", "3"],
        [
            *("explore", "--model", m, "--replay", t, "--sweep", "--contours", "2"),
            *("--alphas", "0,0.5", "--thresholds", "0.5", "--max-decisions", "3"),
            *("--out", str(d / "s.h5")),
        ],
        [*live, "--shape", "circle", "--out", str(d / "l1.h5")],
        [
            *(*live, "--shape", "tape-holder", "--strategy", "weighted-posterior"),
            *("--alpha", "0.5", "--forward", "adaptive", "--out", str(d / "l2.h5")),
        ],
    ]


def main() -> int:
    from typer.testing import CliRunner

    from tactcli.cli import app

    t0 = time.perf_counter()
    print("tactcli: compiling the kernels ahead of use (under a minute, once)", flush=True)
    runner = CliRunner()
    with tempfile.TemporaryDirectory(prefix="tactcli-warm-") as tmp:
        for args in commands(Path(tmp)):
            r = runner.invoke(app, args)
            if r.exit_code != 0:
                print(f"tactcli warm-up: {' '.join(args[:1])} failed:\n{r.output}", file=sys.stderr)
                return 1
    print(f"tactcli: kernels compiled and cached in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
