"""Running episodes: the one loop behind collection, in-training evaluation and ``tia.evaluate``."""

from __future__ import annotations

from typing import Callable

import gymnasium as gym
import numpy as np

from tia.agents.agent import Agent
from tia.envs.policies import Policy

#: Independent seed streams: four derived from a run's seed, one from an evaluation's episode seed.
TRAIN_EPISODES, EVAL_EPISODES, MEDIA_BATCHES, REPLAY_SAMPLING, EVALUATION_EPISODES = 0, 1, 2, 3, 4


def derive_seed(seed: int, stream: int, *index: int) -> int:
    """A 32-bit seed for (run seed, stream, index...): reproducible and independent across streams."""
    return int(np.random.SeedSequence([seed, stream, *index]).generate_state(1)[0])


class AgentPolicy:
    """The agent as a :class:`~tia.envs.policies.Policy`: exploring (collection) or its mode (evaluation)."""

    def __init__(self, agent: Agent, explore: bool):
        self.agent, self.explore = agent, explore
        self.state = None

    def reset(self, env: gym.Env, seed: int) -> None:
        self.state = self.agent.initial_policy_state()

    def act(self, obs: np.ndarray) -> np.ndarray:
        action, self.state = self.agent.act(obs, self.state, self.explore)
        return action


def run_episode(env: gym.Env, policy: Policy, seed: int,
                after_step: Callable[[], None] | None = None) -> dict[str, np.ndarray]:
    """One episode; returns it in replay layout (see :mod:`tia.replay`): obs (L+1, H, W, C) uint8,
    action (L+1, A), reward (L+1,) and discount (L+1,) float32, entry 0 being the reset observation."""
    obs, _ = env.reset(seed=seed)
    policy.reset(env, seed)
    action_dim = env.action_space.shape[0]
    observations, actions, rewards, discounts = [obs], [np.zeros(action_dim, np.float32)], [0.0], [1.0]
    done = False
    while not done:
        action = np.asarray(policy.act(obs), dtype=np.float32)
        obs, reward, terminated, truncated, _ = env.step(action)
        observations.append(obs)
        actions.append(action)
        rewards.append(reward)
        discounts.append(0.0 if terminated else 1.0)  # a time limit (truncation) does not end the future
        done = terminated or truncated
        if after_step is not None:
            after_step()
    return {"obs": np.stack(observations), "action": np.stack(actions),
            "reward": np.asarray(rewards, dtype=np.float32), "discount": np.asarray(discounts, dtype=np.float32)}


def episode_return(episode: dict[str, np.ndarray]) -> float:
    return float(episode["reward"].sum())
