"""Help panels: a command's options grouped by what they are for (typer's
`rich_help_panel`), so `--help` reads grid, algorithm, rig, CAN, safety and output
apart instead of one long list."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

#: The shared rig options (cli/hardware_options.py), by panel.
RIG = "Rig (real hardware)"
CAN = "Skin on CAN"
SAFETY = "Safety and faults"
RIG_OPTIONS = {
    RIG: ("port", "z_port", "z_axis", "nxt_mm_per_degree", "nxt_home_height", "object_x",
          "object_y", "sensor"),
    CAN: ("can_interface", "can_channel", "can_bitrate", "can_board", "can_triangle",
          "can_configure", "can_log", "drift_rate", "out_of_range"),
    SAFETY: ("reflex_counts", "reflex_taxels"),
}  # fmt: skip


def grouped(panels: dict[str, tuple[str, ...]], rest: str = "Options") -> Callable[[F], F]:
    """Mark a command's options with their panels (each named parameter's, and `rest` for
    the others); `apply` sets them on the click command typer builds from it."""

    def decorate(fn: F) -> F:
        fn.__tactcli_panels__ = (panels, rest)  # type: ignore[attr-defined]
        return fn

    return decorate


def apply(command: Any, fn: Callable[..., Any]) -> None:
    """Put each option of `command` (built from `fn`) in the panel `grouped` gave it."""
    marked = getattr(fn, "__tactcli_panels__", None)
    if marked is None:
        return
    panels, rest = marked
    where = {name: panel for panel, names in panels.items() for name in names}
    for param in command.params:
        if hasattr(param, "rich_help_panel") and type(param).__name__ == "TyperOption":
            param.rich_help_panel = where.get(param.name, rest)
