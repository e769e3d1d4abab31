"""Every command's numeric options, checked in one place before any work starts.

Each subcommand is a `CheckedCommand`: before it runs, every float it was given must
be finite, and every option named in `BOUNDS` must lie in its range. A value outside
gives one line naming the option, its range and the paper's value where there is one
(exit 2). A new option with a natural range joins `BOUNDS` and the bad-input table
(tests/test_bad_inputs.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from typer.core import TyperCommand

from tactcli.errors import UsageError

BIG = 2**63 - 1


@dataclass(frozen=True)
class Bound:
    """low <= value <= high (`above`: low < value), with a hint for the fix."""

    low: float
    high: float = math.inf
    above: bool = False
    hint: str = ""

    def holds(self, v: float) -> bool:
        return (v > self.low if self.above else v >= self.low) and v <= self.high

    def text(self) -> str:
        if self.above and self.high == math.inf:
            rng = f"above {self.low:g}"
        elif self.high == math.inf:
            rng = f"at least {self.low:g}"
        elif self.high >= BIG:
            rng = f"from {self.low:g} to 2**63 - 1"
        else:
            rng = f"from {self.low:g} to {self.high:g}"
        return rng + (f" ({self.hint})" if self.hint else "")


#: Option (the parameter's name) -> its range, for every command that has it.
BOUNDS: dict[str, Bound] = {
    "seed": Bound(0, BIG, hint="seeds are whole numbers from 0"),
    "sensor_seed": Bound(0, BIG),
    # a grid finer than these repeats one pose: 0.01 deg and 1 um are below any robot's
    # repeatability (icub-hardware.md), and a press under 0.05 mm meets no foam
    "angle_step": Bound(0.01, 360, hint="deg; the paper uses 5"),
    "n_angles": Bound(1),
    "position_step": Bound(0.001, hint="mm; the paper uses 0.2"),
    "position_range": Bound(0, 1000, above=True, hint="the paper uses 18 mm"),
    "taps_per_class": Bound(1, hint="the paper uses 5"),
    "object_radius": Bound(0, 10_000, above=True, hint="mm; the paper's circle is 40 mm"),
    "press_depth": Bound(0.05, 20, hint="mm of indentation; the paper presses 2"),
    "sim_tap_seconds": Bound(0, 3600),
    "can_bitrate": Bound(0, 10_000_000, above=True, hint="bit/s; the skin's bus runs at 1e6"),
    "can_board": Bound(0, 15, hint="MTB addresses are 0-15; hand boards are 14"),
    "can_triangle": Bound(0, 15, hint="fingertips are 0 index .. 4 thumb"),
    "bins": Bound(2, 65_536, hint="the default is 100"),
    # past 1e6 the regulariser drowns every count (a uniform model), and near 1e308 the
    # log table (eq. 1) overflows to -inf
    "epsilon": Bound(0, 1e6, above=True, hint="the default is 0.01"),
    "trials": Bound(1, 100_000_000, hint="the paper uses 10,000"),
    "max_taps": Bound(1, 10_000, hint="the paper caps at 50"),
    "max_decisions": Bound(1, 1_000_000),
    "contours": Bound(1, 1_000_000),
    "jobs": Bound(1, 64, hint="stages at once; this machine has few cores"),
    "chunk": Bound(1),
    "chunk_cells": Bound(1),
    "count": Bound(1),
    "step": Bound(0, 1000, above=True, hint="mm; the paper steps 2 mm"),
    "delta": Bound(-180, 180, hint="deg per step; the paper uses 5"),
    "seconds_per_mm": Bound(0, 10, hint="s of travel per mm, such as 0.05"),
    "nxt_mm_per_degree": Bound(-1, 1, hint="mm of z travel per motor degree, measured"),
    "nxt_home_height": Bound(0, 100, above=True, hint="mm from the touch switch to the object"),
    "seconds": Bound(0, 1e7, hint="0 records until Ctrl-C"),
    "frames": Bound(0, BIG, hint="0 records until Ctrl-C"),
    "drift_rate": Bound(0, 1, hint="0 is off; 0.05 tracks a slow drift"),
    "reflex_counts": Bound(1, 240, hint="the skin decodes to at most 240 counts; default 230"),
    "reflex_taxels": Bound(1, 12, hint="of the fingertip's 12 taxels; default 5"),
    "seek": Bound(0, 100, above=True, hint="mm; the default seeks 0.5 mm a step"),
    "travel": Bound(0, 500, above=True, hint="mm below the start"),
    "dx": Bound(-1000, 1000, hint="mm"),
    "dy": Bound(-1000, 1000, hint="mm"),
    "dz": Bound(-100, 100, hint="mm"),
}


def _flag(cmd: Any, name: str) -> str:
    for p in cmd.params:
        if p.name == name:
            longs = [o for o in p.opts if o.startswith("--")]
            return longs[0] if longs else name
    return name


def check(cmd: Any, params: dict[str, Any]) -> None:
    """Raise a UsageError for the first value out of range (see the module)."""
    for name, v in params.items():
        if isinstance(v, bool) or not isinstance(v, int | float):
            continue
        if isinstance(v, float) and not math.isfinite(v):
            raise UsageError(f"{_flag(cmd, name)} must be a finite number, not {v}")
        b = BOUNDS.get(name)
        if b is not None and not b.holds(v):
            raise UsageError(f"{_flag(cmd, name)} must be {b.text()}, not {v:g}")


class CheckedCommand(TyperCommand):
    """A subcommand whose numeric options are checked (`check`) before it runs."""

    def invoke(self, ctx: Any) -> Any:
        check(self, ctx.params)
        return super().invoke(ctx)
