"""The shape benchmark: live-sim contour following across shapes, strategies and
forward models (beyond the paper; docs/forward.md).

Every cell (shape x setting) follows N contours from random starts on the edge and
keeps the contour means with their standard errors, how the loops ended (closed,
left the edge, out of decisions), how near a corner a lost loop was last seen, and
the corners found. The file also keeps each cell's first traced contour, so `tactcli
plot benchmark` and `tactcli plot forward` draw from it alone.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tactcli import paper
from tactcli.angles import wrap_deg
from tactcli.errors import UsageError
from tactcli.explore import forward_models, strategies
from tactcli.explore.control import Strategy
from tactcli.explore.forward import ForwardModel
from tactcli.explore.forward_models import ForwardPlugin
from tactcli.explore.strategies import StrategyPlugin
from tactcli.explore.trace import LOST_FAR, LOST_STEPS
from tactcli.formats import exploration
from tactcli.formats import model as model_file
from tactcli.formats.common import check_output, provenance_attrs
from tactcli.plugins import describe as describe_plugin
from tactcli.robot.rig import Robot
from tactcli.shapes.library import BUILT_IN, load_shape
from tactcli.shapes.outline import Outline, Polygon

CORNER_TURN_DEG = 45.0  # a polygon vertex turning at least this much is a corner
ON_EDGE_MM = 3.0  # a decision this close to the outline is still on the edge


@dataclass(frozen=True)
class Setting:
    strategy: Strategy | StrategyPlugin  # a built-in, or a plug-in's object
    alpha: float
    forward: ForwardModel | ForwardPlugin  # a built-in, or a plug-in's object

    @property
    def label(self) -> str:
        """Short and unique: 'none', 'prior 0.7 fixed', 'posterior 0.7 adaptive', and a
        plug-in by its name: 'gated-prior 0.7 fixed'."""
        if self.strategy is Strategy.none:
            return "none"
        name = strategies.resolve(self.strategy).name
        short = name.removeprefix("weighted-") if name in strategies.BUILTINS else name
        return f"{short} {self.alpha:g} {forward_models.label(self.forward)}"


def plugin_settings(
    plugin: StrategyPlugin | None, forward: ForwardPlugin | None, alpha: float
) -> tuple[Setting, ...]:
    """A plug-in strategy's cells under each forward model, as the built-ins have, and a
    plug-in forward model's under each strategy (and the plug-in strategy)."""
    forwards: list[ForwardModel | ForwardPlugin] = [*ForwardModel, *([forward] if forward else [])]
    cells = [Setting(plugin, alpha, f) for f in forwards] if plugin is not None else []
    if forward is not None:
        for s in (Strategy.weighted_prior, Strategy.weighted_posterior):
            cells.append(Setting(s, alpha, forward))
    return tuple(cells)


DEFAULT_SETTINGS = (
    Setting(Strategy.none, 0.0, ForwardModel.fixed),
    Setting(Strategy.weighted_prior, 0.7, ForwardModel.fixed),
    Setting(Strategy.weighted_prior, 0.7, ForwardModel.adaptive),
    Setting(Strategy.weighted_prior, 0.7, ForwardModel.oracle),
    Setting(Strategy.weighted_posterior, 0.7, ForwardModel.fixed),
    Setting(Strategy.weighted_posterior, 0.7, ForwardModel.adaptive),
    Setting(Strategy.weighted_posterior, 0.7, ForwardModel.oracle),
)
CELL_METRICS = (
    "angle_error_deg",
    "position_error_mm",
    "taps_per_decision",
    "closed",
    "hausdorff_mm",
)


@dataclass
class BenchmarkConfig:
    model: Path
    out: Path
    shapes: tuple[str, ...] = tuple(BUILT_IN)
    settings: tuple[Setting, ...] = DEFAULT_SETTINGS
    contours: int = 8
    threshold: float = paper.LIVE_THRESHOLD
    seed: int = 0
    max_taps: int = paper.MAX_TAPS
    delta_deg: float = paper.DELTA_DEG
    executor: str = "local"
    force: bool = False

    def options(self) -> dict[str, Any]:
        plugins = {
            s.label: {
                **(
                    {"strategy": strategies.describe(strategies.resolve(s.strategy))}
                    if not strategies.is_builtin(strategies.resolve(s.strategy))
                    else {}
                ),
                **(
                    {"forward": describe_plugin(s.forward)}
                    if forward_models.is_plugin(s.forward)
                    else {}
                ),
            }
            for s in self.settings
            if not strategies.is_builtin(strategies.resolve(s.strategy))
            or forward_models.is_plugin(s.forward)
        }
        return {
            "shapes": list(self.shapes),
            "settings": [s.label for s in self.settings],
            **({"strategy_plugins": plugins} if plugins else {}),
            "contours": self.contours,
            "threshold": self.threshold,
            "seed": self.seed,
            "max_taps": self.max_taps,
            "delta_deg": self.delta_deg,
        }


def corner_points(outline: Outline) -> np.ndarray:
    """The outline's corners (k, 2): polygon vertices turning by CORNER_TURN_DEG or more."""
    if not isinstance(outline, Polygon):
        return np.zeros((0, 2))
    v = outline.vertices
    seg = np.roll(v, -1, axis=0) - v
    ang = np.degrees(np.arctan2(seg[:, 1], seg[:, 0]))
    turn = wrap_deg(ang - np.roll(ang, 1))  # turn at each vertex
    return np.asarray(v[np.abs(turn) >= CORNER_TURN_DEG])


def step_turns(outline: Outline, d_mm: float, spacing_mm: float = 0.05) -> np.ndarray:
    """How much the edge angle turns over each d_mm step along the outline (deg, signed),
    from every point of a fine ring: what a perfect forward model would shift by."""
    n = max(int(outline.perimeter_mm / spacing_mm), 16)
    ring = outline.boundary(n)
    _, angle = outline.nearest(ring)
    angle = angle[np.argsort(outline.arc_position(ring))]
    k = max(round(d_mm / (outline.perimeter_mm / n)), 1)
    return wrap_deg(np.roll(angle, -k) - angle)


def turn_stats(outline: Outline, delta_deg: float) -> dict[str, float]:
    """The shape's turn per benchmark step, and how far the fixed shift Delta is from it."""
    turn = step_turns(outline, paper.STEP_MM)  # the benchmark steps as the paper does
    return {
        "turn_mean_deg": float(np.mean(turn)),
        "turn_sd_deg": float(np.std(turn)),
        "fixed_misfit_deg": float(np.mean(np.abs(turn - delta_deg))),
    }


@dataclass(frozen=True)
class BenchmarkCell:
    """One executor task: one shape under one setting."""

    shape: str
    setting: Setting
    cfg: BenchmarkConfig


def _cell(model: Path, cell: BenchmarkCell) -> dict[str, Any]:
    """Run one cell live on the simulator; its means, SEs and first trace (module level,
    so it pickles)."""
    from tactcli.explore.run import ExploreConfig, trace_runs, validate

    shape, s, cfg = cell.shape, cell.setting, cell.cfg
    t = time.perf_counter()
    run_cfg = ExploreConfig(
        model=model,
        out=Path(""),  # nothing is written: the cell's arrays stay in memory
        live=Robot.sim,
        shape=shape,
        strategy=s.strategy,
        alpha=s.alpha,
        threshold=cfg.threshold,
        forward=s.forward,
        contours=cfg.contours,
        seed=cfg.seed,
        max_taps=cfg.max_taps,
        delta_deg=cfg.delta_deg,
    )
    validate(run_cfg)
    outline = load_shape(shape)
    _, _, groups, _ = trace_runs(run_cfg, model_file.load(model), outline)
    m, runs = groups["metrics"], groups["runs"]
    n = len(m["closed"])
    res: dict[str, Any] = {"seconds": time.perf_counter() - t}
    for k in CELL_METRICS:
        v = m[k].astype(np.float64)
        res[k] = float(np.nanmean(v))
        res[f"{k}_se"] = float(np.nanstd(v, ddof=1) / np.sqrt(n)) if n > 1 else 0.0
    lost = runs["lost"]
    res["left_edge"] = float(np.mean(lost == LOST_FAR))
    res["out_of_decisions"] = float(np.mean(lost == LOST_STEPS))
    cp = corner_points(outline)
    res["corners_true"] = float(len(cp))
    found = runs["corners"]
    res["corners_found"] = float(len(found)) / n
    # Where a lost loop left the outline: its last decision within ON_EDGE_MM of the edge;
    # the median distance from there to the nearest corner.
    res["lost_corner_mm"] = np.nan
    if len(cp) and np.any(lost):
        left = []
        for i in np.flatnonzero(lost):
            pos = runs["position"][i, : int(runs["n_decisions"][i])]
            on = np.flatnonzero(np.abs(outline.signed_distance(pos)) <= ON_EDGE_MM)
            if on.size:
                left.append(pos[on[-1]])
        if left:
            d = np.hypot(*(np.asarray(left)[:, None, :] - cp[None]).transpose(2, 0, 1))
            res["lost_corner_mm"] = float(np.median(d.min(axis=1)))
    e = runs["edge_points"][0]
    res["trace"] = e[~np.isnan(e[:, 0])]
    res["outline"] = outline.boundary(360)
    return res


@dataclass
class BenchmarkResult:
    path: Path
    seconds: float
    rows: list[dict[str, Any]]


def run(
    cfg: BenchmarkConfig, progress: Callable[[int, int], None] | None = None
) -> BenchmarkResult:
    """Every shape x setting cell on the executor, then one file."""
    from tactcli.scale.executor import check_spec
    from tactcli.scale.executor import parse as executor_from

    if cfg.contours < 2:
        raise UsageError("--contours must be at least 2 for standard errors")
    check_spec(cfg.executor)
    out = check_output(cfg.out, cfg.force)
    # a bad shape fails before any cell runs; each shape's turns are worked out once
    turns = {shape: turn_stats(load_shape(shape), cfg.delta_deg) for shape in cfg.shapes}
    t0 = time.perf_counter()
    chunks = [BenchmarkCell(shape, s, cfg) for shape in cfg.shapes for s in cfg.settings]
    done = [0]

    def step(_: int, __: object) -> None:
        done[0] += 1
        if progress:
            progress(done[0], len(chunks))

    with executor_from(cfg.executor) as ex:
        results = ex.map(_cell, cfg.model, chunks, step)
    rows = []
    for cell, r in zip(chunks, results, strict=True):
        shape, s = cell.shape, cell.setting
        name = Path(shape).stem if Path(shape).suffix else shape
        fwd = forward_models.label(s.forward)
        rows.append({"shape": name, "setting": s.label, "forward": fwd, **r, **turns[shape]})
    write(out, cfg, rows)
    return BenchmarkResult(out, time.perf_counter() - t0, rows)


def write(out: Path, cfg: BenchmarkConfig, rows: list[dict[str, Any]]) -> None:
    numeric = [k for k in rows[0] if k not in ("shape", "setting", "forward", "trace", "outline")]
    n_d = max(len(r["trace"]) for r in rows)
    traces = np.full((len(rows), max(n_d, 1), 2), np.nan)
    for i, r in enumerate(rows):
        traces[i, : len(r["trace"])] = r["trace"]
    groups = {
        "benchmark": {
            "shape": np.array([r["shape"] for r in rows], dtype="S"),
            "setting": np.array([r["setting"] for r in rows], dtype="S"),
            "forward": np.array([r["forward"] for r in rows], dtype="S"),
            **{k: np.array([r[k] for r in rows], dtype=np.float64) for k in numeric},
            "trace": traces,
            "outline": np.stack([r["outline"] for r in rows]),
        }
    }
    attrs = provenance_attrs(cfg.options(), {"model": cfg.model})
    attrs.update({"kind": "benchmark", "mode": "live:sim", "threshold": cfg.threshold})
    exploration.write(
        out, attrs, groups, units={"benchmark/trace": "mm", "benchmark/outline": "mm"}
    )
