"""Gaussian recurrent state-space model of Dreamer V1 (reference section 1.5)."""

from __future__ import annotations

from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import nn

from tia.models.distributions import diag_gaussian_kl
from tia.models.networks import keras_init_

MIN_STD = 0.1


class State(NamedTuple):
    """An RSSM state; every field has the same leading batch shape (*B)."""

    mean: torch.Tensor  # (*B, S)
    std: torch.Tensor  # (*B, S)
    stoch: torch.Tensor  # (*B, S)
    deter: torch.Tensor  # (*B, D)

    def map(self, fn) -> "State":
        return State(*(fn(x) for x in self))

    def detach(self) -> "State":
        return self.map(torch.Tensor.detach)

    @staticmethod
    def stack(states: list["State"], dim: int) -> "State":
        return State(*(torch.stack(xs, dim) for xs in zip(*states)))


class RSSM(nn.Module):
    """GRU core with a Gaussian prior p(s_t | h_t) and posterior q(s_t | h_t, e_t); std = softplus + 0.1.

    The first layer of the prior sees [stoch, action] and that of the posterior [deter, embed]; the
    parts of those layers that only touch the action or the embedding are applied to a whole
    sequence at once (same parameters and result as the concatenated layer, far fewer small matmuls).
    """

    def __init__(self, stoch: int, deter: int, hidden: int, action_dim: int, embed_dim: int):
        super().__init__()
        self.stoch_size, self.deter_size = stoch, deter
        self.img_in = nn.Linear(stoch + action_dim, hidden)
        self.cell = nn.GRUCell(hidden, deter)
        self.img_out = nn.Linear(deter, hidden)
        self.img_dist = nn.Linear(hidden, 2 * stoch)
        self.obs_in = nn.Linear(deter + embed_dim, hidden)
        self.obs_dist = nn.Linear(hidden, 2 * stoch)
        keras_init_(self)

    @property
    def feat_size(self) -> int:
        return self.stoch_size + self.deter_size

    def initial(self, batch: int, device: torch.device | str = "cpu") -> State:
        zeros = lambda size: torch.zeros(batch, size, device=device)  # noqa: E731
        return State(zeros(self.stoch_size), zeros(self.stoch_size), zeros(self.stoch_size), zeros(self.deter_size))

    @staticmethod
    def feat(state: State) -> torch.Tensor:
        return torch.cat([state.stoch, state.deter], -1)  # (*B, S + D)

    def _gaussian(self, stats: torch.Tensor, deter: torch.Tensor) -> State:
        mean, pre_std = stats.chunk(2, -1)
        std = F.softplus(pre_std) + MIN_STD
        stoch = mean + std * torch.randn_like(mean)
        return State(mean, std, stoch, deter)

    # Split first layers: W [x, y] + b == W_x x + (W_y y + b).
    def _action_part(self, action: torch.Tensor) -> torch.Tensor:
        return F.linear(action, self.img_in.weight[:, self.stoch_size:], self.img_in.bias)

    def _embed_part(self, embed: torch.Tensor) -> torch.Tensor:
        return F.linear(embed, self.obs_in.weight[:, self.deter_size:], self.obs_in.bias)

    def _prior(self, prev: State, action_part: torch.Tensor) -> State:
        x = F.elu(F.linear(prev.stoch, self.img_in.weight[:, :self.stoch_size]) + action_part)
        deter = self.cell(x, prev.deter)
        return self._gaussian(self.img_dist(F.elu(self.img_out(deter))), deter)

    def _posterior(self, prior: State, embed_part: torch.Tensor) -> State:
        x = F.elu(F.linear(prior.deter, self.obs_in.weight[:, :self.deter_size]) + embed_part)
        return self._gaussian(self.obs_dist(x), prior.deter)

    def img_step(self, prev: State, action: torch.Tensor) -> State:
        """Prior one step ahead; action (B, A) is the action taken in ``prev``."""
        return self._prior(prev, self._action_part(action))

    def obs_step(self, prev: State, action: torch.Tensor, embed: torch.Tensor) -> tuple[State, State]:
        """(posterior, prior) for one step; action (B, A) led into the observation embedded as (B, E)."""
        prior = self.img_step(prev, action)
        return self._posterior(prior, self._embed_part(embed)), prior

    def observe(self, embed: torch.Tensor, action: torch.Tensor,
                start: State | None = None) -> tuple[State, State]:
        """Filter a sequence: embed (B, T, E), action (B, T, A) with action[:, t] leading into o_t.

        Returns posterior and prior states with fields shaped (B, T, *).
        """
        batch, length = embed.shape[:2]
        state = start if start is not None else self.initial(batch, embed.device)
        action_parts, embed_parts = self._action_part(action), self._embed_part(embed)  # (B, T, H)
        posts, priors = [], []
        for t in range(length):
            prior = self._prior(state, action_parts[:, t])
            state = self._posterior(prior, embed_parts[:, t])
            posts.append(state)
            priors.append(prior)
        return State.stack(posts, 1), State.stack(priors, 1)

    @staticmethod
    def kl(post: State, prior: State) -> torch.Tensor:
        """KL(post || prior) per state, summed over the stochastic dims; gradients reach both sides."""
        return diag_gaussian_kl(post.mean, post.std, prior.mean, prior.std)
