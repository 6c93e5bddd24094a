"""Recurrent state-space models: Dreamer V1's Gaussian one (reference section 1.5) and DreamerV2's
discrete one (32 categoricals of 32 classes, a layer-normalised GRU, KL balancing)."""

from __future__ import annotations

from typing import NamedTuple, TypeVar

import torch
import torch.nn.functional as F
from torch import nn

from tia.models.distributions import categorical_kl, diag_gaussian_kl, one_hot_sample
from tia.models.networks import keras_init_

MIN_STD = 0.1


class State(NamedTuple):
    """An RSSM state; every field has the same leading batch shape (*B)."""

    mean: torch.Tensor  # (*B, S)
    std: torch.Tensor  # (*B, S)
    stoch: torch.Tensor  # (*B, S)
    deter: torch.Tensor  # (*B, D)

    def map(self, fn) -> "State":
        return _map(self, fn)

    def detach(self) -> "State":
        return _map(self, torch.Tensor.detach)


class DiscreteState(NamedTuple):
    """A discrete RSSM state, flat over its latents (L categoricals of K classes, S = L K)."""

    logits: torch.Tensor  # (*B, S)
    stoch: torch.Tensor  # (*B, S): L one-hot vectors, straight-through
    deter: torch.Tensor  # (*B, D)

    def map(self, fn) -> "DiscreteState":
        return _map(self, fn)

    def detach(self) -> "DiscreteState":
        return _map(self, torch.Tensor.detach)


AnyState = TypeVar("AnyState", State, DiscreteState)


def _map(state: AnyState, fn) -> AnyState:
    return type(state)(*(fn(x) for x in state))


def stack_states(states: list[AnyState], dim: int) -> AnyState:
    return type(states[0])(*(torch.stack(xs, dim) for xs in zip(*states)))


class RSSM(nn.Module):
    """GRU core with a Gaussian prior p(s_t | h_t) and posterior q(s_t | h_t, e_t); std = softplus + 0.1.

    The first layer of the prior sees [stoch, action] and that of the posterior [deter, embed]; the
    parts of those layers that only touch the action or the embedding are applied to a whole
    sequence at once (same parameters and result as the concatenated layer, far fewer small matmuls).
    """

    def __init__(self, stoch: int, deter: int, hidden: int, action_dim: int, embed_dim: int):
        super().__init__()
        self.stoch_size, self.deter_size = stoch, deter
        self.img_in = nn.Linear(stoch + action_dim, hidden)
        self.cell = self._make_cell(hidden, deter)
        self.img_out = nn.Linear(deter, hidden)
        self.img_dist = nn.Linear(hidden, self._stats_size(stoch))
        self.obs_in = nn.Linear(deter + embed_dim, hidden)
        self.obs_dist = nn.Linear(hidden, self._stats_size(stoch))
        keras_init_(self)

    @staticmethod
    def _make_cell(hidden: int, deter: int) -> nn.Module:
        return nn.GRUCell(hidden, deter)

    @staticmethod
    def _stats_size(stoch: int) -> int:
        return 2 * stoch  # mean and pre-softplus std

    @property
    def feat_size(self) -> int:
        return self.stoch_size + self.deter_size

    def initial(self, batch: int, device: torch.device | str = "cpu") -> State:
        zeros = lambda size: torch.zeros(batch, size, device=device)  # noqa: E731
        return State(zeros(self.stoch_size), zeros(self.stoch_size), zeros(self.stoch_size), zeros(self.deter_size))

    @staticmethod
    def feat(state: State) -> torch.Tensor:
        return torch.cat([state.stoch, state.deter], -1)  # (*B, S + D)

    def _state(self, stats: torch.Tensor, deter: torch.Tensor) -> State:
        mean, pre_std = stats.chunk(2, -1)
        std = F.softplus(pre_std) + MIN_STD
        stoch = mean + std * torch.randn_like(mean)
        return State(mean, std, stoch, deter)

    # Split first layers: W [x, y] + b == W_x x + (W_y y + b).
    def _action_part(self, action: torch.Tensor) -> torch.Tensor:
        return F.linear(action, self.img_in.weight[:, self.stoch_size:], self.img_in.bias)

    def _embed_part(self, embed: torch.Tensor) -> torch.Tensor:
        return F.linear(embed, self.obs_in.weight[:, self.deter_size:], self.obs_in.bias)

    def _deter_step(self, prev, action_part: torch.Tensor) -> torch.Tensor:
        """The GRU's next deterministic state (B, D) from the previous state and the action's part."""
        x = F.elu(F.linear(prev.stoch, self.img_in.weight[:, :self.stoch_size]) + action_part)
        return self.cell(x, prev.deter)

    def _prior(self, deter: torch.Tensor) -> State:
        """The prior p(s | h) of deterministic states (*B, D)."""
        return self._state(self.img_dist(F.elu(self.img_out(deter))), deter)

    def _posterior(self, deter: torch.Tensor, embed_part: torch.Tensor) -> State:
        x = F.elu(F.linear(deter, self.obs_in.weight[:, :self.deter_size]) + embed_part)
        return self._state(self.obs_dist(x), deter)

    def img_step(self, prev: State, action: torch.Tensor) -> State:
        """Prior one step ahead; action (B, A) is the action taken in ``prev``."""
        return self._prior(self._deter_step(prev, self._action_part(action)))

    def obs_step(self, prev: State, action: torch.Tensor, embed: torch.Tensor) -> tuple[State, State]:
        """(posterior, prior) for one step; action (B, A) led into the observation embedded as (B, E)."""
        prior = self.img_step(prev, action)
        return self._posterior(prior.deter, self._embed_part(embed)), prior

    def posterior_step(self, prev: State, action: torch.Tensor, embed: torch.Tensor) -> State:
        """:meth:`obs_step`'s posterior alone, bit for bit (acting needs no prior). The prior's
        sample noise is still drawn and dropped: the random stream, and with it every episode a
        policy collects, stays that of :meth:`obs_step`; its layers are not run."""
        deter = self._deter_step(prev, self._action_part(action))
        torch.randn_like(prev.stoch)  # the prior sample's noise, (B, S)
        return self._posterior(deter, self._embed_part(embed))

    def observe(self, embed: torch.Tensor, action: torch.Tensor) -> tuple[State, State]:
        """Filter a sequence: embed (B, T, E), action (B, T, A) with action[:, t] leading into o_t.

        Returns posterior and prior states with fields shaped (B, T, *). Only the GRU and the
        posterior are stepped; the prior's layers, which the filter does not feed back, run once
        on the whole sequence of deterministic states.
        """
        return observe_jointly([self], [embed], action)[0]

    @staticmethod
    def kl(post: State, prior: State) -> torch.Tensor:
        """KL(post || prior) per state, summed over the stochastic dims; gradients reach both sides."""
        return diag_gaussian_kl(post.mean, post.std, prior.mean, prior.std)


class LayerNormGRUCell(nn.Module):
    """DreamerV2's GRU: one dense layer on [input, state], layer-normalised, split into reset,
    candidate and update gates; the update gate's bias starts at -1 so a new cell mostly keeps its state."""

    def __init__(self, input_size: int, hidden_size: int, update_bias: float = -1.0):
        super().__init__()
        self.layer = nn.Linear(input_size + hidden_size, 3 * hidden_size)
        self.norm = nn.LayerNorm(3 * hidden_size, eps=1e-3)  # Keras' epsilon
        self.update_bias = update_bias

    def forward(self, x: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        parts = self.norm(self.layer(torch.cat([x, state], -1)).float()).to(x.dtype)
        reset, candidate, update = parts.chunk(3, -1)
        candidate = torch.tanh(torch.sigmoid(reset) * candidate)
        update = torch.sigmoid(update + self.update_bias)
        return update * candidate + (1 - update) * state  # (B, D)


class DiscreteRSSM(RSSM):
    """DreamerV2's RSSM: the state's stochastic part is ``latents`` one-hot categoricals of ``classes``
    classes each, sampled with straight-through gradients; the GRU is :class:`LayerNormGRUCell`. The
    layers are V1's (the split first layers included), with logits in place of mean and std."""

    def __init__(self, latents: int, classes: int, deter: int, hidden: int, action_dim: int, embed_dim: int):
        super().__init__(latents * classes, deter, hidden, action_dim, embed_dim)
        self.latents, self.classes = latents, classes

    @staticmethod
    def _make_cell(hidden: int, deter: int) -> nn.Module:
        return LayerNormGRUCell(hidden, deter)

    @staticmethod
    def _stats_size(stoch: int) -> int:
        return stoch  # one logit per class of every latent

    def initial(self, batch: int, device: torch.device | str = "cpu") -> DiscreteState:
        zeros = lambda size: torch.zeros(batch, size, device=device)  # noqa: E731
        return DiscreteState(zeros(self.stoch_size), zeros(self.stoch_size), zeros(self.deter_size))

    def grouped(self, flat: torch.Tensor) -> torch.Tensor:
        """(*B, L K) -> (*B, L, K)."""
        return flat.reshape(*flat.shape[:-1], self.latents, self.classes)

    def _state(self, stats: torch.Tensor, deter: torch.Tensor) -> DiscreteState:
        stoch = one_hot_sample(self.grouped(stats)).flatten(-2).to(stats.dtype)
        return DiscreteState(stats, stoch, deter)

    def posterior_step(self, prev: DiscreteState, action: torch.Tensor, embed: torch.Tensor) -> DiscreteState:
        """:meth:`obs_step`'s posterior, the prior computed too: what its multinomial sample draws
        from the random stream is torch's to decide, so it is drawn as :meth:`obs_step` draws it."""
        return self.obs_step(prev, action, embed)[0]

    def observe(self, embed: torch.Tensor, action: torch.Tensor) -> tuple[DiscreteState, DiscreteState]:
        """:meth:`RSSM.observe` for the discrete state, one RSSM at a time."""
        state = self.initial(embed.shape[0], embed.device)
        action_parts, embed_parts = self._action_part(action).unbind(1), self._embed_part(embed).unbind(1)  # T x (B, H)
        posts = []
        for action_part, embed_part in zip(action_parts, embed_parts):
            state = self._posterior(self._deter_step(state, action_part), embed_part)
            posts.append(state)
        post = stack_states(posts, 1)
        return post, self._prior(post.deter)

    def balanced_kl(self, post: DiscreteState, prior: DiscreteState, balance: float, free: float,
                    direction: str) -> tuple[torch.Tensor, torch.Tensor]:
        """(loss, per-state KL) of KL balancing: ``balance`` weighs the term that trains the prior
        towards the (stopped) posterior, 1 - ``balance`` the one that trains the posterior; each
        batch-mean term is floored at ``free`` nats. ``direction`` "original" is the TIA code's
        KL(prior || post) for both terms; "paper" is the DreamerV2 paper's KL(post || prior)."""
        post_logits, prior_logits = self.grouped(post.logits), self.grouped(prior.logits)
        if direction == "original":
            trains_prior = categorical_kl(prior_logits, post_logits.detach())
            trains_post = categorical_kl(prior_logits.detach(), post_logits)
        elif direction == "paper":
            trains_prior = categorical_kl(post_logits.detach(), prior_logits)
            trains_post = categorical_kl(post_logits, prior_logits.detach())
        else:
            raise ValueError(f"unknown KL direction '{direction}'; valid choices: original, paper")
        loss = balance * trains_prior.mean().clamp(min=free) + (1 - balance) * trains_post.mean().clamp(min=free)
        return loss, trains_prior.detach()


def _block_diagonal(matrices: list[torch.Tensor], gates: int = 1) -> torch.Tensor:
    """One matrix from the same layer of several models whose inputs and outputs are concatenated:
    block-diagonal, or with ``gates`` row chunks per matrix (a GRU's gates, mean and std), one
    block-diagonal matrix per chunk, stacked, so every gate stays one slice of the output."""
    if len(matrices) == 1:
        return matrices[0]
    return torch.cat([torch.block_diag(*chunks) for chunks in zip(*(m.chunk(gates, 0) for m in matrices))], 0)


def _concatenated(vectors: list[torch.Tensor], gates: int = 1) -> torch.Tensor:
    """The bias of the layer :func:`_block_diagonal` builds: the vectors (or their gate chunks) concatenated."""
    if len(vectors) == 1:
        return vectors[0]
    return torch.cat([torch.cat(chunks) for chunks in zip(*(v.chunk(gates) for v in vectors))])


def observe_jointly(rssms: list[RSSM], embeds: list[torch.Tensor],
                    action: torch.Tensor) -> list[tuple[State, State]]:
    """:meth:`RSSM.observe` of several Gaussian RSSMs on one action sequence, each with its own
    embeddings (B, T, E_k), in one step loop: their states side by side and each stepped layer
    block-diagonal over them, so that a step costs the operations of one RSSM (at the sizes of
    TIA's task and distractor models, the filter is bound by the number of operations, not by
    their arithmetic). The same function as filtering each on its own; the noise of the samples
    is drawn for all models at once, so the samples differ from those of separate calls.

    Weights are sliced and transposed once per sequence, not once per step.
    """
    if any(isinstance(rssm, DiscreteRSSM) for rssm in rssms):
        raise TypeError("observe_jointly filters Gaussian RSSMs; a DiscreteRSSM observes on its own")
    stoch_sizes, deter_sizes = [r.stoch_size for r in rssms], [r.deter_size for r in rssms]
    stoch_in = _block_diagonal([r.img_in.weight[:, :r.stoch_size] for r in rssms]).t()  # (sum S, sum H)
    gru = (_block_diagonal([r.cell.weight_ih for r in rssms], 3), _block_diagonal([r.cell.weight_hh for r in rssms], 3),
           _concatenated([r.cell.bias_ih for r in rssms], 3), _concatenated([r.cell.bias_hh for r in rssms], 3))
    deter_in = _block_diagonal([r.obs_in.weight[:, :r.deter_size] for r in rssms]).t()  # (sum D, sum H)
    stats_out = _block_diagonal([r.obs_dist.weight for r in rssms], 2).t()  # (sum H, 2 sum S): means, then stds
    stats_bias = _concatenated([r.obs_dist.bias for r in rssms], 2)
    action_parts = torch.cat([r._action_part(action) for r in rssms], -1).unbind(1)  # T x (B, sum H)
    embed_parts = torch.cat([r._embed_part(e) for r, e in zip(rssms, embeds)], -1).unbind(1)  # T x (B, sum H)
    batch = action.shape[0]
    state = State(*(torch.zeros(batch, sum(stoch_sizes), device=action.device) for _ in range(3)),
                  torch.zeros(batch, sum(deter_sizes), device=action.device))
    posts = []
    for action_part, embed_part in zip(action_parts, embed_parts):
        deter = torch.gru_cell(F.elu(torch.mm(state.stoch, stoch_in) + action_part), state.deter, *gru)
        hidden = F.elu(torch.mm(deter, deter_in) + embed_part)
        state = rssms[0]._state(torch.addmm(stats_bias, hidden, stats_out), deter)
        posts.append(state)
    post = stack_states(posts, 1)  # fields (B, T, sum S) and (B, T, sum D)
    per_model = zip(*(x.split(stoch_sizes, -1) for x in post[:3]), post.deter.split(deter_sizes, -1))
    return [(State(*fields), rssm._prior(fields[-1])) for rssm, fields in zip(rssms, per_model)]
