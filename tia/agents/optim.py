"""Named Adam optimisers with a global-norm clip each (reference section 1.9)."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn


@dataclass
class OptimGroup:
    """Parameters that one optimiser updates."""

    name: str
    modules: list[nn.Module]
    lr: float
    # May hold parameters an earlier group holds too: each group then steps them with its own Adam
    # state from the same raw gradient (DreamerV2 TIA's joint decoder, in the task and the distractor
    # optimisers as the original). Off, sharing is refused: it would usually be a mistake.
    shares: bool = False

    def parameters(self) -> list[nn.Parameter]:
        return [p for module in self.modules for p in module.parameters()]


class Optimizers:
    """One Adam per group (TF's betas; TF's epsilon value, applied PyTorch-style: see docs/deviations.md).

    ``weight_decay`` is DreamerV2's decoupled decay: every parameter of a group is multiplied by
    (1 - weight_decay) before its Adam step, not scaled by the learning rate (unlike AdamW).
    """

    def __init__(self, groups: list[OptimGroup], eps: float, clip: float, fused: bool = False,
                 weight_decay: float = 0.0):
        self.clip, self.weight_decay = clip, weight_decay
        self.params = {g.name: g.parameters() for g in groups}
        self.settings = {g.name: {"lr": g.lr, "eps": eps} for g in groups}
        # fused: one kernel per step on CUDA (the default there); the CPU keeps the per-tensor loop.
        self.adams = {g.name: torch.optim.Adam(self.params[g.name], lr=g.lr, betas=(0.9, 0.999), eps=eps,
                                               fused=fused) for g in groups}
        seen: set[int] = set()
        self.shared: set[int] = set()  # ids of parameters in more than one group
        for group in groups:
            ids = {id(p) for p in self.params[group.name]}
            if seen & ids and not group.shares:
                raise ValueError(f"optimiser group '{group.name}' shares parameters with an earlier group")
            self.shared |= seen & ids
            seen |= ids
        self._raw_grads: dict[int, torch.Tensor] = {}  # of shared parameters, before any group clipped them

    def zero_grad(self, name: str | None = None) -> None:
        for group in [name] if name else self.adams:
            self.adams[group].zero_grad(set_to_none=True)
            for p in self.params[group]:
                self._raw_grads.pop(id(p), None)

    def step(self, name: str) -> torch.Tensor:
        """Clip the group's gradients to the global norm and take one Adam step; returns the pre-clip
        norm as a tensor on the parameters' device (reading it would wait for the device)."""
        params = [p for p in self.params[name] if p.grad is not None]
        if not params:
            return torch.zeros((), device=self.params[name][0].device)
        for p in params:
            if id(p) in self.shared:  # clipping scales in place: every group starts from the raw gradient
                p.grad.copy_(self._raw_grads.setdefault(id(p), p.grad.clone()))
        norm = torch.nn.utils.clip_grad_norm_(params, self.clip)
        if self.weight_decay:
            with torch.no_grad():
                torch._foreach_mul_(self.params[name], 1 - self.weight_decay)
        self.adams[name].step()
        return norm

    def state_dict(self) -> dict:
        return {name: adam.state_dict() for name, adam in self.adams.items()}

    def load_state_dict(self, state: dict) -> None:
        """The saved moments and step counts, with this optimiser's learning rates and epsilon: torch's
        own load would bring back the saved ones, and a branch may have changed them."""
        for name, adam in self.adams.items():
            adam.load_state_dict(state[name])
            for group in adam.param_groups:
                group.update(self.settings[name])
