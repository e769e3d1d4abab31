"""The tapping grid of the paper's Sec. 3.3, as a config with derived poses and classes."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from tactcli import paper
from tactcli.errors import UsageError


@dataclass(frozen=True)
class GridConfig:
    """Edge angles x positions along the edge normal; consecutive taps form position classes."""

    angle_start_deg: float = 0.0
    angle_step_deg: float = paper.ANGLE_STEP_DEG
    n_angles: int = paper.N_ANGLES
    position_step_mm: float = paper.POSITION_STEP_MM
    position_range_mm: float = paper.POSITION_RANGE_MM
    taps_per_class: int = paper.TAPS_PER_CLASS

    def validate(self) -> None:
        if self.n_angles < 1:
            raise UsageError("the grid has no angles; give --n-angles of 1 or more")
        if self.angle_step_deg <= 0 or self.angle_step_deg * self.n_angles > 360.0 + 1e-9:
            raise UsageError(
                f"--angle-step {self.angle_step_deg} x --n-angles {self.n_angles} does not fit in "
                "360 deg; give a positive step with step x angles <= 360"
            )
        if self.position_step_mm <= 0:
            raise UsageError("--position-step must be positive; the paper uses 0.2 mm")
        if self.position_range_mm <= 0:
            raise UsageError("--position-range must be positive; the paper uses 18 mm")
        if self.position_step_mm > self.position_range_mm:
            raise UsageError(
                f"--position-step {self.position_step_mm} mm is larger than --position-range "
                f"{self.position_range_mm} mm; make the step smaller than the range"
            )
        if self.taps_per_class < 1:
            raise UsageError("--taps-per-class must be at least 1; the paper uses 5")
        n = self.taps_per_row_float
        if abs(n - round(n)) > 1e-6:
            raise UsageError(
                f"--position-range {self.position_range_mm} is not a whole number of "
                f"--position-step {self.position_step_mm}; make the range a multiple of the step"
            )
        if round(n) % self.taps_per_class:
            raise UsageError(
                f"{round(n)} taps per angle do not split into classes of {self.taps_per_class}; "
                "choose --taps-per-class dividing range/step"
            )

    @property
    def taps_per_row_float(self) -> float:
        return self.position_range_mm / self.position_step_mm

    @property
    def taps_per_row(self) -> int:
        return round(self.taps_per_row_float)

    @property
    def n_positions(self) -> int:
        return self.taps_per_row // self.taps_per_class

    @property
    def n_taps(self) -> int:
        return self.n_angles * self.taps_per_row

    def angles_deg(self) -> np.ndarray:
        """Edge angle of each row (class centres)."""
        return (self.angle_start_deg + self.angle_step_deg * np.arange(self.n_angles)) % 360.0

    def tap_positions_mm(self) -> np.ndarray:
        """Nominal position of each tap of a row: centred on the edge, object side first."""
        half = 0.5 * self.position_range_mm
        return -half + self.position_step_mm * (np.arange(self.taps_per_row) + 0.5)

    def tap_position_class(self) -> np.ndarray:
        return np.arange(self.taps_per_row) // self.taps_per_class

    def class_positions_mm(self) -> np.ndarray:
        """Position class centres: the mean of each class's tap positions."""
        per_class = self.tap_positions_mm().reshape(self.n_positions, self.taps_per_class)
        return np.asarray(per_class.mean(axis=1))

    def to_dict(self) -> dict[str, object]:
        return asdict(self)
