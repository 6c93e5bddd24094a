import pytest
import torch
from torch import nn

from tia.agents.optim import OptimGroup, Optimizers


def test_decoupled_weight_decay_scales_every_parameter_before_the_adam_step():
    torch.manual_seed(0)
    layer = nn.Linear(3, 2)
    start = [p.detach().clone() for p in layer.parameters()]
    optimizers = Optimizers([OptimGroup("model", [layer], lr=0.0)], eps=1e-5, clip=100.0, weight_decay=1e-2)
    layer(torch.randn(4, 3)).sum().backward()
    optimizers.step("model")
    for before, after in zip(start, layer.parameters()):
        torch.testing.assert_close(after.detach(), 0.99 * before)  # lr 0: only the decay moved them
    plain = Optimizers([OptimGroup("model", [layer], lr=0.0)], eps=1e-5, clip=100.0)
    decayed = [p.detach().clone() for p in layer.parameters()]
    plain.step("model")
    for before, after in zip(decayed, layer.parameters()):
        assert torch.equal(after, before)  # no decay by default (V1)


def test_groups_may_not_share_parameters():
    layer = nn.Linear(3, 2)
    with pytest.raises(ValueError, match="optimiser group 'b' shares parameters with an earlier group"):
        Optimizers([OptimGroup("a", [layer], 1e-3), OptimGroup("b", [layer], 1e-3)], eps=1e-7, clip=100.0)
