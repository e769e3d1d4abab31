"""Train a stable-baselines3 PPO agent on tactcli/ContourFollow-v0 and compare its
learning curve with the paper's strategies (eq. 7's threshold) on the same metric.

    pip install 'tactcli[rl]'
    python examples/rl/train_ppo.py --model data/model.h5 --timesteps 40000 --out reports/rl

The agent chooses, tap by tap, whether to decide (action "decide", belief
observations): the paper's decision-time choice, learnt instead of thresholded. Every
`--eval-every` steps it is evaluated deterministically on the same seeds as the
reference policies (weighted prior, alpha 0.7, at thresholds 0.5 and 0.9), and
curve.json and curve.png are written to --out. docs/extending.md shows the curve.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import tactcli.envs as envs

METRICS = ("return", "angle_error_deg", "taps_per_decision", "closed")


def evaluate(env: envs.ContourFollowEnv, policy, seeds: list[int]) -> dict[str, float]:
    rows = [envs.run_episode(env, policy, seed=s) for s in seeds]
    return {k: float(np.mean([r[k] for r in rows])) for k in METRICS}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, required=True, help="model file from tactcli train")
    ap.add_argument("--out", type=Path, required=True, help="folder for curve.json, curve.png")
    ap.add_argument("--timesteps", type=int, default=40_000)
    ap.add_argument("--eval-every", type=int, default=4_000)
    ap.add_argument("--eval-episodes", type=int, default=8)
    ap.add_argument("--shape", default="circle")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()

    from stable_baselines3 import PPO

    opts = dict(shape=a.shape, strategy="weighted-prior", alpha=0.7)
    train_env = envs.ContourFollowEnv(a.model, **opts)
    eval_env = envs.ContourFollowEnv(a.model, **opts)
    seeds = list(range(10_000, 10_000 + a.eval_episodes))  # never trained on
    reference = {
        f"threshold {th:g}": evaluate(eval_env, envs.threshold_policy(th), seeds)
        for th in (0.5, 0.9)
    }
    agent = PPO(
        "MlpPolicy", train_env, n_steps=min(1024, a.eval_every), batch_size=64,
        seed=a.seed, verbose=0, device="cpu",
    )  # fmt: skip

    def act(env: envs.ContourFollowEnv) -> int:
        obs = env._obs()
        action, _ = agent.predict(obs, deterministic=True)
        return int(action)

    curve = [{"timesteps": 0, **evaluate(eval_env, act, seeds)}]
    t0 = time.perf_counter()
    done = 0
    while done < a.timesteps:
        step = min(a.eval_every, a.timesteps - done)
        agent.learn(total_timesteps=step, reset_num_timesteps=False)
        done += step
        curve.append({"timesteps": done, **evaluate(eval_env, act, seeds)})
        print(f"{done} steps: " + ", ".join(f"{k} {curve[-1][k]:.3g}" for k in METRICS), flush=True)
    a.out.mkdir(parents=True, exist_ok=True)
    result = {
        "options": {**opts, "timesteps": a.timesteps, "eval_episodes": a.eval_episodes,
                    "model": str(a.model), "seed": a.seed},
        "train_seconds": time.perf_counter() - t0,
        "curve": curve,
        "reference": reference,
    }  # fmt: skip
    (a.out / "curve.json").write_text(json.dumps(result, indent=1))
    plot(result, a.out / "curve.png")
    print(f"wrote {a.out / 'curve.json'} and {a.out / 'curve.png'}")


def plot(result: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), constrained_layout=True)
    steps = [c["timesteps"] for c in result["curve"]]
    for ax, key, label in zip(
        axes,
        ("return", "angle_error_deg", "taps_per_decision"),
        ("episode return", "angle error (deg)", "taps per decision"),
        strict=True,
    ):
        ax.plot(steps, [c[key] for c in result["curve"]], "o-", color="k", label="PPO agent")
        for (name, ref), colour in zip(result["reference"].items(), ("C0", "C3"), strict=False):
            ax.axhline(ref[key], color=colour, ls="--", label=f"weighted prior α 0.7, {name}")
        ax.set_xlabel("training steps (taps and decisions on the prior)")
        ax.set_title(label)
    axes[0].legend(fontsize=8)
    n = result["options"]["eval_episodes"]
    fig.suptitle(
        f"PPO on tactcli/ContourFollow-v0 ({result['options']['shape']}, decide action), "
        f"mean over {n} held-out seeds, against the paper's threshold policies"
    )
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main()
