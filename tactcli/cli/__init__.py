"""The `tactcli` command line: one thin module per subcommand over a pure `run(cfg)`."""

from __future__ import annotations

import typer

from tactcli import __version__
from tactcli.cli import (
    benchmark,
    collect,
    emulate,
    evaluate,
    explore,
    info,
    pipeline,
    plot,
    rig,
    sensor,
    sim,
    train,
)
from tactcli.cli.checks import CheckedCommand
from tactcli.cli.common import OneLineGroup, state

app = typer.Typer(
    name="tactcli",
    help="Active tactile perception and contour following with robot fingertips.",
    no_args_is_help=True,
    add_completion=True,  # --install-completion for bash, zsh, fish
    pretty_exceptions_enable=False,
    cls=OneLineGroup,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"tactcli {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks for errors."),
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version."
    ),
) -> None:
    state.debug = debug


app.command("collect", cls=CheckedCommand)(collect.collect)
app.command("train", cls=CheckedCommand)(train.train)
app.command("evaluate", cls=CheckedCommand)(evaluate.evaluate)
app.command("explore", cls=CheckedCommand)(explore.explore)
app.command("benchmark", cls=CheckedCommand)(benchmark.benchmark)
app.command("plot", cls=CheckedCommand)(plot.plot)
app.command("pipeline", cls=CheckedCommand)(pipeline.pipeline)
app.command("info", cls=CheckedCommand)(info.info)
app.command("emulate", cls=CheckedCommand)(emulate.emulate)
app.add_typer(sensor.app, name="sensor")
app.add_typer(rig.app, name="rig")
app.add_typer(sim.app, name="sim")


def main() -> None:
    app()
