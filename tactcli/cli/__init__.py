"""The `tactcli` command line: one thin module per subcommand over a pure `run(cfg)`.

A subcommand's module (and what it imports: numpy, h5py, the stages) loads only when that
subcommand runs or shows its help, so `tactcli --help` and `--version` answer at once.
"""

from __future__ import annotations

import importlib
import sys
from typing import Any

import typer

from tactcli import __version__
from tactcli.cli.common import OneLineGroup, state

#: Each subcommand: the module under tactcli.cli and its command function (or, for a
#: group of commands, its typer app `app`), and the line `tactcli --help` lists it with
#: (held to the command's own help by tests/test_cli_startup.py).
COMMANDS: dict[str, tuple[str, str]] = {
    "collect": ("collect", "Tap a grid of edge angles x positions and write it to a dataset file."),
    "train": ("train", "Fit per-class, per-taxel histograms and write a model file."),
    "evaluate": (
        "evaluate",
        "Measure angle and position errors against decision time, passive and active.",
    ),
    "explore": (
        "explore",
        "Follow an object's contour, 2 mm per decision, with a sensorimotor strategy.",
    ),
    "benchmark": (
        "benchmark",
        "Follow every shape under none and both strategies (alpha 0.7) with the fixed, "
        "adaptive and oracle forward models, live on the simulator.",
    ),
    "plot": (
        "plot",
        "Draw one of the paper's figures, or one beyond it, from the files it reads.",
    ),
    "pipeline": ("pipeline", "Run the study stage by stage and write <reports>/REPORT.md."),
    "info": ("info", "Show what a tactcli file holds and where it came from."),
    "export": (
        "interop",
        "Write a tactcli file as a table pandas reads in one line, or as NPZ arrays.",
    ),
    "import": (
        "interop",
        "Turn a grid recorded elsewhere (NPZ arrays, CSV as export writes it, or a YARP "
        "skin log with the poses it tapped) into a dataset that train, evaluate and "
        "explore read.",
    ),
    "emulate": (
        "emulate",
        "Run an emulated controller on a pseudo-terminal until Ctrl-C, printing its port.",
    ),
    "sensor": ("sensor", "The iCub fingertip over CAN: decode logs, monitor taxels."),
    "rig": (
        "rig",
        "Set a real rig up: home its axes, jog them, find the contact height, rehearse a "
        "collect's commands.",
    ),
    "sim": ("sim", "The fingertip simulator: profiles and calibration."),
}
GROUPS = ("sensor", "rig", "sim")  # typer apps of their own


def load_command(name: str) -> Any:
    """The click command (or group) `name`, importing its module."""
    from tactcli.cli.checks import CheckedCommand

    module = importlib.import_module(f"tactcli.cli.{COMMANDS[name][0]}")
    if name in GROUPS:
        cmd = typer.main.get_command(module.app)
    else:
        from tactcli.cli import panels

        fn = getattr(module, name, None) or getattr(module, f"{name}_")  # import_: a keyword
        single = typer.Typer(pretty_exceptions_enable=False, add_completion=False)
        single.command(name, cls=CheckedCommand)(fn)
        cmd = typer.main.get_command(single)
        panels.apply(cmd, fn)
    cmd.name = name
    return cmd


class LazyGroup(OneLineGroup):
    """The root group: lists its subcommands from `COMMANDS` and loads one only to run it
    or show its help."""

    def list_commands(self, ctx: Any) -> list[str]:
        return list(COMMANDS)

    def get_command(self, ctx: Any, cmd_name: str) -> Any:
        if cmd_name not in COMMANDS:
            return None
        loaded = self.commands.get(cmd_name)
        if loaded is None:
            loaded = self.commands[cmd_name] = load_command(cmd_name)
        return loaded

    def format_help(self, ctx: Any, formatter: Any) -> None:
        # The listing needs only each command's line: stand-ins, so nothing is imported.
        real = dict(self.commands)
        for name, (_, line) in COMMANDS.items():
            if name not in self.commands:
                self.commands[name] = _stand_in(name, line, name in GROUPS)
        try:
            super().format_help(ctx, formatter)
        finally:
            self.commands.clear()
            self.commands.update(real)


def _stand_in(name: str, line: str, group: bool) -> Any:
    """A command that only names itself and its help line, for the root listing."""
    from typer.core import TyperCommand, TyperGroup

    return (TyperGroup if group else TyperCommand)(name=name, help=line)


app = typer.Typer(
    name="tactcli",
    help="Active tactile perception and contour following with robot fingertips.",
    no_args_is_help=True,
    add_completion=True,  # --install-completion for bash, zsh, fish
    pretty_exceptions_enable=False,
    cls=LazyGroup,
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


def main() -> None:
    try:
        app()
    finally:
        try:
            sys.stdout.flush()  # a closed pipe shows here when the output was buffered
        except BrokenPipeError:
            from tactcli.cli.common import quiet_stdout

            quiet_stdout()
