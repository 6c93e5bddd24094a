"""Environments with uint8 (H, W, C) image observations and float action vectors (A,): a Box in
[-1, 1] for the continuous-control envs, one-hot vectors (:class:`tia.envs.spaces.OneHot`) for Atari.

``make_env(config, seed)`` builds the env a config names; every env is also registered with
Gymnasium (``tia/ManyWorld-v0``, ``tia/DMC-v0``, ``tia/Atari-v0``) and passes
``gymnasium.utils.env_checker.check_env``:
``gym.make("tia/DMC-v0", task="walker_run", render_mode="rgb_array")`` works with Gymnasium's
wrappers (``RecordVideo``...). The time limit is the env's own (``time_limit`` env steps, i.e.
``time_limit / action_repeat`` agent steps, after which it truncates); ``make_env`` also sets it as
the spec's ``max_episode_steps``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium as gym

from tia.config import ENVS, EnvConfig

for _entry in ENVS.values():
    gym.register(id=_entry.gym_id, entry_point=_entry.entry_point)


def check_render_mode(render_mode: str | None, metadata: dict[str, Any]) -> None:
    if render_mode is not None and render_mode not in metadata["render_modes"]:
        raise ValueError(f"unknown render_mode {render_mode!r}; valid choices: {', '.join(metadata['render_modes'])}")


def make_env(config: EnvConfig, seed: int = 0) -> gym.Env:
    """The env a config describes. ``seed`` drives construction-time choices (which background videos,
    and in which order); episodes are seeded at ``reset``."""
    kwargs = {k: v for k, v in dataclasses.asdict(config).items() if k != "name"}
    agent_steps = math.ceil(config.time_limit / config.action_repeat)
    entry = ENVS[config.name]
    if entry.seeded:
        kwargs["seed"] = seed
    return gym.make(entry.gym_id, max_episode_steps=agent_steps, **kwargs)
