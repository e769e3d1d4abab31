"""The paper's figures, one function per kind, drawn from result files only."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import Normalize

from tactcli.angles import wrap_deg
from tactcli.errors import UsageError
from tactcli.formats import dataset, evaluation, exploration
from tactcli.plot.style import (
    ACTIVE,
    ERROR_CMAP,
    INK,
    NO_DATA,
    OUTLINE,
    PASSIVE,
    save,
    taxel_colours,
)
from tactcli.sensor import fingertip


def _hold_mean(taps: np.ndarray) -> np.ndarray:
    """Mean of each taxel over the middle of the tap (the hold), per tap (n, n_taxels)."""
    s = taps.shape[1]
    return np.asarray(taps[:, s // 4 : 3 * s // 4].astype(np.float64).mean(axis=1))


def data_overview(inputs: list[Path], out: Path, every_deg: float = 20.0) -> Path:
    """Fig. 5: each taxel's pressure across the positions, one panel per angle."""
    ds = dataset.read(inputs[0], partial_ok=True)
    angles = [
        a
        for a in ds.class_angle_deg
        if np.isclose(a % every_deg, 0) or np.isclose(a % every_deg, every_deg)
    ]
    if not angles:
        angles = list(ds.class_angle_deg[:1])
    cols = min(6, len(angles))
    rows = int(np.ceil(len(angles) / cols))
    fig, axes = plt.subplots(
        rows,
        cols,
        figsize=(2.3 * cols + 1.2, 2.0 * rows),
        sharex=True,
        sharey=True,
        squeeze=False,
        layout="constrained",
    )
    colours = taxel_colours(ds.taps.shape[2])
    for ax, a in zip(axes.ravel(), angles, strict=False):
        sel = np.flatnonzero(np.isclose(ds.angle_deg, a))
        order = sel[np.argsort(ds.position_mm[sel])]
        m = _hold_mean(ds.taps[order])
        for k in range(m.shape[1]):
            ax.plot(ds.position_mm[order], m[:, k], color=colours[k], lw=1, label=str(k))
        ax.set_title(f"{a:g} deg", fontsize=9)
    for ax in axes.ravel()[len(angles) :]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("position (mm)")
    for ax in axes[:, 0]:
        ax.set_ylabel("pressure (counts)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, title="taxel", loc="outside right center", frameon=False)
    fig.suptitle(
        f"Tactile data across the edge ({Path(inputs[0]).name}): hold-phase mean "
        "of each taxel; negative = over the object"
    )
    return save(fig, out)


def single_taps(inputs: list[Path], out: Path, angle_deg: float = 0.0) -> Path:
    """Fig. 4: one tap on the surface, at the edge and in air, and the taxel layout."""
    ds = dataset.read(inputs[0], partial_ok=True)
    a = ds.class_angle_deg[np.argmin(np.abs(wrap_deg(ds.class_angle_deg - angle_deg)))]
    sel = np.flatnonzero(np.isclose(ds.angle_deg, a))
    pos = ds.position_mm[sel]
    picks = {
        "flat surface": sel[np.argmin(pos)],
        "edge": sel[np.argmin(np.abs(pos))],
        "air": sel[np.argmax(pos)],
    }
    t = np.arange(ds.taps.shape[1]) / ds.sample_rate_hz
    colours = taxel_colours(ds.taps.shape[2])
    fig, axes = plt.subplots(
        2, 3, figsize=(11, 6.4), gridspec_kw={"height_ratios": [1.2, 1]}, layout="constrained"
    )
    top = max(float(ds.taps[list(picks.values())].max()), 1.0)
    xy = fingertip.TAXEL_POSITIONS_MM[:, [0, 2]] if ds.taps.shape[2] == 12 else None
    sc = None
    for j, (name, i) in enumerate(picks.items()):
        ax = axes[0, j]
        for k in range(ds.taps.shape[2]):
            ax.plot(t, ds.taps[i, :, k], color=colours[k], lw=1, label=str(k))
        ax.set_ylim(0, top * 1.05)
        ax.set_title(f"({'ABC'[j]}) {name}: {ds.position_mm[i]:+.1f} mm, {a:g} deg")
        ax.set_xlabel("time (s)")
        if j == 0:
            ax.set_ylabel("pressure (counts)")
        lay = axes[1, j]
        if xy is None:
            lay.axis("off")
            continue
        m = _hold_mean(ds.taps[i : i + 1])[0]
        sc = lay.scatter(
            xy[:, 0], xy[:, 1], c=m, cmap="Greys", vmin=0, vmax=top, s=380, edgecolors=INK
        )
        for k, (x, z) in enumerate(xy):
            lay.annotate(
                str(k),
                (x, z),
                ha="center",
                va="center",
                fontsize=7,
                color="white" if m[k] > 0.5 * top else INK,
            )
        lay.set_aspect("equal")
        lay.set_xlabel("fingertip x (mm)")
        lay.set_xlim(-23.5, -7.5)
        lay.set_ylim(-7.5, 7.5)
        lay.set_title(f"(D) taxel layout: {name}", fontsize=9)
        if j == 0:
            lay.set_ylabel("fingertip z (mm)")
    axes[0, 2].legend(title="taxel", ncol=2, loc="center left", bbox_to_anchor=(1.02, 0.5))
    if sc is not None:
        fig.colorbar(sc, ax=axes[1, :], label="hold-phase pressure (counts)", shrink=0.8)
    return save(fig, out)


def _spread_over_angles(err: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Each position's standard error over its angle classes: the trial-weighted spread
    of the classes' mean errors, over the root of the classes with trials."""
    w = np.where(np.isnan(err), 0.0, n.astype(np.float64))
    e = np.nan_to_num(err)
    total = np.maximum(w.sum(axis=0), 1e-12)
    mean = (w * e).sum(axis=0) / total
    var = (w * (e - mean) ** 2).sum(axis=0) / total
    k = np.maximum((w > 0).sum(axis=0), 1)
    return np.asarray(np.sqrt(var / k))


def ring(inputs: list[Path], out: Path, min_threshold: float = 0.5) -> Path:
    """Fig. 9: passive angle error over angle x position as a ring, and by position.

    Cells pool the trials of every threshold >= `min_threshold` (about 8 trials per
    class and threshold otherwise).
    """
    ev = evaluation.read(inputs[0])
    res = ev.modes["passive"]
    err, n_trials, ths = res.pooled_angle_error(min_threshold)
    ang = np.radians(ev.class_angle_deg)
    pos = ev.class_position_mm
    dpos = np.median(np.diff(pos)) if len(pos) > 1 else 1.0
    da = np.median(np.diff(ang)) if len(ang) > 1 else 2 * np.pi
    fig = plt.figure(figsize=(6.2, 8))
    ax = fig.add_axes((0.08, 0.36, 0.8, 0.6), projection="polar")
    th_edges = np.concatenate([ang - da / 2, [ang[-1] + da / 2]])
    r0 = 10.0  # inner radius of the ring, in position units
    r_edges = r0 + np.arange(len(pos) + 1) * dpos
    cmap = plt.get_cmap(ERROR_CMAP).with_extremes(bad=NO_DATA)  # a class no trial drew
    mesh = ax.pcolormesh(
        th_edges,
        r_edges,
        np.ma.masked_invalid(err.T),
        cmap=cmap,
        vmin=0,
        vmax=90,
        shading="flat",
    )
    if np.isnan(err).any():
        from matplotlib.patches import Patch

        ax.legend(
            handles=[Patch(color=NO_DATA, label="no trials")],
            loc="lower left",
            bbox_to_anchor=(-0.12, -0.08),
            fontsize=7,
            frameon=False,
        )
    ax.set_ylim(0, r_edges[-1])
    ax.set_yticks([])
    ax.grid(False)
    for r, label in (
        (r_edges[0], f"{pos[0] - dpos / 2:g} mm"),
        (r0 + (0 - pos[0] + dpos / 2), "0 mm"),
        (r_edges[-1], f"+{pos[-1] + dpos / 2:g} mm"),
    ):
        ax.annotate(
            label,
            (np.radians(100), r),
            ha="center",
            va="center",
            fontsize=7,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8},
        )
    ax.set_title(
        f"Passive angle error by class (θ {ths.min():g}-{ths.max():g} pooled)\n"
        "inner ring: over the object, outer ring: air",
        fontsize=9,
    )
    fig.colorbar(
        mesh, ax=ax, label="mean absolute angle error (deg)", shrink=0.7, pad=0.1, extend="max"
    )
    bx = fig.add_axes((0.12, 0.06, 0.76, 0.22))
    per_pos = res.angle_error_by_position(min_threshold)[0]
    bx.errorbar(pos, per_pos, yerr=_spread_over_angles(err, n_trials), fmt="o-", color=PASSIVE,
                capsize=2, lw=1.2, label="±1 SE over the angle classes")  # fmt: skip
    bx.legend(loc="upper left", fontsize=7, frameon=False)
    best = int(np.argmin(per_pos))
    bx.annotate(
        f"best {per_pos[best]:.1f} deg at {pos[best]:+g} mm",
        (pos[best], per_pos[best]),
        xytext=(0, 25),
        textcoords="offset points",
        ha="center",
        arrowprops={"arrowstyle": "->", "color": INK},
    )
    bx.set_xlabel("position class (mm)")
    bx.set_ylabel("angle error (deg)")
    bx.set_ylim(bottom=0)
    return save(fig, out)


def _acuity_from(inputs: list[Path]) -> tuple[dict[str, dict[str, np.ndarray]], str]:
    p = Path(inputs[0])
    groups = exploration.read(p)[1] if _format(p) == "exploration" else {}
    if groups:
        if "sweep/passive" not in groups:
            raise UsageError(f"{p} holds runs, not a sweep; give a sweep file (explore --sweep)")
        out = {}
        for mode in ("passive", "active"):
            g = groups[f"sweep/{mode}"]
            out[mode] = {
                "thresholds": g["thresholds"],
                "angle": g["angle_error_deg"][0],
                "position": g["position_error_mm"][0],
                "taps": g["taps_per_decision"][0],
                "angle_se": g["angle_error_deg_se"][0],
                "position_se": g["position_error_mm_se"][0],
            }
        return out, "contour-averaged, replayed circle"
    ev = evaluation.read(p)
    return {
        m: {
            "thresholds": r.thresholds,
            "angle": r.summary["angle_error_deg"],
            "position": r.summary["position_error_mm"],
            "taps": r.summary["decision_taps"],
            "angle_se": r.summary["angle_error_se"],
            "position_se": r.summary["position_error_se"],
        }
        for m, r in ev.modes.items()
    }, "single decisions, off-line Monte Carlo"


def _format(p: Path) -> str:
    import h5py

    try:
        with h5py.File(p, "r") as f:
            v = f.attrs.get("tactcli_format", "")
            return v.decode() if isinstance(v, bytes) else str(v)
    except OSError as e:
        raise UsageError(f"{p} is not a readable HDF5 file") from e


def acuity(inputs: list[Path], out: Path) -> Path:
    """Figs. 10 and 12: angle and position error against decision time, passive vs active."""
    data, what = _acuity_from(inputs)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8), layout="constrained")
    for mode, colour in (("passive", PASSIVE), ("active", ACTIVE)):
        d = data[mode]
        for ax, key in ((axes[0], "angle"), (axes[1], "position")):
            ax.plot(d["taps"], d[key], "-", color=colour, label=mode, lw=1.5)
            se = d[f"{key}_se"]  # a band of one standard error of the mean
            ax.fill_between(d["taps"], d[key] - se, d[key] + se, color=colour, alpha=0.25, lw=0)
            for th, marker in ((0.2, "o"), (0.9, "+")):
                j = np.flatnonzero(np.isclose(d["thresholds"], th))
                if j.size:
                    ax.plot(
                        d["taps"][j],
                        d[key][j],
                        marker,
                        color=INK,
                        ms=8,
                        mfc="none",
                        label=f"θ = {th:g}" if mode == "active" else None,
                    )
    for ax, key, unit, tag in ((axes[0], "angle", "deg", "A"), (axes[1], "position", "mm", "B")):
        ax.set_xlabel("mean decision time (taps)")
        ax.set_ylabel(f"{key} error ({unit})")
        ax.set_ylim(bottom=0)
        ax.set_xlim(left=0)
        ax.set_title(f"({tag}) {key}")
    axes[1].legend()
    fig.suptitle(f"Acuity against decision time: {what} (bands: ±1 standard error)")
    return save(fig, out)


def _strategy_sweeps(path: Path) -> tuple[dict[str, dict[str, np.ndarray]], list[str]]:
    """A sweep file's groups and the strategies it swept (one line if it swept none)."""
    _, groups = exploration.read(path)
    names = [n for n in ("weighted-prior", "weighted-posterior") if f"sweep/{n}" in groups]
    if not names:
        raise UsageError(f"{path} has no strategy sweep; run explore --sweep")
    return groups, names


def strategies(inputs: list[Path], out: Path) -> Path:
    """Figs. 13-14: contour-averaged errors against decision time, one line per alpha."""
    groups, names = _strategy_sweeps(inputs[0])
    fig, axes = plt.subplots(
        len(names), 2, figsize=(9.5, 3.6 * len(names)), squeeze=False, layout="constrained"
    )
    cmap = plt.get_cmap("viridis_r")
    norm = Normalize(0.0, 1.0)
    shown_note = ""
    for r, name in enumerate(names):
        g = groups[f"sweep/{name}"]
        alphas, thetas = g["alphas"], g["thresholds"]
        # At most about 8 lines, so that they can be told apart: every k-th alpha and the last.
        step = max(1, int(np.ceil(len(alphas) / 8)))
        rows = sorted({*range(0, len(alphas), step), len(alphas) - 1})
        if step > 1:
            shown_note = f"; {len(rows)} of {len(alphas)} α shown"
        marks = {th: m for th, m in ((0.2, "s"), (0.9, "^")) if np.any(np.isclose(thetas, th))}
        for i in rows:
            a = alphas[i]
            for ax, key in ((axes[r, 0], "angle_error_deg"), (axes[r, 1], "position_error_mm")):
                x, y, se = g["taps_per_decision"][i], g[key][i], g[f"{key}_se"][i]
                ax.plot(x, y, "-o", color=cmap(norm(a)), ms=2.5, lw=1.2)
                ax.fill_between(x, y - se, y + se, color=cmap(norm(a)), alpha=0.15, lw=0)
                for th, m in marks.items():  # the paper's two thresholds on each line
                    j = int(np.argmin(np.abs(thetas - th)))
                    ax.plot(x[j], y[j], m, mfc="white", mec=INK, ms=6, zorder=4,
                            label=f"θ {th:g}" if i == rows[0] else None)  # fmt: skip
        axes[r, 0].legend(loc="upper right", fontsize=8, frameon=False)
        for ax, what, unit in ((axes[r, 0], "angle", "deg"), (axes[r, 1], "position", "mm")):
            ax.set_xlabel("mean decision time (taps)")
            ax.set_ylabel(f"{what} error ({unit})")
            ax.set_ylim(bottom=0)
            ax.set_xlim(left=0)
            ax.set_title(f"{name}: {what}")
        fig.colorbar(
            plt.cm.ScalarMappable(cmap=cmap, norm=norm), ax=axes[r, :], label="α", shrink=0.9
        )
    fig.suptitle(
        "Contour-averaged acuity with the sensorimotor strategies (replayed circle; "
        f"bands: ±1 standard error; markers: θ 0.2 and 0.9{shown_note})"
    )
    return save(fig, out)


def sweep_maps(inputs: list[Path], out: Path) -> Path:
    """The strategy sweep as alpha x theta maps: angle error, position error and decision
    time for each strategy (the grid Figs. 13-14 draw as lines)."""
    groups, names = _strategy_sweeps(inputs[0])
    panels = (
        ("angle_error_deg", "angle error (deg)", ERROR_CMAP),
        ("position_error_mm", "position error (mm)", ERROR_CMAP),
        ("taps_per_decision", "decision time (taps)", "viridis"),
    )
    fig, axes = plt.subplots(
        len(names), 3, figsize=(12, 3.6 * len(names)), squeeze=False, layout="constrained"
    )
    for r, name in enumerate(names):
        g = groups[f"sweep/{name}"]
        alphas, thetas = g["alphas"], g["thresholds"]
        for ax, (key, label, cmap) in zip(axes[r], panels, strict=True):
            values = np.ma.masked_invalid(g[key])
            # One cell per grid value, equal in size however the grid is spaced.
            mesh = ax.pcolormesh(values, cmap=cmap)
            best = np.unravel_index(np.ma.argmin(values), values.shape)
            if key != "taps_per_decision":
                ax.plot(best[1] + 0.5, best[0] + 0.5, "w*", ms=12, mec=INK, mew=0.8)
            _grid_ticks(ax.xaxis, thetas)
            _grid_ticks(ax.yaxis, alphas)
            ax.set_xlabel("belief threshold θ")
            ax.set_ylabel("α")
            ax.set_title(f"{name}: {label.split(' (')[0]}")
            fig.colorbar(mesh, ax=ax, label=label, shrink=0.9)
    fig.suptitle("The strategy sweep over α × θ (replayed circle; ★ the lowest error)")
    return save(fig, out)


def _grid_ticks(axis: Any, values: np.ndarray) -> None:
    """Ticks at the cells' centres, labelled with the grid's values (at most 11)."""
    idx = np.arange(0, len(values), max(1, int(np.ceil(len(values) / 11))))
    axis.set_ticks(idx + 0.5, labels=[f"{v:g}" for v in np.asarray(values)[idx]])


def _data_range(ax: Any, outline: np.ndarray, attrs: dict[str, Any]) -> None:
    """The exploration boundary: the outline offset to the data range's two ends, where
    a replayed fingertip is clamped to the end class (the paper's Figs. 11 and 15)."""
    rng = attrs.get("position_range_mm")
    if rng is None or not str(attrs.get("mode", "")).startswith("replay"):
        return
    from shapely.geometry import Polygon as ShapelyPolygon

    shape = ShapelyPolygon(outline)
    values = json.loads(rng) if isinstance(rng, str) else rng  # lists are kept as JSON text
    for k, d in enumerate(np.asarray(values, dtype=float)):
        grown = shape.buffer(float(d))  # + off the object (air), - over it
        if grown.is_empty or grown.geom_type != "Polygon":
            continue
        x, y = grown.exterior.xy
        ax.plot(
            x,
            y,
            "--",
            color=OUTLINE,
            lw=0.9,
            label="data range (replay clamps)" if k == 0 else None,
        )


def _trace_panels(inputs: list[Path], out: Path, taps: bool, title: str, max_cols: int = 4) -> Path:
    cols = min(max_cols, len(inputs))
    rows = int(np.ceil(len(inputs) / cols))
    fig, axes = plt.subplots(
        rows, cols, figsize=(3.5 * cols, 3.7 * rows), squeeze=False, layout="constrained"
    )
    for ax, p in zip(axes.ravel(), inputs, strict=False):
        attrs, groups = exploration.read(p)
        if "runs" not in groups:
            raise UsageError(f"{p} holds a sweep, not runs; give files from explore runs")
        outline = np.asarray(json.loads(attrs["outline_json"]))
        ring_ = np.vstack([outline, outline[:1]])
        ax.plot(ring_[:, 0], ring_[:, 1], "-", color=OUTLINE, lw=2.4, label="true outline")
        _data_range(ax, outline, attrs)
        opts = json.loads(attrs["options_json"])
        active = not opts.get("passive", False)
        colour = ACTIVE if active else PASSIVE
        runs = groups["runs"]
        i = 0
        if taps and len(groups.get("taps", {}).get("log", [])):
            log = groups["taps"]["log"]
            log = log[log[:, 0] == i]
            ax.plot(
                log[:, 3],
                log[:, 4],
                "o",
                ms=2.5,
                mfc="none",
                color=colour,
                alpha=0.35,
                mew=0.6,
                label="taps",
            )
        e = runs["edge_points"][i]
        e = e[~np.isnan(e[:, 0])]
        ax.plot(
            e[:, 0],
            e[:, 1],
            "-",
            color=INK if taps else colour,
            lw=1.3,
            zorder=3,
            label="perceived edge",
        )
        closed = bool(groups["metrics"]["closed"][i])
        mode = attrs.get("mode", "")
        m = groups["metrics"]
        ax.set_title(
            f"{attrs.get('shape', '')}, {opts['strategy']}"
            f"{', α ' + format(opts['alpha'], 'g') if opts['strategy'] != 'none' else ''}\n"
            f"{'active' if active else 'passive'}, θ {opts['threshold']:g}, {mode}: "
            f"{'closed' if closed else 'not closed'}\n"
            f"{float(m['angle_error_deg'][i]):.1f}°, {float(m['position_error_mm'][i]):.2f} mm, "
            f"{float(m['taps_per_decision'][i]):.1f} taps a decision",
            fontsize=8,
        )
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
    for ax in axes.ravel()[len(inputs) :]:
        ax.axis("off")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), frameon=False)
    fig.suptitle(title)
    return save(fig, out)


def contours(inputs: list[Path], out: Path) -> Path:
    """Figs. 11 and 15: traced contours; circles mark every tap, the line the perceived edge."""
    return _trace_panels(
        inputs, out, taps=True, title="Traced contours: taps (circles) and perceived edge (line)"
    )


def shapes(inputs: list[Path], out: Path) -> Path:
    """Fig. 16: built-in shapes traced live; the line is the perceived edge."""
    return _trace_panels(inputs, out, taps=False, title="Shapes traced live (perceived edge)")


def live_strategies(inputs: list[Path], out: Path) -> Path:
    """Fig. 17: the circle traced live with each strategy and weight (the runs behind
    P11), three to a row."""
    return _trace_panels(
        inputs,
        out,
        taps=False,
        title="Fig. 17: the strategies live on the circle (perceived edge; errors per contour)",
        max_cols=3,
    )


def _benchmark(inputs: list[Path]) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    from tactcli.formats.exploration import read_benchmark

    if len(inputs) != 1:
        raise UsageError("give one shape benchmark file (from `tactcli benchmark`)")
    return read_benchmark(inputs[0])


#: Okabe-Ito colours for the benchmark's strategies; hatches for its forward models
STRATEGY_COLOURS = {"none": "#999999", "prior": "#E69F00", "posterior": "#0072B2"}
FORWARD_HATCHES = {"fixed": None, "adaptive": "//", "oracle": "xx"}


def benchmark(inputs: list[Path], out: Path) -> Path:
    """Shape benchmark: angle error (mean +- SE) and loop closure per shape and setting."""
    opts, rows = _benchmark(inputs)
    shapes = list(dict.fromkeys(str(r["shape"]) for r in rows))
    settings = list(dict.fromkeys(str(r["setting"]) for r in rows))
    cell = {(str(r["shape"]), str(r["setting"])): r for r in rows}
    fig, axes = plt.subplots(3, 1, figsize=(10, 8.5), sharex=True, layout="constrained")
    width = 0.8 / len(settings)
    x = np.arange(len(shapes))
    for j, name in enumerate(settings):
        colour = STRATEGY_COLOURS.get(name.split(" ", 1)[0], "#56B4E9")
        hatch = FORWARD_HATCHES.get(name.rsplit(" ", 1)[-1])
        pos = x - 0.4 + (j + 0.5) * width
        for ax, key in zip(axes, ("angle_error_deg", "position_error_mm", "closed"), strict=True):
            v = np.array([float(cell[(sh, name)][key]) for sh in shapes])
            se = np.array([float(cell[(sh, name)][f"{key}_se"]) for sh in shapes])
            ax.bar(
                pos,
                v,
                width,
                yerr=se,
                color=colour,
                hatch=hatch,
                edgecolor=INK,
                lw=0.4,
                capsize=2,
                error_kw={"lw": 0.8},
                label=name if key == "closed" else None,
            )
    axes[0].set_ylabel("angle error (deg)")
    axes[1].set_ylabel("position error (mm)")
    axes[2].set_ylabel("loops closed (fraction)")
    axes[2].set_ylim(0, 1.05)
    axes[2].set_xticks(x, shapes)
    axes[2].legend(
        ncols=min(5, len(settings)),
        loc="upper center",
        bbox_to_anchor=(0.5, -0.12),
        fontsize=8,
        frameon=False,
    )
    fig.suptitle(
        f"Shape benchmark, live simulator: {opts['contours']} starts per cell, "
        f"θ {opts['threshold']:g}\n(bars: mean ± SE; colour: strategy; plain: fixed forward "
        "model, //: adaptive, xx: oracle, the true turn)"
    )
    return save(fig, out)


#: a colour per forward model in `forward_traces` (Okabe-Ito)
FORWARD_COLOURS = {"fixed": PASSIVE, "adaptive": ACTIVE, "oracle": "#0072B2"}


def forward_traces(inputs: list[Path], out: Path) -> Path:
    """Traced shapes for the best setting of each forward model (lowest mean angle error
    over the shapes), one row per forward model."""
    _, rows = _benchmark(inputs)
    shapes = list(dict.fromkeys(str(r["shape"]) for r in rows))
    best: dict[str, str] = {}
    for fwd in dict.fromkeys(str(r["forward"]) for r in rows):  # built-ins, then plug-ins
        cand = {str(r["setting"]) for r in rows if r["forward"] == fwd and r["setting"] != "none"}
        if cand:
            best[fwd] = min(
                cand,
                key=lambda s: float(
                    np.mean([float(r["angle_error_deg"]) for r in rows if r["setting"] == s])
                ),
            )
    if not best:
        raise UsageError(f"{inputs[0]} has no strategy with a forward model to draw")
    cell = {(str(r["shape"]), str(r["setting"])): r for r in rows}
    fig, axes = plt.subplots(
        len(best),
        len(shapes),
        figsize=(2.6 * len(shapes), 2.9 * len(best)),
        squeeze=False,
        layout="constrained",
    )
    for i, (fwd, name) in enumerate(best.items()):
        for j, sh in enumerate(shapes):
            ax = axes[i, j]
            r = cell[(sh, name)]
            ring_ = np.asarray(r["outline"])
            ring_ = np.vstack([ring_, ring_[:1]])
            ax.plot(ring_[:, 0], ring_[:, 1], ":", color=INK, lw=1.1)
            tr = np.asarray(r["trace"])
            ax.plot(tr[:, 0], tr[:, 1], "-", color=FORWARD_COLOURS.get(fwd, PASSIVE), lw=1.2)
            ax.set_aspect("equal")
            ax.set_title(
                f"{sh}: {float(r['angle_error_deg']):.1f} ± {float(r['angle_error_deg_se']):.1f}°, "
                f"closed {float(r['closed']):.2f}",
                fontsize=8,
            )
            ax.tick_params(labelsize=7)
            if j == 0:
                ax.set_ylabel(f"{name}\ny (mm)", fontsize=8)
            if i == len(best) - 1:
                ax.set_xlabel("x (mm)", fontsize=8)
    fig.suptitle(
        "Traced shapes, best setting per forward model (first start; titles: mean ± SE over starts)"
    )
    return save(fig, out)


def animate_run(inputs: list[Path], out: Path) -> Path:
    """A run decision by decision (tactcli/plot/animate.py), loaded only when asked for."""
    from tactcli.plot.animate import animate

    return animate(inputs, out)


KINDS = {
    "data": data_overview,
    "taps": single_taps,
    "ring": ring,
    "acuity": acuity,
    "strategies": strategies,
    "sweep-maps": sweep_maps,
    "contours": contours,
    "shapes": shapes,
    "live-strategies": live_strategies,
    "benchmark": benchmark,
    "forward": forward_traces,
    "animate": animate_run,
}
