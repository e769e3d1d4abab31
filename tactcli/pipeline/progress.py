"""How a stage reports its progress to the pipeline that runs it.

A command run by `tactcli pipeline` finds `ENV` set and writes its progress bar's
updates to stderr as lines (`format_line`) instead of drawing the bar; the pipeline
reads them (`parse_line`) and draws every stage's progress with an ETA in one place.
"""

from __future__ import annotations

ENV = "TACTCLI_PROGRESS"
LINES = "lines"
_PREFIX = "@tactcli-progress "


def format_line(done: int, total: int) -> str:
    return f"{_PREFIX}{int(done)} {int(total)}\n"


def parse_line(line: str) -> tuple[int, int] | None:
    """(done, total) from a progress line, or None for any other line."""
    if not line.startswith(_PREFIX):
        return None
    parts = line[len(_PREFIX) :].split()
    if len(parts) != 2 or not all(p.isdigit() for p in parts):
        return None
    return int(parts[0]), int(parts[1])
