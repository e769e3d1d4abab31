"""Digest of tactcli's results on a small check grid, to hold a refactor to bit-identical.

Runs collect, train, evaluate (serial and on two processes), replay, the sweep (on
two processes), live sim and the shape benchmark from the source tree given, then
hashes every numeric dataset of every output file (attributes hold timings, versions
and paths, so they are left out). Run it on the commit before a refactor and after:

    git worktree add /tmp/before HEAD~1
    .venv/bin/python benchmarks/results_digest.py --tree /tmp/before --out before.json
    .venv/bin/python benchmarks/results_digest.py --out after.json --compare before.json

It prints one line per output and exits 1 when any differs from --compare. Where a
change is meant to move results (a fidelity change, or an operation order), keep both
runs' files (--keep DIR) and give the earlier one as --against: each differing dataset
then prints how many of its entries moved and by how much.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]

GRID = ["--angle-step", "10", "--n-angles", "36"]
M = ["--model", "model.h5"]
R = ["--replay", "test.h5"]
COMMANDS: list[tuple[str, list[str]]] = [
    ("train-data", ["collect", "--out", "train.h5", "--seed", "1", *GRID]),
    ("test-data", ["collect", "--out", "test.h5", "--seed", "2", *GRID]),
    ("model", ["train", "train.h5", "--test", "test.h5", "--out", "model.h5"]),
    ("evaluate", ["evaluate", "test.h5", *M, "--out", "ev.h5", "--trials", "2000"]),
    (
        "evaluate-2p",
        [
            "evaluate",
            "test.h5",
            *M,
            "--out",
            "ev2.h5",
            "--trials",
            "2000",
            "--executor",
            "processes:2",
            "--chunk",
            "300",
        ],
    ),
    (
        "replay-passive",
        ["explore", *M, *R, "--passive", "--threshold", "0.2", "--seed", "3", "--out", "rp.h5"],
    ),
    ("replay-active", ["explore", *M, *R, "--threshold", "0.9", "--seed", "3", "--out", "ra.h5"]),
    (
        "replay-wpost",
        [
            "explore",
            *M,
            *R,
            "--strategy",
            "weighted-posterior",
            "--alpha",
            "0.7",
            "--threshold",
            "0.85",
            "--seed",
            "5",
            "--out",
            "rw.h5",
        ],
    ),
    (
        "replay-adaptive",
        [
            "explore",
            *M,
            *R,
            "--forward",
            "adaptive",
            "--strategy",
            "weighted-prior",
            "--alpha",
            "0.5",
            "--threshold",
            "0.85",
            "--seed",
            "6",
            "--out",
            "rf.h5",
        ],
    ),
    (
        "sweep-2p",
        [
            "explore",
            *M,
            *R,
            "--sweep",
            "--contours",
            "12",
            "--alphas",
            "0,0.5,0.99",
            "--thresholds",
            "0.2,0.9",
            "--executor",
            "processes:2",
            "--out",
            "sweep.h5",
        ],
    ),
    (
        "live-wpost",
        [
            "explore",
            *M,
            "--live",
            "sim",
            "--shape",
            "circle",
            "--strategy",
            "weighted-posterior",
            "--alpha",
            "0.7",
            "--threshold",
            "0.85",
            "--max-decisions",
            "40",
            "--out",
            "live.h5",
        ],
    ),
    (
        "replay-star",
        [
            "explore",
            *M,
            *R,
            "--shape",
            "star",
            "--strategy",
            "weighted-prior",
            "--alpha",
            "0.5",
            "--threshold",
            "0.8",
            "--contours",
            "3",
            "--seed",
            "7",
            "--out",
            "rs.h5",
        ],
    ),
    (
        "live-tape",
        [
            "explore",
            *M,
            "--live",
            "sim",
            "--shape",
            "tape-holder",
            "--threshold",
            "0.85",
            "--max-decisions",
            "30",
            "--out",
            "lt.h5",
        ],
    ),
    (
        "benchmark",
        [
            "benchmark",
            *M,
            "--shapes",
            "circle-2cm,square",
            "--contours",
            "2",
            "--max-taps",
            "10",
            "--threshold",
            "0.85",
            "--out",
            "bench.h5",
        ],
    ),
]
# Datasets that measure the machine, not the result.
TIMING = ("seconds", "elapsed", "wall")


def digest_h5(path: Path) -> dict[str, str]:
    """sha256 of each numeric dataset's dtype, shape and bytes, by dataset name."""
    out: dict[str, str] = {}

    def visit(name: str, obj: object) -> None:
        if isinstance(obj, h5py.Dataset) and not any(t in name for t in TIMING):
            a = np.asarray(obj[()])
            if a.dtype.kind in "biufc":
                h = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode())
                h.update(np.ascontiguousarray(a).tobytes())
                out[name] = h.hexdigest()[:16]

    with h5py.File(path, "r") as f:
        f.visititems(visit)
    return out


def moved(path_a: Path, path_b: Path, name: str) -> str:
    """How far dataset `name` moved between two runs' files: entries changed, largest |change|."""
    with h5py.File(path_a, "r") as fa, h5py.File(path_b, "r") as fb:
        if name not in fa or name not in fb:
            return f"{name}: in one run only"
        a, b = np.asarray(fa[name][()]), np.asarray(fb[name][()])
    if a.shape != b.shape:
        return f"{name}: shape {a.shape} -> {b.shape}"
    ne = ~((a == b) | (np.isnan(a) & np.isnan(b))) if a.dtype.kind == "f" else a != b
    big = float(np.nanmax(np.abs(a.astype(float) - b.astype(float)))) if ne.any() else 0.0
    return f"{name}: {int(ne.sum())} of {a.size} entries moved, largest by {big:.3g}"


def run(tree: Path, work: Path) -> dict[str, dict[str, str]]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    result: dict[str, dict[str, str]] = {}
    for name, argv in COMMANDS:
        t0 = time.perf_counter()
        if argv[0] == "benchmark" and not (tree / "tactcli/cli/benchmark.py").exists():
            argv = ["explore", "--benchmark", *argv[1:]]  # before it was its own command
        proc = subprocess.run(
            [sys.executable, "-m", "tactcli", *argv],
            cwd=work,
            env=env,
            text=True,
            capture_output=True,
        )
        if proc.returncode != 0:
            sys.exit(f"{name}: tactcli {' '.join(argv)} failed:\n{proc.stderr}")
        out = Path(work, argv[argv.index("--out") + 1])
        result[name] = digest_h5(out)
        print(f"{name:16s} {time.perf_counter() - t0:6.1f} s  {len(result[name])} datasets")
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tree", type=Path, default=ROOT, help="source tree to run (default: this)")
    ap.add_argument("--out", type=Path, required=True, help="digest to write (JSON)")
    ap.add_argument("--compare", type=Path, help="an earlier digest to compare with")
    ap.add_argument("--keep", type=Path, help="keep the runs' files in this folder")
    ap.add_argument("--against", type=Path, help="an earlier run's --keep folder, to size changes")
    args = ap.parse_args()
    if args.keep is not None:
        args.keep.mkdir(parents=True, exist_ok=True)
        result = run(args.tree.resolve(), args.keep.resolve())
    else:
        with tempfile.TemporaryDirectory() as tmp:
            result = run(args.tree.resolve(), Path(tmp))
    args.out.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    if args.compare is None:
        return
    before = json.loads(args.compare.read_text())
    bad = 0
    for name in sorted(set(before) | set(result)):
        a, b = before.get(name, {}), result.get(name, {})
        diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
        print(f"{name:16s} {'identical' if not diff else 'DIFFERS: ' + ', '.join(diff)}")
        bad += bool(diff)
        if diff and args.against is not None and args.keep is not None:
            argv = dict(COMMANDS)[name]
            out = argv[argv.index("--out") + 1]
            for k in diff:
                print("    " + moved(args.against / out, args.keep / out, k))
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
