"""`tactcli explore`: contour following, replayed or live, and strategy sweeps (Secs. 4.2-4.3)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.live import Live
from rich.table import Table

from tactcli import paper
from tactcli.cli import hardware_options as hw
from tactcli.cli import panels
from tactcli.cli import plugin_options as po
from tactcli.cli.common import console, handle_errors, out, parse_floats, run_resumable
from tactcli.errors import UsageError
from tactcli.explore.control import DEFAULT_PREDICTION, Prediction, Strategy
from tactcli.explore.forward import ForwardModel
from tactcli.explore.forward_models import from_cli as forward_from_cli
from tactcli.explore.run import ExploreConfig, check_unit_range, run, validate
from tactcli.explore.strategies import from_cli as load_strategy
from tactcli.explore.strategies import parse_options
from tactcli.explore.sweep import SweepConfig, partial_path, validate_sweep
from tactcli.explore.sweep import run as sweep_run
from tactcli.explore.trace import Trace
from tactcli.perception.active import BeliefOnMove
from tactcli.plugins import parse_options as plugin_options
from tactcli.robot.plugins import rig_plugin_of
from tactcli.robot.rig import Robot
from tactcli.words import count

DEFAULT_ALPHAS = ",".join(f"{a:g}" for a in paper.ALPHAS)
DEFAULT_THRESHOLDS = ",".join(f"{t:g}" for t in paper.THRESHOLDS)


def plain_loop_note(strategy: str, alpha: float) -> None:
    """Say so when a strategy's weight makes it the plain loop: alpha 0 gives the forward
    model no weight (eqs. 11, 13), so the run is `--strategy none`'s."""
    if alpha == 0 and strategy in ("weighted-prior", "weighted-posterior"):
        console.print(
            f"note: --strategy {strategy} with --alpha 0 is the plain loop (--strategy none); "
            "give --alpha above 0 to weigh the forward model"
        )


def best_cells(path: Path) -> list[str]:
    """Each sweep table's best cell by angle error, with its standard error."""
    from tactcli.formats import exploration

    _, groups = exploration.read(path)
    lines = []
    for name, g in groups.items():
        if not name.startswith("sweep/"):
            continue
        err = np.where(np.isnan(g["angle_error_deg"]), np.inf, g["angle_error_deg"])
        if len(g["alphas"]) > 1 and np.any(g["alphas"] > 0):  # alpha 0 is the plain loop
            err = np.where(g["alphas"][:, None] > 0, err, np.inf)
        i, j = np.unravel_index(int(np.argmin(err)), err.shape)
        se = g["angle_error_deg_se"][i, j]
        se_text = f" ± {se:.2f}" if se > 0 else ""
        alpha = f"α {g['alphas'][i]:g}, " if len(g["alphas"]) > 1 else ""
        lines.append(
            f"  best {name.removeprefix('sweep/')}: {g['angle_error_deg'][i, j]:.2f}{se_text} "
            f"deg, {g['position_error_mm'][i, j]:.3f} mm, "
            f"{g['taps_per_decision'][i, j]:.2f} taps a decision ({alpha}θ {g['thresholds'][j]:g})"
        )
    return lines


def _status(k: int, tr: Trace, perimeter_mm: float, started: float) -> Table:
    """The live table: each contour's decisions, taps and progress round the outline, and
    the time left at the pace so far."""
    import time

    gone = float(
        np.clip(np.min(np.where(tr.closed | (tr.lost > 0), perimeter_mm, tr.progress_mm)), 0, None)
    )
    spent = time.monotonic() - started
    eta = (
        f", about {spent * (perimeter_mm - gone) / gone:.0f} s left"
        if 0 < gone < perimeter_mm
        else ""
    )
    t = Table(title=f"contour following, decision {k + 1}{eta}", show_header=True)
    for c in ("decisions", "taps", "last angle", "last position", "progress", "state"):
        t.add_column(c, justify="right")
    for i in range(min(len(tr.start), 5)):
        d = int(tr.n_decisions[i])
        last = d - 1
        state = "closed" if tr.closed[i] else ("lost" if tr.lost[i] else "following")
        t.add_row(
            str(d),
            str(int(tr.taps[i].sum())),
            f"{tr.angle_dec[i, last]:.0f} deg" if d else "-",
            f"{tr.position_dec[i, last]:+.1f} mm" if d else "-",
            f"{tr.progress_mm[i]:.0f} of {perimeter_mm:.0f} mm",
            state,
        )
    return t


@handle_errors
@panels.grouped(
    {
        "Run": ("model", "out_path", "replay", "live", "shape", "contours", "seed", "force",
                "max_decisions", "sim_profile", "rig_plugin", "rig_option"),
        "Algorithm": ("strategy", "strategy_option", "alpha", "threshold", "fixation",
                      "passive", "step", "delta", "forward", "forward_option", "max_taps",
                      "prediction", "belief_on_move"),
        "Sweep": ("sweep", "alphas", "thresholds", "executor", "chunk_cells", "resume"),
        **panels.RIG_OPTIONS,
    }
)  # fmt: skip
@hw.rig_options
def explore(
    model: Annotated[Path, typer.Option(help="Model file from `tactcli train`.")],
    out_path: Annotated[Path, typer.Option("--out", "-o", help="Exploration file to write.")],
    replay: Annotated[
        Path | None, typer.Option(help="Replay the taps of this test dataset.")
    ] = None,
    live: Annotated[
        Robot | None, typer.Option(help="Tap live on this rig: the simulator or hardware.")
    ] = None,
    shape: Annotated[
        str, typer.Option(help="Built-in shape or a .json/.csv/.svg outline.")
    ] = "circle",
    strategy: Annotated[
        str,
        typer.Option(
            help="Sensorimotor strategy: none, weighted-prior, weighted-posterior, an "
            "installed plug-in's name or module:Class (docs/extending.md). With --sweep, a "
            "plug-in adds its own rows beside the built-ins'."
        ),
    ] = Strategy.none.value,
    strategy_option: po.StrategyOptions = None,
    alpha: Annotated[float, typer.Option(help="Weight of the forward model (0-1).")] = 0.0,
    threshold: Annotated[
        float, typer.Option(help="Belief threshold for a decision.")
    ] = paper.THRESHOLD,
    fixation: Annotated[float, typer.Option(help="Fixation position, mm.")] = paper.FIXATION_MM,
    passive: Annotated[bool, typer.Option(help="No active repositioning.")] = False,
    step: Annotated[float, typer.Option(help="Exploratory step d, mm.")] = paper.STEP_MM,
    delta: Annotated[
        float, typer.Option(help="Forward-model shift per step, deg.")
    ] = paper.DELTA_DEG,
    forward: Annotated[
        str,
        typer.Option(
            help="Forward model: fixed (shift by --delta), adaptive, oracle (the true "
            "turn from the outline: a bound for any model, replay and sim only), an "
            "installed plug-in's name or module:Class (docs/extending.md)."
        ),
    ] = ForwardModel.fixed.value,
    forward_option: po.ForwardOptions = None,
    max_taps: Annotated[int, typer.Option(help="Cap on taps per decision.")] = paper.MAX_TAPS,
    max_decisions: Annotated[
        int | None,
        typer.Option(
            help="Cap on decisions per contour. [default: three perimeters' worth of steps]"
        ),
    ] = None,
    contours: Annotated[int, typer.Option(help="Contours from random starts.")] = 1,
    seed: Annotated[int, typer.Option(help="Seed of starts and draws.")] = 0,
    sweep: Annotated[bool, typer.Option(help="Sweep thresholds x alphas (Figs. 12-14).")] = False,
    alphas: Annotated[str, typer.Option(help="Sweep: alphas, comma separated.")] = DEFAULT_ALPHAS,
    thresholds: Annotated[
        str, typer.Option(help="Sweep: thresholds, comma separated.")
    ] = DEFAULT_THRESHOLDS,
    force: Annotated[bool, typer.Option(help="Overwrite an existing output.")] = False,
    executor: Annotated[
        str, typer.Option(help="Sweep: where cells run: local, processes[:N], dask[:ADDRESS].")
    ] = "local",
    chunk_cells: Annotated[int, typer.Option(help="Sweep: cells per executor task.")] = 4,
    resume: Annotated[
        bool, typer.Option(help="Sweep: continue an interrupted sweep from OUT.partial.")
    ] = False,
    prediction: Annotated[
        Prediction,
        typer.Option(
            help="What eq. 12 shifts into the next decision's P_fwd: the decided belief "
            "(mixture), the active posterior (posterior), or its angle marginal with "
            "positions flat (angle); docs/exploration.md."
        ),
    ] = DEFAULT_PREDICTION,
    belief_on_move: Annotated[
        BeliefOnMove,
        typer.Option(
            help="After a repositioning move: shift the belief with the fingertip (the "
            "motion step) or keep it where it was; docs/exploration.md."
        ),
    ] = BeliefOnMove.shift,
    sim_profile: Annotated[
        str | None,
        typer.Option(
            help="--live sim: simulator profile (calibrated, geometric, ideal) or profile "
            "file; default: the simulator the model was trained on."
        ),
    ] = None,
    rig_plugin: po.RigPluginName = None,
    rig_option: po.RigOptions = None,
    rig: hw.RigArgs = hw.RigArgs(),  # the shared rig options, added by @hw.rig_options
) -> None:
    """Follow an object's contour, 2 mm per decision, with a sensorimotor strategy.

    Example: tactcli explore --model m.h5 --live sim --strategy weighted-posterior --out x.h5
    """
    common = dict(
        model=model,
        out=out_path,
        replay=replay,
        live=live,
        shape=shape,
        strategy=load_strategy(strategy, parse_options(strategy_option or [])),
        alpha=alpha,
        threshold=threshold,
        fixation_mm=fixation,
        passive=passive,
        d_mm=step,
        delta_deg=delta,
        max_taps=max_taps,
        max_decisions=max_decisions,
        contours=contours,
        seed=seed,
        force=force,
        forward=forward_from_cli(forward, plugin_options(forward_option or [], "--forward-option")),
        sim_profile=sim_profile,
        prediction=prediction,
        belief_on_move=belief_on_move,
        hardware=rig.hardware(live or Robot.sim, out_path, None),
        rig_plugin=rig_plugin_of(rig_plugin, rig_option),
    )
    alpha_grid = parse_floats(alphas, "--alphas")
    threshold_grid = parse_floats(thresholds, "--thresholds")
    check_unit_range("--alphas", alpha_grid, closed=True)
    check_unit_range("--thresholds", threshold_grid, closed=False)
    if resume and not sweep:
        raise UsageError("--resume continues an interrupted --sweep; add --sweep or drop it")
    if not sweep:
        given = [
            name
            for name, value, default in (
                ("--alphas", alphas, DEFAULT_ALPHAS),
                ("--thresholds", thresholds, DEFAULT_THRESHOLDS),
                ("--executor", executor, "local"),
                ("--chunk-cells", chunk_cells, 4),
            )
            if value != default
        ]
        if given:
            raise UsageError(f"{given[0]} is a --sweep option; add --sweep or drop it")
    if sweep:
        sweep_cfg = SweepConfig(
            **common,  # type: ignore[arg-type]
            alphas=alpha_grid,
            thresholds=threshold_grid,
            executor=executor,
            chunk_cells=chunk_cells,
            resume=resume,
        )
        validate_sweep(sweep_cfg)
        from tactcli.cli import costs

        n_al, n_th = len(alpha_grid), len(threshold_grid)
        plugin_rows = 0 if strategy in ("none", "weighted-prior", "weighted-posterior") else 1
        cells = n_th * (2 + (2 + plugin_rows) * n_al)
        if contours < 2:
            console.print(
                f"note: {contours} contour a cell gives no standard errors; "
                "use --contours 2 or more (the paper runs 5,000)"
            )
        r = run_resumable(
            "sweep (contours)",
            lambda bar: sweep_run(
                sweep_cfg,
                progress=costs.first_said(bar, lambda: costs.sweep(contours, cells, executor)),
            ),
            partial_path(out_path),
            "finished cells",
        )
        again = r.summary.get("chunks_resumed", 0)
        resumed = f", resumed after {again} of {r.summary['chunks']} chunks" if again else ""
        out.print(
            f"wrote {r.path}: a sweep of {count(contours, 'contour')} a "
            f"cell in {r.seconds:.1f} s{resumed}"
        )
        for line in best_cells(r.path):
            out.print(line)
        return
    cfg = ExploreConfig(**common)  # type: ignore[arg-type]
    validate(cfg)  # before the live display opens
    plain_loop_note(strategy, alpha)
    import time

    from tactcli.shapes.library import load_shape

    perimeter = load_shape(shape).perimeter_mm
    started = time.monotonic()
    with Live(console=console, refresh_per_second=8, transient=True) as display:
        r = run(cfg, on_decision=lambda k, tr: display.update(_status(k, tr, perimeter, started)))
    s = r.summary
    n = count(contours, "contour")
    t = Table(
        title=f"{out_path}: {strategy}, alpha {alpha:g}, threshold {threshold:g}, "
        f"{'passive' if passive else f'active (fixation {fixation:+g} mm)'}, {shape}, {n}"
    )
    t.add_column("metric")
    t.add_column(f"mean over {n}", justify="right")
    for k, label, fmt in (
        ("angle_error_deg", "angle error", "{:.2f} deg"),
        ("position_error_mm", "position error", "{:.3f} mm"),
        ("taps_per_decision", "taps a decision", "{:.2f}"),
        ("taps", "taps a contour", "{:,.0f}"),
        ("moves", "moves a contour", "{:,.0f}"),
        ("closed", "closed the loop", "{:.0%}"),
        ("hausdorff_mm", "Hausdorff distance to the outline", "{:.2f} mm"),
        ("offset_error_mm", "offset from the edge (unclamped)", "{:.3f} mm"),
        ("clamped_fraction", "decisions beyond the data range", "{:.0%}"),
    ):
        v = s[k]
        t.add_row(label, "-" if v != v else fmt.format(v))  # NaN: not measured in this mode
    out.print(t)
    if r.trace is not None:
        tr = r.trace
        for i in np.flatnonzero(tr.lost):
            last = int(tr.n_decisions[i]) - 1
            p = tr.position[i, last]
            out.print(
                f"contour {i}: {s['lost'][i]} at ({p[0]:.1f}, {p[1]:.1f}) mm "
                f"after {count(last + 1, 'decision')}"
            )
    out.print(f"time {r.seconds:.1f} s")
