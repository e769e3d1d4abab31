"""The simulated tap and eq. 2 for a tap, each beside the implementation it replaced (run
in the same process, as ratios): the compiled contact model against the sample-by-sample
reference (sensor/reference.py: the previous `TapSimulator`'s stress, force crossing and
polygon inside test; the placement and a circle's distances are the compiled ones in
both), eq. 2 on the occupied bins against the dense product, and collect of the paper's
6,480-tap grid (bar: 3 s warm).

One tap is the live path: one pose, its own generator, as `explore --live sim` taps.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from _common import median_seconds, report

from tactcli.collect.run import CollectConfig, run, tap_generators
from tactcli.perception import likelihood as lk
from tactcli.sensor.profiles import make_simulator
from tactcli.sensor.reference import ReferenceTapSimulator
from tactcli.shapes.library import load_shape


def ratio(name: str, old: float, new: float) -> None:
    print(f"{'  ratio ' + name:<58} {old / new:10.1f} x")


def one_tap(sim: object, shape: str, repeats: int) -> float:
    outline = load_shape(shape)
    run_fx = sim.run_effects(1)  # type: ignore[attr-defined]
    nrm = np.radians(30.0 - 90.0)
    base = outline.edge_point(30.0)
    poses = base + np.linspace(-6, 6, 13)[:, None] * np.array([np.cos(nrm), np.sin(nrm)])
    i = iter(range(10**9))

    def tap() -> None:
        k = next(i)
        sim.simulate(  # type: ignore[attr-defined]
            outline, poses[k % 13][None], [np.random.default_rng([1, 2, k])], run_fx
        )

    tap()
    return median_seconds(tap, repeats=repeats)


def main() -> None:
    fast, ref = make_simulator(), ReferenceTapSimulator(make_simulator().cfg)
    print("one simulated tap, live path (default profile), median:")
    for shape in ("circle", "tape-holder"):
        new, old = one_tap(fast, shape, 301), one_tap(ref, shape, 61)
        report(f"  {shape}: compiled", new, bar=0.2e-3 if shape == "circle" else None, unit="ms")
        report(f"  {shape}: reference (sample by sample, shapely)", old, unit="ms")
        ratio(shape, old, new)

    # Eq. 2 for one tap and for a bank, on a model of the paper's size (1,296 classes).
    rng = np.random.default_rng(0)
    outline = load_shape("circle")
    xy = outline.edge_point(0.0) + np.linspace(-9, 9, 90)[:, None] * np.array([0.0, -1.0])
    taps = np.concatenate(
        [fast.simulate(outline, xy, tap_generators(s, 0, 90), fast.run_effects(1)) for s in (1, 2)]
    )
    edges = lk.uniform_bin_edges(0, 240, 100)
    cls = rng.integers(0, 1296, len(taps))
    log_p = lk.log_probabilities(lk.class_histograms(taps, cls, 1296, edges), 0.01)
    table_t = np.ascontiguousarray(log_p.reshape(1296, -1).T)
    ev = lk.Evidence.taxel_sum
    print("eq. 2, 1,296 classes, median:")
    for n, reps in ((1, 301), (180, 9)):
        t = taps[:n]
        new = median_seconds(lambda t=t: lk.log_likelihood_few(t, table_t, edges, ev), reps)
        old = median_seconds(lambda t=t: lk.log_likelihood(t, log_p, edges, ev), reps)
        report(f"  {n} tap(s): occupied bins", new / n, unit="ms")
        report(f"  {n} tap(s): dense product (previous for banks)", old / n, unit="ms")
        ratio(f"{n} tap(s)", old, new)

    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "grid.h5"
        run(CollectConfig(out=out, force=True))  # warm: kernels loaded
        full = median_seconds(lambda: run(CollectConfig(out=out, force=True)), repeats=3)
    report("collect: the paper's 72 x 90 grid to HDF5, warm", full, bar=3.0)
    rows = 4
    xy_rows = [
        outline.edge_point(a) + np.linspace(-9, 9, 90)[:, None] * np.array([0.0, -1.0])
        for a in (0.0, 90.0, 180.0, 270.0)
    ]
    run_fx = ref.run_effects(1)
    old = median_seconds(
        lambda: [ref.simulate(outline, p, tap_generators(1, 0, 90), run_fx) for p in xy_rows],
        repeats=3,
    )
    new = median_seconds(
        lambda: [fast.simulate(outline, p, tap_generators(1, 0, 90), run_fx) for p in xy_rows],
        repeats=5,
    )
    report(f"  simulate {rows} rows of 90 taps: compiled", new / rows, unit="ms")
    report(f"  simulate {rows} rows of 90 taps: previous", old / rows, unit="ms")
    ratio("a row", old, new)


if __name__ == "__main__":
    main()
