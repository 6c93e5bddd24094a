import typing

import gymnasium as gym
import numpy as np
import pytest

from tia.config import DistractorColour, ManyWorldConfig
from tia.envs import make_env
from tia.envs.manyworld import PALETTE, ManyWorldEnv
from tia.envs.policies import RandomPolicy, ServoPolicy
from tia.rollout import episode_return, run_episode


def rollout_frames(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    frames, positions = [obs], [env.block_positions()]
    for action in actions:
        obs, *_ = env.step(action)
        frames.append(obs)
        positions.append(env.block_positions())
    return np.stack(frames), np.stack(positions)


def test_observation_contract():
    env = make_env(ManyWorldConfig(distractors=2, image_size=32, time_limit=250, action_repeat=2, goal_range=0.2))
    obs, info = env.reset(seed=0)
    assert obs.shape == (32, 32, 3) and obs.dtype == np.uint8
    assert env.observation_space.contains(obs)
    assert env.action_space.shape == (2,)
    assert "distance" in info


def test_registered_with_gymnasium():
    env = gym.make("tia/ManyWorld-v0", distractors=1)
    obs, _ = env.reset(seed=1)
    assert obs.shape == (32, 32, 3)


def test_same_seed_same_frames_different_seed_different_frames():
    actions = np.random.default_rng(0).uniform(-1, 1, (20, 2))
    a, _ = rollout_frames(ManyWorldEnv(distractors=3), 7, actions)
    b, _ = rollout_frames(ManyWorldEnv(distractors=3), 7, actions)
    c, _ = rollout_frames(ManyWorldEnv(distractors=3), 8, actions)
    d, _ = rollout_frames(ManyWorldEnv(goal_range=0.2), 1, actions[:1])
    e, _ = rollout_frames(ManyWorldEnv(goal_range=0.2), 2, actions[:1])
    assert not np.array_equal(d[0], e[0])
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a[0], c[0])


def test_distractor_motion_is_independent_of_the_action():
    rng = np.random.default_rng(0)
    _, moved = rollout_frames(ManyWorldEnv(distractors=3), 3, rng.uniform(-1, 1, (40, 2)))
    _, still = rollout_frames(ManyWorldEnv(distractors=3), 3, np.zeros((40, 2)))
    assert not np.allclose(moved[:, 0], still[:, 0])  # the target block follows the action
    np.testing.assert_allclose(moved[:, 1:], still[:, 1:])  # the distractors do not
    assert np.abs(np.diff(still[:, 1:], axis=0)).sum() > 0.1  # and they do move


def test_episode_length_and_reward_range():
    env = ManyWorldEnv(distractors=1, time_limit=30, action_repeat=1)
    episode = run_episode(env, RandomPolicy(), seed=0)
    assert len(episode["reward"]) == 31
    assert np.all(episode["reward"][1:] > 0) and np.all(episode["reward"] <= 1)


def test_action_repeat_sums_rewards_over_env_steps():
    env = ManyWorldEnv(time_limit=40, action_repeat=4, goal_range=0.2)
    episode = run_episode(env, ServoPolicy(), seed=0)
    assert len(episode["reward"]) == 11  # 40 env steps = 10 decisions
    assert episode["reward"].max() > 1.0


def test_servo_policy_scores_far_above_random():
    env = ManyWorldEnv(distractors=2)
    servo = [episode_return(run_episode(env, ServoPolicy(), seed=s)) for s in range(3)]
    random = [episode_return(run_episode(env, RandomPolicy(), seed=s)) for s in range(3)]
    assert min(servo) > 220
    assert max(random) < 150
    assert np.mean(servo) > 2 * np.mean(random)


def test_distractor_colours_recolour_the_blocks_and_change_nothing_else():
    assert tuple(PALETTE) == typing.get_args(DistractorColour)  # every colour a config may name can be drawn
    actions = np.random.default_rng(0).uniform(-1, 1, (30, 2))
    purple, moves = rollout_frames(ManyWorldEnv(distractors=3), 5, actions)
    black, same_moves = rollout_frames(ManyWorldEnv(distractors=3, distractor_colours=["yellow", "green", "black"]),
                                       5, actions)
    np.testing.assert_array_equal(moves, same_moves)
    changed = np.any(purple != black, axis=-1)  # (T, H, W): the pixels of the third block
    assert changed.any(axis=(1, 2)).mean() > 0.5
    # Drawn black (tinted under the translucent goal) where the default draws purple, blue-heavy.
    assert np.all(black[changed].sum(-1, dtype=int) < purple[changed].sum(-1, dtype=int))
    assert np.median(black[changed].max(-1)) < 40 and np.median(purple[changed][:, 2]) > 150


def test_invalid_distractor_count():
    with pytest.raises(ValueError, match="distractors must be in 0..3"):
        ManyWorldEnv(distractors=4)
    with pytest.raises(ValueError, match="need a colour per distractor from yellow, green, purple, black"):
        ManyWorldEnv(distractors=2, distractor_colours=["green", "white"])


def test_goal_is_centred_by_default_and_drawn_with_a_goal_range():
    env = ManyWorldEnv()
    env.reset(seed=3)
    assert np.allclose(env.target_state()["goal"], 0)
    env = ManyWorldEnv(goal_range=0.2)
    goals = []
    for seed in range(5):
        env.reset(seed=seed)
        goals.append(env.target_state()["goal"])
    goals = np.array(goals)
    assert np.abs(goals).max() <= 0.2 and np.ptp(goals, axis=0).min() > 0.05
