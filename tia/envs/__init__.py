"""Environments with uint8 (H, W, C) image observations and Box actions in [-1, 1].

``make_env(config, seed)`` builds the env a config names; every env is also registered with
Gymnasium (``tia/ManyWorld-v0``, ``tia/DMC-v0``).
"""

from __future__ import annotations

import gymnasium as gym

import dataclasses

from tia.config import DMCConfig, EnvConfig, ManyWorldConfig

gym.register(id="tia/ManyWorld-v0", entry_point="tia.envs.manyworld:ManyWorldEnv")
gym.register(id="tia/DMC-v0", entry_point="tia.envs.dmc:DMCEnv")


def make_env(config: EnvConfig, seed: int = 0) -> gym.Env:
    """The env a config describes. ``seed`` drives construction-time choices (which background videos,
    where playback starts); episodes are seeded at ``reset``."""
    kwargs = {k: v for k, v in dataclasses.asdict(config).items() if k != "name"}
    if isinstance(config, ManyWorldConfig):
        return gym.make("tia/ManyWorld-v0", **kwargs)
    if isinstance(config, DMCConfig):
        return gym.make("tia/DMC-v0", seed=seed, **kwargs)
    raise TypeError(f"no env for {config!r}")
