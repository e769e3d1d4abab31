"""`tactcli pipeline FILE`: run a study's stages (skipping unchanged ones) and write its report."""

from __future__ import annotations

import time
from enum import StrEnum
from pathlib import Path
from types import TracebackType
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.progress import Progress, SpinnerColumn

from tactcli.cli.common import bar_columns, handle_errors, out


class StageStart(StrEnum):
    fork = "fork"
    fresh = "fresh"


#: Without a terminal, a running stage's progress is printed at most this often (s).
PLAIN_EVERY_S = 20.0


class StageProgress:
    """The running stage's progress while a pipeline runs: a live bar with its ETA on a
    terminal; elsewhere (a log, CI) a line every PLAIN_EVERY_S seconds."""

    def __init__(self, console: Console) -> None:
        self.console = console
        self._bars: Progress | None = None
        if console.is_terminal:
            self._bars = Progress(SpinnerColumn(), *bar_columns(), console=console, transient=True)
        self._tasks: dict[str, Any] = {}
        self._started: dict[str, float] = {}
        self._printed: dict[str, float] = {}

    def __enter__(self) -> StageProgress:
        if self._bars is not None:
            self._bars.start()
        return self

    def __exit__(
        self, kind: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._bars is not None:
            self._bars.stop()

    def log(self, message: str) -> None:
        self.console.print(message, markup=False)

    def update(self, stage: str, done: int | None, total: int | None) -> None:
        now = time.monotonic()
        if done is None:  # the stage started
            self._started[stage] = self._printed[stage] = now
            if self._bars is not None:
                self._tasks[stage] = self._bars.add_task(f"[{stage}]", total=None)
            return
        if done < 0:  # the stage ended
            if self._bars is not None and stage in self._tasks:
                self._bars.remove_task(self._tasks.pop(stage))
            return
        if self._bars is not None:
            self._bars.update(self._tasks[stage], completed=done, total=total)
            return
        total = total or 0
        if done >= total or now - self._printed[stage] >= PLAIN_EVERY_S:
            self._printed[stage] = now
            took = now - self._started[stage]
            eta = f", eta {took * (total - done) / done:.0f} s" if 0 < done < total else ""
            share = f" ({100 * done / total:.0f} %)" if total else ""
            self.log(f"[{stage}] {done:,} of {total:,}{share}, {took:.0f} s{eta}")


@handle_errors
def pipeline(
    path: Annotated[Path, typer.Argument(help="Pipeline file, e.g. pipelines/paper.toml.")],
    force: Annotated[bool, typer.Option(help="Re-run every stage.")] = False,
    dry_run: Annotated[
        bool, typer.Option("--dry-run", help="Say which stages would run and why; run none.")
    ] = False,
    settings: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            metavar="NAME=VALUE",
            help="Override one of the file's \\[params], e.g. --set contours=5000 (repeatable).",
        ),
    ] = None,
    root: Annotated[
        Path | None,
        typer.Option(
            help="The project folder everything the pipeline writes must stay in "
            "(default: the working folder). It only bounds the writes: stages run, and "
            "relative paths resolve, in the working folder."
        ),
    ] = None,
    jobs: Annotated[
        int,
        typer.Option(
            "--jobs",
            "-j",
            help="Run up to this many stages at once (a stage waits for those it reads).",
        ),
    ] = 1,
    start: Annotated[
        StageStart,
        typer.Option(
            help="How each stage's process starts: fork (from one process that loaded "
            "tactcli once, saving ~1 s a stage; Linux) or fresh (a new `python -m "
            "tactcli` each).",
        ),
    ] = StageStart.fork,
) -> None:
    """Run the study stage by stage and write <reports>/REPORT.md.

    Example: tactcli pipeline pipelines/paper.toml --set contours=5000 --jobs 2
    """
    from tactcli.pipeline import report, runner, spec

    study = spec.load(path, spec.parse_settings(settings or []), root)
    runner.check_folders(study)  # a file where a folder goes: said before anything, dry run too
    if dry_run:
        steps = runner.plan(study, force=force)
        for name, reason in steps:
            what = "up to date" if reason is None else f"would run: {reason}"
            out.print(f"[{name}] {what}", markup=False)
        n = sum(r is not None for _, r in steps)
        out.print(f"{n} of {len(steps)} stages would run")
        return
    t0 = time.perf_counter()
    with StageProgress(out) as shown:
        results = runner.run(
            study,
            log=shown.log,
            force=force,
            on_progress=shown.update,
            jobs=jobs,
            fork=start is StageStart.fork,
        )
    existing = study.reports / "REPORT.md"
    if not any(r.ran for r in results) and existing.exists():
        out.print(f"every stage is up to date; {existing} is unchanged")
        return
    rep = report.write(study, results, time.perf_counter() - t0)
    out.print(
        f"wrote {rep} ({sum(r.ran for r in results)} of {len(results)} stages ran, "
        f"{time.perf_counter() - t0:.1f} s)"
    )
