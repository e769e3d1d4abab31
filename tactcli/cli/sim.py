"""`tactcli sim`: the simulator's profiles, and fitting one to evidence."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from tactcli.cli.common import LazyBar, console, handle_errors, out

app = typer.Typer(help="The fingertip simulator: profiles and calibration.", no_args_is_help=True)


@app.command("calibrate")
@handle_errors
def calibrate(
    objective: Annotated[
        Path,
        typer.Argument(
            help="Objective file (TOML): what to match (the paper's Sec. 4.1 or a recorded "
            "dataset), the parameters to search and the optimiser."
        ),
    ],
    out_path: Annotated[Path, typer.Option("--out", "-o", help="Profile file to write (.toml).")],
    log: Annotated[
        Path | None,
        typer.Option(help="Log of every candidate (JSON lines); default OUT.log.jsonl."),
    ] = None,
    resume: Annotated[
        bool, typer.Option(help="Continue an interrupted search from its log.")
    ] = False,
    force: Annotated[bool, typer.Option(help="Overwrite the profile and start a new log.")] = False,
) -> None:
    """Search the simulator's parameters against an objective; write the best as a profile
    that `collect --sim-profile FILE` reads."""
    from tactcli.calibrate.search import CalibrateConfig, run

    cfg = CalibrateConfig(objective, out_path, log, resume, force)
    with LazyBar("candidates") as bar:
        try:
            r = run(cfg, progress=bar.update)
        except KeyboardInterrupt:
            console.print(
                f"interrupted: every candidate measured is kept in {cfg.log_path}; run the "
                "same command with --resume to continue"
            )
            raise typer.Exit(130) from None
    t = Table(title=f"profile {out_path}: loss {r.loss:.3g}", show_header=False)
    for k, v in r.best.items():
        t.add_row(k, f"{v:.4g}")
    for k, v in r.statistics.items():
        t.add_row(k, f"{v:.3g}")
    t.add_row("candidates", f"{r.candidates} ({r.measured} measured now)")
    t.add_row("time", f"{r.seconds:.0f} s")
    out.print(t)


@app.command("profiles")
@handle_errors
def list_profiles() -> None:
    """The named simulator profiles and how each differs from the geometric one."""
    from tactcli.sensor import profiles

    ref = profiles.GEOMETRIC
    t = Table(title="simulator profiles (collect --sim-profile NAME)")
    t.add_column("profile")
    t.add_column("differs from geometric")
    for name, cfg in profiles.PROFILES.items():
        diff = [
            f"{f.name}={getattr(cfg, f.name)}"
            for f in fields(cfg)
            if f.name != "profile" and getattr(cfg, f.name) != getattr(ref, f.name)
        ]
        default = " (default)" if name == profiles.DEFAULT_PROFILE else ""
        t.add_row(name + default, ", ".join(diff) or "-")
    out.print(t)
