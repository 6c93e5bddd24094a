import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from tia.config import compose, env_from_dict
from tia.envs import make_env

DMC_VARIANTS = [{"background": "none"}, {"background": "noise"}, {"background": "video"},
                {"background": "video", "video_mode": "episode"}]


def checked(env_id: str, **kwargs) -> list[str]:
    """Gymnasium's own checker on a registered env; returns its warnings (it raises on errors)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gym.make(env_id, render_mode="rgb_array", **kwargs)
        check_env(env.unwrapped)
        env.close()
    return [str(w.message) for w in caught if "settotalmass" not in str(w.message)]


def test_manyworld_passes_the_gymnasium_checker():
    assert checked("tia/ManyWorld-v0", distractors=2) == []


@pytest.mark.parametrize("variant", DMC_VARIANTS, ids=lambda v: "-".join(v.values()))
def test_dmc_passes_the_gymnasium_checker_with_every_background(variant):
    assert checked("tia/DMC-v0", task="walker_run", time_limit=20, **variant) == []


def test_atari_passes_the_gymnasium_checker():
    assert checked("tia/Atari-v0", game="demon_attack", time_limit=400) == []


def test_the_original_continuous_background_stream_is_an_option_and_fails_the_seed_check():
    with pytest.raises(AssertionError, match=r"reset\(seed=123\)` is non-deterministic"):
        checked("tia/DMC-v0", background="noise", background_stream="continuous")


@pytest.mark.parametrize("preset", ["manyworld", "dmc"])
def test_make_env_sets_the_time_limit_and_renders_the_observation(preset):
    config = env_from_dict({**compose([f"env={preset}"])["env"], "time_limit": 20})
    env = make_env(config)
    assert env.spec.max_episode_steps == math.ceil(config.time_limit / config.action_repeat) == 10
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(env.render(), obs)  # no background by default: the same image again
    steps, done = 0, False
    while not done:
        obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
        steps, done = steps + 1, terminated or truncated
    assert steps == 10
    with pytest.raises(ValueError, match="unknown render_mode 'ansi'; valid choices: rgb_array"):
        type(env.unwrapped)(render_mode="ansi")
