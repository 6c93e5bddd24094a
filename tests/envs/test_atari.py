import numpy as np
import pytest

from tia.config import ConfigError, env_from_dict, env_preset
from tia.envs import make_env
from tia.envs.atari import games
from tia.envs.policies import RandomPolicy
from tia.envs.spaces import OneHot
from tia.rollout import run_episode


def atari(**overrides):
    return make_env(env_from_dict({**env_preset("atari"), **overrides}))


def test_the_preset_is_the_original_preprocessing():
    env = atari(game="demon_attack")
    assert env.observation_space.shape == (64, 64, 1) and env.observation_space.dtype == np.uint8
    assert env.action_space == OneHot(18) and env.action_space.n == 18  # the full action space
    assert env.spec.max_episode_steps == 27_000  # 108,000 frames at 4 frames per agent step
    obs, info = env.reset(seed=0)
    assert obs.shape == (64, 64, 1) and info["lives"] == 4
    assert env.render().shape == (210, 160, 3)  # the colour screen, for videos


def test_an_episode_repeats_with_its_seed_and_the_random_policy_acts_in_one_hot():
    env = atari(game="demon_attack", time_limit=800)
    first, again, other = (run_episode(env, RandomPolicy(), seed) for seed in (3, 3, 4))
    for key in ("obs", "action", "reward"):
        np.testing.assert_array_equal(first[key], again[key])
    assert not np.array_equal(first["obs"], other["obs"])
    actions = first["action"][1:]
    assert np.all(actions.sum(1) == 1) and set(np.unique(actions)) == {0.0, 1.0}
    assert len(first["reward"]) == 201  # the reset observation and 800 / 4 agent steps


def test_the_time_limit_truncates_and_the_end_of_the_game_terminates():
    env = atari(game="demon_attack", time_limit=40)
    env.reset(seed=0)
    ends = [env.step(env.action_space.sample())[2:4] for _ in range(10)]
    assert ends[:-1] == [(False, False)] * 9 and ends[-1] == (False, True)
    env = atari(game="demon_attack", time_limit=100_000)
    env.reset(seed=0)
    env.action_space.seed(0)
    terminated = truncated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
    assert terminated and not truncated and info["lives"] == 0


@pytest.mark.parametrize("life_done", [False, True])
def test_a_lost_life_ends_the_episode_only_when_asked(life_done):
    env = atari(game="breakout", life_done=life_done)
    _, info = env.reset(seed=0)
    env.action_space.seed(0)
    lives = info["lives"]
    while True:
        _, _, terminated, _, info = env.step(env.action_space.sample())
        if info["lives"] < lives:
            break
        assert not terminated
    assert terminated == life_done and info["lives"] == lives - 1


def test_sticky_actions_come_from_the_reset_seed():
    def frames(seed: int, sticky: float) -> np.ndarray:
        env = atari(game="demon_attack", sticky_actions=sticky, noop_max=0)
        obs = [env.reset(seed=seed)[0]]
        rng = np.random.default_rng(0)  # the same action sequence for every seed
        for _ in range(60):
            obs.append(env.step(env.action_space.one_hot(int(rng.integers(18))))[0])
        return np.stack(obs)

    np.testing.assert_array_equal(frames(0, 0.0), frames(1, 0.0))  # nothing random is left
    assert not np.array_equal(frames(0, 0.25), frames(1, 0.25))


def test_an_action_that_is_not_one_hot_is_refused():
    env = atari(game="pong")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="not a one-hot action of 18"):
        env.step(np.full(18, 1 / 18, np.float32))


def test_an_unknown_game_fails_with_the_valid_ones():
    assert {"demon_attack", "robotank", "yars_revenge", "pong"} <= set(games())
    with pytest.raises(ConfigError, match=r"unknown Atari game 'env.game=space_wars'; valid choices: .*demon_attack"):
        atari(game="space_wars")
    with pytest.raises(ConfigError, match="'env.sticky_actions' must be a probability"):
        atari(sticky_actions=1.5)
