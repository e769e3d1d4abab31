"""`explore`: contour following runs and sweeps, replayed or live, to an exploration file."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from tactcli import paper, plugins
from tactcli.errors import FormatError, UsageError
from tactcli.evidence import draws
from tactcli.evidence.bank import build_bank, check_compatible, fixation_class
from tactcli.explore import forward_models, strategies
from tactcli.explore.control import DEFAULT_PREDICTION, Prediction, Strategy
from tactcli.explore.engine import follow
from tactcli.explore.forward import AdaptiveParams, ForwardModel
from tactcli.explore.forward_models import ForwardPlugin
from tactcli.explore.metrics import ContourMetrics, contour_metrics, corners, edge_points
from tactcli.explore.sources import LiveSource, ReplaySource, TapSource
from tactcli.explore.strategies import StrategyPlugin
from tactcli.explore.trace import LOST_REASONS, FollowParams, Trace
from tactcli.formats import dataset, exploration
from tactcli.formats import model as model_file
from tactcli.formats.common import check_output, provenance_attrs
from tactcli.perception.active import BeliefOnMove
from tactcli.perception.model import HistogramModel
from tactcli.robot import plugins as rig_plugins
from tactcli.robot.hardware import HardwareConfig
from tactcli.robot.plugins import RigPlugin
from tactcli.robot.rig import Robot
from tactcli.sensor import profiles
from tactcli.sensor.simulator import SimConfig
from tactcli.shapes.library import load_shape
from tactcli.shapes.outline import Outline

#: A live run's seed for its run-to-run effects and tap keys: explore's --seed plus this.
RUN_SEED_OFFSET = 1000


@dataclass
class ExploreConfig:
    model: Path
    out: Path
    replay: Path | None = None  # test dataset to replay; None with live
    live: Robot | None = None  # the rig of a live run
    shape: str = "circle"
    #: a built-in (Strategy) or a plug-in's object (tactcli/explore/strategies.py)
    strategy: Strategy | StrategyPlugin = Strategy.none
    alpha: float = 0.0
    threshold: float = paper.THRESHOLD
    fixation_mm: float = paper.FIXATION_MM
    passive: bool = False
    d_mm: float = paper.STEP_MM
    delta_deg: float = paper.DELTA_DEG
    max_taps: int = paper.MAX_TAPS
    max_decisions: int | None = None  # default: 3 perimeters' worth of steps
    contours: int = 1
    seed: int = 0
    #: eq. 12 or beyond it (docs/forward.md): a built-in, or a plug-in's object
    forward: ForwardModel | ForwardPlugin = ForwardModel.fixed
    adaptive: AdaptiveParams = field(default_factory=AdaptiveParams)
    force: bool = False
    hardware: HardwareConfig | None = None  # for --live rcx | grbl
    #: --live sim: a profile name or file; None = the simulator the model was trained on
    sim_profile: str | None = None
    #: what eq. 12 shifts into P_fwd: the decided belief, or the posterior (docs/exploration.md)
    prediction: Prediction = DEFAULT_PREDICTION
    #: the motion step: a repositioning move shifts the belief with the fingertip
    belief_on_move: BeliefOnMove = BeliefOnMove.shift
    #: --live sim: a rig or sensor plug-in in the simulator's place
    rig_plugin: RigPlugin | None = None

    def options(self) -> dict[str, Any]:
        d = {
            k: (str(v) if isinstance(v, Path) else v)
            for k, v in self.__dict__.items()
            if k not in ("hardware", "adaptive", "rig_plugin")
        }
        if self.rig_plugin is not None:
            d["rig_plugin"] = {"spec": self.rig_plugin.spec, "options": self.rig_plugin.options}
        if self.forward == ForwardModel.adaptive:
            d["adaptive"] = asdict(self.adaptive)
        if self.hardware is not None:
            d["hardware"] = {
                "robot": self.hardware.robot.value,
                "object_xy": list(self.hardware.object_xy),
            }
        strat = strategies.resolve(self.strategy)
        d["forward"] = forward_models.label(self.forward)
        if forward_models.is_plugin(self.forward):
            d["forward_plugin"] = plugins.describe(self.forward)
        d["strategy"] = strat.name
        if not strategies.is_builtin(strat):
            d["strategy_plugin"] = strategies.describe(strat)
        d["prediction"] = self.prediction.value
        d["belief_on_move"] = BeliefOnMove(self.belief_on_move).value
        return d


@dataclass
class ExploreResult:
    path: Path
    seconds: float
    summary: dict[str, Any] = field(default_factory=dict)
    trace: Trace | None = None


def validate(cfg: ExploreConfig) -> None:
    """What every mode's options must satisfy, checked before any work."""
    if (cfg.replay is None) == (cfg.live is None):
        raise UsageError("give either --replay TEST.h5 or --live sim")
    if cfg.hardware is not None and cfg.hardware.can.log is not None:
        check_output(cfg.hardware.can.log, cfg.force)  # never clobber an earlier run's log
    if cfg.sim_profile is not None:
        if cfg.live != "sim":
            raise UsageError("--sim-profile chooses the simulated finger of --live sim; drop it")
        profiles.load(cfg.sim_profile)  # a name or a readable profile file, before any work
    if cfg.rig_plugin is not None:
        if cfg.live != "sim":
            raise UsageError(
                "--rig-plugin takes the place of --live sim's simulator; use --live sim"
            )
        rig_plugins.find(cfg.rig_plugin.spec)
    check_unit_range("--alpha", (cfg.alpha,), closed=True)
    check_unit_range("--threshold", (cfg.threshold,), closed=False)
    if cfg.d_mm <= 0:
        raise UsageError("--step must be positive (mm); the paper uses 2 mm")
    if cfg.contours < 1:
        raise UsageError("--contours must be at least 1")
    if not forward_models.is_plugin(cfg.forward) and cfg.forward not in set(ForwardModel):
        choices = ", ".join(ForwardModel)
        raise UsageError(f"--forward {cfg.forward!r}: choose one of {choices}")
    if cfg.forward == ForwardModel.oracle and cfg.replay is None and cfg.live != "sim":
        raise UsageError(
            "--forward oracle reads the true outline: use it with --replay or --live sim"
        )
    if cfg.max_taps < 1:
        raise UsageError("--max-taps must be at least 1")


def check_unit_range(name: str, values: tuple[float, ...], closed: bool) -> None:
    """Weights in [0, 1] (`closed`) or thresholds in [0, 1): one line naming the option."""
    if any(not (0.0 <= v <= 1.0 if closed else 0.0 <= v < 1.0) for v in values):
        raise UsageError(f"{name} must be in [0, 1{']' if closed else ')'}")


def recorded_range(model: HistogramModel) -> tuple[float, float]:
    """The recorded position range (mm): replayed contours start anywhere across it."""
    return float(model.class_position_mm.min()), float(model.class_position_mm.max())


def random_starts(
    outline: Outline, n: int, seed: int, offsets_mm: tuple[float, float]
) -> np.ndarray:
    """n start positions: uniform along the outline, uniform offsets along the outward normal."""
    k = draws.key(seed, 99)
    ids = np.arange(n)
    s = draws.uniform(k, ids, 0, 0) * outline.perimeter_mm
    off = offsets_mm[0] + draws.uniform(k, ids, 0, 1) * (offsets_mm[1] - offsets_mm[0])
    ring = outline.boundary(4096)
    arc = outline.arc_position(ring)
    j = np.argmin(np.abs(arc[None, :] - s[:, None]), axis=1)
    base = ring[j]
    _, ang = outline.nearest(base)
    nrm = np.radians(ang - 90.0)
    return np.asarray(base + off[:, None] * np.column_stack([np.cos(nrm), np.sin(nrm)]))


def _source(cfg: ExploreConfig, model: HistogramModel, outline: Outline) -> TapSource:
    """The tap source; its draws depend on the seed only, so every strategy and setting
    sees the same taps for the same contour (alpha = 0 reproduces `none` exactly)."""
    if cfg.replay is not None:
        test = dataset.read(cfg.replay)
        check_compatible(model, test)
        bank = build_bank(model, test)
        if np.any(bank.counts == 0):
            raise UsageError(f"{cfg.replay} lacks taps for some classes; replay needs a full grid")
        return ReplaySource(outline, bank, draws.key(cfg.seed, 7))
    from tactcli.robot.rig import make_rig
    from tactcli.sensor.sim_skin import SimSkinConfig

    run_seed = cfg.seed + RUN_SEED_OFFSET  # the live run's run-to-run effects and tap keys
    if cfg.live != "sim":
        if cfg.hardware is None:
            raise UsageError(f"--live {cfg.live} needs --port (and --z-port for an RCX robot)")
        skin = SimSkinConfig(outline, run_seed, live_simulator(cfg, model))  # --sensor sim
        rig = make_rig(str(cfg.live), opts=cfg.hardware, skin=skin)
    elif cfg.rig_plugin is not None:
        rig = cfg.rig_plugin.make(
            outline=outline, run_seed=run_seed, sim=live_simulator(cfg, model)
        )
    else:
        rig = make_rig("sim", outline=outline, run_seed=run_seed, sim=live_simulator(cfg, model))
    if rig.n_taxels != model.n_taxels:
        raise UsageError(
            f"the {cfg.live} rig has {rig.n_taxels} taxels but the model "
            f"{model.n_taxels}; use a model trained on this sensor"
        )
    return LiveSource(outline, rig, model, run_seed)


def live_simulator(cfg: ExploreConfig, model: HistogramModel) -> SimConfig:
    """The fingertip a live-sim run taps with: `--sim-profile`, else the simulator the
    model's training taps came from (a lab explores with the finger it trained), else
    the default profile."""
    if cfg.sim_profile is not None:
        return profiles.load(cfg.sim_profile)
    recorded = model.attrs.get("simulator_json")
    if recorded:
        try:
            values = json.loads(str(recorded))
        except ValueError as e:
            raise FormatError(f"{cfg.model}: simulator_json is not JSON ({e})") from e
        return profiles.with_values(SimConfig(), values, f"{cfg.model} simulator_json")
    return profiles.PROFILES[profiles.DEFAULT_PROFILE]


def _params(
    cfg: ExploreConfig,
    model: HistogramModel,
    outline: Outline,
    strategy: Strategy | StrategyPlugin,
    alpha: np.ndarray,
    theta: np.ndarray,
    active: bool,
    record: bool,
) -> FollowParams:
    step = float(np.median(np.diff(model.class_angle_deg))) if model.n_angles > 1 else 360.0
    shift = round(cfg.delta_deg / step)
    max_dec = cfg.max_decisions or int(np.ceil(3 * outline.perimeter_mm / cfg.d_mm))
    pos = model.class_position_mm
    lost = None if cfg.replay is not None else float(np.abs(pos).max() + 3.0)
    return FollowParams(
        strategy=strategy,
        alpha=alpha,
        threshold=theta,
        active=active,
        fixation_class=fixation_class(model, cfg.fixation_mm),
        d_mm=cfg.d_mm,
        shift_classes=shift,
        max_taps=cfg.max_taps,
        max_decisions=max_dec,
        lost_mm=lost,
        record_taps=record,
        forward=cfg.forward,
        adaptive=cfg.adaptive,
        prediction=cfg.prediction,
        belief_on_move=BeliefOnMove(cfg.belief_on_move),
    )


def trace_arrays(tr: Trace) -> dict[str, np.ndarray]:
    return {
        "start": tr.start,
        "position": tr.position,
        "angle_dec_deg": tr.angle_dec,
        "position_dec_mm": tr.position_dec,
        "angle_true_deg": tr.angle_true,
        "position_true_mm": tr.position_true,
        "taps": tr.taps,
        "belief": tr.belief,
        "n_decisions": tr.n_decisions,
        "progress_mm": tr.progress_mm,
        "lost": tr.lost,
    }


def trace_runs(
    cfg: ExploreConfig,
    model: HistogramModel,
    outline: Outline,
    on_decision: Callable[[int, Trace], None] | None = None,
) -> tuple[Trace, ContourMetrics, dict[str, dict[str, np.ndarray]], str | None]:
    """Follow `cfg.contours` contours, replayed or live: the trace, its metrics, the
    arrays a runs file holds (metrics, runs, taps) and, live, the rig's description."""
    src = _source(cfg, model, outline)
    n = cfg.contours
    # Replay starts anywhere across the recorded range, as the paper's off-line Monte
    # Carlo; a live rig starts with the fingertip on the edge, as its real-time runs.
    start = random_starts(outline, n, cfg.seed, recorded_range(model) if cfg.replay else (0.0, 0.0))
    params = _params(
        cfg,
        model,
        outline,
        cfg.strategy,
        np.full(n, cfg.alpha),
        np.full(n, cfg.threshold),
        not cfg.passive,
        record=True,
    )
    try:
        tr = follow(src, start, params, on_decision=on_decision)
    finally:
        src.close()  # a live rig lifts the finger and closes its ports
    m = contour_metrics(tr, outline, model.class_position_mm)
    groups: dict[str, dict[str, np.ndarray]] = {
        "metrics": {k: getattr(m, k) for k in exploration.METRICS},
        "runs": trace_arrays(tr),
        "taps": {"log": np.array(tr.tap_log, dtype=np.float64).reshape(-1, 5)},
    }
    corner_list = [(i, int(c), *edge_points(tr, i)[c]) for i in range(n) for c in corners(tr, i)]
    groups["runs"]["corners"] = np.array(corner_list, dtype=np.float64).reshape(-1, 4)
    groups["runs"]["edge_points"] = np.full_like(tr.position, np.nan)
    for i in range(n):
        e = edge_points(tr, i)
        groups["runs"]["edge_points"][i, : len(e)] = e
    rig_json = None
    if isinstance(src, LiveSource):
        described = src.rig.describe()
        if cfg.rig_plugin is not None:
            described = {**described, "plugin": cfg.rig_plugin.describe(src.rig)}
        rig_json = json.dumps(described, default=str)
    return tr, m, groups, rig_json


def run_attrs(cfg: ExploreConfig, outline: Outline) -> dict[str, Any]:
    """The provenance and outline every exploration file records."""
    inputs: dict[str, str | Path] = {"model": cfg.model}
    if cfg.replay:
        inputs["test"] = cfg.replay
    attrs = provenance_attrs(cfg.options(), inputs)
    attrs.update(
        {
            "shape": cfg.shape,
            "perimeter_mm": outline.perimeter_mm,
            "mode": "replay" if cfg.replay else f"live:{cfg.live}",
            "outline_json": outline.boundary(360).round(4).tolist(),
        }
    )
    strat = strategies.resolve(cfg.strategy)
    if not strategies.is_builtin(strat):  # the plug-in's name, class, version, parameters
        attrs["strategy_json"] = json.dumps(strategies.describe(strat), sort_keys=True)
    if forward_models.is_plugin(cfg.forward):
        attrs["forward_json"] = json.dumps(plugins.describe(cfg.forward), sort_keys=True)
    return attrs


def run(
    cfg: ExploreConfig, on_decision: Callable[[int, Trace], None] | None = None
) -> ExploreResult:
    """Follow `cfg.contours` contours, replayed or live, into a runs file."""
    validate(cfg)
    out = check_output(cfg.out, cfg.force)
    t0 = time.perf_counter()
    outline = load_shape(cfg.shape)
    model = model_file.load(cfg.model)
    attrs = run_attrs(cfg, outline)
    # The model's position classes span the data range: replay clamps a fingertip past it.
    attrs["position_range_mm"] = list(recorded_range(model))
    tr, m, groups, rig_json = trace_runs(cfg, model, outline, on_decision)
    # A list of strings in the file (an HDF5 string array), one a contour.
    reasons = [LOST_REASONS[int(c)] for c in tr.lost]
    attrs["lost_reasons"] = np.array(reasons, dtype=h5py.string_dtype())
    attrs["kind"] = "runs"
    if rig_json is not None:  # the rig that tapped: for the simulator, its finger
        attrs["rig_json"] = rig_json
    exploration.write(
        out,
        attrs,
        groups,
        units={
            "runs/position": "mm",
            "runs/angle_dec_deg": "deg",
            "runs/angle_true_deg": "deg",
            "runs/position_dec_mm": "mm",
            "runs/position_true_mm": "mm",
            "runs/edge_points": "mm",
        },
    )
    summary: dict[str, Any] = {k: float(np.nanmean(getattr(m, k))) for k in exploration.METRICS}
    summary["lost"] = [LOST_REASONS[int(c)] for c in tr.lost]
    return ExploreResult(out, time.perf_counter() - t0, summary, tr)
