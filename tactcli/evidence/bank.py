"""Replayed test evidence: each recorded test tap scored once against every class.

`evaluate`'s Monte Carlo and `explore`'s replay both draw taps from a bank; the
compatibility check says whether a model can score a dataset at all.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from tactcli.errors import IncompatibleError, UsageError
from tactcli.formats import dataset
from tactcli.perception.model import HistogramModel


class BankArrays(NamedTuple):
    """A bank's tap table and class grid as the compiled loops take them (numba reads
    named tuples as typed records)."""

    ratios: np.ndarray  # (n_taps, n_classes) likelihood ratios, position-major
    order: np.ndarray  # int64, tap indices sorted by true class
    starts: np.ndarray  # int64, class c's taps are order[starts[c]:starts[c + 1]]
    counts: np.ndarray  # int64, taps per class
    class_angle: np.ndarray  # float64, deg
    class_pos: np.ndarray  # float64, mm
    key: np.uint64  # the draws' key (evidence.draws)


def bank_arrays(
    ratios: np.ndarray,
    order: np.ndarray,
    starts: np.ndarray,
    class_angle_deg: np.ndarray,
    class_position_mm: np.ndarray,
    key: int,
) -> BankArrays:
    """The record of a tap table (float32 or float64 ratios, kept as given)."""
    return BankArrays(
        ratios,
        order.astype(np.int64),
        starts.astype(np.int64),
        np.diff(starts).astype(np.int64),
        class_angle_deg.astype(np.float64),
        class_position_mm.astype(np.float64),
        np.uint64(key),
    )


@dataclass(frozen=True)
class EvidenceBank:
    """Precomputed test evidence: each test tap's log-likelihood against every class."""

    log_lik: np.ndarray  # (n_taps, n_classes), eq. 2
    order: np.ndarray  # tap indices sorted by true class
    starts: np.ndarray  # (n_classes + 1,) class c's taps are order[starts[c]:starts[c+1]]
    n_angles: int
    n_positions: int
    class_angle_deg: np.ndarray
    class_position_mm: np.ndarray

    @property
    def n_classes(self) -> int:
        return self.n_angles * self.n_positions

    @property
    def counts(self) -> np.ndarray:
        return np.diff(self.starts)

    @property
    def present(self) -> np.ndarray:
        return np.flatnonzero(self.counts > 0)

    @functools.cached_property
    def ratios(self) -> np.ndarray:
        """Each tap's likelihood ratios exp(L - max L) over the classes, position-major
        (class (angle m, position q) at q * n_angles + m), as perception.kernel takes them."""
        ll = self.log_lik
        top = ll.max(axis=1)
        # one copy into the kernel's order, then subtract and exponentiate in place
        r = np.ascontiguousarray(
            ll.reshape(-1, self.n_angles, self.n_positions).transpose(0, 2, 1)
        ).reshape(len(ll), -1)
        r -= top[:, None]
        np.exp(r, out=r)
        return r


def check_compatible(model: HistogramModel, ds: dataset.Dataset) -> None:
    """A dataset can be scored by a model only if their classes and taxels agree."""
    name = ds.path.name if ds.path else "dataset"
    if ds.taps.shape[2] != model.n_taxels:
        raise IncompatibleError(
            f"{name} has {ds.taps.shape[2]} taxels but the model has {model.n_taxels}; "
            "use a model trained on the same sensor"
        )
    if ds.n_angles != model.n_angles or ds.n_positions != model.n_positions:
        raise IncompatibleError(
            f"{name} has {ds.n_angles} x {ds.n_positions} classes but the model has "
            f"{model.n_angles} x {model.n_positions}; use a model trained on the same grid"
        )
    if not (
        np.allclose(ds.class_angle_deg, model.class_angle_deg)
        and np.allclose(ds.class_position_mm, model.class_position_mm)
    ):
        raise IncompatibleError(
            f"{name}'s class centres differ from the model's; use a model trained on the same grid"
        )


def build_bank(model: HistogramModel, test: dataset.Dataset, chunk: int = 2048) -> EvidenceBank:
    """Each test tap's eq. 2 log-likelihood against all classes, computed once."""
    ll = np.vstack(
        [model.log_likelihood(test.taps[s : s + chunk]) for s in range(0, len(test.taps), chunk)]
    )
    order, starts = test.taps_by_class()
    return EvidenceBank(
        ll,
        order,
        starts,
        model.n_angles,
        model.n_positions,
        model.class_angle_deg,
        model.class_position_mm,
    )


def fixation_class(model: HistogramModel, fixation_mm: float) -> int:
    """The position class whose centre is nearest `fixation_mm`; off the grid is an error."""
    pos = model.class_position_mm
    half = 0.5 * (np.median(np.diff(pos)) if len(pos) > 1 else 1.0)
    if not pos.min() - half <= fixation_mm <= pos.max() + half:
        raise UsageError(
            f"--fixation {fixation_mm} mm is off the grid "
            f"({pos.min() - half:g}..{pos.max() + half:g}"
            " mm); choose a position inside it"
        )
    return int(np.argmin(np.abs(pos - fixation_mm)))
