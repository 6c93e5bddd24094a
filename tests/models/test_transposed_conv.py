import pytest
import torch
import torch.nn.functional as F

from tia.models.transposed_conv import conv_transpose2d


@pytest.mark.parametrize("cin, cout, size, kernel", [
    (16, 8, 7, 3),  # the 32x32 decoder's middle layers (the stride does not divide the kernel)
    (8, 6, 15, 4),  # its last layer (sub-pixel form)
    (16, 8, 5, 5),  # the 64x64 decoder's layers
    (8, 3, 13, 6),
])
def test_conv_transpose2d_matches_pytorch_and_its_gradients(cin, cout, size, kernel):
    torch.manual_seed(0)
    x = torch.randn(4, cin, size, size).contiguous(memory_format=torch.channels_last).requires_grad_()
    weight = (0.1 * torch.randn(cin, cout, kernel, kernel)).requires_grad_()
    bias = torch.randn(cout).requires_grad_()
    out_size = 2 * (size - 1) + kernel
    grad = torch.randn(4, cout, out_size, out_size)  # not channels-last: either layout may come back
    results = []
    for fn in (lambda: F.conv_transpose2d(x, weight, bias, stride=2), lambda: conv_transpose2d(x, weight, bias, 2)):
        out = fn()
        results.append((out, *torch.autograd.grad(out, (x, weight, bias), grad)))
    (ref, *ref_grads), (ours, *our_grads) = results
    assert ours.shape == ref.shape == (4, cout, out_size, out_size)
    assert ours.is_contiguous(memory_format=torch.channels_last)
    if kernel % 2:  # the adjoint convolution's kernel: the same arithmetic
        assert torch.equal(ours, ref)
    torch.testing.assert_close(ours, ref)
    assert torch.equal(our_grads[0], ref_grads[0]) and torch.equal(our_grads[1], ref_grads[1])
    torch.testing.assert_close(our_grads[2], ref_grads[2])


def test_input_without_gradient_gets_none():
    x = torch.randn(2, 4, 3, 3)
    weight, bias = torch.randn(4, 2, 3, 3, requires_grad=True), torch.zeros(2, requires_grad=True)
    out = conv_transpose2d(x, weight, bias, 2)
    out.sum().backward()
    assert x.grad is None and weight.grad is not None and bias.grad is not None


@pytest.mark.parametrize("memory_format", [torch.contiguous_format, torch.channels_last])
def test_input_gradient_has_the_input_memory_layout(memory_format):
    # ReLU's backward before the layer is 10-25x slower when its two operands' layouts differ.
    x = torch.randn(2, 4, 3, 3).contiguous(memory_format=memory_format).requires_grad_()
    weight, bias = torch.randn(4, 2, 3, 3), torch.zeros(2)
    conv_transpose2d(x, weight, bias, 2).sum().backward()
    assert x.grad.is_contiguous(memory_format=memory_format)
