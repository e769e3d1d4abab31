"""Counter-based random draws: each value depends only on (key, trial, step, stream).

A trial's draws are then the same whatever batch or chunk it runs in, so results
for a seed do not depend on how the work is split. The hash is written once, compiled
(numba): the compiled replay loop calls `index_one` per tap, numpy callers `integers`
on arrays of trials.
"""

from __future__ import annotations

import numpy as np

from tactcli import jit

_C1 = np.uint64(0x9E3779B97F4A7C15)
_C2 = np.uint64(0xD1B54A32D192ED03)
_C3 = np.uint64(0xABC98388FB8FAC03)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_TO_UNIT = 1.0 / 9007199254740992.0  # 2**-53


def key(*parts: int) -> int:
    """A 64-bit key from a seed and labels (mode, threshold index, ...)."""
    return int(np.random.SeedSequence([int(p) for p in parts]).generate_state(1, np.uint64)[0])


@jit.njit(cache=True, inline="always")
def _mix(z: np.uint64) -> np.uint64:
    """splitmix64's finaliser (wrapping uint64 arithmetic)."""
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


@jit.njit(cache=True)
def uniform_one(k: np.uint64, trial: int, step: int, stream: int) -> float:
    """A uniform [0, 1) draw for one trial at one step of one stream."""
    z = np.uint64(trial) * _C1 + np.uint64(step) * _C2 + np.uint64(stream) * _C3
    z = _mix(_mix(z) ^ k)
    return float(z >> np.uint64(11)) * _TO_UNIT


@jit.njit(cache=True)
def index_one(k: np.uint64, trial: int, step: int, stream: int, n: int) -> int:
    """An integer in [0, n) for one trial: which of n recorded taps it draws."""
    return min(int(uniform_one(k, trial, step, stream) * n), n - 1)


@jit.njit(cache=True)
def _uniform_many(k: np.uint64, trial: np.ndarray, step: int, stream: int) -> np.ndarray:
    out = np.empty(trial.shape[0], np.float64)
    for i in range(trial.shape[0]):
        out[i] = uniform_one(k, trial[i], step, stream)
    return out


def uniform(k: int, trial: np.ndarray, step: int, stream: int) -> np.ndarray:
    """Uniform [0, 1) draws for each trial id at one step of one stream."""
    t = np.asarray(trial, dtype=np.uint64)
    flat = _uniform_many(np.uint64(k), t.reshape(-1), int(step), int(stream))
    return np.asarray(flat.reshape(t.shape))


def integers(k: int, trial: np.ndarray, step: int, stream: int, n: np.ndarray | int) -> np.ndarray:
    """Integers in [0, n) for each trial (n may differ per trial)."""
    u = uniform(k, trial, step, stream)
    return np.asarray(np.minimum((u * n).astype(np.int64), np.asarray(n) - 1))
