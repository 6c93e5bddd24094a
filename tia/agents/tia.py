"""TIA world model: task and distractor models, mask-mixed joint decoder, adversarial reward head
(reference section 2)."""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from tia.agents.optim import OptimGroup, Optimizers
from tia.agents.world_model import Batch, LatentModel, WorldModel, frozen, reward_head
from tia.config import AgentConfig, TIAMethod
from tia.models.distributions import unit_normal_log_prob
from tia.models.networks import ConvDecoder, keras_init_
from tia.models.rssm import State
from tia.models.sizes import Sizes


class JointDecoder(nn.Module):
    """Two mask decoders (task, distractor); their mask-feature maps, concatenated, go through a 1x1
    conv and a sigmoid to one mask m that mixes the two mean images: m * task + (1 - m) * distractor."""

    def __init__(self, task_feat: int, task_depth: int, disen_feat: int, disen_depth: int,
                 image_size: int, channels: int):
        super().__init__()
        self.channels = channels
        self.task_decoder = ConvDecoder(task_feat, task_depth, image_size, 2 * channels)
        self.disen_decoder = ConvDecoder(disen_feat, disen_depth, image_size, 2 * channels)
        self.mask_conv = keras_init_(nn.Linear(2 * channels, 1))  # a 1x1 conv on (..., H, W, 2C)

    def forward(self, feat: torch.Tensor, disen_feat: torch.Tensor) -> dict[str, torch.Tensor]:
        task_mean, task_mask_feat = self.task_decoder(feat).split(self.channels, -1)  # (B, T, H, W, C) each
        disen_mean, disen_mask_feat = self.disen_decoder(disen_feat).split(self.channels, -1)
        mask = torch.sigmoid(self.mask_conv(torch.cat([task_mask_feat, disen_mask_feat], -1)))  # (B, T, H, W, 1)
        joint = mask * task_mean + (1 - mask) * disen_mean
        return {"joint": joint, "task": task_mean, "distractor": disen_mean, "mask": mask}


class TIAWorldModel(WorldModel):
    """J_T = task KL - log p(o | s, s') - log p(r | s);
    J_S = distractor KL - log p(o | s, s') - lambda_os log p_only(o | s') + lambda_radv log q(r | s').

    Optimiser groups (reference section 2.4): ``model`` (task encoder, RSSM, reward) on J_T; ``disen``
    (distractor encoder, RSSM, distractor-only decoder) on J_S; ``decode`` (both mask decoders and the
    mask conv) on J_T + J_S; ``adversary`` (the adversarial reward head), stepped inside the update on
    its own reward NLL of the detached distractor features.
    """

    inner_groups = ("adversary",)

    def __init__(self, task: Sizes, disen: Sizes, agent: AgentConfig, method: TIAMethod,
                 image_size: int, channels: int, action_dim: int):
        super().__init__(agent)
        self.method = method
        self.task = LatentModel(task.cnn_depth, task.deter, task.stoch, image_size, channels, action_dim)
        self.reward = reward_head(self.task.feat_size, task.units)
        self.disen = LatentModel(disen.cnn_depth, disen.deter, disen.stoch, image_size, channels, action_dim)
        self.disen_only_decoder = ConvDecoder(self.disen.feat_size, disen.cnn_depth, image_size, channels)
        self.adversary = reward_head(self.disen.feat_size, disen.units)
        self.joint_decoder = JointDecoder(self.task.feat_size, task.cnn_depth, self.disen.feat_size,
                                          disen.cnn_depth, image_size, channels)

    def optim_groups(self) -> list[OptimGroup]:
        lr = self.agent_config.model_lr
        return [OptimGroup("model", [self.task, self.reward], lr),
                OptimGroup("disen", [self.disen, self.disen_only_decoder], lr),
                OptimGroup("decode", [self.joint_decoder], lr),
                OptimGroup("adversary", [self.adversary], self.method.adversary_lr)]

    def _adversary_nll(self, disen_feat: torch.Tensor, reward: torch.Tensor) -> torch.Tensor:
        return -unit_normal_log_prob(reward, self.adversary(disen_feat).squeeze(-1), 0).mean()

    def fit_adversary(self, disen_feat: torch.Tensor, reward: torch.Tensor, optimizers: Optimizers) -> dict:
        """The original's "max over q": warm-started Adam steps on the current batch, features detached."""
        disen_feat = disen_feat.detach()
        grad_norm = torch.zeros((), device=disen_feat.device)
        for _ in range(self.method.adversary_iters):
            optimizers.zero_grad("adversary")
            self._adversary_nll(disen_feat, reward).backward()
            grad_norm = optimizers.step("adversary")
        with torch.no_grad():
            nll = self._adversary_nll(disen_feat, reward)
        return {"adversary_reward_loss": nll, "adversary_grad_norm": grad_norm}

    def losses(self, batch: Batch, optimizers: Optimizers) -> dict[str, Any]:
        """Fit the adversary, then J_T, J_S and the joint log-likelihood at the current parameters."""
        cfg, method = self.agent_config, self.method
        post, prior, feat = self.task.observe(batch.obs, batch.action)
        disen_post, disen_prior, disen_feat = self.disen.observe(batch.obs, batch.action)
        metrics = self.fit_adversary(disen_feat, batch.reward, optimizers)
        with frozen(self.adversary):  # the distractor loss moves the features, never the adversary
            adversary_ll = -self._adversary_nll(disen_feat, batch.reward)

        joint_ll = unit_normal_log_prob(batch.obs, self.joint_decoder(feat, disen_feat)["joint"], 3).mean()
        disen_only_ll = unit_normal_log_prob(batch.obs, self.disen_only_decoder(disen_feat), 3).mean()
        reward_ll, reward_metrics = self.reward_terms(feat, batch.reward)
        kl_loss, task_metrics = self.task.kl_terms(post, prior, cfg.free_nats)
        disen_kl_loss, disen_metrics = self.disen.kl_terms(disen_post, disen_prior, cfg.free_nats, "disen_")

        task_loss = cfg.kl_scale * kl_loss - joint_ll - method.reward_scale * reward_ll  # J_T
        disen_loss = (method.disen_kl_scale * disen_kl_loss - joint_ll - method.lambda_os * disen_only_ll
                      + method.lambda_radv * adversary_ll)  # J_S
        metrics.update(**task_metrics, **disen_metrics, **reward_metrics, model_loss=task_loss.detach(),
                       disen_model_loss=disen_loss.detach(), image_loss=-joint_ll.detach(),
                       disen_only_loss=-disen_only_ll.detach(), adversary_reward_ll=adversary_ll.detach())
        return {"task_loss": task_loss, "disen_loss": disen_loss, "joint_ll": joint_ll, "post": post,
                "metrics": metrics}

    def compute_gradients(self, batch: Batch, optimizers: Optimizers) -> tuple[State, dict]:
        terms = self.losses(batch, optimizers)
        # One backward pass serves all three groups. J_T and J_S each hold -joint_ll once, and only
        # the joint term reaches both models, so (J_T + J_S + joint_ll) gives the task model dJ_T,
        # the distractor model dJ_S and the joint decoder -d joint_ll; the decoder's optimiser
        # minimises J_T + J_S, i.e. twice the joint term, hence the factor 2.
        (terms["task_loss"] + terms["disen_loss"] + terms["joint_ll"]).backward()
        for p in self.joint_decoder.parameters():
            if p.grad is not None:
                p.grad.mul_(2.0)
        return terms["post"].detach(), terms["metrics"]

    @torch.no_grad()
    def reconstruct(self, batch: Batch) -> dict[str, torch.Tensor]:
        _, _, feat = self.task.observe(batch.obs, batch.action)
        _, _, disen_feat = self.disen.observe(batch.obs, batch.action)
        panels = self.joint_decoder(feat, disen_feat)
        return {"observation": batch.obs, **panels, "distractor_only": self.disen_only_decoder(disen_feat)}
