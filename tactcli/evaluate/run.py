"""`evaluate`: passive and active Monte Carlo over thresholds, to an evaluation file."""

from __future__ import annotations

import csv
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tactcli import paper
from tactcli.errors import UsageError
from tactcli.evaluate.montecarlo import TrialResults, run_batched
from tactcli.evidence import draws
from tactcli.evidence.bank import EvidenceBank, build_bank, check_compatible, fixation_class
from tactcli.formats import dataset, evaluation
from tactcli.formats import model as model_file
from tactcli.formats.common import atomic_path, check_output, provenance_attrs
from tactcli.perception.active import BeliefOnMove
from tactcli.scale.executor import Executor, LocalExecutor, check_spec
from tactcli.scale.executor import parse as executor_from

MODE_LABEL = {"passive": 1, "active": 2}


@dataclass
class EvaluateConfig:
    test: Path
    model: Path
    out: Path
    thresholds: tuple[float, ...] = paper.THRESHOLDS
    trials: int = paper.TRIALS
    max_taps: int = paper.MAX_TAPS
    fixation_mm: float | None = None
    #: the motion step after each repositioning move (docs/evaluation.md)
    belief_on_move: BeliefOnMove = BeliefOnMove.shift
    seed: int = 0
    batch: int = 1024
    chunk: int = 1024  # trials per executor task (recorded in the results)
    executor: str = "local"  # local | processes[:N] | dask[:ADDRESS]
    independent_thresholds: bool = False
    csv: Path | None = None
    force: bool = False

    def options(self) -> dict[str, object]:
        return {
            "thresholds": list(self.thresholds),
            "trials": self.trials,
            "max_taps": self.max_taps,
            "fixation_mm": self.fixation_mm,
            "belief_on_move": self.belief_on_move.value,
            "seed": self.seed,
            "batch": self.batch,
            "chunk": self.chunk,
            "independent_thresholds": self.independent_thresholds,
        }


@dataclass
class EvaluateResult:
    file: evaluation.EvaluationFile
    seconds: float
    timings: dict[str, float] = field(default_factory=dict)


def validate(cfg: EvaluateConfig) -> None:
    if not cfg.thresholds:
        raise UsageError("no thresholds given; pass --thresholds like 0,0.5,0.99")
    bad = [t for t in cfg.thresholds if not 0.0 <= t < 1.0]
    if bad:
        raise UsageError(f"--thresholds: {bad[0]} is outside [0, 1); thresholds must be in [0, 1)")
    if cfg.trials < 1:
        raise UsageError("--trials must be at least 1")
    if cfg.max_taps < 1:
        raise UsageError("--max-taps must be at least 1")
    if cfg.batch < 1:
        raise UsageError("--batch must be at least 1")
    if cfg.chunk < 1:
        raise UsageError("--chunk must be at least 1")
    check_spec(cfg.executor)  # a bad or unbounded --executor, before any work


@dataclass(frozen=True)
class TrialTask:
    """One executor task: trials `ids` of one mode at `thresholds`, drawn with `key`."""

    ids: np.ndarray
    thresholds: np.ndarray
    mode: str
    max_taps: int
    fix: int
    key: int
    batch: int
    on_move: str = BeliefOnMove.shift


def _trial_chunk(bank: EvidenceBank, task: TrialTask) -> TrialResults:
    """Run one task (module level, so it pickles)."""
    return run_batched(
        bank,
        task.ids,
        task.thresholds,
        task.mode,
        task.max_taps,
        task.fix,
        task.key,
        task.batch,
        task.on_move,
    )


def run_mode(
    bank: EvidenceBank,
    cfg: EvaluateConfig,
    mode: str,
    fix: int,
    progress: Callable[[int], None] | None = None,
    executor: Executor | None = None,
) -> TrialResults:
    """All trials of one mode, in chunks of `cfg.chunk` trials on the executor."""
    th = np.asarray(cfg.thresholds, dtype=np.float64)
    ids = np.arange(cfg.trials)
    groups = (
        [(th, draws.key(cfg.seed, MODE_LABEL[mode]))]
        if not cfg.independent_thresholds
        else [(th[i : i + 1], draws.key(cfg.seed, MODE_LABEL[mode], i + 1)) for i in range(len(th))]
    )
    chunks = [
        TrialTask(
            ids[s : s + cfg.chunk], t, mode, cfg.max_taps, fix, k, cfg.batch, cfg.belief_on_move
        )
        for t, k in groups
        for s in range(0, cfg.trials, cfg.chunk)
    ]
    ex = executor or LocalExecutor()

    def done(i: int, _: object) -> None:
        if progress:
            progress(len(chunks[i].ids) * len(chunks[i].thresholds))

    parts = ex.map(_trial_chunk, bank, chunks, done)
    per_group = len(range(0, cfg.trials, cfg.chunk))
    cols = [
        TrialResults.concat(parts[g * per_group : (g + 1) * per_group]) for g in range(len(groups))
    ]
    if len(cols) == 1:
        return cols[0]
    return TrialResults(
        cols[0].true_class,
        *(
            np.hstack([getattr(c, f) for c in cols])
            for f in ("angle_error_deg", "position_error_mm", "decision_taps", "capped")
        ),
    )


def summarise(
    r: TrialResults, thresholds: np.ndarray, n_angles: int, n_positions: int
) -> evaluation.ModeResults:
    n = r.angle_error_deg.shape[0]
    se = np.sqrt(max(n - 1, 1))

    def mean_se(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = x.astype(np.float64)
        return x.mean(axis=0), x.std(axis=0, ddof=1 if n > 1 else 0) / se

    summary = {}
    for key, se_key, arr in (
        ("angle_error_deg", "angle_error_se", r.angle_error_deg),
        ("position_error_mm", "position_error_se", r.position_error_mm),
        ("decision_taps", "decision_taps_se", r.decision_taps),
    ):
        summary[key], summary[se_key] = mean_se(arr)
    summary["capped_fraction"] = r.capped.mean(axis=0)
    n_cls = n_angles * n_positions
    trials = np.bincount(r.true_class, minlength=n_cls).astype(np.float64)
    per_class = {
        "per_class_trials": np.repeat(
            trials.reshape(1, n_angles, n_positions), len(thresholds), axis=0
        )
    }
    for name, arr in (
        ("per_class_angle_error_deg", r.angle_error_deg),
        ("per_class_position_error_mm", r.position_error_mm),
    ):
        sums = np.stack(
            [
                np.bincount(r.true_class, weights=arr[:, i], minlength=n_cls)
                for i in range(len(thresholds))
            ]
        )
        with np.errstate(invalid="ignore", divide="ignore"):
            per_class[name] = (sums / trials[None, :]).reshape(
                len(thresholds), n_angles, n_positions
            )
    return evaluation.ModeResults(thresholds, summary, per_class)


def best_position_class(res: evaluation.ModeResults) -> int:
    """The position class with the smallest angle error, pooled over thresholds and angles."""
    return int(np.argmin(res.angle_error_by_position()[0]))


def write_csv(path: Path, ev: evaluation.EvaluationFile) -> None:
    fields = ["mode", "threshold", *evaluation.SUMMARY_FIELDS]
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(fields)
        for mode, res in ev.modes.items():
            for i, th in enumerate(res.thresholds):
                w.writerow(
                    [
                        mode,
                        f"{th:g}",
                        *(f"{res.summary[k][i]:.6g}" for k in evaluation.SUMMARY_FIELDS),
                    ]
                )


def run(cfg: EvaluateConfig, progress: Callable[[int, int], None] | None = None) -> EvaluateResult:
    """Run passive then active Monte Carlo; `progress(done, total)` counts trial-thresholds."""
    validate(cfg)
    out = check_output(cfg.out, cfg.force)
    csv_out = None if cfg.csv is None else check_output(cfg.csv, cfg.force)
    if csv_out is not None and csv_out.resolve() == out.resolve():
        raise UsageError("--csv names the same file as --out; give it its own path")
    t0 = time.perf_counter()
    model = model_file.load(cfg.model)
    test = dataset.read(cfg.test)
    check_compatible(model, test)
    fix_given = None if cfg.fixation_mm is None else fixation_class(model, cfg.fixation_mm)
    timings: dict[str, float] = {}
    bank = build_bank(model, test)
    missing = np.flatnonzero(bank.counts == 0)
    if missing.size:
        raise UsageError(
            f"{cfg.test} has no taps for {missing.size} classes; active trials move between "
            "classes and need every class: evaluate on a full grid"
        )
    timings["log_likelihood_s"] = time.perf_counter() - t0
    total = 2 * cfg.trials * len(cfg.thresholds)
    done = [0]

    def step(n: int) -> None:
        done[0] += n
        if progress:
            progress(done[0], total)

    th = np.asarray(cfg.thresholds, dtype=np.float64)
    with executor_from(cfg.executor) as ex:
        t1 = time.perf_counter()
        # The fixation does not affect passive trials; any class will do there.
        passive = summarise(
            run_mode(bank, cfg, "passive", 0, step, ex), th, model.n_angles, model.n_positions
        )
        timings["passive_s"] = time.perf_counter() - t1
        fix = best_position_class(passive) if fix_given is None else fix_given
        t2 = time.perf_counter()
        active = summarise(
            run_mode(bank, cfg, "active", fix, step, ex), th, model.n_angles, model.n_positions
        )
        timings["active_s"] = time.perf_counter() - t2
    attrs = provenance_attrs(cfg.options(), {"test": cfg.test, "model": cfg.model})
    attrs.update(
        {
            "fixation_source": "given" if fix_given is not None else "best passive position class",
            **{f"timing_{k}": v for k, v in timings.items()},
        }
    )
    ev = evaluation.EvaluationFile(
        {"passive": passive, "active": active},
        model.class_angle_deg,
        model.class_position_mm,
        fix,
        float(model.class_position_mm[fix]),
        attrs,
    )
    evaluation.write(out, ev)
    if csv_out is not None:
        write_csv(csv_out, ev)
    return EvaluateResult(ev, time.perf_counter() - t0, timings)
