"""`tactcli train`: fit the histogram likelihood model (eqs. 1-2) to a dataset file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from tactcli.cli.common import console, handle_errors, out
from tactcli.perception.likelihood import Evidence
from tactcli.perception.model import DEFAULT_BINS, DEFAULT_EPSILON, DEFAULT_EVIDENCE
from tactcli.train.run import TrainConfig, run


@handle_errors
def train(
    dataset: Annotated[Path, typer.Argument(help="Training dataset file.")],
    out_path: Annotated[Path, typer.Option("--out", "-o", help="Model file to write (.h5).")],
    bins: Annotated[int, typer.Option(help="Histogram bins per taxel.")] = DEFAULT_BINS,
    epsilon: Annotated[
        float, typer.Option(help="Additive regulariser of bin counts.")
    ] = DEFAULT_EPSILON,
    vmin: Annotated[
        float | None, typer.Option("--min", help="Lowest bin edge (default: data min).")
    ] = None,
    vmax: Annotated[
        float | None, typer.Option("--max", help="Highest bin edge (default: data max).")
    ] = None,
    test: Annotated[
        Path | None, typer.Option(help="Also score single taps of this dataset.")
    ] = None,
    evidence: Annotated[
        Evidence,
        typer.Option(
            help="Eq. 2's normalisation: mean (as printed), taxel-sum (taxels summed, "
            "samples averaged) or sum (docs/evidence.md)."
        ),
    ] = DEFAULT_EVIDENCE,
    force: Annotated[bool, typer.Option(help="Overwrite an existing output.")] = False,
) -> None:
    """Fit per-class, per-taxel histograms and write a model file.

    Example: tactcli train data/train.h5 --test data/test.h5 --out data/model.h5
    """
    cfg = TrainConfig(dataset, out_path, bins, epsilon, vmin, vmax, test, force, evidence)
    with console.status("fitting histograms"):
        r = run(cfg)
    m = r.model
    t = Table(title=f"model {out_path}", show_header=False)
    t.add_row("classes", f"{m.n_angles} angles x {m.n_positions} positions = {m.n_classes}")
    t.add_row(
        "taxels x bins", f"{m.n_taxels} x {m.n_bins}  (edges {m.edges[0]:g}..{m.edges[-1]:g})"
    )
    t.add_row("epsilon", f"{m.epsilon:g}")
    t.add_row("evidence (eq. 2)", m.evidence.value)
    t.add_row(
        "single-tap MAP accuracy (train)",
        f"{100 * r.train_accuracy:.1f} %, angle error {r.train_angle_error_deg:.1f} deg",
    )
    if r.test_accuracy is not None:
        t.add_row(
            "single-tap MAP accuracy (test)",
            f"{100 * r.test_accuracy:.1f} %, angle error {r.test_angle_error_deg:.1f} deg",
        )
    t.add_row("time", f"{r.seconds:.1f} s")
    out.print(t)
