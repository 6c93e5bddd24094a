"""The few distributions Dreamer needs, as plain tensor functions.

Unit-variance Normals model images, rewards, values and inverse-model actions; diagonal Gaussians
are the V1 RSSM states; a tanh-transformed Normal is the V1 actor. DreamerV2's states are groups of
categoricals, sampled as one-hot vectors with straight-through gradients.
"""

from __future__ import annotations

import functools
import math
from typing import Callable, TypeVar

import torch
import torch.nn.functional as F

from tia.models import HALF_LOG_2PI

Fn = TypeVar("Fn", bound=Callable)

#: TF-probability's tanh bijector clips |y| to this before atanh.
TANH_CLIP = 0.99999997


def float32(fn: Fn) -> Fn:
    """Run ``fn`` on float32 copies of its tensor arguments with autocast off. Under bfloat16
    autocast (``cuda.bf16``) the networks run in bfloat16, but sums of log-likelihoods, KLs and
    returns lose too much in its 8-bit mantissa; without autocast this adds one check per call."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        device = next((a.device.type for a in args if isinstance(a, torch.Tensor)), "cpu")
        if not torch.is_autocast_enabled(device):
            return fn(*args, **kwargs)
        args = tuple(a.float() if isinstance(a, torch.Tensor) else a for a in args)
        with torch.autocast(device, enabled=False):
            return fn(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


@float32
def unit_normal_log_prob(x: torch.Tensor, mean: torch.Tensor, event_dims: int) -> torch.Tensor:
    """log N(x; mean, 1) summed over the last ``event_dims`` dims (constant included, as the original)."""
    log_prob = -0.5 * (x - mean) ** 2 - HALF_LOG_2PI
    return log_prob.sum(dim=tuple(range(-event_dims, 0))) if event_dims else log_prob


@float32
def image_log_likelihood(target: torch.Tensor, mean: torch.Tensor) -> torch.Tensor:
    """Batch-mean log N(target; mean, 1) of images (*B, H, W, C), each summed over H, W, C: the
    value of ``unit_normal_log_prob(target, mean, 3).mean()`` in one fused squared-error kernel
    (forward and backward), which at the miniature's sizes is several times faster than its five
    image-sized steps."""
    images = target.shape[:-3].numel()
    return -0.5 * F.mse_loss(mean, target, reduction="sum") / images - HALF_LOG_2PI * target.shape[-3:].numel()


@float32
def diag_gaussian_kl(mean1: torch.Tensor, std1: torch.Tensor, mean2: torch.Tensor,
                     std2: torch.Tensor) -> torch.Tensor:
    """KL(N(mean1, std1) || N(mean2, std2)) summed over the last dim."""
    var_ratio = (std1 / std2) ** 2
    mahalanobis = ((mean1 - mean2) / std2) ** 2
    return 0.5 * (var_ratio + mahalanobis - 1 - torch.log(var_ratio)).sum(-1)


@float32
def diag_gaussian_entropy(std: torch.Tensor) -> torch.Tensor:
    return (0.5 + HALF_LOG_2PI + torch.log(std)).sum(-1)


@float32
def bernoulli_log_prob(target: torch.Tensor, logits: torch.Tensor) -> torch.Tensor:
    """log Bernoulli(target; sigmoid(logits)) elementwise, for soft targets in [0, 1] too (minus the
    binary cross-entropy, as TF's Bernoulli): DreamerV2's discount head."""
    return -F.binary_cross_entropy_with_logits(logits, target, reduction="none")


def one_hot_sample(logits: torch.Tensor) -> torch.Tensor:
    """A one-hot sample per categorical over the last dim of logits (*B, K), with the straight-through
    gradient of its probabilities (sample + (p - stop_grad(p))), as the original's ``OneHotDist``."""
    probs = logits.float().softmax(-1)
    index = torch.multinomial(probs.reshape(-1, probs.shape[-1]), 1).reshape(probs.shape[:-1])
    sample = F.one_hot(index, probs.shape[-1]).to(probs.dtype)
    return sample + (probs - probs.detach())  # (*B, K); exactly one-hot in value


@float32
def categorical_kl(p_logits: torch.Tensor, q_logits: torch.Tensor) -> torch.Tensor:
    """KL(p || q) of independent categoricals: logits (*B, L, K), summed over the L latents."""
    p_log = p_logits.log_softmax(-1)
    return (p_log.exp() * (p_log - q_logits.log_softmax(-1))).sum((-2, -1))


@float32
def categorical_entropy(logits: torch.Tensor) -> torch.Tensor:
    """Entropy of independent categoricals: logits (*B, L, K), summed over the L latents."""
    log = logits.log_softmax(-1)
    return -(log.exp() * log).sum((-2, -1))


class TanhNormal:
    """Independent Normal(mean, std) over the last dim pushed through tanh (the Dreamer actor); in
    float32 even under bfloat16 autocast (its pointwise operations then stay float32)."""

    def __init__(self, mean: torch.Tensor, std: torch.Tensor):
        self.mean, self.std = mean.float(), std.float()  # (*B, A); no copy when already float32

    def rsample(self, shape: tuple[int, ...] = ()) -> torch.Tensor:
        noise = torch.randn(shape + self.mean.shape, dtype=self.mean.dtype, device=self.mean.device)
        return torch.tanh(self.mean + self.std * noise)

    def log_prob(self, y: torch.Tensor) -> torch.Tensor:
        y = y.clamp(-TANH_CLIP, TANH_CLIP)
        x = torch.atanh(y)
        base = -0.5 * ((x - self.mean) / self.std) ** 2 - torch.log(self.std) - HALF_LOG_2PI
        # log|d tanh(x)/dx| = log(1 - tanh(x)^2), in the numerically stable form TF uses.
        log_det = 2.0 * (math.log(2.0) - x - F.softplus(-2.0 * x))
        return (base - log_det).sum(-1)

    def mode(self, samples: int) -> torch.Tensor:
        """The most likely of ``samples`` draws, as the original's sample-based mode."""
        draws = self.rsample((samples,))  # (samples, *B, A)
        best = self.log_prob(draws).argmax(0)  # (*B,)
        return torch.gather(draws, 0, best[None, ..., None].expand(1, *draws.shape[1:])).squeeze(0)
