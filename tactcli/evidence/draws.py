"""Counter-based random draws: each value depends only on (key, trial, step, stream).

A trial's draws are then the same whatever batch or chunk it runs in, so results
for a seed do not depend on how the work is split.
"""

from __future__ import annotations

import numpy as np

_C1 = np.uint64(0x9E3779B97F4A7C15)
_C2 = np.uint64(0xD1B54A32D192ED03)
_C3 = np.uint64(0xABC98388FB8FAC03)


def _mix(z: np.ndarray) -> np.ndarray:
    """splitmix64's finaliser on uint64 arrays (wrapping arithmetic)."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return np.asarray(z ^ (z >> np.uint64(31)))


def key(*parts: int) -> int:
    """A 64-bit key from a seed and labels (mode, threshold index, ...)."""
    return int(np.random.SeedSequence([int(p) for p in parts]).generate_state(1, np.uint64)[0])


def uniform(k: int, trial: np.ndarray, step: int, stream: int) -> np.ndarray:
    """Uniform [0, 1) draws for each trial id at one step of one stream."""
    t = np.asarray(trial, dtype=np.uint64)
    with np.errstate(over="ignore"):
        z = t * _C1 + np.uint64(step) * _C2 + np.uint64(stream) * _C3
        z = _mix(_mix(z) ^ np.uint64(k))
    return np.asarray((z >> np.uint64(11)).astype(np.float64) * (1.0 / 9007199254740992.0))


def integers(k: int, trial: np.ndarray, step: int, stream: int, n: np.ndarray | int) -> np.ndarray:
    """Integers in [0, n) for each trial (n may differ per trial)."""
    u = uniform(k, trial, step, stream)
    return np.asarray(np.minimum((u * n).astype(np.int64), np.asarray(n) - 1))
