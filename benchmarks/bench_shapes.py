"""Live-sim contour following across shapes: none, both strategies, fixed and adaptive forward.

Every built-in shape and one user SVG outline; each cell runs N contours from random
starts on the edge (batched); prints and writes reports/shapes_benchmark.csv with the
contour-averaged errors, taps per decision, closure and Hausdorff distance, each with
its standard error over contours.
"""

from __future__ import annotations

import csv
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from tactcli.collect.run import CollectConfig
from tactcli.collect.run import run as collect
from tactcli.explore.control import Strategy
from tactcli.explore.run import ExploreConfig, run
from tactcli.train.run import TrainConfig
from tactcli.train.run import run as train

SVG = (
    '<svg xmlns="http://www.w3.org/2000/svg"><path d="M 0 -18 C 14 -18 22 -8 20 4 '
    'C 18 16 6 22 -4 20 C -16 18 -22 6 -20 -6 C -18 -14 -10 -18 0 -18 Z"/></svg>'
)
CONFIGS = [
    ("none", Strategy.none, 0.0, "fixed"),
    ("weighted-prior fixed", Strategy.weighted_prior, 0.7, "fixed"),
    ("weighted-prior adaptive", Strategy.weighted_prior, 0.7, "adaptive"),
    ("weighted-posterior fixed", Strategy.weighted_posterior, 0.7, "fixed"),
    ("weighted-posterior adaptive", Strategy.weighted_posterior, 0.7, "adaptive"),
]


def main(n: int = 6) -> None:
    out = Path("reports/shapes_benchmark.csv")
    out.parent.mkdir(exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        collect(CollectConfig(out=d / "train.h5"))
        train(TrainConfig(d / "train.h5", d / "model.h5"))
        (d / "blob.svg").write_text(SVG)
        shapes = [
            "circle",
            "circle-2cm",
            "circle-4cm",
            "tape-holder",
            "square",
            "star",
            str(d / "blob.svg"),
        ]
        for shape in shapes:
            for label, strategy, alpha, fwd in CONFIGS:
                t = time.perf_counter()
                run(
                    ExploreConfig(
                        model=d / "model.h5",
                        out=d / "r.h5",
                        live="sim",
                        shape=shape,
                        strategy=strategy,
                        alpha=alpha,
                        threshold=0.85,
                        forward=fwd,
                        contours=n,
                        seed=11,
                        force=True,
                    )
                )
                import h5py

                with h5py.File(d / "r.h5") as f:
                    m = {
                        k: f[f"metrics/{k}"][()].astype(float)
                        for k in (
                            "angle_error_deg",
                            "position_error_mm",
                            "taps_per_decision",
                            "closed",
                            "hausdorff_mm",
                        )
                    }
                row = {
                    "shape": Path(shape).stem if shape.endswith(".svg") else shape,
                    "setting": label,
                    "seconds": time.perf_counter() - t,
                }
                for k, v in m.items():
                    row[k] = float(np.nanmean(v))
                    row[f"{k}_se"] = float(np.nanstd(v, ddof=1) / np.sqrt(len(v)))
                rows.append(row)
                print(
                    f"{row['shape']:<12} {label:<28} angle {row['angle_error_deg']:5.1f}"
                    f"±{row['angle_error_deg_se']:4.1f} deg  pos {row['position_error_mm']:4.2f}"
                    f"±{row['position_error_mm_se']:4.2f} mm  taps {row['taps_per_decision']:4.1f}"
                    f"  closed {row['closed']:.2f}  hausdorff {row['hausdorff_mm']:5.1f} mm"
                    f"  ({row['seconds']:.0f} s)",
                    flush=True,
                )
    with out.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 6)
