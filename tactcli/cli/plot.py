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
    live_strategies = "live-strategies"  # Fig. 17
    benchmark = "benchmark"  # shape benchmark: errors and closure (beyond the paper)
    forward = "forward"  # shape benchmark: traced shapes per forward model
    animate = "animate"  # a run decision by decision, as a GIF or MP4


@handle_errors
def plot(
    kind: Annotated[Kind, typer.Argument(help="Which figure.")],
    inputs: Annotated[list[Path], typer.Argument(help="Result files the figure is drawn from.")],
    out_path: Annotated[
        Path, typer.Option("--out", "-o", help="Image (.png, .svg, .pdf); animate: .gif, .mp4.")
    ],
    force: Annotated[bool, typer.Option(help="Overwrite an existing output.")] = False,
) -> None:
    """Draw one of the paper's figures, or one beyond it, from the files it reads.

    \b
    data        Fig. 5: tactile data across the edge   dataset (collect)
    taps        Fig. 4: single taps                    dataset (collect)
    ring        Fig. 9: passive error by class         evaluation (evaluate)
    acuity      Figs. 10, 12: error against taps       evaluation, or sweep
    strategies  Figs. 13-14: a line per alpha          sweep (explore --sweep)
    sweep-maps  the sweep as alpha x theta maps        sweep (explore --sweep)
    contours    Figs. 11, 15: traced contours          1-4 runs (explore)
    shapes      Fig. 16: shapes traced live            runs (explore --live)
    live-strategies  Fig. 17: strategies live          runs (explore --live)
    benchmark   the shape benchmark                    benchmark (benchmark)
    forward     best setting per forward model         benchmark (benchmark)
    animate     a run, decision by decision (.gif)     runs (explore)

    Example: tactcli plot ring data/evaluation.h5 --out reports/fig09.png
    """
    from tactcli.plot.figures import KINDS

    movie = kind is Kind.animate
    if movie and out_path.suffix.lower() not in (".gif", ".mp4"):
        raise UsageError(f"--out {out_path}: an animation is a .gif or an .mp4 file")
    if not movie and out_path.suffix.lower() not in ("", ".png", ".svg", ".pdf"):
        raise UsageError(f"--out {out_path}: give a .png, .svg or .pdf file")
    for p in inputs:
        if not p.exists():
            raise UsageError(f"{p} does not exist; check the path")
    check_output(out_path, force)
    path = KINDS[kind.value](list(inputs), out_path)
    out.print(f"wrote {path}")
