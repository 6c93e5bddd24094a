"""Behaviour learning in imagination, shared by every method (reference section 1.8).

The actor is trained by backpropagating lambda-returns through the imagined dynamics (the world
model and the value head pass gradients but are not updated); the value head regresses the returns.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from tia.agents.world_model import frozen
from tia.config import AgentConfig
from tia.models.distributions import TanhNormal, float32, unit_normal_log_prob
from tia.models.networks import MLP
from tia.models.rssm import RSSM, State

ACTOR_LAYERS = 4
VALUE_LAYERS = 3


class Actor(nn.Module):
    """Tanh-normal policy: mean = scale * tanh(raw / scale), std = softplus(raw + c) + min_std with
    c chosen so that the initial std is ``action_init_std``."""

    def __init__(self, feat_size: int, action_dim: int, units: int, cfg: AgentConfig):
        super().__init__()
        self.net = MLP(feat_size, 2 * action_dim, units, ACTOR_LAYERS)
        self.mean_scale, self.min_std = cfg.action_mean_scale, cfg.action_min_std
        self.raw_init_std = math.log(math.exp(cfg.action_init_std) - 1)

    def forward(self, feat: torch.Tensor) -> TanhNormal:
        raw_mean, raw_std = self.net(feat).chunk(2, -1)
        mean = self.mean_scale * torch.tanh(raw_mean / self.mean_scale)
        std = F.softplus(raw_std + self.raw_init_std) + self.min_std
        return TanhNormal(mean, std)


@float32
def lambda_return(reward: torch.Tensor, value: torch.Tensor, bootstrap: torch.Tensor, discount: float,
                  lam: float) -> torch.Tensor:
    """R_t = r_t + discount * ((1 - lam) v_{t+1} + lam R_{t+1}) over time dim 0, with R_T = bootstrap.

    reward, value: (T, N) with value[t] = v(s_t); bootstrap: (N,) = v(s_T).
    """
    next_value = torch.cat([value[1:], bootstrap[None]], 0)
    inputs = reward + discount * (1 - lam) * next_value
    returns, last = [], bootstrap
    for t in reversed(range(reward.shape[0])):
        last = inputs[t] + discount * lam * last
        returns.append(last)
    return torch.stack(returns[::-1], 0)  # (T, N)


class Behavior(nn.Module):
    """Actor and value; :meth:`compute_gradients` leaves their gradients in ``.grad``."""

    def __init__(self, feat_size: int, action_dim: int, units: int, cfg: AgentConfig):
        super().__init__()
        self.cfg = cfg
        self.actor = Actor(feat_size, action_dim, units, cfg)
        self.value = MLP(feat_size, 1, units, VALUE_LAYERS)

    def imagine(self, rssm: RSSM, start: State) -> torch.Tensor:
        """Features of ``horizon`` imagined states after ``start`` (N, *): (H, N, F), start excluded."""
        state, feats = start, []
        for _ in range(self.cfg.horizon):
            action = self.actor(RSSM.feat(state).detach()).rsample()
            state = rssm.img_step(state, action)
            feats.append(RSSM.feat(state))
        return torch.stack(feats, 0)

    def compute_gradients(self, rssm: RSSM, reward_head: nn.Module, start: State,
                          world_model: nn.Module) -> dict[str, torch.Tensor]:
        cfg = self.cfg
        with frozen(world_model, self.value):
            feats = self.imagine(rssm, start)  # (H, N, F)
            reward = reward_head(feats).squeeze(-1)  # (H, N)
            value = self.value(feats).squeeze(-1)  # (H, N)
            returns = lambda_return(reward[:-1], value[:-1], value[-1], cfg.discount, cfg.disclam)  # (H-1, N)
            weights = cfg.discount ** torch.arange(returns.shape[0], device=returns.device, dtype=returns.dtype)
            actor_loss = -(weights[:, None] * returns).mean()
        actor_loss.backward()
        value_pred = self.value(feats[:-1].detach()).squeeze(-1)
        value_loss = -(weights[:, None] * unit_normal_log_prob(returns.detach(), value_pred, 0)).mean()
        value_loss.backward()
        return {"actor_loss": actor_loss.detach(), "value_loss": value_loss.detach(),
                "imagined_reward": reward.detach().mean(), "lambda_return": returns.detach().mean()}
