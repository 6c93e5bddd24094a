"""A strided transposed convolution computed with oneDNN's fast convolution kernels.

PyTorch's CPU ``conv_transpose2d`` runs oneDNN's deconvolution primitive, which at the decoders'
small channel counts is 2-4x slower than the same arithmetic done as other convolution calls
(measured on an Intel Xeon with AVX-512, one thread, 512 images of 32x32):

- a kernel that the stride does not divide (3 with stride 2): the forward pass is exactly the
  input gradient of the adjoint convolution, which oneDNN computes with its backward-data kernel,
  3x faster and bit for bit equal;
- a kernel that the stride divides (4 with stride 2): the sub-pixel form, one stride-1 convolution
  with stride^2 times the output channels whose outputs interleave into the image, 2x faster; it
  sums the same products in another order, so it matches to float32 rounding, not bitwise.

The backward pass is the adjoint convolution for the input gradient and the convolution's weight
gradient with input and output exchanged, both bit for bit what autograd computes for
``conv_transpose2d``; at these sizes it is as fast as autograd's own backward kernel or up to 20 %
faster, except on 8 -> 6 channels (TIA's mask decoders at width 0.5), where it is 25 % slower.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

_conv_backward = torch.ops.aten.convolution_backward


def subpixel_weight(weight: torch.Tensor, stride: int) -> torch.Tensor:
    """(Cin, Cout, k, k) transposed-conv weight -> (s s Cout, Cin, k/s, k/s) stride-1 conv weight.

    Output phase (p, q) of row s i + p sums x[i - a] w[p + s a] over a: a correlation over the
    input padded by k/s - 1 with the taps p + s a in reverse order.
    """
    cin, cout, k, _ = weight.shape
    m = k // stride
    taps = weight.reshape(cin, cout, m, stride, m, stride)  # (Cin, Cout, a, p, b, q): tap = a s + p
    return taps.permute(3, 5, 1, 0, 2, 4).flip(-2, -1).reshape(stride * stride * cout, cin, m, m)


class _ConvTranspose2d(torch.autograd.Function):
    """The transposed convolution of :func:`conv_transpose2d` on CPU, in the forms described above."""

    @staticmethod
    def forward(ctx, x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor, stride: int) -> torch.Tensor:
        # The input gradient leaves in the input's memory layout: an elementwise backward before this
        # layer (ReLU's) is 10-25x slower on operands of mixed layouts.
        ctx.input_channels_last = x.is_contiguous(memory_format=torch.channels_last)
        x = x.contiguous(memory_format=torch.channels_last)  # (N, Cin, H, W)
        ctx.save_for_backward(x, weight)
        ctx.stride = stride
        n, _, h, w = x.shape
        cout, k = weight.shape[1], weight.shape[2]
        if k % stride == 0:
            m = k // stride
            y = F.conv2d(x, subpixel_weight(weight, stride), bias.repeat(stride * stride), padding=m - 1)
            y = y.permute(0, 2, 3, 1).reshape(n, h + m - 1, w + m - 1, stride, stride, cout)  # (N, H', W', p, q, C)
            y = y.transpose(2, 3).reshape(n, stride * (h + m - 1), stride * (w + m - 1), cout)
            return y.permute(0, 3, 1, 2)  # (N, C, Ho, Wo), channels-last
        out_shape = (n, cout, stride * (h - 1) + k, stride * (w - 1) + k)
        like_out = torch.empty(out_shape, dtype=x.dtype, memory_format=torch.channels_last)  # only its shape is read
        y = _conv_backward(x, like_out, weight, None, [stride] * 2, [0, 0], [1, 1], False, [0, 0], 1,
                           [True, False, False])[0]
        return y.add_(bias[None, :, None, None])

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        x, weight = ctx.saved_tensors
        stride = ctx.stride
        grad = grad.contiguous(memory_format=torch.channels_last)  # (N, Cout, Ho, Wo)
        grad_x = grad_weight = grad_bias = None
        if ctx.needs_input_grad[0]:
            grad_x = F.conv2d(grad, weight, stride=stride)
            if not ctx.input_channels_last:
                grad_x = grad_x.contiguous()
        if ctx.needs_input_grad[1]:
            grad_weight = _conv_backward(x, grad, weight, None, [stride] * 2, [0, 0], [1, 1], False, [0, 0], 1,
                                         [False, True, False])[1]
        if ctx.needs_input_grad[2]:
            grad_bias = grad.sum((0, 2, 3))
        return grad_x, grad_weight, grad_bias, None


def conv_transpose2d(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor, stride: int) -> torch.Tensor:
    """``F.conv_transpose2d(x, weight, bias, stride)`` without padding, on CPU by the faster forms
    above; x (N, Cin, H, W) -> (N, Cout, Ho, Wo) in channels-last memory. Other devices, and CPU
    autocast (whose casts these calls would bypass), use PyTorch's own kernel."""
    if x.device.type != "cpu" or torch.is_autocast_enabled("cpu"):
        return F.conv_transpose2d(x, weight, bias, stride=stride)
    return _ConvTranspose2d.apply(x, weight, bias, stride)
