"""One calibration candidate: simulate with its parameters and measure the objective."""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from tactcli.calibrate import sec41
from tactcli.calibrate.objective import Objective
from tactcli.collect.grid import GridConfig
from tactcli.collect.run import CollectConfig
from tactcli.collect.run import run as collect
from tactcli.errors import FormatError
from tactcli.formats import dataset
from tactcli.sensor.simulator import SimConfig


@dataclass(frozen=True)
class Measured:
    loss: float
    statistics: dict[str, float]


def taxel_statistics(ds: dataset.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """Per class and taxel, the mean and the spread of the samples (n_classes, n_taxels)."""
    idx = ds.class_index
    n = np.bincount(idx, minlength=ds.n_classes).astype(np.float64)[:, None]
    x = ds.taps.astype(np.float64)
    s1 = np.zeros((ds.n_classes, x.shape[2]))
    s2 = np.zeros_like(s1)
    np.add.at(s1, idx, x.mean(axis=1))
    np.add.at(s2, idx, (x**2).mean(axis=1))
    mean = s1 / n
    return mean, np.sqrt(np.maximum(s2 / n - mean**2, 0.0))


def recorded_grid(ds: dataset.Dataset) -> tuple[GridConfig, float]:
    """The grid and object radius a tactcli-collected dataset was tapped on."""
    try:
        opts = json.loads(str(ds.attrs.get("options_json", "")))
        grid = GridConfig(**opts["grid"])
        radius = float(opts["object_radius_mm"])
    except (ValueError, KeyError, TypeError) as e:
        raise FormatError(
            f"{ds.path}: options_json does not say the grid it was tapped on; a dataset "
            "objective needs a grid tactcli can repeat (collect it with tactcli collect)"
        ) from e
    return grid, radius


@lru_cache(maxsize=2)
def _recorded(path: Path) -> tuple[GridConfig, float, np.ndarray, np.ndarray, float]:
    """A recorded grid's poses and statistics, read once per process, not per candidate."""
    rec = dataset.read(path)
    grid, radius = recorded_grid(rec)
    m_rec, s_rec = taxel_statistics(rec)
    return grid, radius, m_rec, s_rec, float(rec.taps.astype(np.float64).std()) or 1.0


def dataset_loss(sim: SimConfig, obj: Objective, work: Path) -> Measured:
    """Per-class taxel means and spreads of a simulated grid against the recorded one's,
    each in units of the recorded samples' spread, squared and averaged."""
    assert obj.dataset is not None
    grid, radius, m_rec, s_rec, scale = _recorded(obj.dataset)
    collect(
        CollectConfig(
            out=work / "sim.h5", grid=grid, seed=obj.seeds[0], object_radius_mm=radius, sim=sim
        )
    )
    m_sim, s_sim = taxel_statistics(dataset.read(work / "sim.h5"))
    d_mean = float(np.mean(((m_sim - m_rec) / scale) ** 2))
    d_spread = float(np.mean(((s_sim - s_rec) / scale) ** 2))
    return Measured(d_mean + d_spread, {"mean_term": d_mean, "spread_term": d_spread})


def paper_loss(sim: SimConfig, obj: Objective, work: Path) -> Measured:
    """Sec. 4.1 on simulated runs: for each (train, test) seed pair, collect both,
    train and evaluate; the loss is taken at the pairs' mean, and the statistics carry
    each figure's spread across the pairs (`NAME_sd`)."""
    from tactcli.evaluate.run import EvaluateConfig
    from tactcli.evaluate.run import run as evaluate
    from tactcli.train.run import TrainConfig
    from tactcli.train.run import run as train

    runs = []
    for train_seed, test_seed in obj.seed_pairs:
        for name, seed in (("train", train_seed), ("test", test_seed)):
            collect(CollectConfig(out=work / f"{name}.h5", seed=seed, sim=sim, force=True))
        train(
            TrainConfig(
                work / "train.h5",
                work / "model.h5",
                epsilon=obj.epsilon,
                evidence=obj.evidence,
                force=True,
            )
        )
        ev = evaluate(
            EvaluateConfig(
                work / "test.h5", work / "model.h5", work / "ev.h5", trials=obj.trials, force=True
            )
        ).file
        runs.append(sec41.statistics(ev))
    got, spread = sec41.mean_and_spread(runs)
    stats = got.to_dict()
    if len(runs) > 1:
        stats.update({f"{k}_sd": v for k, v in spread.items()})
    return Measured(sec41.loss(got, obj.targets, obj.ratio_weight), stats)


def measure(obj: Objective, values: dict[str, float]) -> Measured:
    """The objective at one candidate, in a scratch folder of its own."""
    sim = obj.candidate(values)
    with tempfile.TemporaryDirectory(prefix="tactcli-calibrate-") as d:
        if obj.kind == "dataset":
            return dataset_loss(sim, obj, Path(d))
        return paper_loss(sim, obj, Path(d))
