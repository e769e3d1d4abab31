"""`tactcli collect`: tap the paper's grid (Sec. 3.3) on a rig into a dataset file."""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Any

import typer

from tactcli import paper
from tactcli.cli import hardware_options as hw
from tactcli.cli import panels
from tactcli.cli import plugin_options as po
from tactcli.cli.common import handle_errors, out, run_resumable
from tactcli.collect.grid import GridConfig
from tactcli.collect.run import CollectConfig, partial_path, run
from tactcli.robot.plugins import rig_plugin_of
from tactcli.robot.rig import Robot
from tactcli.sensor import profiles
from tactcli.sensor.profiles import DEFAULT_PROFILE


@handle_errors
@panels.grouped(
    {
        "Grid": ("angle_start", "angle_step", "n_angles", "position_step", "position_range",
                 "taps_per_class", "object_radius"),
        "Simulator": ("sim_profile", "sensor_seed", "sim_tap_seconds", "press_depth",
                      "rig_plugin", "rig_option"),
        **panels.RIG_OPTIONS,
        "Output and runs": ("out_path", "seed", "robot", "force", "resume", "yes", "dry_run"),
    }
)  # fmt: skip
@hw.rig_options
def collect(
    out_path: Annotated[Path, typer.Option("--out", "-o", help="Dataset file to write (.h5).")],
    seed: Annotated[int, typer.Option(help="Run seed: another seed gives an independent run.")] = 1,
    robot: Annotated[Robot, typer.Option(help="Rig backend.")] = Robot.sim,
    angle_start: Annotated[float, typer.Option(help="First edge angle, deg.")] = 0.0,
    angle_step: Annotated[float, typer.Option(help="Edge angle step, deg.")] = paper.ANGLE_STEP_DEG,
    n_angles: Annotated[int, typer.Option(help="Number of edge angles.")] = paper.N_ANGLES,
    position_step: Annotated[
        float, typer.Option(help="Tap spacing along the edge normal, mm.")
    ] = paper.POSITION_STEP_MM,
    position_range: Annotated[
        float, typer.Option(help="Range tapped across the edge, mm.")
    ] = paper.POSITION_RANGE_MM,
    taps_per_class: Annotated[
        int, typer.Option(help="Consecutive taps per position class.")
    ] = paper.TAPS_PER_CLASS,
    object_radius: Annotated[
        float,
        typer.Option(
            help="Radius of the circular object, mm.",
            show_default=f"{paper.CIRCLE_RADIUS_MM:.2f}, the paper's: a 2 mm step turns 5 deg",
        ),
    ] = paper.CIRCLE_RADIUS_MM,
    press_depth: Annotated[
        float | None,
        typer.Option(
            help="Press depth, mm: the simulator's indentation of the pad (--robot sim), or "
            "the z axis's press below the contact height (a real robot; default 2, limit "
            "4; --sensor sim then presses in proportion)."
        ),
    ] = None,
    sim_profile: Annotated[
        str,
        typer.Option(
            help="Simulator: profile (calibrated, geometric, ideal; docs/simulator.md) or a "
            "profile file from `tactcli sim calibrate`."
        ),
    ] = DEFAULT_PROFILE,
    sensor_seed: Annotated[int, typer.Option(help="Simulator: which simulated fingertip.")] = 0,
    sim_tap_seconds: Annotated[
        float, typer.Option(help="Simulator: pace each tap like a real rig, s (0 = flat out).")
    ] = 0.0,
    rig_plugin: po.RigPluginName = None,
    rig_option: po.RigOptions = None,
    force: Annotated[bool, typer.Option(help="Overwrite an existing output.")] = False,
    resume: Annotated[bool, typer.Option(help="Continue an interrupted run.")] = False,
    yes: Annotated[
        bool, typer.Option("--yes", help="Collect a grid of more than 10 million taps.")
    ] = False,
    dry_run: Annotated[
        bool,
        typer.Option(
            "--dry-run",
            help="Print the commands this collect would send to the robot and z axis (run "
            "against emulated controllers; no port is opened and nothing is written).",
        ),
    ] = False,
    rig: hw.RigArgs = hw.RigArgs(),  # the shared rig options, added by @hw.rig_options
) -> None:
    """Tap a grid of edge angles x positions and write it to a dataset file.

    Example: tactcli collect --seed 2 --out data/test.h5
    """
    grid = GridConfig(
        angle_start, angle_step, n_angles, position_step, position_range, taps_per_class
    )
    sim = replace(profiles.load(sim_profile), sensor_seed=sensor_seed)
    if press_depth is not None and robot is Robot.sim:  # a real robot's z presses instead
        sim = replace(sim, press_depth_mm=press_depth)
    cfg = CollectConfig(
        out=out_path,
        grid=grid,
        seed=seed,
        robot=robot,
        object_radius_mm=object_radius,
        sim=sim,
        force=force,
        resume=resume,
        sim_tap_seconds=sim_tap_seconds,
        yes=yes,
        hardware=rig.hardware(robot, out_path, press_depth),
        rig_plugin=rig_plugin_of(rig_plugin, rig_option),
    )
    if dry_run:
        from tactcli.robot.dry_run import collect_commands

        lines = collect_commands(replace(cfg, force=True))
        # one write: tens of thousands of lines through rich took longer than the run
        out.file.write("".join(f"{line}\n" for line in lines))
        return
    from tactcli.cli import costs

    def said(bar: Callable[[int, int], None]) -> Callable[[int, int], None]:
        if robot is Robot.sim:
            return bar
        return costs.first_said(bar, lambda: costs.hardware_collect(grid.n_taps))

    result = run_resumable(
        "collect",
        lambda bar: run(cfg, progress=said(bar)),
        partial_path(out_path),
        "completed rows",
    )
    resumed = f", resumed after {result.rows_resumed} rows" if result.rows_resumed else ""
    out.print(
        f"wrote {result.path}: {result.n_taps} taps ({grid.n_angles} angles x "
        f"{grid.taps_per_row} taps, {grid.n_positions} position classes) "
        f"in {result.seconds:.1f} s{resumed}"
    )


def dry_run_command(fn: Callable[..., Any]) -> Callable[..., None]:
    """`collect` as `rig dry-run`: the same options, less --dry-run (always on), and
    --out optional (nothing is written)."""
    sig = inspect.signature(fn)
    params = [
        p.replace(default=Path("dry-run.h5")) if p.name == "out_path" else p
        for p in sig.parameters.values()
        if p.name != "dry_run"
    ]

    @functools.wraps(fn)
    def dry_run(**kwargs: Any) -> None:
        fn(**kwargs, dry_run=True)

    dry_run.__signature__ = sig.replace(parameters=params)  # type: ignore[attr-defined]
    dry_run.__doc__ = """Print every command a collect with these options would send, port by
    port and in order, from the real drivers run against emulated controllers: no port
    is opened and nothing is written (the same as `collect --dry-run`).

    Example: tactcli rig dry-run --robot rcx --port /dev/ttyUSB0 --z-port /dev/ttyACM0
    """
    return dry_run
