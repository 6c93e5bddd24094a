"""Behaviour learning in imagination: Dreamer V1's (reference section 1.8), shared by the V1 methods,
and DreamerV2's (section 5.1), shared by the V2 methods.

V1: a tanh-normal actor trained by backpropagating lambda-returns through the imagined dynamics
(the world model and the value head pass gradients but are not updated); the value head regresses
the returns. V2: a one-hot actor whose gradient mixes that dynamics gradient with REINFORCE, an
entropy bonus, returns discounted by the predicted discounts and bootstrapped from a slow copy of
the value head.

Both expose ``from_config``, ``start_states`` (imagination starts from a batch's posteriors),
``compute_gradients`` (actor and value gradients in ``.grad``) and ``policy_action``.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from tia.agents.world_model import WorldModel, frozen
from tia.config import AgentConfig, Config, DreamerV2Method
from tia.models.distributions import TanhNormal, float32, one_hot_sample, unit_normal_log_prob
from tia.models.networks import MLP
from tia.models.rssm import RSSM, State
from tia.models.sizes import task_sizes

ACTOR_LAYERS = 4
VALUE_LAYERS = 3
VALUE_LAYERS_V2 = 4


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
def lambda_return(reward: torch.Tensor, value: torch.Tensor, bootstrap: torch.Tensor,
                  discount: float | torch.Tensor, lam: float) -> torch.Tensor:
    """R_t = r_t + g_t ((1 - lam) v_{t+1} + lam R_{t+1}) over time dim 0, with R_T = bootstrap and
    g_t = discount (a constant, V1) or discount[t] (predicted, V2).

    reward, value (and a discount tensor): (T, N) with value[t] = v(s_t); bootstrap: (N,) = v(s_T).
    """
    next_value = torch.cat([value[1:], bootstrap[None]], 0)
    inputs = reward + discount * (1 - lam) * next_value
    returns, last = [], bootstrap
    for t in reversed(range(reward.shape[0])):
        last = inputs[t] + (discount if isinstance(discount, float) else discount[t]) * lam * last
        returns.append(last)
    return torch.stack(returns[::-1], 0)  # (T, N)


def imagination_starts(post: State) -> State:
    """Every posterior state of a batch, (B, T, *) -> (B*T, *)."""
    return post.map(lambda x: x.reshape(-1, x.shape[-1]))


class Behavior(nn.Module):
    """Dreamer V1's actor and value; :meth:`compute_gradients` leaves their gradients in ``.grad``."""

    def __init__(self, feat_size: int, action_dim: int, units: int, cfg: AgentConfig):
        super().__init__()
        self.cfg = cfg
        self.actor = Actor(feat_size, action_dim, units, cfg)
        self.value = MLP(feat_size, 1, units, VALUE_LAYERS)

    @classmethod
    def from_config(cls, config: Config, feat_size: int, action_dim: int) -> "Behavior":
        return cls(feat_size, action_dim, task_sizes(config.model).units, config.agent)

    start_states = staticmethod(imagination_starts)

    def imagine(self, rssm: RSSM, start: State) -> torch.Tensor:
        """Features of ``horizon`` imagined states after ``start`` (N, *): (H, N, F), start excluded."""
        state, feats = start, []
        for _ in range(self.cfg.horizon):
            action = self.actor(RSSM.feat(state).detach()).rsample()
            state = rssm.img_step(state, action)
            feats.append(RSSM.feat(state))
        return torch.stack(feats, 0)

    def compute_gradients(self, world_model: WorldModel, start: State, env_steps: int) -> dict[str, torch.Tensor]:
        cfg = self.cfg
        with frozen(world_model, self.value):
            feats = self.imagine(world_model.task.rssm, start)  # (H, N, F)
            reward = world_model.reward(feats).squeeze(-1)  # (H, N)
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

    @torch.no_grad()
    def policy_action(self, feat: torch.Tensor, explore: bool) -> torch.Tensor:
        """The actor's sample plus Gaussian noise when exploring, its sample-based mode otherwise
        (reference section 1.10); feat (1, F) -> action (1, A)."""
        dist = self.actor(feat)
        if explore:
            action = dist.rsample()
            return (action + self.cfg.expl_amount * torch.randn_like(action)).clamp(-1, 1)
        return dist.mode(self.cfg.eval_samples)


def linear_schedule(start: float, end: float, duration: int, step: int) -> float:
    """``start`` moving linearly to ``end`` over ``duration`` steps, then ``end`` (DreamerV2's linear)."""
    mix = min(max(step / duration, 0.0), 1.0)
    return (1 - mix) * start + mix * end


class BehaviorV2(nn.Module):
    """DreamerV2's one-hot actor, value and slow value target (reference section 5.1)."""

    def __init__(self, feat_size: int, action_dim: int, units: int, cfg: AgentConfig, method: DreamerV2Method):
        super().__init__()
        self.cfg, self.method = cfg, method
        self.actor = MLP(feat_size, action_dim, units, ACTOR_LAYERS)  # logits of the action's categorical
        self.value = MLP(feat_size, 1, units, VALUE_LAYERS_V2)
        self.slow_value = MLP(feat_size, 1, units, VALUE_LAYERS_V2).requires_grad_(False)
        self.register_buffer("updates", torch.zeros((), dtype=torch.int64))  # for the slow target's copies

    @classmethod
    def from_config(cls, config: Config, feat_size: int, action_dim: int) -> "BehaviorV2":
        return cls(feat_size, action_dim, task_sizes(config.model).units, config.agent, config.method)

    @staticmethod
    def start_states(post: State) -> State:
        """The posterior states of every time step but the last, (B, T, *) -> (B*(T-1), *)."""
        return imagination_starts(post.map(lambda x: x[:, :-1]))

    def imagine(self, rssm: RSSM, start: State) -> tuple[torch.Tensor, torch.Tensor]:
        """(features, actions) of ``horizon`` imagined states, the start included: (H, N, F), (H, N, A);
        action t is sampled (straight-through) in state t from the actor on detached features."""
        state, feats, actions = start, [], []
        for t in range(self.cfg.horizon):
            feat = RSSM.feat(state)
            action = one_hot_sample(self.actor(feat.detach()))
            feats.append(feat)
            actions.append(action)
            if t < self.cfg.horizon - 1:
                state = rssm.img_step(state, action)
        return torch.stack(feats, 0), torch.stack(actions, 0)

    def compute_gradients(self, world_model: WorldModel, start: State, env_steps: int) -> dict[str, torch.Tensor]:
        cfg, method = self.cfg, self.method
        with torch.no_grad():  # the copy every slow_target_every updates, without reading the counter on the host
            copy = self.updates % method.slow_target_every == 0
            for slow, current in zip(self.slow_value.parameters(), self.value.parameters()):
                slow.copy_(torch.where(copy, current, slow))
        self.updates += 1
        mix = linear_schedule(method.imag_gradient_mix_start, method.imag_gradient_mix_end,
                              method.schedule_env_steps, env_steps)
        entropy_scale = linear_schedule(method.actor_entropy_start, method.actor_entropy_end,
                                        method.schedule_env_steps, env_steps)
        with frozen(world_model, self.value):
            feats, actions = self.imagine(world_model.task.rssm, start)  # (H, N, F), (H, N, A)
            reward = world_model.reward(feats).squeeze(-1)  # (H, N), the mean of the reward head
            discount = torch.sigmoid(world_model.discount(feats).squeeze(-1))  # (H, N), the discount head's mean
            slow = self.slow_value(feats).squeeze(-1)  # (H, N)
            returns = lambda_return(reward[:-1], slow[:-1], slow[-1], discount[:-1], cfg.disclam)  # (H-1, N)
            # Weight of each imagined state: the chance the episode is still running there.
            weights = torch.cumprod(torch.cat([torch.ones_like(discount[:1]), discount[:-1]], 0), 0).detach()
            log_probs = F.log_softmax(self.actor(feats.detach()), -1)  # (H, N, A)
            entropy = -(log_probs.exp() * log_probs).sum(-1)  # (H, N)
            advantage = (returns - self.value(feats[:-1]).squeeze(-1)).detach()
            reinforce = (actions * log_probs).sum(-1)[:-1] * advantage
            target = mix * returns + (1 - mix) * reinforce + entropy_scale * entropy[:-1]
            actor_loss = -(weights[:-1] * target).mean()
        actor_loss.backward()
        value_pred = self.value(feats[:-1].detach()).squeeze(-1)
        value_loss = -(weights[:-1] * unit_normal_log_prob(returns.detach(), value_pred, 0)).mean()
        value_loss.backward()
        return {"actor_loss": actor_loss.detach(), "value_loss": value_loss.detach(),
                "actor_ent": entropy.detach().mean(), "imag_gradient_mix": torch.tensor(mix, device=feats.device),
                "imagined_reward": reward.detach().mean(), "lambda_return": returns.detach().mean()}

    @torch.no_grad()
    def policy_action(self, feat: torch.Tensor, explore: bool) -> torch.Tensor:
        """An actor sample while collecting, its most likely action when evaluating, each mixed with
        a uniform random action with probability ``train_noise`` / ``eval_noise``; feat (1, F) -> (1, A)."""
        logits = self.actor(feat)
        if explore:
            action, noise = one_hot_sample(logits), self.method.train_noise
        else:
            action, noise = F.one_hot(logits.argmax(-1), logits.shape[-1]).float(), self.method.eval_noise
        if noise:
            action = one_hot_sample(torch.log(noise / action.shape[-1] + (1 - noise) * action))
        return action
