"""A result does not depend on whether numba compiled the kernel or read it from cache,
nor on which loop compiled a shared function first.

numba keeps a compiled callee twice, in its own library and linked into each caller;
with fast-math reductions the two copies can vectorise differently, and which one a
warm process calls depends on load order. numba also compiles a called function under
its first caller's flags and keeps that copy for later callers, so a function the
fast-math sweep shares with the engine would compute differently in a process where
the sweep ran first. The shared kernels, geometry and class lookup are inlined into
their callers so that every caller runs its own copy.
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


ORDER_SNIPPET = """
import hashlib, sys
import numpy as np
from tactcli.perception import classes
from tactcli.shapes.library import load_shape
if sys.argv[1] == "sweep":  # the fast-math loop compiles (and caches) the shared functions
    from tactcli.explore.engine import follow
    from tactcli.explore.run import random_starts
    from tactcli.explore.sources import ReplaySource
    from tactcli.explore.trace import FollowParams
    from tactcli.evidence import draws
    from tests.helpers import noisy_bank
    c = load_shape("circle")  # compiles the polygon branch too, and nothing before the loop
    follow(ReplaySource(c, noisy_bank(1), draws.key(1, 2)), random_starts(c, 2, 3, (-2, 2)),
           FollowParams(max_decisions=5))
    sys.exit()
rng = np.random.default_rng(1)
h = hashlib.sha256()
for name in ("star", "tape-holder"):
    o = load_shape(name)
    pts = np.vstack([o.boundary(4096), o.boundary(3000) + rng.normal(0.0, 2.0, (3000, 2))])
    near, angle = o.nearest(pts)
    for x in (near, angle, o.arc_position(pts)):
        h.update(np.ascontiguousarray(x).tobytes())
ca, cp = np.arange(72) * 5.0, np.arange(18) - 8.5
angle = np.concatenate([rng.uniform(0, 360, 2000), ca + 2.5, ca + 2.5 - 1e-13])
sd = np.concatenate([rng.uniform(-10, 10, 2000), cp[:-1] + 0.5, cp[:-1] + 0.5 + 1e-13])
sd = np.resize(sd, angle.shape)
h.update(classes.nearest_classes(angle, sd, ca, cp).tobytes())
sys.stdout.write(h.hexdigest())
"""


def _run(cache: Path, what: str) -> str:
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(root)}
    out = subprocess.run(
        [sys.executable, "-c", ORDER_SNIPPET, what],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return out.stdout.strip()


def test_geometry_and_class_lookup_do_not_depend_on_the_sweep_compiling_first(
    tmp_path: Path,
) -> None:
    """The stages are separate processes sharing one numba cache: the engine's geometry
    and class lookup read the same after a sweep has compiled first as on their own."""
    alone = _run(tmp_path / "alone", "geometry")
    _run(tmp_path / "shared", "sweep")
    after_sweep = _run(tmp_path / "shared", "geometry")
    assert len(alone) == 64 and alone == after_sweep
