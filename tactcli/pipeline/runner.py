"""Run a study's stages in order, skipping those whose command, inputs and code are unchanged.

Each stage's command, input hashes, the code that ran it (tactcli's version and a hash of
its source) and its time are kept in `<reports>/pipeline.lock.json` (like DVC's lock
file), so a re-run says why a stage ran again.
"""

from __future__ import annotations

import concurrent.futures
import json
import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tactcli.errors import StageError, UsageError
from tactcli.formats import lock as output_lock
from tactcli.formats.common import atomic_text, sha256_file
from tactcli.pipeline import launcher, progress
from tactcli.pipeline.fingerprint import code_fingerprint
from tactcli.pipeline.spec import Stage, Study, reads_from
from tactcli.words import count


@dataclass
class StageResult:
    name: str
    ran: bool
    reason: str
    seconds: float


def lock_path(study: Study) -> Path:
    return study.reports / "pipeline.lock.json"


def read_lock(study: Study) -> dict[str, Any]:
    p = lock_path(study)
    if not p.exists():
        return {}
    try:
        data = json.loads(p.read_text())
    except (ValueError, OSError):
        return {}  # unreadable: every stage is run again and the lock rewritten
    if not isinstance(data, dict):
        return {}
    # an entry that is not a table (a hand-edited or damaged lock) counts as never run
    return {k: v for k, v in data.items() if isinstance(v, dict)}


def _write_lock(study: Study, lock: dict[str, Any]) -> None:
    p = lock_path(study)
    p.parent.mkdir(parents=True, exist_ok=True)
    atomic_text(p, json.dumps(lock, indent=1, sort_keys=True))


def _why(stage: Stage, entry: dict[str, Any] | None, deps: dict[str, str]) -> str | None:
    """Why the stage must run, or None when it is up to date."""
    if entry is None:
        return "never ran"
    missing = [o for o in stage.outs if not Path(o).exists()]
    if missing:
        return f"output {missing[0]} is missing"
    if entry.get("run") != stage.run:
        return "its command changed"
    code = code_fingerprint()
    was = entry.get("code") or {}
    if was.get("version") != code["version"]:
        return f"tactcli's version changed ({was.get('version', 'unknown')} -> {code['version']})"
    if was.get("source_sha256") != code["source_sha256"]:
        return "tactcli's code changed"
    for d, h in deps.items():
        if entry.get("deps", {}).get(d) != h:
            return f"input {d} changed"
    recorded = entry.get("outs_sha256", {})
    for o in stage.outs:
        if o in recorded and sha256_file(o) != recorded[o]:
            return f"output {o} changed since the stage wrote it"
    return None


def plan(study: Study, force: bool = False) -> list[tuple[str, str | None]]:
    """What `run` would do, running nothing: each stage's reason to run, or None when it
    is up to date. A stage that reads an output of a stage that will run runs too."""
    lock = read_lock(study)
    remade: dict[str, str] = {}  # output path -> the stage that will write it again
    steps: list[tuple[str, str | None]] = []
    for stage in study.stages:
        by = [(d, remade[d]) for d in stage.deps if d in remade]
        absent = [d for d in stage.deps if d not in remade and not Path(d).exists()]
        reason: str | None
        if force:
            reason = "forced"
        elif by:
            reason = f"input {by[0][0]} is remade by {by[0][1]}"
        elif absent:
            reason = f"input {absent[0]} does not exist and no earlier stage makes it"
        else:
            reason = _why(stage, lock.get(stage.name), {d: sha256_file(d) for d in stage.deps})
        if reason is not None:
            remade.update((o, stage.name) for o in stage.outs)
        steps.append((stage.name, reason))
    return steps


#: on_progress(stage, done, total): a stage started (None, None), reported its progress,
#: or ended (done == total == -1).
OnProgress = Callable[[str, int | None, int | None], None]


class Starter:
    """How each stage's process starts: forked from a stage launcher that has loaded
    tactcli once (`pipeline.launcher`), or fresh (`python -m tactcli`, ~1.5 s of
    start-up each). The launcher is started with the first stage that runs, which runs
    fresh while it loads; one that fails to load leaves every stage fresh, said once."""

    def __init__(self, fork: bool, log: Callable[[str], None]) -> None:
        self.fork = fork and launcher.available()
        self.log = log
        self.env = {**os.environ, progress.ENV: progress.LINES}
        self._launcher: launcher.Launcher | None = None
        self._lock = threading.Lock()

    def start(self, argv: list[str]) -> subprocess.Popen[str] | launcher.Stage:
        with self._lock:
            first = self.fork and self._launcher is None
            if first:
                self._launcher = launcher.Launcher(self.env)
            forked = self._launcher
        if forked is not None and not first and self.fork:
            if forked.ready():
                try:
                    return forked.start(argv)
                except OSError as e:  # it has ended since (killed from outside)
                    why = f"ended ({e})"
            else:
                why = f"did not load ({forked.failed})"
            with self._lock:
                if self.fork:
                    self.fork = False
                    self.log(f"stages start fresh: the stage launcher {why}")
        return subprocess.Popen(
            [sys.executable, "-m", "tactcli", *argv],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=self.env,
            bufsize=1,
        )

    def close(self) -> None:
        if self._launcher is not None:
            self._launcher.close()


def _run_stage(
    stage: Stage, on_progress: OnProgress | None, starter: Starter
) -> tuple[int, str, str]:
    """Run one stage's command, passing its progress lines to `on_progress` as they
    come; returns its exit code, stdout and the rest of its stderr."""
    stdout: list[str] = []
    rest: list[str] = []
    proc = starter.start([*stage.run, "--force"])
    out, err = proc.stdout, proc.stderr
    assert out is not None and err is not None
    drain = threading.Thread(target=lambda: stdout.extend(out), daemon=True)
    drain.start()
    if on_progress is not None:
        on_progress(stage.name, None, None)
    try:
        for line in err:
            got = progress.parse_line(line)
            if got is None:
                rest.append(line)
            elif on_progress is not None:
                on_progress(stage.name, *got)
        code = proc.wait()
    finally:
        if proc.poll() is None:  # Ctrl-C in the pipeline: the stage stops with it
            proc.terminate()
            proc.wait()
        drain.join()
        out.close()
        err.close()
        if on_progress is not None:
            on_progress(stage.name, -1, -1)
    return code, "".join(stdout), "".join(rest)


class Overall:
    """The whole run's progress: stages ended of those in the file, and the time left by
    the stages' recorded costs (the lock's seconds from their last run; a stage that
    turns out up to date leaves the sum as it is skipped)."""

    def __init__(self, study: Study, lock: dict[str, Any]) -> None:
        self.total = len(study.stages)
        self.cost = {st.name: (lock.get(st.name) or {}).get("seconds") for st in study.stages}
        self.ended: set[str] = set()
        self.started = time.monotonic()

    def end(self, name: str) -> str:
        """`stage k of N` and the time left, for the line a stage ends with."""
        self.ended.add(name)
        left = [c for n, c in self.cost.items() if n not in self.ended]
        known = sum(float(c) for c in left if c is not None)
        untimed = sum(c is None for c in left)
        text = f"{len(self.ended)} of {self.total} stages"
        if not left:
            return f"{text}, {time.monotonic() - self.started:.0f} s in all"
        stages = f"{count(untimed, 'stage')} not timed yet"
        if not any(c is not None for c in left):  # a first run: nothing to go by
            return f"{text}; {stages}"
        eta = f"about {_duration(known)} left" if known >= 1 else "under a second left"
        return f"{text}; {eta} by the last run's times" + (f" and {stages}" if untimed else "")


def _duration(seconds: float) -> str:
    return f"{seconds / 60:.0f} min" if seconds >= 90 else f"{seconds:.0f} s"


def _stage(
    study: Study,
    stage: Stage,
    lock: dict[str, Any],
    guard: threading.Lock,
    log: Callable[[str], None],
    force: bool,
    on_progress: OnProgress | None,
    starter: Starter,
    overall: Overall | None = None,
) -> StageResult:
    """Run one stage if it is out of date (its inputs made), recording it in the lock."""
    for d in stage.deps:
        if not Path(d).exists():
            raise StageError(
                f"stage {stage.name}: input {d} does not exist; an earlier stage "
                "should make it: check the pipeline file"
            )
    deps = {d: sha256_file(d) for d in stage.deps}
    with guard:
        entry = lock.get(stage.name)
    reason = "forced" if force else _why(stage, entry, deps)
    if reason is None:
        log(f"[{stage.name}] up to date")
        if overall is not None:
            with guard:
                overall.end(stage.name)
        return StageResult(stage.name, False, "up to date", float((entry or {}).get("seconds", 0)))
    log(f"[{stage.name}] runs: {reason}")
    for o in stage.outs:
        Path(o).parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    try:
        code, stdout, stderr = _run_stage(stage, on_progress, starter)
    except launcher.LauncherGone as e:
        raise StageError(f"stage {stage.name} ({' '.join(stage.run[:2])} ...): {e}") from e
    took = time.perf_counter() - t0
    if code != 0:
        tail = (stderr or stdout).strip().splitlines()[-1:] or ["(no output)"]
        why = tail[0].removeprefix("error: ")
        raise StageError(f"stage {stage.name} ({' '.join(stage.run[:2])} ...) failed: {why}")
    record = {
        "run": stage.run,
        "deps": deps,
        "outs": stage.outs,
        "outs_sha256": {o: sha256_file(o) for o in stage.outs if Path(o).is_file()},
        "code": code_fingerprint(),
        "seconds": took,
        "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    with guard:  # one writer of the lock file, however many stages run
        lock[stage.name] = record
        _write_lock(study, lock)
        where = f" ({overall.end(stage.name)})" if overall is not None else ""
    log(f"[{stage.name}] done in {took:.1f} s{where}")
    return StageResult(stage.name, True, reason, took)


#: The lock file one running pipeline holds in its data folder (data/.pipeline.lock).
STUDY_LOCK = ".pipeline"


def needs(study: Study) -> dict[str, set[str]]:
    """The earlier stages whose outputs each stage reads: what it waits for (a loaded
    study's stages read only what earlier ones make)."""
    names = [st.name for st in study.stages]
    return {names[i]: {names[j] for j in js} for i, js in enumerate(reads_from(study.stages))}


def check_folders(study: Study) -> None:
    """The study's `data` and `reports` folders can be made: a file in the place of one
    (or of a folder on its path) is one line naming it, before anything runs."""
    for what, folder in (("data", study.data), ("reports", study.reports)):
        for p in (folder, *folder.parents):
            if p.exists() and not p.is_dir():
                raise UsageError(
                    f"the study's {what} folder {folder}: {p} is a file, not a folder; "
                    f'remove it or set {what} = "..." to another folder'
                )


def _make_folder(what: str, folder: Path) -> None:
    """The study's `data` or `reports` folder, made if missing (`check_folders` first)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(
            f"cannot make the study's {what} folder {folder} ({e.strerror}); set {what} to "
            "a folder you can write"
        ) from e


def run(
    study: Study,
    log: Callable[[str], None] = print,
    force: bool = False,
    on_progress: OnProgress | None = None,
    jobs: int = 1,
    fork: bool = True,
) -> list[StageResult]:
    """Run the study's stages, `jobs` at a time: a stage starts once every earlier stage
    whose outputs it reads has ended (in file order with one job). A failure stops new
    stages from starting; those running finish, and the failure is raised. `fork`:
    stages are forked from a stage launcher where the machine can (`Starter`)."""
    check_folders(study)
    for what, folder in (("data", study.data), ("reports", study.reports)):
        _make_folder(what, folder)
    busy = (
        f"another pipeline (process {{pid}}) is running the study in {study.data}; wait for "
        "it to finish or stop it, then run again"
    )
    with output_lock.writing(study.data / STUDY_LOCK, busy=busy):
        starter = Starter(fork, log)
        try:
            return _run(study, log, force, on_progress, jobs, starter)
        finally:
            starter.close()


def _run(
    study: Study,
    log: Callable[[str], None],
    force: bool,
    on_progress: OnProgress | None,
    jobs: int,
    starter: Starter,
) -> list[StageResult]:
    lock = read_lock(study)
    guard = threading.Lock()
    overall = Overall(study, lock)
    if jobs <= 1:
        return [
            _stage(study, st, lock, guard, log, force, on_progress, starter, overall)
            for st in study.stages
        ]
    wait = needs(study)
    results: dict[str, StageResult] = {}
    pending = list(study.stages)
    failure: BaseException | None = None
    with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
        running: dict[concurrent.futures.Future[StageResult], str] = {}
        while pending or running:
            if failure is None:
                for st in [st for st in pending if wait[st.name] <= results.keys()]:
                    if len(running) >= jobs:
                        break
                    pending.remove(st)
                    job = pool.submit(
                        _stage, study, st, lock, guard, log, force, on_progress, starter, overall
                    )
                    running[job] = st.name
            if not running:
                break
            finished, _ = concurrent.futures.wait(
                running, return_when=concurrent.futures.FIRST_COMPLETED
            )
            for job in finished:
                name = running.pop(job)
                try:
                    results[name] = job.result()
                except BaseException as e:  # kept, and raised once the running stages end
                    failure = failure or e
    if failure is not None:
        raise failure
    return [results[st.name] for st in study.stages]
