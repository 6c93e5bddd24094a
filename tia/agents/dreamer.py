"""Dreamer (V1) world model: encoder, RSSM, image decoder, reward head (reference section 1.7)."""

from __future__ import annotations

import torch

from tia.agents.optim import OptimGroup, Optimizers
from tia.agents.world_model import Batch, LatentModel, WorldModel, reward_head
from tia.config import AgentConfig
from tia.models.distributions import unit_normal_log_prob
from tia.models.networks import ConvDecoder
from tia.models.rssm import State
from tia.models.sizes import Sizes


class DreamerWorldModel(WorldModel):
    """loss = kl_scale * max(KL, free_nats) - log p(o | s) - log p(r | s), one optimiser."""

    def __init__(self, sizes: Sizes, agent: AgentConfig, image_size: int, channels: int, action_dim: int):
        super().__init__(agent)
        self.task = LatentModel(sizes.cnn_depth, sizes.deter, sizes.stoch, image_size, channels, action_dim)
        self.decoder = ConvDecoder(self.task.feat_size, sizes.cnn_depth, image_size, channels)
        self.reward = reward_head(self.task.feat_size, sizes.units)

    def optim_groups(self) -> list[OptimGroup]:
        return [OptimGroup("model", [self.task, self.decoder, self.reward], self.agent_config.model_lr)]

    def compute_gradients(self, batch: Batch, optimizers: Optimizers) -> tuple[State, dict]:
        cfg = self.agent_config
        post, prior, feat = self.task.observe(batch.obs, batch.action)
        kl_loss, metrics = self.task.kl_terms(post, prior, cfg.free_nats)
        image_ll = unit_normal_log_prob(batch.obs, self.decoder(feat), 3).mean()
        reward_ll, reward_metrics = self.reward_terms(feat, batch.reward)
        loss = cfg.kl_scale * kl_loss - image_ll - reward_ll
        loss.backward()
        metrics.update(**reward_metrics, image_loss=-image_ll.detach(), model_loss=loss.detach())
        return post.detach(), metrics

    @torch.no_grad()
    def reconstruct(self, batch: Batch) -> dict[str, torch.Tensor]:
        _, _, feat = self.task.observe(batch.obs, batch.action)
        return {"observation": batch.obs, "reconstruction": self.decoder(feat)}
