"""`tactcli/ContourFollow-v0`: contour following as a gymnasium environment.

The same simulated fingertip, outlines, perception layer (eqs. 2-9) and control layer
(eqs. 10-14) as `tactcli explore --live sim`, one contour an episode, driven step by
step by the engine's own functions, so a policy is judged on exactly the loop and the
metrics the paper's strategies are (docs/extending.md):

- action "decide" (the paper's choice of when to decide): Discrete(2). 0 taps again
  (with active repositioning, eqs. 8-9), 1 decides now on the current belief (eq. 7's
  test replaced by the policy), then moves d along the decided edge (eq. 10) and
  predicts the next prior (eq. 12). The tap cap (`max_taps`) decides regardless.
  `threshold_policy(theta)` is eq. 7 itself: with the default options an episode
  reproduces `explore --live sim --seed S` for that strategy, tap for tap.
- action "move": Box(2) in [-1, 1]. Every step taps once, decides on that tap, then
  moves `along * d` along the decided edge and `normal * reach` along its outward
  normal (reach: the sensing range, as eq. 9 bounds a repositioning move).

Observations: "belief" (default), Box(0, 1) of the decision belief's angle marginal
(n_angles), its position marginal (n_positions), taps so far / max_taps and 1 once
there is a forward-model prediction; or "taps", the last tap's raw readings, Box(0,
255, (n_samples, n_taxels)), zeros before the first tap of an episode.

Reward each step: the arc length gained round the outline (mm), less `tap_cost` per
tap made, less `offset_cost` times the fingertip's distance from the edge (mm) after
each exploratory move, less `lost_penalty` on leaving the edge. Terminated: the loop
closed or the contour was lost (further from the edge than the sensing range plus 3
mm, as explore's live runs). Truncated: `max_decisions` decisions (default three
perimeters' worth of steps). `info["metrics"]` at the end holds explore's metrics.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from tactcli import paper
from tactcli.explore import control, engine
from tactcli.explore.control import Strategy
from tactcli.explore.forward import ForwardModel
from tactcli.explore.metrics import contour_metrics
from tactcli.explore.run import (
    RUN_SEED_OFFSET,
    ExploreConfig,
    _params,
    _source,
    live_simulator,
    random_starts,
)
from tactcli.explore.sources import LiveSource
from tactcli.explore.trace import LOST_FAR, LOST_NONE, LOST_STEPS
from tactcli.formats import exploration
from tactcli.formats import model as model_file
from tactcli.perception import decision
from tactcli.perception.model import HistogramModel
from tactcli.robot.sim import SimRig
from tactcli.shapes.library import load_shape

METRICS = exploration.METRICS  # explore's metrics, one a contour


@dataclass(frozen=True)
class EnvConfig:
    """The environment's options; the loop's are explore's (ExploreConfig)."""

    model: Path | str | HistogramModel
    shape: str = "circle"
    strategy: Any = Strategy.none  # a built-in or a plug-in strategy object
    alpha: float = 0.0
    forward: Any = ForwardModel.fixed
    sim_profile: str | None = None  # default: the simulator the model was trained on
    passive: bool = False
    max_taps: int = paper.MAX_TAPS
    max_decisions: int | None = None
    d_mm: float = paper.STEP_MM
    fixation_mm: float = paper.FIXATION_MM
    observation: str = "belief"  # belief | taps
    action: str = "decide"  # decide | move
    tap_cost: float = 0.1
    offset_cost: float = 0.5
    lost_penalty: float = 20.0
    #: info["metrics"] with the Hausdorff distance too (shapely: ~30 ms an episode);
    #: `metrics()` always has it
    hausdorff_in_info: bool = False


class ContourFollowEnv(gym.Env[np.ndarray, Any]):
    """One contour an episode on the simulated fingertip (module docstring)."""

    metadata = {"render_modes": []}  # noqa: RUF012 (gymnasium's own attribute)

    def __init__(self, model: Path | str | HistogramModel, **options: Any) -> None:
        self.cfg = EnvConfig(model=model, **options)
        if self.cfg.observation not in ("belief", "taps"):
            raise ValueError("observation must be 'belief' or 'taps'")
        if self.cfg.action not in ("decide", "move"):
            raise ValueError("action must be 'decide' or 'move'")
        m = self.cfg.model
        self.model = m if isinstance(m, HistogramModel) else model_file.load(Path(m))
        self.outline = load_shape(self.cfg.shape)
        self._explore = ExploreConfig(
            model=Path(str(m)) if not isinstance(m, HistogramModel) else Path("model"),
            out=Path(""),
            live="sim",  # type: ignore[arg-type]
            shape=self.cfg.shape,
            strategy=self.cfg.strategy,
            alpha=self.cfg.alpha,
            threshold=0.0,  # the policy decides; eq. 7's threshold is threshold_policy's
            fixation_mm=self.cfg.fixation_mm,
            passive=self.cfg.passive,
            d_mm=self.cfg.d_mm,
            max_taps=self.cfg.max_taps,
            max_decisions=self.cfg.max_decisions,
            forward=self.cfg.forward,
            sim_profile=self.cfg.sim_profile,
        )
        a_n, p_n = self.model.n_angles, self.model.n_positions
        self.n_angles, self.n_positions = a_n, p_n
        if self.cfg.observation == "belief":
            self.observation_space: spaces.Box = spaces.Box(
                0.0, 1.0, (a_n + p_n + 2,), dtype=np.float32
            )
        else:
            self.observation_space = spaces.Box(
                0.0, 255.0, (self._n_samples(), self.model.n_taxels), dtype=np.float32
            )
        if self.cfg.action == "decide":
            self.action_space: spaces.Space[Any] = spaces.Discrete(2)
        else:
            self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self._src: LiveSource | None = None
        self.seed_value = 0

    def _n_samples(self) -> int:
        """Samples a tap of the simulated fingertip the episodes tap with."""
        return int(live_simulator(self._explore, self.model).n_samples)

    # -- the episode

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """A new contour: the start and the run's draws follow `seed` as explore's do."""
        super().reset(seed=seed)
        self.seed_value = int(seed) if seed is not None else int(self.np_random.integers(2**31))
        cfg = replace(self._explore, seed=self.seed_value)
        if self._src is None:
            src = _source(cfg, self.model, self.outline)
            assert isinstance(src, LiveSource)
        else:  # the same simulated fingertip, a new run: as explore's rig for this seed
            rig = self._src.rig
            assert isinstance(rig, SimRig)
            rig.rerun(self.seed_value + RUN_SEED_OFFSET)
            src = LiveSource(self.outline, rig, self.model, self.seed_value + RUN_SEED_OFFSET)
        self._src = src
        start = random_starts(self.outline, 1, self.seed_value, (0.0, 0.0))
        params = _params(
            cfg,
            self.model,
            self.outline,
            cfg.strategy,
            np.full(1, cfg.alpha),
            np.full(1, 0.0),
            not cfg.passive,
            record=False,
        )
        self._run = engine._Run(src, start, params, np.arange(1))
        self._k = 0
        self._progress = 0.0
        self._taps_last = np.zeros(self.observation_space.shape, dtype=np.float32)
        self._begin_decision()
        return self._obs(), {"seed": self.seed_value}

    def _begin_decision(self) -> None:
        """A new decision from the strategy's prior; tap at once unless the prior itself
        may be decided on (eq. 11's prior, alpha > 0, once there is a prediction)."""
        run = self._run
        self._d = engine._Decision(run, np.arange(1))
        self._t = 0
        self._prior: tuple[np.ndarray, np.ndarray] | None = None
        self._o: engine.Observed | None = None
        if self.cfg.action == "decide" and run.strategy.decides_on_prior:
            ab, pb, may = engine._prior_belief(run, self._d)
            if may[0]:
                self._prior = (ab, pb)
                return
        self._tap()

    def _tap(self) -> None:
        self._t += 1
        self._o = engine._observe(self._run, self._d, self._k, self._t)
        if self.cfg.observation == "taps" and self._src is not None:
            taps = self._src.last_taps
            assert taps is not None
            self._taps_last = np.asarray(taps[0], dtype=np.float32)

    def _obs(self) -> np.ndarray:
        if self.cfg.observation == "taps":
            return np.array(self._taps_last, dtype=np.float32)
        if self._o is not None:
            ab, pb = self._o.angle[0], self._o.position[0]
        elif self._prior is not None:
            ab, pb = self._prior[0][0], self._prior[1][0]
        else:  # the episode has ended
            ab, pb = np.zeros(self.n_angles), np.zeros(self.n_positions)
        extra = [self._t / self.cfg.max_taps, float(self._run.has_fwd[0])]
        return np.asarray(np.clip(np.concatenate([ab, pb, extra]), 0.0, 1.0), dtype=np.float32)

    def belief(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The decision belief's angle and position marginals now (None at an end)."""
        if self._o is not None:
            return self._o.angle[0], self._o.position[0]
        if self._prior is not None:
            return self._prior[0][0], self._prior[1][0]
        return None

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        run, tr = self._run, self._run.tr
        reward = 0.0
        if self.cfg.action == "move":
            assert self._o is not None
            engine._resolve(run, self._d, self._k, self._t, self._o, np.array([True]))
            a = np.clip(np.asarray(action, dtype=np.float64).reshape(2), -1.0, 1.0)
            w = tr.angle_dec[:1, self._k]
            move = control.exploratory_move(w, self.cfg.d_mm * a[0]) + control.normal_move(
                w, np.array([a[1] * run.reach])
            )
            return self._finish_decision(move, reward)
        decide = bool(np.asarray(action).reshape(-1)[0]) if np.ndim(action) else bool(action)
        if self._prior is not None:  # the prior's turn
            ab, pb = self._prior
            self._prior = None
            if decide:
                engine._decide_on_prior(run, self._d, self._k, np.array([True]), ab, pb)
                return self._finish_decision(None, reward)
            self._tap()
            return self._obs(), reward - self.cfg.tap_cost, False, False, {}
        assert self._o is not None
        cross = np.array([decide or self._t == self.cfg.max_taps])
        engine._resolve(run, self._d, self._k, self._t, self._o, cross)
        if cross[0]:
            return self._finish_decision(None, reward)
        self._tap()
        return self._obs(), reward - self.cfg.tap_cost, False, False, {}

    def _finish_decision(
        self, move: np.ndarray | None, reward: float
    ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Eq. 10's move (or the policy's), eq. 12's prediction, progress; then the next
        decision or the episode's end."""
        run, tr, k = self._run, self._run.tr, self._k
        running = np.arange(1)
        if move is None:
            move = control.exploratory_move(tr.angle_dec[running, k], run.params.d_mm)
        engine._predict(run, self._d, k, move)
        still = engine._advance(run, running, k, move)
        reward += float(tr.progress_mm[0] - self._progress)
        self._progress = float(tr.progress_mm[0])
        reward -= self.cfg.offset_cost * float(abs(run.source.outline.signed_distance(run.pos)[0]))
        self._k += 1
        terminated = still.size == 0
        truncated = not terminated and self._k >= run.params.max_decisions
        if terminated and tr.lost[0] == LOST_FAR:
            reward -= self.cfg.lost_penalty
        info: dict[str, Any] = {"decisions": self._k}
        if terminated or truncated:
            if truncated:
                tr.lost[0] = LOST_STEPS
            self._o, self._prior = None, None
            info["metrics"] = self.metrics(fidelity=self.cfg.hausdorff_in_info)
            info["closed"] = bool(tr.closed[0])
            info["lost"] = int(tr.lost[0]) != LOST_NONE
        else:
            self._begin_decision()
            if self._o is not None:
                reward -= self.cfg.tap_cost  # the next decision's first tap
        return self._obs(), reward, terminated, truncated, info

    def metrics(self, fidelity: bool = True) -> dict[str, float]:
        """explore's metrics for this episode's contour so far (`fidelity`: with the
        Hausdorff distance, else NaN)."""
        m = contour_metrics(self._run.tr, self.outline, self.model.class_position_mm, fidelity)
        return {k: float(getattr(m, k)[0]) for k in METRICS}

    def close(self) -> None:
        if self._src is not None:
            self._src.close()
            self._src = None


def threshold_policy(threshold: float = paper.THRESHOLD) -> Any:
    """Eq. 7 as a policy for action "decide": decide once the belief's largest angle
    marginal exceeds `threshold`. With it an episode is `explore --live sim`'s run."""

    def act(env: gym.Env[np.ndarray, Any]) -> int:
        core = env.unwrapped
        assert isinstance(core, ContourFollowEnv)
        b = core.belief()
        if b is None:
            return 1
        return int(bool(decision.crossed(b[0][None], np.array([threshold]))[0]))

    return act


def run_episode(env: gym.Env[np.ndarray, Any], policy: Any, seed: int) -> dict[str, float]:
    """One episode under `policy(env) -> action`: explore's metrics and the return."""
    core = env.unwrapped
    assert isinstance(core, ContourFollowEnv)
    env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        _, r, term, trunc, _ = env.step(policy(env))
        total += float(r)
        done = term or trunc
    full = core.metrics()  # with the Hausdorff distance
    return {**full, "return": total, "steps": float(core._run.tr.taps.sum())}
