"""Flush-to-zero is scoped to the compiled loop and does what it says."""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest

from tactcli.evidence import draws
from tactcli.explore import fpu
from tactcli.explore.engine import follow
from tactcli.explore.run import random_starts
from tactcli.explore.sources import ReplaySource
from tactcli.explore.trace import FollowParams
from tactcli.shapes.library import load_shape

from .helpers import noisy_bank

FACTORS = np.array([1e-30, 1e-10, 1e20], dtype=np.float32)  # 1e-40 half way: subnormal


@nb.njit
def subnormal_product(a: np.ndarray, flush: bool) -> np.float32:
    """a[0] * a[1] * a[2] in float32, with flush-to-zero set or not; the factors come in
    an array so that nothing is folded at compile time."""
    old = fpu.get_csr()
    if flush:
        fpu.set_csr(old | fpu.FTZ_DAZ)
    v: np.float32 = a[0] * a[1] * a[2]
    fpu.set_csr(old)
    return v


@pytest.mark.skipif(not fpu.X86, reason="MXCSR is x86's")
def test_flush_to_zero_flushes_only_when_set() -> None:
    assert subnormal_product(FACTORS, True) == 0.0
    assert subnormal_product(FACTORS, False) == pytest.approx(1e-20, rel=1e-3)


def test_the_compiled_loop_restores_the_control_word() -> None:
    before = fpu.get_csr()
    outline = load_shape("circle")
    src = ReplaySource(outline, noisy_bank(2), draws.key(3, 7))
    start = random_starts(outline, 2, 4, (-8.5, 8.5))
    tr = follow(src, start, FollowParams(max_taps=5, max_decisions=4), ids=np.arange(2))
    assert tr.n_decisions.sum() == 8
    assert fpu.get_csr() == before
    assert subnormal_product(FACTORS, False) > 0.0  # gradual underflow is back
