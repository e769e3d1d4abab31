"""`tactcli pipeline FILE`: run a study's stages (skipping unchanged ones) and write its report."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from tactcli.cli.common import handle_errors, out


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
            "(default: the working folder)."
        ),
    ] = None,
) -> None:
    """Run the study stage by stage and write <reports>/REPORT.md.

    Example: tactcli pipeline pipelines/paper.toml --set contours=5000
    """
    from tactcli.pipeline import report, runner, spec

    study = spec.load(path, spec.parse_settings(settings or []), root)
    if dry_run:
        steps = runner.plan(study, force=force)
        for name, reason in steps:
            what = "up to date" if reason is None else f"would run: {reason}"
            out.print(f"[{name}] {what}", markup=False)
        n = sum(r is not None for _, r in steps)
        out.print(f"{n} of {len(steps)} stages would run")
        return
    t0 = time.perf_counter()
    results = runner.run(study, log=lambda m: out.print(m, markup=False), force=force)
    existing = study.reports / "REPORT.md"
    if not any(r.ran for r in results) and existing.exists():
        out.print(f"every stage is up to date; {existing} is unchanged")
        return
    rep = report.write(study, results, time.perf_counter() - t0)
    out.print(
        f"wrote {rep} ({sum(r.ran for r in results)} of {len(results)} stages ran, "
        f"{time.perf_counter() - t0:.1f} s)"
    )
