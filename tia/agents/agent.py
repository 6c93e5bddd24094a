"""The agent: a world model of the chosen method, its behaviour learner (V1's or V2's), their
optimisers, the update (all gradients first, then every step, as the original's TF semantics) and
the policy."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
from torch import nn

from tia.agents.optim import OptimGroup, Optimizers
from tia.agents.world_model import Batch, WorldModel
from tia.config import METHODS, Config, DreamerV2Method, resolve
from tia.models.networks import count_parameters
from tia.models.rssm import State

#: The behaviour learner's optimiser groups, after the world model's.
BEHAVIOR_GROUPS = ("actor", "value")


def build_world_model(config: Config, image_shape: tuple[int, int, int], action_dim: int) -> WorldModel:
    """The world model of the config's method, as its entry in :data:`tia.config.METHODS` names it."""
    size, _, channels = image_shape
    return resolve(METHODS[config.method.name].world_model).from_config(config, size, channels, action_dim)


class PolicyState(NamedTuple):
    """What the policy carries between steps of one episode."""

    latent: State  # (1, *) task-model posterior
    action: torch.Tensor  # (1, A) the previous action


def preprocess_obs(obs: np.ndarray | torch.Tensor, device: torch.device | str) -> torch.Tensor:
    """uint8 images (..., H, W, C) -> float in [-0.5, 0.5] (reference section 1.2)."""
    return torch.as_tensor(obs, device=device).float() / 255.0 - 0.5


class Agent(nn.Module):
    """World model, behaviour and their optimisers on ``device``; on CUDA, ``config.cuda`` picks fused
    Adam and bfloat16 autocast of the update."""

    def __init__(self, config: Config, image_shape: tuple[int, int, int], action_dim: int,
                 device: torch.device | str = "cpu"):
        super().__init__()
        device = torch.device(device)
        self.config = config
        self.action_dim = action_dim
        self.world_model = build_world_model(config, image_shape, action_dim)
        self.behavior = resolve(METHODS[config.method.name].behavior).from_config(
            config, self.world_model.task.feat_size, action_dim)
        self.to(device)
        agent, on_cuda = config.agent, device.type == "cuda"
        self.groups = self.world_model.optim_groups() + [
            OptimGroup("actor", [self.behavior.actor], agent.actor_lr),
            OptimGroup("value", [self.behavior.value], agent.value_lr)]
        weight_decay = config.method.weight_decay if isinstance(config.method, DreamerV2Method) else 0.0
        self.optimizers = Optimizers(self.groups, agent.adam_eps, agent.grad_clip,
                                     fused=on_cuda and config.cuda.fused_adam, weight_decay=weight_decay)
        self.autocast_bf16 = on_cuda and config.cuda.bf16
        # Order of the original's updates: model (and TIA's distractor, decode), actor, value.
        self.outer_groups = [g.name for g in self.groups if g.name not in self.world_model.inner_groups]

    @property
    def device(self) -> torch.device:
        return next(self.parameters()).device

    def parameter_counts(self) -> dict[str, int]:
        counts = {g.name: sum(p.numel() for p in g.parameters()) for g in self.groups}
        counts["world_model"] = count_parameters(self.world_model)
        counts["total"] = count_parameters(self)
        return counts

    # ---- learning ------------------------------------------------------------------------------
    def compute_gradients(self, batch: Batch, env_steps: int = 0,
                          skip: frozenset[str] = frozenset()) -> dict[str, torch.Tensor]:
        """Every outer group's gradient at the current parameters (no imagination when ``skip`` holds
        both behaviour groups); nothing but inner groups moves. ``env_steps`` (of the run so far)
        drives the schedules (TIA's lambda_os warm-up, V2's behaviour). Metrics are detached scalar
        tensors on the device: nothing here waits for the device."""
        self.optimizers.zero_grad()
        post, metrics = self.world_model.compute_gradients(batch, self.optimizers, env_steps)
        if not skip >= set(BEHAVIOR_GROUPS):
            metrics.update(self.behavior.compute_gradients(self.world_model, self.imagination_start_states(post),
                                                           env_steps))
        return {k: v.detach().float() for k, v in metrics.items()}

    def imagination_start_states(self, post: State) -> State:
        """The states imagination starts from, (N, *): the behaviour learner's start states of the
        posterior ``post``, or ``imagine_starts`` of them drawn at random."""
        start = self.behavior.start_states(post)  # (N, *)
        starts = self.config.agent.imagine_starts
        if starts:
            keep = torch.randperm(start.deter.shape[0], device=start.deter.device)[:starts]
            start = start.map(lambda x: x[keep])
        return start

    def apply_gradients(self, skip: frozenset[str] = frozenset()) -> dict[str, torch.Tensor]:
        """One step of every outer group but those in ``skip``."""
        return {f"{name}_grad_norm": self.optimizers.step(name) for name in self.outer_groups if name not in skip}

    def update(self, batch: Batch, env_steps: int = 0, skip: frozenset[str] = frozenset()) -> dict[str, torch.Tensor]:
        """One update: the world model, then the actor and value in its imagination; the behaviour
        groups in ``skip`` (of :data:`BEHAVIOR_GROUPS`) do not move."""
        with torch.autocast(self.device.type, torch.bfloat16, enabled=self.autocast_bf16):
            metrics = self.compute_gradients(batch, env_steps, skip)
        metrics.update(self.apply_gradients(skip))
        return metrics

    # ---- acting --------------------------------------------------------------------------------
    def initial_policy_state(self) -> PolicyState:
        device = self.device
        return PolicyState(self.world_model.task.rssm.initial(1, device),
                           torch.zeros(1, self.action_dim, device=device))

    @torch.inference_mode()  # as no_grad, without view and version tracking: less overhead on the ~50 small ops
    def act(self, obs: np.ndarray, state: PolicyState, explore: bool) -> tuple[np.ndarray, PolicyState]:
        """One action for one observation (H, W, C) uint8, exploring (collection) or not (evaluation),
        as the behaviour learner's ``policy_action`` picks it."""
        task = self.world_model.task
        embed = task.encoder(preprocess_obs(obs[None], self.device))
        latent = task.rssm.posterior_step(state.latent, state.action, embed)
        action = self.behavior.policy_action(task.rssm.feat(latent), explore)
        return action[0].cpu().numpy(), PolicyState(latent, action)

    # ---- checkpoints ---------------------------------------------------------------------------
    def training_state(self) -> dict:
        return {"modules": self.state_dict(), "optimizers": self.optimizers.state_dict()}

    def load_training_state(self, state: dict) -> None:
        self.load_state_dict(state["modules"])
        self.optimizers.load_state_dict(state["optimizers"])
