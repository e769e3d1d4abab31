"""`tactcli benchmark`: the shape benchmark, live-sim contour following across shapes,
strategies and forward models (beyond the paper; docs/forward.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from tactcli.cli import plugin_options as po
from tactcli.cli.common import LazyBar, handle_errors, out
from tactcli.errors import UsageError
from tactcli.explore import forward_models, strategies
from tactcli.explore.benchmark import BenchmarkConfig, plugin_settings, run
from tactcli.explore.forward_models import from_cli as forward_from_cli
from tactcli.explore.run import check_unit_range
from tactcli.plugins import parse_options as plugin_options

#: The defaults the options show are the config's own.
DEFAULTS = BenchmarkConfig(model=Path(), out=Path())
COLUMNS = (
    "shape",
    "setting",
    "angle (deg)",
    "position (mm)",
    "taps/dec",
    "closed",
    "Hausdorff (mm)",
)


@handle_errors
def benchmark(
    model: Annotated[Path, typer.Option(help="Model file from `tactcli train`.")],
    out_path: Annotated[Path, typer.Option("--out", "-o", help="Benchmark file to write.")],
    shapes: Annotated[
        str, typer.Option(help="Shapes, comma separated (built-ins or outline files).")
    ] = ",".join(DEFAULTS.shapes),
    contours: Annotated[
        int, typer.Option(help="Contours from random starts per cell (2 or more).")
    ] = DEFAULTS.contours,
    threshold: Annotated[
        float, typer.Option(help="Belief threshold for a decision.")
    ] = DEFAULTS.threshold,
    seed: Annotated[int, typer.Option(help="Seed of starts and taps.")] = DEFAULTS.seed,
    max_taps: Annotated[int, typer.Option(help="Cap on taps per decision.")] = DEFAULTS.max_taps,
    delta: Annotated[
        float, typer.Option(help="The fixed forward model's shift per step, deg.")
    ] = DEFAULTS.delta_deg,
    executor: Annotated[
        str, typer.Option(help="Where cells run: local, processes[:N], dask[:ADDRESS].")
    ] = DEFAULTS.executor,
    strategy: Annotated[
        str | None,
        typer.Option(
            help="A plug-in strategy (installed name or module:Class) to add beside the "
            "built-ins, under each forward model (docs/extending.md)."
        ),
    ] = None,
    strategy_option: po.StrategyOptions = None,
    forward: Annotated[
        str | None,
        typer.Option(
            help="A plug-in forward model (installed name or module:Class) to add beside "
            "fixed, adaptive and oracle, under both strategies (docs/extending.md)."
        ),
    ] = None,
    forward_option: po.ForwardOptions = None,
    alpha: Annotated[float, typer.Option(help="The plug-ins' weight alpha (0-1).")] = 0.7,
    force: Annotated[bool, typer.Option(help="Overwrite an existing output.")] = False,
) -> None:
    """Follow every shape under none and both strategies (alpha 0.7) with the fixed,
    adaptive and oracle forward models, live on the simulator.

    Example: tactcli benchmark --model data/model.h5 --contours 8 --out data/benchmark.h5
    """
    if contours < 2:
        raise UsageError("--contours must be 2 or more for standard errors (try 8)")
    names = tuple(x.strip() for x in shapes.split(",") if x.strip())
    if not names:
        raise UsageError("--shapes is empty: give built-in names or outline files, comma separated")
    settings = DEFAULTS.settings
    if strategy is None and strategy_option:
        raise UsageError("--strategy-option sets a plug-in; add --strategy or drop it")
    if forward is None and forward_option:
        raise UsageError("--forward-option sets a plug-in; add --forward or drop it")
    if strategy is None and forward is None and alpha != 0.7:
        raise UsageError("--alpha weighs a plug-in; add --strategy or --forward, or drop it")
    plugin = fwd = None
    if strategy is not None:
        plugin = strategies.load(strategy, strategies.parse_options(strategy_option or []))
        if strategies.is_builtin(plugin):
            raise UsageError(
                f"--strategy {strategy} is a built-in, benchmarked already; give a plug-in"
            )
    if forward is not None:
        made = forward_from_cli(forward, plugin_options(forward_option or [], "--forward-option"))
        if not forward_models.is_plugin(made):
            raise UsageError(
                f"--forward {forward} is a built-in, benchmarked already; give a plug-in"
            )
        fwd = made
    if plugin is not None or fwd is not None:
        check_unit_range("--alpha", (alpha,), closed=True)
        settings = (*settings, *plugin_settings(plugin, fwd, alpha))  # type: ignore[arg-type]
    cfg = BenchmarkConfig(
        model=model,
        settings=settings,
        out=out_path,
        shapes=names,
        contours=contours,
        threshold=threshold,
        seed=seed,
        max_taps=max_taps,
        delta_deg=delta,
        executor=executor,
        force=force,
    )
    from tactcli.cli import costs

    cells = len(names) * len(settings)
    with LazyBar("benchmark (cells)") as bar:
        say = costs.first_said(bar.update, lambda: costs.benchmark(contours, cells, executor))
        r = run(cfg, progress=say)
    t = Table(title=f"{out_path}: {contours} live-sim contours per cell, threshold {threshold:g}")
    for c in COLUMNS:
        t.add_column(c, justify="left" if c in ("shape", "setting") else "right")
    for row in r.rows:
        t.add_row(
            row["shape"],
            row["setting"],
            f"{row['angle_error_deg']:.1f} ± {row['angle_error_deg_se']:.1f}",
            f"{row['position_error_mm']:.2f} ± {row['position_error_mm_se']:.2f}",
            f"{row['taps_per_decision']:.1f}",
            f"{row['closed']:.2f}",
            f"{row['hausdorff_mm']:.1f}",
        )
    out.print(t)
    out.print(f"wrote {r.path} in {r.seconds:.0f} s")
