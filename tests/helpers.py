"""Toy data the test modules share: small datasets, evidence banks and a follow run."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from tactcli.evidence import draws
from tactcli.evidence.bank import EvidenceBank
from tactcli.explore.control import DEFAULT_PREDICTION, Prediction, Strategy
from tactcli.explore.engine import follow
from tactcli.explore.run import random_starts
from tactcli.explore.sources import ReplaySource
from tactcli.explore.trace import FollowParams, Trace
from tactcli.formats import dataset
from tactcli.robot.hardware import HardwareRig
from tactcli.shapes.library import load_shape

ANGLES = np.arange(72) * 5.0  # the paper's grid of classes
POSITIONS = np.arange(-8.5, 9.0, 1.0)


def toy(n_angles: int = 2, n_positions: int = 3, taps_per_class: int = 2) -> dataset.Dataset:
    rng = np.random.default_rng(0)
    a, p = np.meshgrid(np.arange(n_angles), np.arange(n_positions), indexing="ij")
    ac = np.repeat(a.ravel(), taps_per_class)
    pc = np.repeat(p.ravel(), taps_per_class)
    return dataset.Dataset(
        taps=rng.integers(0, 255, (len(ac), 10, 4), dtype=np.uint8),
        angle_deg=ac * 90.0,
        position_mm=pc - 1.0,
        angle_class=ac,
        position_class=pc,
        class_angle_deg=np.arange(n_angles) * 90.0,
        class_position_mm=np.arange(n_positions) - 1.0,
        sample_rate_hz=50.0,
        sensor="toy",
        source="test",
    )


def perfect_bank(taps_per_class: int = 2) -> EvidenceBank:
    """The paper's 72 x 18 grid with taps that name their class exactly."""
    n = 72 * 18
    cls = np.repeat(np.arange(n), taps_per_class)
    ll = np.full((len(cls), n), -40.0)
    ll[np.arange(len(cls)), cls] = 0.0
    order = np.argsort(cls, kind="stable")
    starts = np.searchsorted(cls[order], np.arange(n + 1))
    return EvidenceBank(ll, order, starts, 72, 18, ANGLES, POSITIONS)


def noisy_bank(seed: int = 0) -> EvidenceBank:
    b = perfect_bank()
    rng = np.random.default_rng(seed)
    b.log_lik[:] = rng.normal(-3.0, 1.0, b.log_lik.shape)
    rows = np.arange(len(b.log_lik))
    b.log_lik[rows, rows // 2] += 4.0  # each tap favours its class: informative, not decisive
    return b


def follow_circle(
    bank: EvidenceBank,
    strategy: Strategy,
    alpha: float,
    theta: float,
    n: int = 6,
    active: bool = True,
    prediction: Prediction = DEFAULT_PREDICTION,
) -> Trace:
    circle = load_shape("circle")
    src = ReplaySource(circle, bank, draws.key(5))
    start = random_starts(circle, n, 1, (-8.5, 8.5))
    p = FollowParams(
        strategy=strategy,
        alpha=np.full(n, alpha),
        threshold=np.full(n, theta),
        active=active,
        fixation_class=9,
        max_decisions=120,
        prediction=prediction,
    )
    return follow(src, start, p)


def kill_at_random(
    start: Callable[[], subprocess.Popen[bytes]],
    times: int,
    rng: np.random.Generator,
    delay_s: tuple[float, float],
    working: Callable[[], bool] | None = None,
) -> int:
    """Start a run and kill -9 it after a random delay, up to `times` times (fewer if a
    run finishes first); returns how many runs were killed. With `working`, the delay
    counts from when the run is seen at work (a state, such as its output file existing),
    so a slow start on a busy machine does not put every kill before any work."""
    kills = 0
    for _ in range(times):
        proc = start()
        if working is not None:
            while proc.poll() is None and not working():
                time.sleep(0.01)
        time.sleep(float(rng.uniform(*delay_s)))
        if proc.poll() is not None:
            break
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        kills += 1
    return kills


def partial_count(part: Path, attr: str) -> int:
    """A running collect's progress counter (`rows_complete`, `taps_complete`) in its
    partial file, or 0 while the file cannot be read."""
    import h5py

    try:
        with h5py.File(part, "r", locking=False) as f:
            return int(f.attrs.get(attr, 0))
    except (OSError, KeyError):
        return 0


def ctrl_c_heard() -> None:
    """A child's `preexec_fn`: SIGINT at its default, so the child's Python turns it into
    KeyboardInterrupt, as in a terminal. A shell that starts the suite in the background
    without job control leaves SIGINT ignored, and children inherit that."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def wait_until(state: Callable[[], bool], timeout_s: float = 30.0, what: str = "a state") -> None:
    """Wait for `state()` to hold, polling; fail after `timeout_s` (a generous bound for a
    busy machine, not a schedule the test relies on)."""
    deadline = time.monotonic() + timeout_s
    while not state():
        if time.monotonic() > deadline:
            raise AssertionError(f"waited {timeout_s:g} s for {what}")
        time.sleep(0.01)


def firing_depths(rig: HardwareRig, xy: np.ndarray, press_mm: float = 4.0) -> list[float]:
    """The depths (0.01 mm apart, down to `press_mm`) at which the rig's simulated skin
    at `xy` gives a reading the reflex fires on: where a watched press should be held."""
    found = []
    for d in np.arange(0.0, press_mm, 0.01):
        reading = rig.sensor.during_press(xy, -d, press_mm)
        if reading is not None and rig.reflex.fires(reading):
            found.append(float(d))
    return found
