"""`tactcli sim calibrate`: search the simulator's parameters against an objective file
with scipy's optimisers, logging every candidate so an interrupted search resumes.

The log (JSON lines) starts with the objective's hash; each later line is one candidate's
values, loss and statistics. A resumed search replays the optimiser with the same seed
and takes each candidate it has already measured from the log, so it ends where an
uninterrupted search would.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from tactcli import __version__
from tactcli.calibrate import objective as objective_file
from tactcli.calibrate.candidate import Measured, measure
from tactcli.calibrate.objective import Objective, split_name
from tactcli.errors import FormatError, OutputExistsError, UsageError
from tactcli.formats.common import atomic_text, check_output
from tactcli.sensor import profiles
from tactcli.sensor.simulator import SimConfig


@dataclass
class CalibrateConfig:
    objective: Path
    out: Path  # the profile file to write (TOML)
    log: Path | None = None  # default: OUT with .log.jsonl
    resume: bool = False
    force: bool = False

    @property
    def log_path(self) -> Path:
        return self.log or self.out.with_suffix(".log.jsonl")


@dataclass
class CalibrateResult:
    best: dict[str, float]
    loss: float
    statistics: dict[str, float]
    candidates: int
    measured: int  # candidates measured by this run (the rest came from the log)
    profile: SimConfig
    seconds: float
    history: list[dict[str, Any]] = field(default_factory=list)


def _key(values: dict[str, float]) -> str:
    return json.dumps(values, sort_keys=True)


class CandidateLog:
    """The append-only record of every candidate measured; one writer, flushed per line."""

    def __init__(self, path: Path, obj: Objective, resume: bool) -> None:
        self.path = path
        self.cache: dict[str, dict[str, Any]] = {}
        header = {"objective_sha256": obj.sha256, "tactcli_version": __version__}
        if path.is_dir():
            raise UsageError(
                f"--log {path} is a folder; give a file in it, such as {path / 'search.log.jsonl'}"
            )
        if path.exists() and not path.is_file():
            raise UsageError(
                f"--log {path} is not a regular file (a pipe or a device); give a file"
            )
        if resume:
            if not path.exists():
                raise UsageError(f"--resume: no log {path} to resume; run without --resume")
            self._read(path, obj)
            self._fh = path.open("a")
        else:
            self._fh = path.open("x") if not path.exists() else None  # type: ignore[assignment]
            if self._fh is None:
                raise OutputExistsError(
                    f"{path} exists; pass --resume to continue that search or --force to start over"
                )
            self._write(header)

    def _read(self, path: Path, obj: Objective) -> None:
        lines = path.read_text().splitlines()
        try:
            head = json.loads(lines[0]) if lines else {}
        except ValueError as e:
            raise FormatError(
                f"{path}: the first line is not JSON ({e}); give the log a search wrote, "
                "or start a new one"
            ) from e
        if head.get("objective_sha256") != obj.sha256:
            raise UsageError(
                f"{path} was written for another objective file; start a new log or "
                "restore the objective it was made with"
            )
        for n, line in enumerate(lines[1:], start=2):
            try:
                rec = json.loads(line)
                self.cache[_key(rec["values"])] = rec
            except (ValueError, KeyError, TypeError):
                if n == len(lines):  # a line cut short by a kill: drop it, measure again
                    keep = "\n".join(lines[: n - 1]) + "\n"
                    atomic_text(path, keep)
                    break
                raise FormatError(
                    f"{path}:{n}: not a candidate record; give the log a search wrote, "
                    "or start a new one"
                ) from None

    def _write(self, rec: dict[str, Any]) -> None:
        self._fh.write(json.dumps(rec) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def add(self, values: dict[str, float], m: Measured, seconds: float) -> dict[str, Any]:
        rec = {"values": values, "loss": m.loss, "statistics": m.statistics, "seconds": seconds}
        self.cache[_key(values)] = rec
        self._write(rec)
        return rec

    def close(self) -> None:
        self._fh.close()


def _measure_task(task: tuple[Objective, dict[str, float]]) -> tuple[Measured, float]:
    obj, values = task
    t0 = time.perf_counter()
    m = measure(obj, values)
    return m, time.perf_counter() - t0


def expected_candidates(obj: Objective) -> int:
    """How many candidates the optimiser measures (differential evolution with tol 0
    runs every generation; Nelder-Mead is capped at the same budget)."""
    o = obj.optimiser
    return max(o.popsize * len(obj.bounds), 5) * (o.maxiter + 1)  # scipy: 5 at least


def profile_toml(obj: Objective, best: dict[str, float], res: dict[str, Any]) -> str:
    """The fitted profile as a file `--sim-profile` reads: the base profile, the
    objective's fixed values and the best candidate's, with how it was found."""
    chosen = obj.candidate(best)
    searched = {split_name(k)[0] for k in best}
    shown = {*profiles.differences(chosen, profiles.PROFILES[obj.base_name]), *searched}
    lines = [
        f"# Written by tactcli {__version__} sim calibrate {obj.path.name}: loss "
        f"{res['loss']:.4g} after {res['candidates']} candidates.",
        "[simulator]",
        f'base = "{obj.base_name}"',
        f'profile = "{obj.path.stem}"',
    ]
    for f in fields(SimConfig):
        if f.name not in shown:
            continue
        v = getattr(chosen, f.name)
        if isinstance(v, str):
            lines.append(f'{f.name} = "{v}"')
        elif isinstance(v, tuple):
            lines.append(f"{f.name} = [{', '.join(repr(float(x)) for x in v)}]")
        else:
            lines.append(f"{f.name} = {v!r}")
    lines += [
        "",
        "[calibration]",
        f'objective = "{obj.path.name}"',
        f'objective_sha256 = "{obj.sha256}"',
        f"loss = {res['loss']!r}",
        f"candidates = {res['candidates']}",
    ]
    lines += [f"{k} = {float(v)!r}" for k, v in res["statistics"].items()]
    return "\n".join(lines) + "\n"


#: How long the pool's workers are given to end after SIGTERM before they are killed, s.
WORKER_STOP_S = 1.0


def _worker_signals() -> None:
    """A worker's signals (the pool's initializer): SIGTERM at its default, so the search's
    stop ends it at once (a fork would inherit the command's SIGTERM-as-Ctrl-C handler),
    and SIGINT ignored, so a terminal's Ctrl-C to the whole group stops the search, which
    then stops its workers, instead of interrupting each candidate."""
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """Terminate the pool's workers at once (a candidate's work is lost, its log line
    never written, so --resume measures it again) rather than wait out their tasks; one
    that has not ended within WORKER_STOP_S is killed."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.terminate()
    deadline = time.monotonic() + WORKER_STOP_S
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.join(timeout=max(deadline - time.monotonic(), 0.0))
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=WORKER_STOP_S)


def run(
    cfg: CalibrateConfig,
    progress: Callable[[int, int], None] | None = None,
    on_start: Callable[[Objective, int], None] | None = None,
) -> CalibrateResult:
    """Search the objective's parameters; write the best as a profile file.
    `on_start(objective, candidates left)` once every check has passed."""
    from scipy.optimize import differential_evolution, minimize

    obj = objective_file.load(cfg.objective)
    out = check_output(cfg.out, cfg.force)
    log_path = cfg.log_path
    if log_path.resolve() == out.resolve():
        raise UsageError("--log and --out must be different files")
    if cfg.force and not cfg.resume and log_path.exists():
        log_path.unlink()
    t0 = time.perf_counter()
    log = CandidateLog(log_path, obj, cfg.resume)
    names = list(obj.bounds)
    lo = np.array([obj.bounds[n][0] for n in names])
    hi = np.array([obj.bounds[n][1] for n in names])
    total = expected_candidates(obj)
    if on_start is not None:
        on_start(obj, max(total - len(log.cache), 0))
    seen: list[dict[str, Any]] = []
    measured = [0]
    pool = ProcessPoolExecutor(max_workers=obj.optimiser.workers, initializer=_worker_signals)

    def values_of(x: np.ndarray) -> dict[str, float]:
        return {n: float(v) for n, v in zip(names, np.clip(x, lo, hi), strict=True)}

    def evaluate_many(xs: Iterable[np.ndarray]) -> list[float]:
        vals = [values_of(np.asarray(x)) for x in xs]
        todo = [v for v in vals if _key(v) not in log.cache]
        unique = list({_key(v): v for v in todo}.values())
        for v, (m, secs) in zip(
            unique, pool.map(_measure_task, [(obj, v) for v in unique]), strict=True
        ):
            log.add(v, m, secs)
            measured[0] += 1
        recs = [log.cache[_key(v)] for v in vals]
        seen.extend(recs)
        if progress:
            progress(min(len(seen), total), total)
        return [float(r["loss"]) for r in recs]

    try:
        o = obj.optimiser
        if o.method == "differential-evolution":
            differential_evolution(
                lambda x: 0.0,  # never called: every candidate goes through `evaluate_many`
                list(zip(lo, hi, strict=True)),
                seed=o.seed,
                maxiter=o.maxiter,
                popsize=o.popsize,
                tol=0.0,
                atol=0.0,
                polish=False,
                init="latinhypercube",
                updating="deferred",
                workers=lambda _f, xs: evaluate_many(list(xs)),
            )
        else:
            x0 = np.array([obj.start[n] for n in names])
            minimize(
                lambda x: evaluate_many([x])[0],
                np.clip(x0, lo, hi),
                method="Nelder-Mead",
                bounds=list(zip(lo, hi, strict=True)),
                options={"maxfev": total, "xatol": 1e-4, "fatol": 1e-6},
            )
    except BaseException:  # Ctrl-C, SIGTERM, a failure: no worker outlives the search
        _stop_workers(pool)
        raise
    finally:
        pool.shutdown(cancel_futures=True)
        log.close()
    best = min(seen, key=lambda r: float(r["loss"]))
    res = {"loss": float(best["loss"]), "candidates": len(seen), "statistics": best["statistics"]}
    text = profile_toml(obj, best["values"], res)
    atomic_text(out, text)
    return CalibrateResult(
        best=dict(best["values"]),
        loss=res["loss"],
        statistics=dict(best["statistics"]),
        candidates=len(seen),
        measured=measured[0],
        profile=profiles.load(str(out)),
        seconds=time.perf_counter() - t0,
        history=seen,
    )
