"""Skin logs recorded through YARP: `yarpdatadumper`'s data.log, as a stream of taps.

yarpdatadumper writes one line per message it receives, "[pck id] [time stamp]
[bottle content]" (YARP's documentation of the tool; with `--txTime` a second stamp
follows the first). An iCub skin port such as /icub/skin/left_hand_comp carries 12
values per triangle, fingertips first (index 0-11, middle 12-23, ring 24-35, little
36-47, thumb 48-59). Its compensated values are 0 with no contact and rise with
pressure, as tactcli's taps do.

`taps` cuts the stream into taps where the fingertip touches: a tap starts `pre`
samples before the largest taxel first reaches `contact_counts`, and holds
`n_samples` samples (the paper's taps: 100 samples at 50 Hz).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tactcli.errors import FormatError


@dataclass(frozen=True)
class YarpTaps:
    taps: np.ndarray  # (n, n_samples, 12) uint8
    onsets_s: np.ndarray  # (n,) the log's time stamp at each tap's contact
    sample_rate_hz: float  # from the stamps' median spacing


def read_log(path: Path, first_taxel: int = 0, stamps: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The log's time stamps (n,) and the fingertip's 12 values (n, 12)."""
    times, rows = [], []
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise FormatError(
            f"{path} is not a readable yarpdatadumper log ({e}); give the data.log it wrote"
        ) from e
    need = 1 + stamps + first_taxel + 12
    for i, line in enumerate(lines, 1):
        fields = line.replace("(", " ").replace(")", " ").split()
        if not fields:
            continue
        if len(fields) < need:
            raise FormatError(
                f"{path}:{i}: {len(fields) - 1 - stamps} values, but taxels "
                f"{first_taxel}..{first_taxel + 11} were asked for; check --first-taxel"
            )
        try:
            times.append(float(fields[stamps]))  # the last stamp: the reader's time
            rows.append([float(v) for v in fields[1 + stamps + first_taxel : need]])
        except ValueError as e:
            raise FormatError(
                f"{path}:{i}: not a line of numbers ({e}); give a yarpdatadumper skin log"
            ) from e
    if not rows:
        raise FormatError(
            f"{path} holds no data lines; give a log recorded while the skin streamed"
        )
    values = np.asarray(rows)
    if not np.isfinite(values).all() or values.min() < 0 or values.max() > 255:
        raise FormatError(f"{path}: skin values must be 0..255 (compensated skin data)")
    return np.asarray(times), values


def taps(
    times: np.ndarray,
    values: np.ndarray,
    n_samples: int = 100,
    contact_counts: float = 10.0,
    pre: int = 5,
) -> YarpTaps:
    """Cut the stream into taps at each contact (module docstring)."""
    touching = values.max(axis=1) >= contact_counts
    onsets = np.flatnonzero(touching & ~np.concatenate([[False], touching[:-1]]))
    out, starts = [], []
    free_from = 0  # a tap's window ends before the next may start
    for k in onsets:
        if k < free_from:
            continue
        a = max(int(k) - pre, 0)
        window = values[a : a + n_samples]
        if len(window) < n_samples:  # the log ends within the tap: hold its last reading
            window = np.vstack([window, np.repeat(window[-1:], n_samples - len(window), 0)])
        out.append(np.rint(window).astype(np.uint8))
        starts.append(times[k])
        free_from = a + n_samples
    dt = np.diff(times)
    rate = float(1.0 / np.median(dt)) if len(dt) and np.median(dt) > 0 else 50.0
    return YarpTaps(
        np.asarray(out, dtype=np.uint8).reshape(-1, n_samples, values.shape[1]),
        np.asarray(starts),
        rate,
    )
