"""TIA on DreamerV2 for Atari (reference section 5.4): task and distractor models with discrete RSSMs
of one size, the mask-mixed joint decoder on 1-channel frames, a distractor-only decoder, and two
adversaries (reward and discount) fitted on the detached distractor features."""

from __future__ import annotations

import torch

from tia.agents.dreamerv2 import (ACTIVATION, V2WorldModel, balanced_kl_terms, discount_log_likelihood, head,
                                  reward_target)
from tia.agents.optim import OptimGroup, Optimizers
from tia.agents.tia import JointDecoder, TaskDistractorPanels, fit_head
from tia.agents.world_model import Batch, LatentModel, frozen, head_log_likelihood
from tia.config import AgentConfig, Config, TIAV2Method
from tia.models.distributions import image_log_likelihood
from tia.models.networks import ConvDecoder
from tia.models.rssm import DiscreteState
from tia.models.sizes import Sizes, distractor_sizes, task_sizes


class TIAV2WorldModel(TaskDistractorPanels, V2WorldModel):
    """J_T = KL - log p(o | s, s') - log p(r | s) - discount_scale log p(d | s);
    J_S = KL' - log p(o | s, s') - lambda_os log p_only(o | s') + lambda_radv log q_r(r | s')
    + lambda_discount_adv log q_d(d | s').

    Optimiser groups (reference section 5.4, item 7): ``model`` (task encoder and RSSM, reward and
    discount heads, the joint decoder) on J_T; ``distractor`` (distractor encoder and RSSM, the
    distractor-only decoder, the joint decoder again, with its own Adam state) on J_S;
    ``adversary_reward`` and ``adversary_discount``, stepped inside the update.
    """

    inner_groups = ("adversary_reward", "adversary_discount")

    def __init__(self, task: Sizes, distractor: Sizes, classes: int, agent: AgentConfig, method: TIAV2Method,
                 image_size: int, channels: int, action_dim: int):
        super().__init__(agent)
        self.method = method
        self.task = LatentModel(task.cnn_depth, task.deter, task.stoch, image_size, channels, action_dim, classes,
                                ACTIVATION)
        self.reward = head(self.task.feat_size, task.units)
        self.discount = head(self.task.feat_size, task.units)
        self.distractor = LatentModel(distractor.cnn_depth, distractor.deter, distractor.stoch, image_size, channels,
                                      action_dim, classes, ACTIVATION)
        feat_s = self.distractor.feat_size
        self.distractor_only_decoder = ConvDecoder(feat_s, distractor.cnn_depth, image_size, channels, ACTIVATION)
        self.adversary_reward = head(feat_s, distractor.units)
        self.adversary_discount = head(feat_s, distractor.units)
        self.joint_decoder = JointDecoder(self.task.feat_size, task.cnn_depth, feat_s, distractor.cnn_depth,
                                          image_size, channels, ACTIVATION)

    @classmethod
    def from_config(cls, config: Config, image_size: int, channels: int, action_dim: int) -> "TIAV2WorldModel":
        return cls(task_sizes(config.model), distractor_sizes(config.model), config.method.classes, config.agent,
                   config.method, image_size, channels, action_dim)

    def optim_groups(self) -> list[OptimGroup]:
        lr, adversary_lr = self.agent_config.model_lr, self.method.adversary_lr
        return [OptimGroup("model", [self.task, self.reward, self.discount, self.joint_decoder], lr),
                OptimGroup("distractor", [self.distractor, self.distractor_only_decoder, self.joint_decoder], lr,
                           shares=True),
                OptimGroup("adversary_reward", [self.adversary_reward], adversary_lr),
                OptimGroup("adversary_discount", [self.adversary_discount], adversary_lr)]

    def _adversary_nll(self, group: str, feat_s: torch.Tensor, batch: Batch) -> torch.Tensor:
        """The NLL of the adversary of optimiser ``group`` on the distractor features."""
        if group == "adversary_reward":
            return -head_log_likelihood(self.adversary_reward, feat_s, reward_target(batch.reward, self.method))
        return -discount_log_likelihood(self.adversary_discount, feat_s, batch, self.agent_config)

    def fit_adversaries(self, feat_s: torch.Tensor, batch: Batch, optimizers: Optimizers) -> dict:
        """Each adversary's inner fit (see :func:`tia.agents.tia.fit_head`); their metrics."""
        metrics = {}
        for group in self.inner_groups:
            nll, grad_norm = fit_head(lambda f: self._adversary_nll(group, f, batch), feat_s, group,
                                      self.method.adversary_iters, optimizers)
            metrics.update({f"{group}_loss": nll, f"{group}_grad_norm": grad_norm})
        return metrics

    def losses(self, batch: Batch, optimizers: Optimizers) -> dict:
        """Fit both adversaries, then J_T, J_S and the joint log-likelihood at the current parameters."""
        method = self.method
        post, prior, feat = self.task.observe(batch.obs, batch.action)
        post_s, prior_s, feat_s = self.distractor.observe(batch.obs, batch.action)
        metrics = self.fit_adversaries(feat_s, batch, optimizers)
        with frozen(self.adversary_reward, self.adversary_discount):  # J_S moves the features, not the adversaries
            adversary_nlls = {group: self._adversary_nll(group, feat_s, batch) for group in self.inner_groups}

        joint_ll = image_log_likelihood(batch.obs, self.joint_decoder(feat, feat_s)["joint"])
        only_ll = image_log_likelihood(batch.obs, self.distractor_only_decoder(feat_s))
        heads_ll, head_metrics = self.head_terms(feat, batch)
        kl_loss, task_metrics = balanced_kl_terms(self.task.rssm, post, prior, method)
        kl_loss_s, distractor_metrics = balanced_kl_terms(self.distractor.rssm, post_s, prior_s, method, "distractor_")

        kl_scale = self.agent_config.kl_scale
        task_loss = kl_scale * kl_loss - joint_ll - heads_ll  # J_T
        distractor_loss = (kl_scale * kl_loss_s - joint_ll - method.lambda_os * only_ll
                           - method.lambda_radv * adversary_nlls["adversary_reward"]
                           - method.lambda_discount_adv * adversary_nlls["adversary_discount"])  # J_S
        metrics.update(**task_metrics, **distractor_metrics, **head_metrics, model_loss=task_loss.detach(),
                       distractor_model_loss=distractor_loss.detach(), image_loss=-joint_ll.detach(),
                       distractor_only_loss=-only_ll.detach())
        return {"task_loss": task_loss, "distractor_loss": distractor_loss, "joint_ll": joint_ll, "post": post,
                "metrics": metrics}

    def compute_gradients(self, batch: Batch, optimizers: Optimizers, env_steps: int) -> tuple[DiscreteState, dict]:
        terms = self.losses(batch, optimizers)
        # One backward pass: J_T and J_S each hold -joint_ll once and only the joint term reaches both
        # models, so (J_T + J_S + joint_ll) leaves the task model dJ_T, the distractor model dJ_S and the
        # joint decoder -d joint_ll, which is its gradient in both J_T and J_S: the ``model`` and
        # ``distractor`` optimisers each step it from that gradient (unlike V1's doubled single step).
        (terms["task_loss"] + terms["distractor_loss"] + terms["joint_ll"]).backward()
        return terms["post"].detach(), terms["metrics"]
