"""The plug-in options, declared once for every command that takes them
(docs/extending.md): each is an annotated type a command's parameter uses."""

from __future__ import annotations

from typing import Annotated

import typer

#: KEY=VALUE pairs for a plug-in's constructor; VALUE is read as JSON, else as text.
_PAIRS = "KEY=VALUE (VALUE read as JSON, else text); repeat for more."

StrategyOptions = Annotated[
    list[str] | None, typer.Option(help=f"A plug-in strategy's parameter, {_PAIRS}")
]
ForwardOptions = Annotated[
    list[str] | None, typer.Option(help=f"A plug-in forward model's parameter, {_PAIRS}")
]
RigPluginName = Annotated[
    str | None,
    typer.Option(
        help="A rig or sensor plug-in (installed name or module:Callable) in the simulator's "
        "place (collect, explore --live sim; docs/extending.md)."
    ),
]
RigOptions = Annotated[
    list[str] | None, typer.Option(help=f"The rig plug-in's parameter, {_PAIRS}")
]
