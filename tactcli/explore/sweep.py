"""`explore --sweep`: the tables behind Figs. 12-14, over alphas x thresholds, resumable.

Each cell follows the same random starts on the replayed test set; cells run in
chunks on the executor, and the finished chunks are checkpointed to OUT.partial so an
interrupted sweep resumes where it stopped (`--resume`).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from tactcli import paper
from tactcli.errors import OutputExistsError, UsageError
from tactcli.explore import strategies
from tactcli.explore.control import Strategy
from tactcli.explore.engine import follow
from tactcli.explore.metrics import contour_metrics
from tactcli.explore.run import (
    ExploreConfig,
    ExploreResult,
    _params,
    _source,
    check_unit_range,
    random_starts,
    recorded_range,
    run_attrs,
    validate,
)
from tactcli.explore.sources import TapSource
from tactcli.explore.trace import FollowParams
from tactcli.formats import exploration
from tactcli.formats import model as model_file
from tactcli.formats.common import atomic_h5, check_output
from tactcli.formats.lock import refuse_if_written, writing
from tactcli.perception.model import HistogramModel
from tactcli.scale.stop import interrupt_on_sigterm
from tactcli.shapes.library import load_shape
from tactcli.shapes.outline import Outline


@dataclass
class SweepConfig(ExploreConfig):
    """A run's options plus the grid of the sweep and how it is spread and resumed."""

    alphas: tuple[float, ...] = paper.ALPHAS
    thresholds: tuple[float, ...] = paper.THRESHOLDS
    chunk_cells: int = 4  # sweep cells per executor task (recorded in the results)
    resume: bool = False  # continue from OUT.partial
    executor: str = "local"  # local | processes[:N] | dask[:ADDRESS]

    def options(self) -> dict[str, Any]:
        d = super().options()
        d.pop("resume", None)
        d["sweep"] = True
        d["alphas"] = list(self.alphas)
        d["thresholds"] = list(self.thresholds)
        return d


def validate_sweep(cfg: SweepConfig) -> None:
    if cfg.live is not None:
        raise UsageError("--sweep replays a test set; give --replay TEST.h5 instead of --live")
    validate(cfg)
    check_unit_range("--alphas", cfg.alphas, closed=True)
    check_unit_range("--thresholds", cfg.thresholds, closed=False)
    if not cfg.alphas or not cfg.thresholds:
        raise UsageError("--sweep needs at least one alpha and one threshold")
    if cfg.chunk_cells < 1:
        raise UsageError("--chunk-cells must be at least 1")
    from tactcli.scale.executor import check_spec

    check_spec(cfg.executor)  # a bad or unbounded --executor, before any work


def run(cfg: SweepConfig, progress: Callable[[int, int], None] | None = None) -> ExploreResult:
    """The whole sweep into one file; `progress(done, total)` counts contours."""
    validate_sweep(cfg)
    out = _check_sweep_output(cfg)
    with writing(out):  # one writer: a second sweep is refused before it touches OUT.partial
        return _run(cfg, out, progress)


def _run(cfg: SweepConfig, out: Path, progress: Callable[[int, int], None] | None) -> ExploreResult:
    t0 = time.perf_counter()
    outline = load_shape(cfg.shape)
    model = model_file.load(cfg.model)
    attrs = run_attrs(cfg, outline)
    summary, tables = _sweep(cfg, model, outline, progress)
    exploration.write(
        out,
        {
            **attrs,
            "kind": "sweep",
            "chunk_cells": cfg.chunk_cells,
            "executor": cfg.executor,
            "sweep_seconds": summary["seconds"],
        },
        tables,
    )
    partial_path(out).unlink(missing_ok=True)
    return ExploreResult(out, time.perf_counter() - t0, summary)


SWEEP_MEANS = (
    "angle_error_deg",
    "position_error_mm",
    "taps_per_decision",
    "offset_error_mm",
    "clamped_fraction",
)
CHECKPOINT_SECONDS = 30.0  # the longest a stopped sweep can lose


def partial_path(out: Path) -> Path:
    return out.with_name(out.name + ".partial")


def _check_sweep_output(cfg: SweepConfig) -> Path:
    """The sweep's output and its checkpoint: refuse to lose either before any work."""
    part = partial_path(Path(cfg.out))
    refuse_if_written(cfg.out)
    if cfg.resume:
        if not part.exists():
            if Path(cfg.out).exists():
                raise UsageError(f"{cfg.out} is already complete; nothing to resume")
            raise UsageError(f"no interrupted sweep to resume ({part} not found); drop --resume")
        return check_output(cfg.out, True)
    out = check_output(cfg.out, cfg.force)
    if part.exists() and not cfg.force:
        raise OutputExistsError(
            f"{part} holds an interrupted sweep; pass --resume to continue it or --force to restart"
        )
    return out


def _sweep_identity(cfg: SweepConfig) -> str:
    """What must match for --resume: everything that changes a cell's numbers."""
    opts = cfg.options()
    for k in ("out", "force", "executor"):
        opts.pop(k, None)
    return json.dumps(opts, sort_keys=True, default=str)


def _load_checkpoint(part: Path, identity: str) -> dict[int, dict[str, np.ndarray]]:

    with h5py.File(part, "r") as f:
        stored = str(f.attrs.get("identity", ""))
        if stored != identity:
            a, b = json.loads(stored or "{}"), json.loads(identity)
            diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
            raise UsageError(
                f"cannot resume {part}: option {', '.join(diff) or '?'} differs; rerun with "
                "the original options or use --force to restart"
            )
        return {
            int(name.split("_")[1]): {k: np.asarray(v[()]) for k, v in g.items()}
            for name, g in f.items()
        }


def _save_checkpoint(part: Path, identity: str, done: dict[int, dict[str, np.ndarray]]) -> None:
    """Every finished chunk's tables, rewritten atomically (they are small)."""
    with atomic_h5(part) as f:
        f.attrs["identity"] = identity
        for i, res in done.items():
            g = f.create_group(f"chunk_{i}")
            for k, v in res.items():
                g.create_dataset(k, data=v)


@dataclass(frozen=True)
class SweepTask:
    """One executor task: the contours of a few sweep cells (`cell_of` says whose)."""

    params: FollowParams
    start: np.ndarray
    ids: np.ndarray
    cell_of: np.ndarray
    n_cells: int


def _sweep_chunk(src: TapSource, task: SweepTask) -> dict[str, np.ndarray]:
    """Follow every contour of a task; per-cell means (module level, so it pickles).
    Draws depend only on the contour ids, never on the chunk."""
    cell_of, n_cells = task.cell_of, task.n_cells
    tr = follow(src, task.start, task.params, ids=task.ids)
    m = contour_metrics(tr, src.outline, src.class_position_mm, fidelity=False)
    out = {}
    for k in SWEEP_MEANS:
        v = getattr(m, k)
        out[k] = np.array([np.nanmean(v[cell_of == c]) for c in range(n_cells)])
        n = np.array([(cell_of == c).sum() for c in range(n_cells)])
        sd = np.array(
            [np.nanstd(v[cell_of == c], ddof=1) if n[c] > 1 else 0.0 for c in range(n_cells)]
        )
        out[f"{k}_se"] = sd / np.sqrt(np.maximum(n, 1))
    out["closed_fraction"] = np.array([m.closed[cell_of == c].mean() for c in range(n_cells)])
    return out


def _sweep(
    cfg: SweepConfig,
    model: HistogramModel,
    outline: Outline,
    progress: Callable[[int, int], None] | None,
) -> tuple[dict[str, Any], dict[str, dict[str, np.ndarray]]]:
    """The tables behind Figs. 12-14: passive and active (alpha = 0) over thresholds, and
    both strategies over alphas x thresholds, each cell over the same random starts.

    Cells run in chunks of `cfg.chunk_cells` on the executor; the replay source (the test
    set's evidence) is sent to each worker once.
    """
    from tactcli.scale.executor import parse as executor_from

    th = np.asarray(cfg.thresholds, dtype=np.float64)
    al = np.asarray(cfg.alphas, dtype=np.float64)
    plan: list[tuple[str, Strategy | strategies.StrategyPlugin, bool, np.ndarray]] = [
        ("passive", Strategy.none, False, np.zeros(1)),
        ("active", Strategy.none, True, np.zeros(1)),
        ("weighted-prior", Strategy.weighted_prior, True, al),
        ("weighted-posterior", Strategy.weighted_posterior, True, al),
    ]
    plugin = strategies.resolve(cfg.strategy)
    if not strategies.is_builtin(plugin):  # its rows beside the built-ins', on their draws
        plan.append((plugin.name, plugin, True, al))
    n = cfg.contours
    start = random_starts(outline, n, cfg.seed, recorded_range(model))
    src = _source(cfg, model, outline)
    chunks, where = [], []
    for name, strategy, active, alphas in plan:
        cells = [(i, j) for i in range(len(alphas)) for j in range(len(th))]
        for b in range(0, len(cells), cfg.chunk_cells):
            part = cells[b : b + cfg.chunk_cells]
            cell_of = np.repeat(np.arange(len(part)), n)
            a_arr = np.array([alphas[i] for i, _ in part])[cell_of]
            t_arr = np.array([th[j] for _, j in part])[cell_of]
            ids = np.array([(i * len(th) + j) * n for i, j in part])[cell_of] + np.tile(
                np.arange(n), len(part)
            )
            params = _params(cfg, model, outline, strategy, a_arr, t_arr, active, record=False)
            chunks.append(
                SweepTask(params, np.tile(start, (len(part), 1)), ids, cell_of, len(part))
            )
            where.append((name, part))
    total = sum(len(c.ids) for c in chunks)
    done = [0]

    def step(i: int) -> None:
        done[0] += len(chunks[i].ids)
        if progress:
            progress(done[0], total)

    t0 = time.perf_counter()
    checkpoint = partial_path(Path(cfg.out))
    identity = _sweep_identity(cfg)
    done_chunks = _load_checkpoint(checkpoint, identity) if cfg.resume else {}
    resumed = len(done_chunks)
    for i in done_chunks:
        step(i)
    todo = [i for i in range(len(chunks)) if i not in done_chunks]
    saved = [time.monotonic()]

    def finished(j: int, res: dict[str, np.ndarray]) -> None:
        done_chunks[todo[j]] = res
        step(todo[j])
        if time.monotonic() - saved[0] >= CHECKPOINT_SECONDS:
            _save_checkpoint(checkpoint, identity, done_chunks)
            saved[0] = time.monotonic()

    # Finished chunks are checkpointed to OUT.partial every CHECKPOINT_SECONDS and when
    # the sweep is stopped (Ctrl-C, SIGTERM, a failure): --resume goes on from there.
    with interrupt_on_sigterm(), executor_from(cfg.executor) as ex:
        _save_checkpoint(checkpoint, identity, done_chunks)
        try:
            ex.map(_sweep_chunk, src, [chunks[i] for i in todo], finished)
        except BaseException:
            _save_checkpoint(checkpoint, identity, done_chunks)
            raise
    results = [done_chunks[i] for i in range(len(chunks))]
    groups: dict[str, dict[str, np.ndarray]] = {}
    for name, _, _, alphas in plan:
        shape = (len(alphas), len(th))
        keys = [*SWEEP_MEANS, *(f"{k}_se" for k in SWEEP_MEANS), "closed_fraction"]
        groups[f"sweep/{name}"] = {
            "alphas": alphas,
            "thresholds": th,
            **{k: np.zeros(shape) for k in keys},
        }
    for (name, part), res in zip(where, results, strict=True):
        g = groups[f"sweep/{name}"]
        for c, (i, j) in enumerate(part):
            for k, v in res.items():
                g[k][i, j] = v[c]
    summary = {
        "seconds": time.perf_counter() - t0,
        "chunks": len(chunks),
        "chunk_cells": cfg.chunk_cells,
        "executor": cfg.executor,
        "chunks_resumed": resumed,
    }
    return summary, groups
