"""TIA world model: task and distractor models, mask-mixed joint decoder, adversarial reward head
(reference section 2)."""

from __future__ import annotations

from typing import Any, Callable

import torch
from torch import nn

from tia.agents.behavior import linear_schedule
from tia.agents.optim import OptimGroup, Optimizers
from tia.agents.world_model import Batch, LatentModel, WorldModel, frozen, head_log_likelihood, reward_head
from tia.config import AgentConfig, Config, TIAMethod
from tia.models.distributions import image_log_likelihood
from tia.models.networks import ConvDecoder, keras_init_
from tia.models.rssm import State
from tia.models.sizes import Sizes, distractor_sizes, task_sizes


def fit_head(nll: Callable[[torch.Tensor], torch.Tensor], feat: torch.Tensor, group: str, iters: int,
             optimizers: Optimizers) -> tuple[torch.Tensor, torch.Tensor]:
    """An adversary's inner fit: ``iters`` warm-started Adam steps of optimiser ``group`` on
    ``nll(feat)`` of the current batch, features detached; returns (its NLL after them, last grad norm)."""
    feat = feat.detach()
    grad_norm = torch.zeros((), device=feat.device)
    for _ in range(iters):
        optimizers.zero_grad(group)
        nll(feat).backward()
        grad_norm = optimizers.step(group)
    with torch.no_grad():
        return nll(feat), grad_norm


class JointDecoder(nn.Module):
    """Two mask decoders (task, distractor); their mask-feature maps, concatenated, go through a 1x1
    conv and a sigmoid to one mask m that mixes the two mean images: m * task + (1 - m) * distractor.

    The 1x1 conv is linear and so is each decoder's last layer: each half of the conv folds into
    its decoder's last layer, which then outputs the mean image and one mask logit instead of C
    mask features. Same function and gradients, without the image-sized concatenation and matmul.
    """

    def __init__(self, task_feat: int, task_depth: int, distractor_feat: int, distractor_depth: int,
                 image_size: int, channels: int, activation: str = "relu"):
        super().__init__()
        self.channels = channels
        self.task_decoder = ConvDecoder(task_feat, task_depth, image_size, 2 * channels, activation)
        self.distractor_decoder = ConvDecoder(distractor_feat, distractor_depth, image_size, 2 * channels, activation)
        self.mask_conv = keras_init_(nn.Linear(2 * channels, 1))  # a 1x1 conv on (..., H, W, 2C)

    def _mean_and_logit(self, decoder: ConvDecoder, feat: torch.Tensor,
                        mask_weight: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The decoder's mean image (*B, H, W, C) and its mask features' part of the mask logit (*B, H, W, 1)."""
        channel_map = torch.block_diag(torch.eye(self.channels, device=feat.device), mask_weight[None])  # (C+1, 2C)
        return decoder(feat, channel_map).split(self.channels, -1)

    def forward(self, feat: torch.Tensor, distractor_feat: torch.Tensor) -> dict[str, torch.Tensor]:
        task_weight, distractor_weight = self.mask_conv.weight[0].split(self.channels)  # (C,) each
        task_mean, task_logit = self._mean_and_logit(self.task_decoder, feat, task_weight)
        distractor_mean, distractor_logit = self._mean_and_logit(self.distractor_decoder, distractor_feat,
                                                                 distractor_weight)
        mask = torch.sigmoid(task_logit + distractor_logit + self.mask_conv.bias)  # (B, T, H, W, 1)
        # m * task + (1 - m) * distractor, in fewer image-sized passes forward and backward
        joint = distractor_mean + mask * (task_mean - distractor_mean)
        return {"joint": joint, "task": task_mean, "distractor": distractor_mean, "mask": mask}


class TaskDistractorPanels:
    """The reconstruction panels of a world model with task and distractor models, a joint decoder
    and a distractor-only decoder (TIA and TIA-V2)."""

    @torch.no_grad()
    def reconstruct(self, batch: Batch) -> dict[str, torch.Tensor]:
        _, _, feat = self.task.observe(batch.obs, batch.action)
        _, _, feat_s = self.distractor.observe(batch.obs, batch.action)
        panels = self.joint_decoder(feat, feat_s)
        return {"observation": batch.obs, **panels, "distractor_only": self.distractor_only_decoder(feat_s)}


class TIAWorldModel(TaskDistractorPanels, WorldModel):
    """J_T = task KL - log p(o | s, s') - log p(r | s);
    J_S = distractor KL - log p(o | s, s') - lambda_os log p_only(o | s') + lambda_radv log q(r | s').

    Optimiser groups (reference section 2.4): ``model`` (task encoder, RSSM, reward) on J_T; ``distractor``
    (distractor encoder, RSSM, distractor-only decoder) on J_S; ``decode`` (both mask decoders and the
    mask conv) on J_T + J_S; ``adversary`` (the adversarial reward head), stepped inside the update on
    its own reward NLL of the detached distractor features.
    """

    inner_groups = ("adversary",)

    def __init__(self, task: Sizes, distractor: Sizes, agent: AgentConfig, method: TIAMethod,
                 image_size: int, channels: int, action_dim: int):
        super().__init__(agent)
        self.method = method
        self.task = LatentModel(task.cnn_depth, task.deter, task.stoch, image_size, channels, action_dim)
        self.reward = reward_head(self.task.feat_size, task.units)
        self.distractor = LatentModel(distractor.cnn_depth, distractor.deter, distractor.stoch, image_size, channels,
                                      action_dim)
        self.distractor_only_decoder = ConvDecoder(self.distractor.feat_size, distractor.cnn_depth, image_size,
                                                   channels)
        self.adversary = reward_head(self.distractor.feat_size, distractor.units)
        self.joint_decoder = JointDecoder(self.task.feat_size, task.cnn_depth, self.distractor.feat_size,
                                          distractor.cnn_depth, image_size, channels)

    @classmethod
    def from_config(cls, config: Config, image_size: int, channels: int, action_dim: int) -> "TIAWorldModel":
        return cls(task_sizes(config.model), distractor_sizes(config.model), config.agent, config.method,
                   image_size, channels, action_dim)

    def optim_groups(self) -> list[OptimGroup]:
        lr = self.agent_config.model_lr
        return [OptimGroup("model", [self.task, self.reward], lr),
                OptimGroup("distractor", [self.distractor, self.distractor_only_decoder], lr),
                OptimGroup("decode", [self.joint_decoder], lr),
                OptimGroup("adversary", [self.adversary], self.method.adversary_lr)]

    def _adversary_nll(self, distractor_feat: torch.Tensor, reward: torch.Tensor) -> torch.Tensor:
        return -head_log_likelihood(self.adversary, distractor_feat, reward)

    def fit_adversaries(self, distractor_feat: torch.Tensor, batch: Batch, optimizers: Optimizers) -> dict:
        """The original's "max over q" (see :func:`fit_head`); its metrics."""
        nll, grad_norm = fit_head(lambda feat: self._adversary_nll(feat, batch.reward), distractor_feat, "adversary",
                                  self.method.adversary_iters, optimizers)
        return {"adversary_reward_loss": nll, "adversary_grad_norm": grad_norm}

    def lambda_os(self, env_steps: int) -> float:
        """lambda_os, risen linearly from 0 over ``method.lambda_os_warmup`` env steps where that is set
        (the paper's section 4.5: a distractor reconstruction weighed in slowly, so that the distractor
        model does not take the whole image before the reward can dissociate it)."""
        warmup = self.method.lambda_os_warmup
        return linear_schedule(0.0, self.method.lambda_os, warmup, env_steps) if warmup else self.method.lambda_os

    def losses(self, batch: Batch, optimizers: Optimizers, env_steps: int) -> dict[str, Any]:
        """Fit the adversary, then J_T, J_S and the joint log-likelihood at the current parameters."""
        cfg, method = self.agent_config, self.method
        # s' (the distractor model's) posterior, prior and features beside the task model's
        (post, prior, feat), (post_s, prior_s, feat_s) = LatentModel.observe_together(
            [self.task, self.distractor], batch.obs, batch.action)
        metrics = self.fit_adversaries(feat_s, batch, optimizers)
        with frozen(self.adversary):  # the distractor loss moves the features, never the adversary
            adversary_ll = -self._adversary_nll(feat_s, batch.reward)

        joint_ll = image_log_likelihood(batch.obs, self.joint_decoder(feat, feat_s)["joint"])
        only_ll = image_log_likelihood(batch.obs, self.distractor_only_decoder(feat_s))
        reward_ll, reward_metrics = self.reward_terms(feat, batch.reward)
        kl_loss, task_metrics = self.task.kl_terms(post, prior, cfg.free_nats)
        kl_loss_s, distractor_metrics = self.distractor.kl_terms(post_s, prior_s, cfg.free_nats, "distractor_")

        task_loss = cfg.kl_scale * kl_loss - joint_ll - method.reward_scale * reward_ll  # J_T
        lambda_os = self.lambda_os(env_steps)
        distractor_loss = (method.distractor_kl_scale * kl_loss_s - joint_ll - lambda_os * only_ll
                           + method.lambda_radv * adversary_ll)  # J_S
        metrics.update(**task_metrics, **distractor_metrics, **reward_metrics, model_loss=task_loss.detach(),
                       distractor_model_loss=distractor_loss.detach(), image_loss=-joint_ll.detach(),
                       distractor_only_loss=-only_ll.detach(), adversary_reward_ll=adversary_ll.detach(),
                       lambda_os=torch.tensor(lambda_os))
        return {"task_loss": task_loss, "distractor_loss": distractor_loss, "joint_ll": joint_ll, "post": post,
                "metrics": metrics}

    def compute_gradients(self, batch: Batch, optimizers: Optimizers, env_steps: int) -> tuple[State, dict]:
        terms = self.losses(batch, optimizers, env_steps)
        # One backward pass serves all three groups. J_T and J_S each hold -joint_ll once, and only
        # the joint term reaches both models, so (J_T + J_S + joint_ll) gives the task model dJ_T,
        # the distractor model dJ_S and the joint decoder -d joint_ll; the decoder's optimiser
        # minimises J_T + J_S, i.e. twice the joint term, hence the factor 2.
        (terms["task_loss"] + terms["distractor_loss"] + terms["joint_ll"]).backward()
        for p in self.joint_decoder.parameters():
            if p.grad is not None:
                p.grad.mul_(2.0)
        return terms["post"].detach(), terms["metrics"]
