"""`tactcli evaluate`: passive and active perception by off-line Monte Carlo (Sec. 4.1)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from tactcli import paper
from tactcli.cli import panels
from tactcli.cli.common import LazyBar, handle_errors, out, parse_floats
from tactcli.evaluate.run import EvaluateConfig, run
from tactcli.perception.active import BeliefOnMove


@handle_errors
@panels.grouped(
    {
        "Algorithm": ("thresholds", "max_taps", "fixation", "belief_on_move"),
        "Monte Carlo": ("trials", "seed", "independent_thresholds", "executor", "chunk"),
        "Output": ("out_path", "csv", "force"),
    },
    rest="Inputs",
)
def evaluate(
    test: Annotated[Path, typer.Argument(help="Test dataset file.")],
    model: Annotated[Path, typer.Option(help="Model file from `tactcli train`.")],
    out_path: Annotated[Path, typer.Option("--out", "-o", help="Evaluation file to write.")],
    thresholds: Annotated[str, typer.Option(help="Belief thresholds, comma separated.")] = ",".join(
        f"{t:g}" for t in paper.THRESHOLDS
    ),
    trials: Annotated[int, typer.Option(help="Monte Carlo trials per threshold.")] = paper.TRIALS,
    max_taps: Annotated[int, typer.Option(help="Cap on taps per decision.")] = paper.MAX_TAPS,
    fixation: Annotated[
        float | None,
        typer.Option(help="Fixation position, mm (default: the best passive position class)."),
    ] = None,
    belief_on_move: Annotated[
        BeliefOnMove,
        typer.Option(
            help="After a repositioning move: shift the belief with the fingertip (the "
            "motion step) or keep it where it was."
        ),
    ] = BeliefOnMove.shift,
    seed: Annotated[int, typer.Option(help="Monte Carlo seed.")] = 0,
    independent_thresholds: Annotated[
        bool,
        typer.Option(
            "--independent-thresholds",
            help="Draw separate trials for each threshold instead of sharing them.",
        ),
    ] = False,
    csv: Annotated[Path | None, typer.Option(help="Also write a CSV summary here.")] = None,
    executor: Annotated[
        str, typer.Option(help="Where trials run: local, processes[:N], dask[:ADDRESS].")
    ] = "local",
    chunk: Annotated[int, typer.Option(help="Trials per task on the executor.")] = 1024,
    force: Annotated[bool, typer.Option(help="Overwrite an existing output.")] = False,
) -> None:
    """Measure angle and position errors against decision time, passive and active.

    Example: tactcli evaluate data/test.h5 --model data/model.h5 --out data/evaluation.h5
    """
    cfg = EvaluateConfig(
        test,
        model,
        out_path,
        parse_floats(thresholds, "--thresholds"),
        trials,
        max_taps,
        fixation,
        belief_on_move,
        seed,
        independent_thresholds=independent_thresholds,
        csv=csv,
        force=force,
        chunk=chunk,
        executor=executor,
    )
    with LazyBar("evaluate") as bar:
        r = run(cfg, progress=bar.update)
    ev = r.file
    t = Table(title=f"{out_path}  (fixation class {ev.fixation_class}: {ev.fixation_mm:+.1f} mm)")
    for col in ("mode", "θ", "angle err (deg)", "position err (mm)", "taps", "capped"):
        t.add_column(col, justify="right")
    for mode, res in ev.modes.items():
        s = res.summary
        for i, th in enumerate(res.thresholds):
            t.add_row(
                mode,
                f"{th:g}",
                f"{s['angle_error_deg'][i]:.2f} ± {s['angle_error_se'][i]:.2f}",
                f"{s['position_error_mm'][i]:.2f} ± {s['position_error_se'][i]:.2f}",
                f"{s['decision_taps'][i]:.2f}",
                f"{100 * s['capped_fraction'][i]:.0f} %",
            )
    out.print(t)
    for mode, res in ev.modes.items():
        s = res.summary
        i = int(np.argmin(s["angle_error_deg"]))
        j = int(np.argmin(s["position_error_mm"]))
        out.print(
            f"{mode}: best angle error {s['angle_error_deg'][i]:.2f} deg "
            f"(θ={res.thresholds[i]:g}), "
            f"best position error {s['position_error_mm'][j]:.2f} mm (θ={res.thresholds[j]:g})"
        )
    out.print(f"time {r.seconds:.1f} s")
