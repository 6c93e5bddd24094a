"""Dreamer (V1) world model: encoder, RSSM, image decoder, reward head (reference section 1.7)."""

from __future__ import annotations

import torch

from tia.agents.world_model import Batch, SingleModelWorldModel
from tia.config import AgentConfig, Config
from tia.models.distributions import image_log_likelihood
from tia.models.networks import ConvDecoder
from tia.models.sizes import Sizes, task_sizes


class DreamerWorldModel(SingleModelWorldModel):
    """The observation term is the image log-likelihood log p(o | s) of a conv decoder."""

    def __init__(self, sizes: Sizes, agent: AgentConfig, image_size: int, channels: int, action_dim: int):
        super().__init__(sizes, agent, image_size, channels, action_dim)
        self.decoder = ConvDecoder(self.task.feat_size, sizes.cnn_depth, image_size, channels)

    @classmethod
    def from_config(cls, config: Config, image_size: int, channels: int, action_dim: int) -> "DreamerWorldModel":
        return cls(task_sizes(config.model), config.agent, image_size, channels, action_dim)

    def observation_terms(self, feat: torch.Tensor, batch: Batch) -> tuple[torch.Tensor, dict]:
        image_ll = image_log_likelihood(batch.obs, self.decoder(feat))
        return image_ll, {"image_loss": -image_ll.detach()}

    @torch.no_grad()
    def reconstruct(self, batch: Batch) -> dict[str, torch.Tensor]:
        _, _, feat = self.task.observe(batch.obs, batch.action)
        return {"observation": batch.obs, "reconstruction": self.decoder(feat)}
