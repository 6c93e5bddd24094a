"""What every world model shares: the batch contract, the encoder+RSSM "latent model", reward terms."""

from __future__ import annotations

import contextlib
from typing import TYPE_CHECKING, Iterator, NamedTuple

import torch
from torch import nn

from tia.agents.optim import OptimGroup, Optimizers
from tia.config import AgentConfig
from tia.models import HALF_LOG_2PI
from tia.models.distributions import diag_gaussian_entropy, unit_normal_log_prob
from tia.models.networks import MLP, ConvEncoder
from tia.models.rssm import RSSM, DiscreteRSSM, State, observe_jointly

if TYPE_CHECKING:
    from tia.config import Config
    from tia.models.sizes import Sizes

REWARD_LAYERS = 2


class Batch(NamedTuple):
    """Training sequences. Index t holds (o_t, a_{t-1}, r_t, d_t): the action stored with an
    observation is the one that led into it (reference section 1.2); d_t is 0 where the episode
    terminated, else 1 (DreamerV2's discount target)."""

    obs: torch.Tensor  # (B, T, H, W, C) float in [-0.5, 0.5]
    action: torch.Tensor  # (B, T, A)
    reward: torch.Tensor  # (B, T)
    discount: torch.Tensor  # (B, T)


@contextlib.contextmanager
def frozen(*modules: nn.Module) -> Iterator[None]:
    """Build graphs that pass gradients *through* these modules without computing gradients *for* them."""
    params = [p for m in modules for p in m.parameters() if p.requires_grad]
    for p in params:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p in params:
            p.requires_grad_(True)


class LatentModel(nn.Module):
    """Conv encoder + RSSM: one "model" of the paper (Dreamer has one, TIA two). With ``classes`` the
    RSSM is DreamerV2's discrete one (``stoch`` categoricals of ``classes`` classes)."""

    def __init__(self, depth: int, deter: int, stoch: int, image_size: int, channels: int, action_dim: int,
                 classes: int = 0, activation: str = "relu"):
        super().__init__()
        self.encoder = ConvEncoder(depth, image_size, channels, activation)
        if classes:
            self.rssm: RSSM = DiscreteRSSM(stoch, classes, deter, deter, action_dim, self.encoder.out_dim)
        else:
            self.rssm = RSSM(stoch, deter, deter, action_dim, self.encoder.out_dim)

    @property
    def feat_size(self) -> int:
        return self.rssm.feat_size

    def observe(self, obs: torch.Tensor, action: torch.Tensor) -> tuple[State, State, torch.Tensor]:
        """Posterior and prior states (B, T, *) and posterior features (B, T, F)."""
        post, prior = self.rssm.observe(self.encoder(obs), action)
        return post, prior, self.rssm.feat(post)

    @staticmethod
    def observe_together(models: list["LatentModel"], obs: torch.Tensor,
                         action: torch.Tensor) -> list[tuple[State, State, torch.Tensor]]:
        """:meth:`observe` of several Gaussian latent models on one batch, their RSSMs filtered in one
        step loop (:func:`tia.models.rssm.observe_jointly`)."""
        filtered = observe_jointly([m.rssm for m in models], [m.encoder(obs) for m in models], action)
        return [(post, prior, m.rssm.feat(post)) for m, (post, prior) in zip(models, filtered)]

    @staticmethod
    def kl_terms(post: State, prior: State, free_nats: float, prefix: str = "") -> tuple[torch.Tensor, dict]:
        """Free nats on the batch-mean KL, as the original: below ``free_nats`` no KL gradient flows."""
        kl = RSSM.kl(post, prior).mean()
        metrics = {f"{prefix}kl": kl.detach(), f"{prefix}prior_ent": diag_gaussian_entropy(prior.std).mean().detach(),
                   f"{prefix}post_ent": diag_gaussian_entropy(post.std).mean().detach()}
        return kl.clamp(min=free_nats), metrics


class WorldModel(nn.Module):
    """Base class. ``task`` and ``reward`` drive acting and imagination; subclasses add their losses.

    Contract of :meth:`compute_gradients`: given a batch (and the run's env steps so far, which drive
    the loss weights' schedules), leave in ``.grad`` of every parameter of
    the *outer* optimiser groups the gradient of that group's loss, at the current parameter values
    (no outer parameter moves), step the *inner* groups itself, and return the detached task
    posterior for imagination plus scalar metrics.
    """

    inner_groups: tuple[str, ...] = ()
    task: LatentModel
    reward: MLP

    def __init__(self, agent: AgentConfig):
        super().__init__()
        self.agent_config = agent
        # Running mean of every reward seen in training batches: the "mean predictor" of the paper's
        # reward-dissociation figure (Fig. 8).
        self.register_buffer("reward_sum", torch.zeros((), dtype=torch.float64))
        self.register_buffer("reward_count", torch.zeros((), dtype=torch.float64))

    @classmethod
    def from_config(cls, config: "Config", image_size: int, channels: int, action_dim: int) -> "WorldModel":
        """The world model a run's config describes (the constructor of :func:`tia.agents.agent.build_world_model`)."""
        raise NotImplementedError

    def optim_groups(self) -> list[OptimGroup]:
        raise NotImplementedError

    def compute_gradients(self, batch: Batch, optimizers: Optimizers, env_steps: int) -> tuple[State, dict]:
        raise NotImplementedError

    def reconstruct(self, batch: Batch) -> dict[str, torch.Tensor]:
        """Images for the rendering figures, each (B, T, H, W, C) in [-0.5, 0.5] (masks in [0, 1])."""
        raise NotImplementedError

    def reward_terms(self, feat: torch.Tensor, reward: torch.Tensor) -> tuple[torch.Tensor, dict]:
        """Task reward log-likelihood, and the NLLs of the task head and of the running-mean predictor."""
        reward_ll = head_log_likelihood(self.reward, feat, reward)
        metrics = {"reward_loss": -reward_ll.detach(), "mean_predictor_loss": self._mean_predictor_nll(reward)}
        return reward_ll, metrics

    @torch.no_grad()
    def _mean_predictor_nll(self, reward: torch.Tensor) -> torch.Tensor:
        mean = self.reward_sum / self.reward_count.clamp(min=1)
        nll = (0.5 * (reward.double() - mean) ** 2).mean() + HALF_LOG_2PI
        self.reward_sum += reward.double().sum()
        self.reward_count += reward.numel()
        return nll.float()


def head_log_likelihood(head: nn.Module, feat: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Batch-mean log N(target; head(feat), 1) of a scalar head (reward heads and adversaries)."""
    return unit_normal_log_prob(target, head(feat).squeeze(-1), 0).mean()


def reward_head(feat_size: int, units: int) -> MLP:
    return MLP(feat_size, 1, units, REWARD_LAYERS)


class SingleModelWorldModel(WorldModel):
    """One latent model and one optimiser: loss = kl_scale * max(KL, free_nats) - observation
    log-likelihood - reward log-likelihood. Dreamer and Dreamer-Inverse differ only in the
    observation term, which subclasses provide with :meth:`observation_terms`."""

    def __init__(self, sizes: "Sizes", agent: AgentConfig, image_size: int, channels: int, action_dim: int):
        super().__init__(agent)
        self.task = LatentModel(sizes.cnn_depth, sizes.deter, sizes.stoch, image_size, channels, action_dim)
        self.reward = reward_head(self.task.feat_size, sizes.units)

    def observation_terms(self, feat: torch.Tensor, batch: Batch) -> tuple[torch.Tensor, dict]:
        """(mean log-likelihood of the observation term, its metrics) from posterior features (B, T, F)."""
        raise NotImplementedError

    def optim_groups(self) -> list[OptimGroup]:
        return [OptimGroup("model", [self], self.agent_config.model_lr)]

    def compute_gradients(self, batch: Batch, optimizers: Optimizers, env_steps: int) -> tuple[State, dict]:
        cfg = self.agent_config
        post, prior, feat = self.task.observe(batch.obs, batch.action)
        kl_loss, metrics = self.task.kl_terms(post, prior, cfg.free_nats)
        observation_ll, observation_metrics = self.observation_terms(feat, batch)
        reward_ll, reward_metrics = self.reward_terms(feat, batch.reward)
        loss = cfg.kl_scale * kl_loss - observation_ll - reward_ll
        loss.backward()
        metrics.update(**observation_metrics, **reward_metrics, model_loss=loss.detach())
        return post.detach(), metrics
