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


def test_a_sharing_group_steps_shared_parameters_again_from_the_raw_gradient_with_its_own_state():
    torch.manual_seed(0)
    shared, own = nn.Linear(3, 2), nn.Linear(3, 2)
    groups = [OptimGroup("task", [shared], 1e-2), OptimGroup("distractor", [own, shared], 1e-2, shares=True)]
    optimizers = Optimizers(groups, eps=1e-5, clip=1e-3)  # a clip small enough to scale every gradient
    (shared(torch.randn(4, 3)).sum() + own(torch.randn(4, 3)).sum()).backward()
    raw = {id(p): p.grad.clone() for p in [*shared.parameters(), *own.parameters()]}

    def clipped(module_params):  # each group clips its own raw gradients to the global norm 1e-3
        norm = torch.cat([raw[id(p)].flatten() for p in module_params]).norm()
        return {id(p): raw[id(p)] * 1e-3 / norm for p in module_params}

    task, distractor = clipped(list(shared.parameters())), clipped([*own.parameters(), *shared.parameters()])
    optimizers.step("task")
    optimizers.step("distractor")
    for p in shared.parameters():  # two Adam states, each with the first moment of its own clipped gradient
        torch.testing.assert_close(optimizers.adams["task"].state[p]["exp_avg"], 0.1 * task[id(p)])
        torch.testing.assert_close(optimizers.adams["distractor"].state[p]["exp_avg"], 0.1 * distractor[id(p)])
    optimizers.zero_grad()
    assert not optimizers._raw_grads  # a new update starts from new gradients


def test_a_loaded_state_keeps_the_moments_and_takes_the_learning_rate_and_epsilon_it_is_loaded_with():
    torch.manual_seed(0)
    layer = nn.Linear(3, 2)
    saved = Optimizers([OptimGroup("actor", [layer], lr=1e-3)], eps=1e-5, clip=100.0)
    layer(torch.randn(4, 3)).sum().backward()
    saved.step("actor")
    loaded = Optimizers([OptimGroup("actor", [layer], lr=4e-5)], eps=1e-7, clip=100.0)
    loaded.load_state_dict(saved.state_dict())
    group = loaded.adams["actor"].param_groups[0]
    assert (group["lr"], group["eps"]) == (4e-5, 1e-7)  # torch's own load would bring back 1e-3 and 1e-5
    for p in layer.parameters():
        assert torch.equal(loaded.adams["actor"].state[p]["exp_avg"], saved.adams["actor"].state[p]["exp_avg"])
