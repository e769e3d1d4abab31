"""`tactcli plot animate`: a contour run decision by decision, as a GIF (or MP4).

Each frame is one decision of the run's first contour:

- the true outline;
- the perceived edge so far;
- the decision's taps, where the fingertip pressed;
- an arrow along the decided edge angle;
- a ring round the fingertip, drawn in proportion to the decision's belief: the
  largest angle marginal, the figure eq. 7 tests against θ.

The caption gives the decision's angle error, taps and belief.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.artist import Artist
from matplotlib.patches import Circle

from tactcli.errors import UsageError
from tactcli.formats import exploration
from tactcli.plot.style import ACTIVE, INK, OUTLINE, PASSIVE
from tactcli.words import article, count

#: At most this many frames: a longer run is shown at every k-th decision.
MAX_FRAMES = 120
FPS = 8


def animate(inputs: list[Path], out: Path) -> Path:
    """The run's first contour, a frame a decision (at most MAX_FRAMES), into `out`."""
    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter

    if len(inputs) != 1:
        raise UsageError("give one runs file (from `tactcli explore`) to animate")
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise UsageError(f"--out {out}: an animation is a .gif or an .mp4 file")
    if suffix == ".mp4" and not FFMpegWriter.isAvailable():
        raise UsageError("--out .mp4 needs ffmpeg on the PATH; install it or write a .gif")
    attrs, groups = exploration.read(inputs[0])
    if attrs.get("kind") != "runs":
        kind = attrs.get("kind")
        raise UsageError(f"{inputs[0]} is {article(str(kind))} file; animate a runs file")
    runs = groups["runs"]
    n = int(runs["n_decisions"][0])
    if n == 0:
        raise UsageError(f"{inputs[0]}: its first contour made no decision; nothing to draw")
    frames = np.unique(np.linspace(0, n - 1, min(n, MAX_FRAMES)).round().astype(int))
    opts = json.loads(attrs["options_json"])
    colour = PASSIVE if opts.get("passive") else ACTIVE
    outline = np.asarray(json.loads(attrs["outline_json"]))
    ring = np.vstack([outline, outline[:1]])
    log = groups.get("taps", {}).get("log", np.zeros((0, 5)))
    log = log[log[:, 0] == 0]
    edge = runs["edge_points"][0]
    pos = runs["position"][0]
    reach = 6.0  # mm: the ring's radius at belief 1

    fig, ax = plt.subplots(figsize=(5.2, 5.4), dpi=90)
    lo, hi = ring.min(axis=0) - 8, ring.max(axis=0) + 8
    ax.plot(ring[:, 0], ring[:, 1], "-", color=OUTLINE, lw=2.4, label="true outline")
    (path,) = ax.plot([], [], "-", color=INK, lw=1.2, label="perceived edge")
    (taps,) = ax.plot(
        [], [], "o", ms=4, mfc="none", color=colour, mew=1.0, label="this decision's taps"
    )
    (here,) = ax.plot([], [], "+", color=colour, ms=10, mew=1.6)
    circle = Circle(
        (0, 0), 0.0, fill=False, color=colour, lw=1.4, label="belief (ring radius 6 mm at 1)"
    )
    ax.add_patch(circle)
    arrow = ax.annotate(
        "", xy=(0, 0), xytext=(0, 0), arrowprops={"arrowstyle": "->", "color": colour}
    )
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncols=2, fontsize=7, frameon=False)
    caption = fig.text(0.5, 0.01, "", ha="center", fontsize=8)
    strategy = opts.get("strategy", "none")
    alpha = f", α {opts.get('alpha', 0):g}" if strategy != "none" else ""
    fig.suptitle(
        f"{attrs.get('shape', '')}: {strategy}{alpha}, θ {opts.get('threshold', 0):g}, "
        f"{attrs.get('mode', '')}",
        fontsize=9,
        y=0.995,
    )

    def draw(k: int) -> list[Artist]:
        e = edge[: k + 1]
        e = e[~np.isnan(e[:, 0])]
        path.set_data(e[:, 0], e[:, 1])
        mine = log[log[:, 1] == k]
        taps.set_data(mine[:, 3], mine[:, 4])
        p = pos[k]
        here.set_data([p[0]], [p[1]])
        b = float(runs["belief"][0, k])
        circle.center = (float(p[0]), float(p[1]))
        circle.set_radius(reach * b)
        w = np.radians(runs["angle_dec_deg"][0, k])
        arrow.xy = (p[0] + 4 * np.cos(w), p[1] + 4 * np.sin(w))
        arrow.set_position((p[0], p[1]))
        err = abs((runs["angle_dec_deg"][0, k] - runs["angle_true_deg"][0, k] + 180) % 360 - 180)
        t = int(runs["taps"][0, k])
        caption.set_text(
            f"decision {k + 1} of {n}: angle error {err:.1f}°, {count(t, 'tap')}, belief {b:.2f}"
        )
        return [path, taps, here, circle, arrow, caption]

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    from tactcli.formats.common import atomic_path

    writer = PillowWriter(fps=FPS) if suffix == ".gif" else FFMpegWriter(fps=FPS)
    try:
        with atomic_path(out, suffix) as tmp:
            anim.save(tmp, writer=writer)
    finally:
        plt.close(fig)
    return out
