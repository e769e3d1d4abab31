"""`tactcli plot KIND INPUT... --out FILE`: the paper's figures from result files."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from tactcli.cli.common import handle_errors, out
from tactcli.errors import UsageError
from tactcli.formats.common import check_output


class Kind(StrEnum):
    data = "data"  # Fig. 5
    taps = "taps"  # Fig. 4
    ring = "ring"  # Fig. 9
    acuity = "acuity"  # Figs. 10, 12
    strategies = "strategies"  # Figs. 13-14
    sweep_maps = "sweep-maps"  # the strategy sweep as alpha x theta maps (beyond the paper)
    contours = "contours"  # Figs. 11, 15
    shapes = "shapes"  # Fig. 16
    benchmark = "benchmark"  # shape benchmark: errors and closure (beyond the paper)
    forward = "forward"  # shape benchmark: traced shapes per forward model


@handle_errors
def plot(
    kind: Annotated[Kind, typer.Argument(help="Which figure.")],
    inputs: Annotated[list[Path], typer.Argument(help="Result files the figure is drawn from.")],
    out_path: Annotated[Path, typer.Option("--out", "-o", help="Image (.png, .svg, .pdf).")],
    force: Annotated[bool, typer.Option(help="Overwrite an existing output.")] = False,
) -> None:
    """Draw one of the paper's figures: data (Fig. 5), taps (4), ring (9), acuity (10, 12),
    strategies (13-14), contours (11, 15), shapes (16); beyond the paper, sweep-maps (the
    strategy sweep as α × θ maps), benchmark and forward (the shape benchmark).

    Example: tactcli plot ring data/evaluation.h5 --out reports/fig09.png
    """
    from tactcli.plot.figures import KINDS

    if out_path.suffix.lower() not in ("", ".png", ".svg", ".pdf"):
        raise UsageError(f"--out {out_path}: give a .png, .svg or .pdf file")
    for p in inputs:
        if not p.exists():
            raise UsageError(f"{p} does not exist; check the path")
    check_output(out_path, force)
    path = KINDS[kind.value](list(inputs), out_path)
    out.print(f"wrote {path}")
