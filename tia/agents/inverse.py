"""Dreamer-Inverse world model: the decoder replaced by an inverse-dynamics head (reference section 3)."""

from __future__ import annotations

import torch

from tia.agents.optim import OptimGroup, Optimizers
from tia.agents.world_model import Batch, LatentModel, WorldModel, reward_head
from tia.config import AgentConfig, InverseMethod
from tia.models.distributions import unit_normal_log_prob
from tia.models.networks import MLP
from tia.models.rssm import State
from tia.models.sizes import Sizes

INVERSE_LAYERS = 4


class InverseWorldModel(WorldModel):
    """loss = kl_scale * max(KL, free_nats) - log q(a | s_t, s_t+1) - log p(r | s).

    ``inverse_target="original"`` predicts ``action[:, t]`` from (s_t, s_t+1), as the original code;
    by the storage convention that action led *into* o_t and is an input of s_t, so the head can
    solve it from s_t alone. ``"corrected"`` predicts ``action[:, t+1]``, the action between them.
    """

    def __init__(self, sizes: Sizes, agent: AgentConfig, method: InverseMethod, image_size: int,
                 channels: int, action_dim: int):
        super().__init__(agent)
        self.method = method
        self.task = LatentModel(sizes.cnn_depth, sizes.deter, sizes.stoch, image_size, channels, action_dim)
        self.inverse = MLP(2 * self.task.feat_size, action_dim, sizes.units, INVERSE_LAYERS)
        self.reward = reward_head(self.task.feat_size, sizes.units)

    def optim_groups(self) -> list[OptimGroup]:
        return [OptimGroup("model", [self.task, self.inverse, self.reward], self.agent_config.model_lr)]

    def inverse_target(self, action: torch.Tensor) -> torch.Tensor:
        return action[:, :-1] if self.method.inverse_target == "original" else action[:, 1:]

    def compute_gradients(self, batch: Batch, optimizers: Optimizers) -> tuple[State, dict]:
        cfg = self.agent_config
        post, prior, feat = self.task.observe(batch.obs, batch.action)
        kl_loss, metrics = self.task.kl_terms(post, prior, cfg.free_nats)
        predicted = self.inverse(torch.cat([feat[:, :-1], feat[:, 1:]], -1))  # (B, T-1, A)
        inverse_ll = unit_normal_log_prob(self.inverse_target(batch.action), predicted, 1).mean()
        reward_ll, reward_metrics = self.reward_terms(feat, batch.reward)
        loss = cfg.kl_scale * kl_loss - inverse_ll - reward_ll
        loss.backward()
        metrics.update(**reward_metrics, inverse_loss=-inverse_ll.detach(), model_loss=loss.detach())
        return post.detach(), metrics

    @torch.no_grad()
    def reconstruct(self, batch: Batch) -> dict[str, torch.Tensor]:
        return {"observation": batch.obs}  # nothing is decoded
