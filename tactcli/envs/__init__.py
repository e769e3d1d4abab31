"""Gymnasium environments on tactcli's simulator: `import tactcli.envs` registers them.

    import gymnasium as gym
    import tactcli.envs
    env = gym.make("tactcli/ContourFollow-v0", model="data/model.h5")

Needs the optional extra: pip install 'tactcli[rl]' (docs/extending.md).
"""

from __future__ import annotations

import gymnasium as gym

from tactcli.envs.contour import ContourFollowEnv, EnvConfig, run_episode, threshold_policy

ENV_ID = "tactcli/ContourFollow-v0"

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="tactcli.envs.contour:ContourFollowEnv")

__all__ = ["ENV_ID", "ContourFollowEnv", "EnvConfig", "run_episode", "threshold_policy"]
