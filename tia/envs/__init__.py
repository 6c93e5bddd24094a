"""Environments with uint8 (H, W, C) image observations and Box actions in [-1, 1].

``make_env(config)`` builds the env a config names; every env is also registered with Gymnasium
(``tia/ManyWorld-v0``).
"""

from __future__ import annotations

import gymnasium as gym

from tia.config import EnvConfig, ManyWorldConfig

gym.register(id="tia/ManyWorld-v0", entry_point="tia.envs.manyworld:ManyWorldEnv")


def make_env(config: EnvConfig) -> gym.Env:
    if isinstance(config, ManyWorldConfig):
        return gym.make("tia/ManyWorld-v0", distractors=config.distractors, image_size=config.image_size,
                        time_limit=config.time_limit, action_repeat=config.action_repeat)
    raise TypeError(f"no env for {config!r}")
