"""Atari 2600 games through ale-py's bundled ROMs, preprocessed as the original DreamerV2 code does
(``wrappers.Atari``; arXiv 2106.15612 section 5.3 for TIA's use of it):

* ALE with sticky actions (``repeat_action_probability`` 0.25) and the full action space (18);
* Gymnasium's ``AtariPreprocessing``: 1 to ``noop_max`` (30) random no-ops at reset, ``action_repeat``
  (4) frames per agent step with the last two max-pooled, an INTER_AREA resize to ``image_size``
  (64), grayscale (one channel); a lost life does not end the episode (``life_done`` false);
* one-hot actions (:class:`tia.envs.spaces.OneHot`);
* ``time_limit`` frames per episode (108,000 = 27,000 agent steps), then a truncation; the end of the
  game is a termination.

Observations are (size, size, 1) uint8 (3 channels with ``grayscale`` false); rewards are the raw
game scores (the learner, not the env, squashes its reward targets). Every random choice (no-ops,
sticky actions) comes from the ``reset`` seed, so an episode repeats with its seed.
"""

from __future__ import annotations

import functools
from typing import Any

import gymnasium as gym
import numpy as np

from tia.config import AtariConfig, ConfigError
from tia.envs import check_render_mode
from tia.envs.spaces import OneHot


@functools.cache
def games() -> tuple[str, ...]:
    """Every game ale-py ships a ROM for, by its snake-case id (``demon_attack``, ``robotank``...)."""
    from ale_py import roms

    return tuple(sorted(roms.get_all_rom_ids()))


def check_config(env: AtariConfig) -> None:
    """Fail early on a game without a ROM or settings the preprocessing cannot run."""
    if env.game not in games():
        raise ConfigError(f"unknown Atari game 'env.game={env.game}'; valid choices: {', '.join(games())}")
    for key in ("image_size", "action_repeat", "time_limit"):
        if getattr(env, key) < 1:
            raise ConfigError(f"'env.{key}' must be at least 1, got {getattr(env, key)}")
    if env.noop_max < 0:
        raise ConfigError(f"'env.noop_max' must be at least 0, got {env.noop_max}")
    if not 0 <= env.sticky_actions <= 1:
        raise ConfigError(f"'env.sticky_actions' must be a probability in [0, 1], got {env.sticky_actions}")


class AtariEnv(gym.Env):
    """One Atari game from pixels; see the module docstring."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 15}

    def __init__(self, game: str = "pong", image_size: int = 64, time_limit: int = 108_000, action_repeat: int = 4,
                 sticky_actions: float = 0.25, full_action_space: bool = True, noop_max: int = 30,
                 grayscale: bool = True, life_done: bool = False, render_mode: str | None = None):
        import ale_py
        from gymnasium.wrappers import AtariPreprocessing

        check_render_mode(render_mode, self.metadata)
        if game not in games():
            raise ValueError(f"unknown Atari game '{game}'; valid choices: {', '.join(games())}")
        self.render_mode = render_mode
        self.game, self.time_limit, self.action_repeat = game, time_limit, action_repeat
        ale_py.ALEInterface.setLoggerMode(ale_py.LoggerMode.Error)  # no banner per env
        base = ale_py.env.AtariEnv(game=game, obs_type="rgb", frameskip=1,
                                   repeat_action_probability=sticky_actions, full_action_space=full_action_space)
        self.env = AtariPreprocessing(base, noop_max=noop_max, frame_skip=action_repeat, screen_size=image_size,
                                      terminal_on_life_loss=life_done, grayscale_obs=grayscale,
                                      grayscale_newaxis=True)
        self.observation_space = self.env.observation_space  # (size, size, 1 or 3) uint8
        self.action_space = OneHot(base.action_space.n)
        self._frames = 0

    def render(self) -> np.ndarray:
        """The full-resolution colour screen (210, 160, 3), what render_mode="rgb_array" returns."""
        return self.env.unwrapped.ale.getScreenRGB()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        obs, _ = self.env.reset(seed=seed)
        self._frames = 0
        return obs, {"lives": self.env.unwrapped.ale.lives()}

    def step(self, action: np.ndarray):
        obs, reward, terminated, _, info = self.env.step(self.action_space.index(action))
        self._frames += self.action_repeat
        truncated = self._frames >= self.time_limit and not terminated
        return obs, float(reward), terminated, truncated, {"lives": info["lives"]}

    def provenance(self) -> dict[str, Any]:
        import ale_py

        return {"game": self.game, "ale_py": ale_py.__version__}

    def close(self) -> None:
        self.env.close()
