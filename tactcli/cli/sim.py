"""`tactcli sim`: the simulator's profiles, and fitting one to evidence."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from tactcli.cli.checks import CheckedCommand
from tactcli.cli.common import handle_errors, out, run_resumable

app = typer.Typer(help="The fingertip simulator: profiles and calibration.", no_args_is_help=True)


@app.command("calibrate", cls=CheckedCommand)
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
    that `collect --sim-profile FILE` reads.

    Example: tactcli sim calibrate tactcli/calibrate/objectives/paper-sec41.toml --out my.toml
    """
    from tactcli.calibrate.search import CalibrateConfig, run

    cfg = CalibrateConfig(objective, out_path, log, resume, force)
    from tactcli.cli import costs

    def said(obj: Any, left: int) -> None:  # once the search's own checks have passed
        costs.calibrate(left, len(obj.seed_pairs), obj.trials, obj.optimiser.workers)

    r = run_resumable(
        "candidates",
        lambda bar: run(cfg, progress=bar, on_start=said),
        cfg.log_path,
        "the candidates measured",
    )
    t = Table(title=f"profile {out_path}: loss {r.loss:.3g}", show_header=False)
    for k, v in r.best.items():
        t.add_row(k, f"{v:.4g}")
    for k, v in r.statistics.items():
        t.add_row(k, f"{v:.3g}")
    t.add_row("candidates", f"{r.candidates} ({r.measured} measured now)")
    t.add_row("time", f"{r.seconds:.0f} s")
    out.print(t)


@app.command("profiles", cls=CheckedCommand)
@handle_errors
def list_profiles() -> None:
    """The named simulator profiles and how each differs from the geometric one.

    Example: tactcli sim profiles
    """
    from tactcli.sensor import profiles

    t = Table(title="simulator profiles (collect --sim-profile NAME)")
    t.add_column("profile")
    t.add_column("differs from geometric")
    for name, cfg in profiles.PROFILES.items():
        diff = [
            f"{k}={profiles.shown(k, v)}"
            for k, v in profiles.differences(cfg, profiles.GEOMETRIC).items()
        ]
        default = " (default)" if name == profiles.DEFAULT_PROFILE else ""
        t.add_row(name + default, ", ".join(diff) or "-")
    out.print(t)
