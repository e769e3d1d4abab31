"""A result does not depend on whether numba compiled the kernel or read it from cache.

numba keeps a compiled callee twice, in its own library and linked into each caller;
with fast-math reductions the two copies can vectorise differently, and which one a
warm process calls depends on load order. The shared kernels are inlined into their
callers so that every caller runs its own copy, cold or warm.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

SNIPPET = """
import hashlib, sys
import numpy as np
from tactcli.perception import kernel
from tactcli.explore import control
rng = np.random.default_rng(0)
n_a, n_p, m = 72, 18, 50
post = rng.random((m, n_a * n_p)); post /= post.sum(1, keepdims=True)
r = rng.random((m, n_a * n_p)) ** 8
post[3], r[3] = 1e-200, r[3] * 1e-200  # every class underflows: the restart
ab, pb = np.empty((m, n_a)), np.empty((m, n_p))
kernel.update_rows(post, r, 1.0 / (n_a * n_p), ab, pb, n_a)
h = hashlib.sha256()
for x in (post, ab, pb, control.forward_shift(post, n_a, n_p, 3)):
    h.update(np.ascontiguousarray(x).tobytes())
sys.stdout.write(h.hexdigest())
"""


def _digest(cache: Path) -> str:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    out = subprocess.run(
        [sys.executable, "-c", SNIPPET], env=env, capture_output=True, text=True, check=True
    )
    return out.stdout.strip()


def test_the_engines_tap_update_is_the_same_compiled_or_cached(tmp_path: Path) -> None:
    cold = _digest(tmp_path)  # compiles and writes the cache
    assert any(tmp_path.rglob("*.nbi")), "the run should have cached its kernels"
    warm = _digest(tmp_path)  # reads it
    assert len(cold) == 64 and cold == warm
    assert cold != hashlib.sha256(b"").hexdigest()
