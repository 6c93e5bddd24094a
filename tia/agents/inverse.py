"""Dreamer-Inverse world model: the decoder replaced by an inverse-dynamics head (reference section 3)."""

from __future__ import annotations

import torch

from tia.agents.world_model import Batch, SingleModelWorldModel
from tia.config import AgentConfig, Config, InverseMethod
from tia.models.distributions import unit_normal_log_prob
from tia.models.networks import MLP
from tia.models.sizes import Sizes, task_sizes

INVERSE_LAYERS = 4


class InverseWorldModel(SingleModelWorldModel):
    """The observation term is log q(a | s_t, s_t+1) of an inverse-dynamics MLP.

    ``inverse_target="original"`` predicts ``action[:, t]`` from (s_t, s_t+1), as the original code;
    by the storage convention that action led *into* o_t and is an input of s_t, so the head can
    solve it from s_t alone. ``"corrected"`` predicts ``action[:, t+1]``, the action between them,
    which is as much an input of s_t+1: with either target the inverse NLL reaches its bound
    without the features encoding the frames (docs/manyworld_cpu.md).
    """

    def __init__(self, sizes: Sizes, agent: AgentConfig, method: InverseMethod, image_size: int,
                 channels: int, action_dim: int):
        super().__init__(sizes, agent, image_size, channels, action_dim)
        self.method = method
        self.inverse = MLP(2 * self.task.feat_size, action_dim, sizes.units, INVERSE_LAYERS)

    @classmethod
    def from_config(cls, config: Config, image_size: int, channels: int, action_dim: int) -> "InverseWorldModel":
        return cls(task_sizes(config.model), config.agent, config.method, image_size, channels, action_dim)

    def inverse_target(self, action: torch.Tensor) -> torch.Tensor:
        return action[:, :-1] if self.method.inverse_target == "original" else action[:, 1:]

    def observation_terms(self, feat: torch.Tensor, batch: Batch) -> tuple[torch.Tensor, dict]:
        predicted = self.inverse(torch.cat([feat[:, :-1], feat[:, 1:]], -1))  # (B, T-1, A)
        inverse_ll = unit_normal_log_prob(self.inverse_target(batch.action), predicted, 1).mean()
        return inverse_ll, {"inverse_loss": -inverse_ll.detach()}

    @torch.no_grad()
    def reconstruct(self, batch: Batch) -> dict[str, torch.Tensor]:
        return {"observation": batch.obs}  # nothing is decoded
