"""Touch-off: find the object's top with the fingertip itself and make it z = 0.

Every press is given below the contact height (`--press-depth` below z = 0), so a run
needs z = 0 at the object's top. The fingertip finds it as a probe does: from where the
user left it (over the object's flat top), z first rises `lift_mm`, so the no-load
baseline is read clear of the object even if the finger was left resting on it (a
baseline read pressed would hide the contact), then steps down a coarse `seek_mm`
at a time until the skin reads a touch, backs up one coarse step, and steps down the
fine `step_mm` until it reads one again. Each step waits for the move to end, then reads
`readings` readings; a touch is a taxel above its no-load noise, the iCub skinManager's
rule (the 95th percentile at no load plus 7 counts). The protective reflex watches every
reading. The contact height so found lies at most one fine step, plus the indentation
the pad needs to read above its noise, below the true top.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from tactcli.errors import RunError, UsageError
from tactcli.robot.nxt import NxtConfig
from tactcli.robot.reflex import Reflex

if TYPE_CHECKING:
    from tactcli.robot.hardware import Skin, ZAxis

#: skinManager's touch rule: above the 95th percentile of the no-load noise plus this.
TOUCH_MARGIN_COUNTS = 7.0


@dataclass(frozen=True)
class TouchOff:
    """How the contact height is searched for (mm, readings per step)."""

    step_mm: float = 0.05  # the fine step: the resolution of the contact height
    seek_mm: float = 0.5  # the coarse step while seeking contact
    travel_mm: float = 20.0  # the farthest below the lifted start the search goes
    lift_mm: float = 5.0  # rise this much first, clear of the object
    readings: int = 25  # read per step: 0.5 s at 50 Hz, for the pad to settle
    noise_readings: int = 50  # at no load, for the touch threshold

    def check(self, nxt: NxtConfig | None = None) -> None:
        """Steps that can be made: a fine step within the coarse one and the travel, and
        on an NXT axis (`nxt`) longer than the motor's stopping tolerance."""
        if not 0.0 < self.step_mm <= self.seek_mm:
            raise UsageError(
                f"--step {self.step_mm:g} mm must be above 0 and at most --seek "
                f"{self.seek_mm:g} mm; the default steps 0.05 mm"
            )
        if self.seek_mm > self.travel_mm:
            raise UsageError(
                f"--seek {self.seek_mm:g} mm is more than --travel {self.travel_mm:g} mm; "
                "seek in smaller steps or travel further"
            )
        if nxt is not None:
            finest = (nxt.tolerance_deg + 1) * abs(nxt.mm_per_degree)
            if self.step_mm < finest:
                raise UsageError(
                    f"--step {self.step_mm:g} mm is within the NXT axis's stopping tolerance "
                    f"({nxt.tolerance_deg} degrees of {abs(nxt.mm_per_degree):g} mm); give "
                    f"--step {finest:.2f} or more"
                )


def touch_threshold(noise: np.ndarray, margin: float = TOUCH_MARGIN_COUNTS) -> np.ndarray:
    """Per taxel (12,): the pressure above which a reading is a touch, from no-load
    readings (n, 12)."""
    return np.percentile(np.asarray(noise, dtype=np.float64), 95, axis=0) + margin


@dataclass(frozen=True)
class Contact:
    height_mm: float  # where the first touch read, in the z axis's frame before zeroing
    start_mm: float  # where the search began, in the same frame
    steps: int  # moves made


def find_contact(z: ZAxis, skin: Skin, cfg: TouchOff, reflex: Reflex) -> Contact:
    """Lower z until the skin reads a touch (see the module); z is left there."""
    start = z.height() + cfg.lift_mm
    z.move_to(start)
    skin.calibrate()  # the finger is clear of the object: this is no load
    threshold = touch_threshold(np.array(list(skin.pressures(cfg.noise_readings))))
    steps = 0

    def touches(height: float) -> bool:
        nonlocal steps
        skin.start_tap(np.random.default_rng(steps))  # readings from after the move only
        z.move_to(height)
        steps += 1
        for p in skin.pressures(cfg.readings):
            if reflex.fires(p):
                raise RunError(
                    f"the reflex fired at z {height:.3f} mm during the touch-off "
                    f"({reflex.loaded(p)} taxels at {reflex.counts} counts); the finger was "
                    "lifted: seek in smaller steps (--seek)"
                )
            if (p > threshold).any():
                return True
        return False

    def search(top: float, step: float) -> float:
        k = 1
        while top - k * step >= start - cfg.travel_mm - 1e-9:
            if touches(top - k * step):
                return top - k * step
            k += 1
        raise RunError(
            f"no touch within {cfg.travel_mm:g} mm below the start (z {start:.3f} mm); "
            "place the finger over the object's flat top, closer to it, or give a "
            "longer --travel"
        )

    coarse = search(start, cfg.seek_mm)
    back = min(coarse + cfg.seek_mm, start)  # the last height that read no touch
    fine = search(back, cfg.step_mm) if cfg.step_mm < cfg.seek_mm else coarse
    return Contact(height_mm=fine, start_mm=start, steps=steps)
