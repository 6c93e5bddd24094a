"""DreamerV2 world model for Atari (reference sections 5.1-5.3): an ELU conv encoder, the discrete
RSSM with KL balancing, an image decoder, and reward and discount heads of four ELU layers."""

from __future__ import annotations

import torch
from torch import nn

from tia.agents.optim import OptimGroup, Optimizers
from tia.agents.world_model import Batch, LatentModel, WorldModel
from tia.config import AgentConfig, Config, DreamerV2Method
from tia.models.distributions import bernoulli_log_prob, categorical_entropy, image_log_likelihood
from tia.models.networks import MLP, ConvDecoder
from tia.models.rssm import DiscreteRSSM, DiscreteState
from tia.models.sizes import Sizes, task_sizes

HEAD_LAYERS = 4  # reward, discount (and TIA's adversaries): 4 x units, ELU
ACTIVATION = "elu"  # DreamerV2 uses ELU in the convolutions too


def head(feat_size: int, units: int) -> MLP:
    return MLP(feat_size, 1, units, HEAD_LAYERS)


def reward_target(reward: torch.Tensor, method: DreamerV2Method) -> torch.Tensor:
    """What the reward heads predict: tanh-squashed rewards (the original's clip_rewards) or raw ones;
    returns are always counted in raw game scores."""
    return torch.tanh(reward) if method.reward_transform == "tanh" else reward


def discount_target(batch: Batch, agent: AgentConfig) -> torch.Tensor:
    """Soft targets of the discount head: the stored discount (0 at a game over) times gamma."""
    return batch.discount * agent.discount


def discount_log_likelihood(head: nn.Module, feat: torch.Tensor, batch: Batch, agent: AgentConfig) -> torch.Tensor:
    """Batch-mean log Bernoulli(discount target; sigmoid(head(feat))) (discount heads and the adversary)."""
    return bernoulli_log_prob(discount_target(batch, agent), head(feat).squeeze(-1)).mean()


def balanced_kl_terms(rssm: DiscreteRSSM, post: DiscreteState, prior: DiscreteState, method: DreamerV2Method,
                      prefix: str = "") -> tuple[torch.Tensor, dict]:
    """(balanced KL loss, its metrics): ``kl`` is the per-state KL of the term that trains the prior."""
    loss, value = rssm.balanced_kl(post, prior, method.kl_balance, method.kl_free, method.kl_direction)
    metrics = {f"{prefix}kl": value.mean(),
               f"{prefix}prior_ent": categorical_entropy(rssm.grouped(prior.logits)).mean().detach(),
               f"{prefix}post_ent": categorical_entropy(rssm.grouped(post.logits)).mean().detach()}
    return loss, metrics


class V2WorldModel(WorldModel):
    """What DreamerV2's world models share: a discrete task model with reward and discount heads."""

    method: DreamerV2Method
    discount: MLP

    def head_terms(self, feat: torch.Tensor, batch: Batch) -> tuple[torch.Tensor, dict]:
        """log p(r | s) + discount_scale * log p(d | s) (batch means), and the heads' metrics."""
        reward_ll, metrics = self.reward_terms(feat, reward_target(batch.reward, self.method))
        discount_ll = discount_log_likelihood(self.discount, feat, batch, self.agent_config)
        metrics["discount_loss"] = -discount_ll.detach()
        return reward_ll + self.method.discount_scale * discount_ll, metrics


class DreamerV2WorldModel(V2WorldModel):
    """loss = kl_scale * balanced KL - log p(o | s) - log p(r | s) - discount_scale * log p(d | s)."""

    def __init__(self, sizes: Sizes, classes: int, agent: AgentConfig, method: DreamerV2Method, image_size: int,
                 channels: int, action_dim: int):
        super().__init__(agent)
        self.method = method
        self.task = LatentModel(sizes.cnn_depth, sizes.deter, sizes.stoch, image_size, channels, action_dim, classes,
                                ACTIVATION)
        self.decoder = ConvDecoder(self.task.feat_size, sizes.cnn_depth, image_size, channels, ACTIVATION)
        self.reward = head(self.task.feat_size, sizes.units)
        self.discount = head(self.task.feat_size, sizes.units)

    @classmethod
    def from_config(cls, config: Config, image_size: int, channels: int, action_dim: int) -> "DreamerV2WorldModel":
        return cls(task_sizes(config.model), config.method.classes, config.agent, config.method, image_size, channels,
                   action_dim)

    def optim_groups(self) -> list[OptimGroup]:
        return [OptimGroup("model", [self], self.agent_config.model_lr)]

    def compute_gradients(self, batch: Batch, optimizers: Optimizers, env_steps: int) -> tuple[DiscreteState, dict]:
        post, prior, feat = self.task.observe(batch.obs, batch.action)
        kl_loss, metrics = balanced_kl_terms(self.task.rssm, post, prior, self.method)
        image_ll = image_log_likelihood(batch.obs, self.decoder(feat))
        heads_ll, head_metrics = self.head_terms(feat, batch)
        loss = self.agent_config.kl_scale * kl_loss - image_ll - heads_ll
        loss.backward()
        metrics.update(**head_metrics, image_loss=-image_ll.detach(), model_loss=loss.detach())
        return post.detach(), metrics

    @torch.no_grad()
    def reconstruct(self, batch: Batch) -> dict[str, torch.Tensor]:
        _, _, feat = self.task.observe(batch.obs, batch.action)
        return {"observation": batch.obs, "reconstruction": self.decoder(feat)}
