"""tactcli/ContourFollow-v0: gymnasium's checker, seeding, and the paper's strategies as
reference policies that give exactly `explore --live sim`'s metrics."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

gym = pytest.importorskip("gymnasium")  # the optional extra: pip install 'tactcli[rl]'

import tactcli.envs as envs  # noqa: E402
from tactcli.cli import app  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    ("action", "observation"), [("decide", "belief"), ("decide", "taps"), ("move", "belief")]
)
def test_the_environment_passes_gymnasiums_checker(
    small_data: dict[str, Path], action: str, observation: str
) -> None:
    from gymnasium.utils.env_checker import check_env

    env = gym.make(envs.ENV_ID, model=small_data["model"], action=action, observation=observation)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=4)
    assert env.observation_space.contains(obs) and info["seed"] == 4
    env.close()


def _trajectory(env: envs.ContourFollowEnv, seed: int, steps: int) -> list[tuple]:
    obs, _ = env.reset(seed=seed)
    out = [tuple(obs.round(6))]
    rng = np.random.default_rng(0)
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(int(rng.integers(2)))
        out.append((tuple(obs.round(6)), r, term, trunc))
        if term or trunc:
            break
    return out


def test_seeding_is_deterministic(small_data: dict[str, Path]) -> None:
    env = envs.ContourFollowEnv(small_data["model"], strategy="weighted-posterior", alpha=0.5)
    a = _trajectory(env, 7, 60)
    _trajectory(env, 8, 30)  # another episode between does not leak into the next
    b = _trajectory(env, 7, 60)
    assert a == b
    assert a != _trajectory(env, 9, 60)


@pytest.mark.parametrize(
    ("strategy", "alpha", "shape", "seed"),
    [
        ("none", 0.0, "circle", 2),
        ("weighted-prior", 0.7, "circle-2cm", 5),
        ("weighted-posterior", 0.7, "circle", 1),
        ("weighted-prior", 1.0, "square", 3),
    ],
)
def test_the_paper_strategies_as_policies_equal_explore_live_sim(
    small_data: dict[str, Path], tmp_path: Path, strategy: str, alpha: float, shape: str, seed: int
) -> None:
    out = tmp_path / "live.h5"
    res = CliRunner().invoke(
        app,
        ["explore", "--model", str(small_data["model"]), "--live", "sim", "--shape", shape,
         "--strategy", strategy, "--alpha", str(alpha), "--threshold", "0.85",
         "--seed", str(seed), "--out", str(out)],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    with h5py.File(out) as f:
        want = {k: float(f["metrics"][k][0]) for k in f["metrics"]}
    env = envs.ContourFollowEnv(small_data["model"], shape=shape, strategy=strategy, alpha=alpha)
    got = envs.run_episode(env, envs.threshold_policy(0.85), seed=seed)
    for k, v in want.items():
        assert got[k] == v or (np.isnan(got[k]) and np.isnan(v)), (k, got[k], v)


def test_the_move_action_follows_the_edge_it_is_told_to(small_data: dict[str, Path]) -> None:
    """Full steps along the decided edge, no normal correction, on the ideal finger:
    progress grows with the steps, and a normal push leaves the edge."""
    env = envs.ContourFollowEnv(
        small_data["model"], action="move", sim_profile="ideal", shape="circle", lost_penalty=5.0
    )
    env.reset(seed=0)
    total = 0.0
    for _ in range(20):
        _, r, term, trunc, _ = env.step(np.array([1.0, 0.0], dtype=np.float32))
        total += r
        assert not (term or trunc)
    assert env.unwrapped._run.tr.progress_mm[0] > 20.0
    assert env.observation_space.contains(env._obs())
    for _ in range(50):
        _, r, term, trunc, info = env.step(np.array([0.0, 1.0], dtype=np.float32))
        if term:
            break
    assert term and info["lost"] and not info["closed"]


def test_the_rl_example_trains_a_few_hundred_steps(
    small_data: dict[str, Path], tmp_path: Path
) -> None:
    pytest.importorskip("stable_baselines3")
    p = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "rl" / "train_ppo.py"), "--model",
         str(small_data["model"]), "--timesteps", "256", "--eval-every", "128",
         "--eval-episodes", "1", "--shape", "circle-2cm", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr[-3000:]
    result = json.loads((tmp_path / "curve.json").read_text())
    assert [c["timesteps"] for c in result["curve"]] == [0, 128, 256]
    assert set(result["reference"]) == {"threshold 0.5", "threshold 0.9"}
    assert (tmp_path / "curve.png").stat().st_size > 10_000


def test_a_plugin_strategy_drives_the_environment_as_it_drives_explore(
    small_data: dict[str, Path], tmp_path: Path
) -> None:
    """A strategy object (docs/extending.md's protocol) in the environment: eq. 7's policy
    gives what `explore --live sim` gives with the same object."""
    from tactcli.explore.run import ExploreConfig
    from tactcli.explore.run import run as explore
    from tactcli.explore.strategies import WeightedPrior

    class Halved(WeightedPrior):
        name = "halved-prior"

        def prior(self, p_fwd, has_fwd, alpha, flat):  # type: ignore[no-untyped-def]
            return super().prior(p_fwd, has_fwd, 0.5 * alpha, flat)

    cfg = ExploreConfig(model=small_data["model"], out=tmp_path / "h.h5", live="sim",  # type: ignore[arg-type]
                        strategy=Halved(), alpha=0.8, threshold=0.85, seed=6)  # fmt: skip
    want = explore(cfg).summary
    env = envs.ContourFollowEnv(small_data["model"], strategy=Halved(), alpha=0.8)
    got = envs.run_episode(env, envs.threshold_policy(0.85), seed=6)
    for k in ("angle_error_deg", "position_error_mm", "taps_per_decision", "closed"):
        assert got[k] == want[k], k
