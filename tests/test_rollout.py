"""The episode loop and the seed streams every run and evaluation draws from."""

import numpy as np

from tia.envs.manyworld import ManyWorldEnv
from tia.envs.policies import RandomPolicy
from tia.rollout import (EVAL_EPISODES, EVALUATION_EPISODES, MEDIA_BATCHES, REPLAY_SAMPLING, TRAIN_EPISODES,
                         derive_seed, episode_return, run_episode)


def test_seed_streams_are_stable_and_independent():
    streams = (TRAIN_EPISODES, EVAL_EPISODES, MEDIA_BATCHES, REPLAY_SAMPLING, EVALUATION_EPISODES)
    assert len(set(streams)) == len(streams)
    seeds = {derive_seed(seed, stream, index) for seed in (0, 1) for stream in streams for index in range(3)}
    assert len(seeds) == 2 * len(streams) * 3  # no two (seed, stream, index) share a seed
    assert derive_seed(0, TRAIN_EPISODES, 2) == derive_seed(0, TRAIN_EPISODES, 2)
    assert all(0 <= s < 2**32 for s in seeds)


def test_an_episode_is_stored_in_replay_layout_and_repeats_with_its_seed():
    env = ManyWorldEnv(distractors=1, time_limit=20, action_repeat=2)
    steps = []
    episode = run_episode(env, RandomPolicy(), seed=5, after_step=lambda: steps.append(1))
    length = 10  # 20 env steps, 2 per agent step
    assert episode["obs"].shape == (length + 1, 32, 32, 3) and episode["obs"].dtype == np.uint8
    assert episode["action"].shape == (length + 1, 2) and not episode["action"][0].any()  # none led into o_0
    assert episode["reward"].shape == (length + 1,) and episode["reward"][0] == 0 and len(steps) == length
    np.testing.assert_array_equal(episode["discount"], np.ones(length + 1))  # a time limit is no terminal
    again = run_episode(env, RandomPolicy(), seed=5)
    other = run_episode(env, RandomPolicy(), seed=6)
    assert all(np.array_equal(episode[k], again[k]) for k in episode)
    assert not np.array_equal(episode["action"], other["action"])
    assert episode_return(episode) == float(episode["reward"].sum())


def test_a_terminal_step_stores_discount_zero():
    from tia.config import env_from_dict, env_preset
    from tia.envs import make_env

    env = make_env(env_from_dict({**env_preset("atari"), "game": "demon_attack"}))
    episode = run_episode(env, RandomPolicy(), seed=0)  # random play loses every life well within the limit
    assert len(episode["reward"]) < env.spec.max_episode_steps
    np.testing.assert_array_equal(episode["discount"], np.r_[np.ones(len(episode["reward"]) - 1), 0.0])
