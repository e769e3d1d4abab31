"""Shared figure style: headless Agg, readable fonts, colour-blind-safe colours."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
from matplotlib.figure import Figure

#: Okabe-Ito colours, safe for the common colour-vision deficiencies.
PASSIVE = "#D55E00"  # vermillion (the paper's red)
ACTIVE = "#009E73"  # bluish green (the paper's green)
INK = "#222222"
TAXEL_CMAP = "Paired"  # 12 categorical colours, one per taxel, told apart in pairs


def taxel_colours(n: int) -> list[tuple[float, float, float, float]]:
    """A categorical colour per taxel (the 12 of "Paired"; they repeat past 12)."""
    cmap = plt.get_cmap(TAXEL_CMAP)
    return [cmap(k % cmap.N) for k in range(n)]


ERROR_CMAP = "magma_r"
OUTLINE = "#bbbbbb"  # the true outline, drawn wide and light under the traces
NO_DATA = "#e6e6e6"  # cells with no trials: a pale grey, empty against the error map

plt.rcParams.update(
    {
        "font.size": 10,
        "axes.titlesize": 10,
        "axes.labelsize": 10,
        "legend.fontsize": 8,
        "xtick.labelsize": 8,
        "ytick.labelsize": 8,
        "figure.dpi": 110,
        "savefig.dpi": 150,
        "svg.fonttype": "none",  # SVG text stays text (editable, searchable), not paths
        "axes.spines.top": False,
        "axes.spines.right": False,
    }
)


def save(fig: Figure, out: Path) -> Path:
    """Write atomically: PNG by default, SVG or PDF by extension."""
    from tactcli.formats.common import atomic_path

    out = Path(out)
    suffix = out.suffix.lower() or ".png"
    try:
        with atomic_path(out, suffix) as tmp:
            fig.savefig(tmp, bbox_inches="tight", format=suffix.lstrip("."))
    finally:
        plt.close(fig)
    return out
