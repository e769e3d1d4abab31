"""The protective reflex: lift the finger at once when a press loads the skin too hard.

The paper's fingertip moves away whenever contact is made, as a protection (Sec. 5).
tactcli's hardware taps add the reflex that guards the pad itself: a tap stops and
the finger lifts when `taxels` or more taxels read at least `counts` in one reading.

Why a count of taxels and not one taxel's peak: the skin decodes to at most its
no-load level (about 240 counts), and a tap on an edge presses a few taxels to that
ceiling by design (the paper's Fig. 4B: "the pressure is concentrated in a small
number of taxels"). Over the simulated paper grid at the nominal press (6,480 taps),
at most 4 taxels read 230 counts or more at once; a press twice as deep puts 5 to 8
there in most taps. The defaults (5 taxels at 230 counts) so never stop a tap the
paper would take and stop an over-press on its first reading.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tactcli.errors import UsageError
from tactcli.sensor.fingertip import N_TAXELS

#: The default limit: below the skin's decoded maximum (its no-load level, 240).
REFLEX_COUNTS = 230
#: The default number of taxels at the limit that fires it.
REFLEX_TAXELS = 5


@dataclass(frozen=True)
class Reflex:
    """Lift when `taxels` or more taxels read `counts` or more in one reading."""

    counts: int = REFLEX_COUNTS
    taxels: int = REFLEX_TAXELS

    def check(self, decoded_max: int) -> None:
        """A limit the skin can reach (`decoded_max`: its no-load level), on 1..12 taxels."""
        if not 1 <= self.counts <= decoded_max:
            raise UsageError(
                f"--reflex-counts {self.counts} cannot fire: the skin decodes to at most "
                f"{decoded_max} counts; give 1 to {decoded_max} (default {REFLEX_COUNTS})"
            )
        if not 1 <= self.taxels <= N_TAXELS:
            raise UsageError(
                f"--reflex-taxels {self.taxels} is not a number of taxels; give 1 to "
                f"{N_TAXELS} (default {REFLEX_TAXELS})"
            )

    def loaded(self, pressure: np.ndarray) -> int:
        """How many taxels of one reading (12,) are at the limit."""
        return int(np.count_nonzero(np.asarray(pressure) >= self.counts))

    def fires(self, pressure: np.ndarray) -> bool:
        return self.loaded(pressure) >= self.taxels

    def first_firing(self, readings: np.ndarray) -> int | None:
        """The first of consecutive readings (m, 12) that fires the reflex, or None: the
        readings a skin gives at once (the simulated skin's whole tap) in one test."""
        hot = np.count_nonzero(np.asarray(readings) >= self.counts, axis=1) >= self.taxels
        return int(np.argmax(hot)) if hot.any() else None

    def describe(self) -> dict[str, int]:
        return {"reflex_counts": self.counts, "reflex_taxels": self.taxels}
