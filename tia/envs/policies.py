"""Scripted reference policies, so that every table can show the scale between chance and competence."""

from __future__ import annotations

from typing import ClassVar, Protocol

import gymnasium as gym
import numpy as np

from tia.envs.spaces import OneHot


class Policy(Protocol):
    """What :func:`tia.rollout.run_episode` drives: reset at episode start, then one action per step."""

    def reset(self, env: gym.Env, seed: int) -> None: ...

    def act(self, obs: np.ndarray) -> np.ndarray: ...


class RandomPolicy:
    """Uniform random actions over the action box (a uniform one-hot for discrete actions, as the
    original's prefill), seeded per episode."""

    label: ClassVar[str] = "Random policy"  # its name in tables and figures

    def __init__(self) -> None:
        self._space: gym.spaces.Box | None = None
        self._rng = np.random.default_rng(0)

    def reset(self, env: gym.Env, seed: int) -> None:
        self._space = env.action_space
        self._rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray) -> np.ndarray:
        assert self._space is not None, "reset() first"
        if isinstance(self._space, OneHot):
            return self._space.one_hot(int(self._rng.integers(self._space.n)))
        low, high = self._space.low, self._space.high
        return self._rng.uniform(low, high).astype(np.float32)


class ServoPolicy:
    """ManyWorld only: drives the target block straight at the goal from the true state (not pixels).

    Full command while farther than ``gain_distance`` from the goal, proportional inside it; with the
    env's velocity-like dynamics this stops on the goal without overshoot.
    """

    label: ClassVar[str] = "Servo policy"  # its name in tables and figures

    def __init__(self, gain_distance: float = 0.05) -> None:
        self.gain_distance = gain_distance
        self._env: gym.Env | None = None

    def reset(self, env: gym.Env, seed: int) -> None:
        if not hasattr(env.unwrapped, "target_state"):
            raise ValueError(f"the servo policy needs ManyWorld's true state; {env.unwrapped!r} has none")
        self._env = env.unwrapped

    def act(self, obs: np.ndarray) -> np.ndarray:
        assert self._env is not None, "reset() first"
        state = self._env.target_state()
        return np.clip((state["goal"] - state["position"]) / self.gain_distance, -1, 1).astype(np.float32)


SCRIPTED_POLICIES = {"random": RandomPolicy, "servo": ServoPolicy}
