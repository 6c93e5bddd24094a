"""Convolutional encoder/decoders and MLP heads of Dreamer V1 (reference sections 1.3-1.6, 2.2).

Images cross module boundaries as (B, T, H, W, C) floats in [-0.5, 0.5]. Inside, convolutions run
on (N, C, H, W) tensors in channels-last memory, which is a free view of the HWC input and the
fastest layout for CPU convolutions.
"""

from __future__ import annotations

from typing import Callable

import torch
import torch.nn.functional as F
from torch import nn

from tia.models.transposed_conv import conv_transpose2d

#: Per image size: encoder kernels, decoder kernels, and the flattened encoder output in units of d.
#: 64x64 is the original's 64 -> 31 -> 14 -> 6 -> 2 (32d features), mirrored by 1 -> 5 -> 13 -> 30 -> 64.
#: 32x32 is the original's kernel-3 encoder, 32 -> 15 -> 7 -> 3 -> 1 (8d features); the original has no
#: 32x32 decoder, ours mirrors the encoder: 1 -> 3 -> 7 -> 15 -> 32.
CONV_LAYOUTS = {
    64: ((4, 4, 4, 4), (5, 5, 6, 6), 32),
    32: ((3, 3, 3, 3), (3, 3, 3, 4), 8),
}


#: Activations by config name: V1's convolutions use ReLU, DreamerV2 uses ELU everywhere.
ACTIVATIONS: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {"relu": F.relu, "elu": F.elu}


def _activation(name: str) -> Callable[[torch.Tensor], torch.Tensor]:
    if name not in ACTIVATIONS:
        raise ValueError(f"unknown activation '{name}'; valid choices: {', '.join(ACTIVATIONS)}")
    return ACTIVATIONS[name]


def _layout(image_size: int) -> tuple[tuple[int, ...], tuple[int, ...], int]:
    if image_size not in CONV_LAYOUTS:
        raise ValueError(f"image size {image_size} not supported; valid: {sorted(CONV_LAYOUTS)}")
    return CONV_LAYOUTS[image_size]


def keras_init_(module: nn.Module) -> nn.Module:
    """Keras defaults, which the original relies on: glorot-uniform kernels, zero biases,
    orthogonal recurrent kernels (PyTorch's defaults differ)."""
    for layer in module.modules():
        if isinstance(layer, (nn.Linear, nn.Conv2d, nn.ConvTranspose2d)):
            nn.init.xavier_uniform_(layer.weight)
            if layer.bias is not None:
                nn.init.zeros_(layer.bias)
        elif isinstance(layer, nn.GRUCell):
            nn.init.xavier_uniform_(layer.weight_ih)
            nn.init.orthogonal_(layer.weight_hh)
            nn.init.zeros_(layer.bias_ih)
            nn.init.zeros_(layer.bias_hh)
    return module


def to_nchw(images: torch.Tensor) -> torch.Tensor:
    """(N, H, W, C) -> (N, C, H, W) view in channels-last memory (no copy for contiguous input)."""
    return images.permute(0, 3, 1, 2).contiguous(memory_format=torch.channels_last)


def to_nhwc(images: torch.Tensor) -> torch.Tensor:
    """(N, C, H, W) -> (N, H, W, C); contiguous without a copy when the input is channels-last."""
    return images.permute(0, 2, 3, 1).contiguous()


class ConvEncoder(nn.Module):
    """Four stride-2 valid convolutions with ReLU (or ``activation``); channels d, 2d, 4d, 8d."""

    def __init__(self, depth: int, image_size: int, channels: int = 3, activation: str = "relu"):
        super().__init__()
        self.act = _activation(activation)
        kernels, _, out_units = _layout(image_size)
        widths = [channels] + [depth * 2**i for i in range(4)]
        self.convs = nn.ModuleList(nn.Conv2d(widths[i], widths[i + 1], k, stride=2) for i, k in enumerate(kernels))
        self.out_dim = out_units * depth
        keras_init_(self)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        batch_shape = obs.shape[:-3]  # obs: (*B, H, W, C)
        x = to_nchw(obs.reshape(-1, *obs.shape[-3:]))
        *hidden, penultimate, last = self.convs
        for conv in hidden:
            x = self.act(conv(x))
        # Activations that precede a flatten run after the reorder to its (C, H, W) order, so that the
        # gradient coming back has their memory layout: ReLU's backward is 10-25x slower on operands
        # of mixed layouts.
        x = penultimate(x)
        if x.shape[-2:] == last.kernel_size:
            # A valid conv whose kernel covers its whole input is a matmul; the CPU conv kernels,
            # above all their input gradient, are several times slower on this shape.
            x = F.linear(self.act(x.contiguous()).flatten(1), last.weight.flatten(1), last.bias)  # (N, E)
        else:
            x = last(self.act(x)).contiguous()
        return self.act(x).reshape(*batch_shape, self.out_dim)  # (*B, E)


class ConvDecoder(nn.Module):
    """Dense to a 1x1 map, then four stride-2 transposed convolutions; channels 4d, 2d, d, out.

    The output is the mean of a unit-variance Normal per pixel. A mask decoder (TIA) is the same
    network with twice the output channels: mean image followed by as many mask-feature maps.
    Hidden layers use ReLU (or ``activation``).
    """

    def __init__(self, feat_dim: int, depth: int, image_size: int, out_channels: int = 3, activation: str = "relu"):
        super().__init__()
        self.act = _activation(activation)
        _, kernels, in_units = _layout(image_size)
        self.in_dim = in_units * depth
        self.dense = nn.Linear(feat_dim, self.in_dim)
        widths = [self.in_dim, 4 * depth, 2 * depth, depth, out_channels]
        self.deconvs = nn.ModuleList(
            nn.ConvTranspose2d(widths[i], widths[i + 1], k, stride=2) for i, k in enumerate(kernels))
        keras_init_(self)

    def forward(self, feat: torch.Tensor, channel_map: torch.Tensor | None = None) -> torch.Tensor:
        """Images (*B, H, W, out_channels) from features (*B, F); with ``channel_map`` (C', out_channels)
        the images' channels mapped linearly to C', folded into the last layer, which is linear: one
        transposed conv to C' channels instead of an image-sized matmul after it."""
        batch_shape = feat.shape[:-1]  # feat: (*B, F)
        x = self.dense(feat.reshape(-1, feat.shape[-1]))  # (N, in_dim), the 1x1 map
        # A transposed conv of a 1x1 map is a matmul: (N, Cin) @ (Cin, Cout k k). PyTorch's CPU
        # kernel is several times slower on this shape, so compute it as the matmul it is.
        first = self.deconvs[0]
        k = first.kernel_size[0]
        x = (x @ first.weight.reshape(self.in_dim, -1)).reshape(-1, first.out_channels, k, k)
        x = self.act(x + first.bias[None, :, None, None])  # (N, 4d, k, k)
        *hidden, last = self.deconvs[1:]
        for deconv in hidden:
            x = self.act(conv_transpose2d(x, deconv.weight, deconv.bias, deconv.stride[0]))
        weight, bias = last.weight, last.bias  # (Cin, Cout, k, k), (Cout,)
        if channel_map is not None:
            weight, bias = torch.einsum("oc,ickl->iokl", channel_map, weight), channel_map @ bias
        x = conv_transpose2d(x, weight, bias, last.stride[0])
        x = to_nhwc(x)
        return x.reshape(*batch_shape, *x.shape[1:])  # (*B, H, W, out_channels or C')


class MLP(nn.Module):
    """``layers`` hidden ELU layers of ``units``, then a linear output."""

    def __init__(self, in_dim: int, out_dim: int, units: int, layers: int):
        super().__init__()
        dims = [in_dim] + [units] * layers
        self.hidden = nn.ModuleList(nn.Linear(a, b) for a, b in zip(dims[:-1], dims[1:]))
        self.out = nn.Linear(dims[-1], out_dim)
        keras_init_(self)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for layer in self.hidden:
            x = F.elu(layer(x))
        return self.out(x)


def count_parameters(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())
