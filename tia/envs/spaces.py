"""Action spaces beyond Gymnasium's own."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


class OneHot(gym.spaces.Box):
    """``n`` discrete actions as one-hot float vectors, the layout the learner stores and predicts
    (the original's ``OneHotAction`` wrapper). A Box in [0, 1]^n, so every env keeps the contract of
    float action vectors (A,); ``sample()`` draws a uniform one-hot, not a point of the box."""

    def __init__(self, n: int, seed: int | None = None):
        super().__init__(0.0, 1.0, (n,), np.float32, seed=seed)
        self.n = n

    def sample(self, mask: Any = None, probability: Any = None) -> np.ndarray:
        return self.one_hot(int(self.np_random.integers(self.n)))

    def one_hot(self, index: int) -> np.ndarray:
        vector = np.zeros(self.n, np.float32)
        vector[index] = 1.0
        return vector

    def index(self, action: np.ndarray) -> int:
        """The action a one-hot vector selects; anything else is refused, as the original does."""
        action = np.asarray(action, dtype=np.float32)
        index = int(action.argmax())
        if action.shape != (self.n,) or not np.array_equal(action, self.one_hot(index)):
            raise ValueError(f"not a one-hot action of {self.n}: {action}")
        return index

    def __repr__(self) -> str:
        return f"OneHot({self.n})"
