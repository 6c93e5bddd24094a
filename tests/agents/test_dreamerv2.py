"""DreamerV2 and TIA-V2 world models (reference section 5): sizes, losses and gradient routing."""

import dataclasses

import numpy as np
import pytest
import torch

from tests.agents.helpers import assert_same, differ, grads, params
from tia.agents.agent import Agent
from tia.agents.dreamerv2 import DreamerV2WorldModel
from tia.agents.optim import Optimizers
from tia.agents.tia_v2 import TIAV2WorldModel
from tia.config import load
from tia.models.networks import count_parameters
from tia.models.sizes import Sizes
from tia.train import to_batch

ATARI_TASK, ATARI_DISTRACTOR = Sizes(48, 600, 32, 400), Sizes(16, 600, 32, 400)  # cnn depth, deter, latents, units


def preset(method: str):
    """The method's preset config on Atari (its learning settings, reference section 5.1)."""
    return load([f"method={method}", "env=atari"])


def tia_v2(sizes=(Sizes(4, 12, 3, 16), Sizes(2, 12, 3, 16)), classes=4, image_size=32, **changes):
    """A small TIA-V2 world model on 32x32x1 frames, initialised from seed 0."""
    config = preset("tia_v2")
    method = dataclasses.replace(config.method, **{"adversary_iters": 2, **changes})
    torch.manual_seed(0)
    return TIAV2WorldModel(*sizes, classes, config.agent, method, image_size, 1, 18)


def batch(size=3, length=5, seed=0, terminal=True):
    rng = np.random.default_rng(seed)
    discount = np.ones((size, length), np.float32)
    if terminal:
        discount[0, -1] = 0.0  # a game over
    actions = np.eye(18, dtype=np.float32)[rng.integers(18, size=(size, length))]
    return to_batch({"obs": rng.integers(0, 256, (size, length, 32, 32, 1), dtype=np.uint8), "action": actions,
                     "reward": rng.uniform(-3, 3, (size, length)).astype(np.float32), "discount": discount}, "cpu")


def world_model_grads(wm, data, seed=0):
    torch.manual_seed(seed)
    optimizers = Optimizers(wm.optim_groups(), 1e-5, 100.0)
    optimizers.zero_grad()
    _, metrics = wm.compute_gradients(data, optimizers, 0)
    return grads(wm), metrics, optimizers


def test_atari_sizes_match_the_original_parameter_counts():
    """Reference section 7, Atari (A = 18, 64x64x1): 30.9 M for TIA, about 20 M for DreamerV2."""
    wm = tia_v2((ATARI_TASK, ATARI_DISTRACTOR), classes=32, image_size=64)
    task = [wm.task, wm.reward, wm.discount, wm.joint_decoder.task_decoder]
    distractor = [wm.distractor, wm.adversary_reward, wm.adversary_discount, wm.joint_decoder.distractor_decoder,
                  wm.distractor_only_decoder]
    assert sum(map(count_parameters, task)) == 19_977_108
    assert sum(map(count_parameters, distractor)) == 10_929_797
    assert count_parameters(wm.joint_decoder.mask_conv) == 3
    assert count_parameters(wm) == 30_906_908
    config = preset("dreamerv2")
    dreamer = DreamerV2WorldModel(ATARI_TASK, 32, config.agent, config.method, 64, 1, 18)
    assert count_parameters(dreamer) == 19_975_379


def test_one_backward_pass_gives_each_group_its_own_loss_and_the_joint_decoder_steps_twice():
    wm = tia_v2()
    start = params(wm)
    fused, _, optimizers = world_model_grads(wm, batch())
    wm.load_state_dict({**wm.state_dict(), **start}, strict=False)
    torch.manual_seed(0)
    terms = wm.losses(batch(), Optimizers(wm.optim_groups(), 1e-5, 100.0))  # fresh adversary Adam states
    groups = {g.name: g.parameters() for g in wm.optim_groups()}
    for group, loss in [("model", terms["task_loss"]), ("distractor", terms["distractor_loss"])]:
        expected = torch.autograd.grad(loss, groups[group], retain_graph=True, allow_unused=True)
        for p, g in zip(groups[group], expected):
            name = next(n for n, q in wm.named_parameters() if q is p)
            torch.testing.assert_close(fused[name], torch.zeros_like(p) if g is None else g, msg=name,
                                       rtol=1e-4, atol=1e-6)
    joint = {id(p) for p in wm.joint_decoder.parameters()}
    assert joint == optimizers.shared  # in both the task and the distractor optimisers


def test_both_adversaries_are_fitted_and_only_the_distractor_model_feels_them():
    data = batch()
    unfitted_model = tia_v2(adversary_iters=0)
    _, unfitted, _ = world_model_grads(unfitted_model, data)
    for adversary in (unfitted_model.adversary_reward, unfitted_model.adversary_discount):
        assert all(p.grad is None for p in adversary.parameters())  # J_S passes through them, never into them
    with_adversaries, fitted, _ = world_model_grads(tia_v2(adversary_iters=5), data)
    for key in ("adversary_reward_loss", "adversary_discount_loss"):
        assert fitted[key] < unfitted[key], key  # five Adam steps on its own NLL lower it
    without, _, _ = world_model_grads(tia_v2(adversary_iters=5, lambda_radv=0.0, lambda_discount_adv=0.0), data)
    task = lambda g: {k: v for k, v in g.items() if k.startswith(("task.", "reward.", "discount."))}  # noqa: E731
    assert_same(task(without), task(with_adversaries))
    part = lambda g: {k: v for k, v in g.items() if k.startswith("distractor.")}  # noqa: E731
    assert differ(part(without), part(with_adversaries))


def test_heads_learn_squashed_rewards_and_soft_discounts():
    torch.manual_seed(0)
    config = preset("dreamerv2")
    agent = dataclasses.replace(config.agent, model_lr=3e-3)
    wm = DreamerV2WorldModel(Sizes(4, 12, 3, 16), 4, agent, config.method, 32, 1, 18)
    data = batch()
    optimizers = Optimizers(wm.optim_groups(), 1e-5, 100.0)
    losses = []
    for _ in range(100):
        optimizers.zero_grad()
        _, metrics = wm.compute_gradients(data, optimizers, 0)
        optimizers.step("model")
        losses.append(metrics)
    post, _, feat = wm.task.observe(data.obs, data.action)
    with torch.no_grad():
        reward = wm.reward(feat).squeeze(-1)
        discount = torch.sigmoid(wm.discount(feat).squeeze(-1))
    # The reward head fits tanh(r) (in [-1, 1]) not r (in [-3, 3]); the discount head 0.995, and less at the end.
    assert (reward - torch.tanh(data.reward)).abs().mean() < (reward - data.reward).abs().mean()
    assert discount[0, -1] < discount[1:, -1].min() and abs(float(discount[1:].mean()) - 0.995) < 0.05
    assert losses[-1]["discount_loss"] < losses[0]["discount_loss"] and set(losses[0]) >= {
        "kl", "prior_ent", "post_ent", "reward_loss", "discount_loss", "image_loss", "model_loss"}


def test_reconstructions_are_one_channel_panels():
    panels = tia_v2().reconstruct(batch())
    assert set(panels) == {"observation", "joint", "task", "distractor", "mask", "distractor_only"}
    assert all(panel.shape == (3, 5, 32, 32, 1) for panel in panels.values())
    torch.testing.assert_close(panels["joint"], panels["mask"] * panels["task"]
                               + (1 - panels["mask"]) * panels["distractor"])


@pytest.mark.parametrize("direction", ["original", "paper"])
def test_the_kl_direction_is_an_option(direction):
    wm = tia_v2(kl_direction=direction)
    _, metrics, _ = world_model_grads(wm, batch())
    assert torch.isfinite(metrics["kl"]) and metrics["kl"] >= 0 and metrics["distractor_kl"] >= 0


def test_the_atari_agent_has_the_original_actor_and_value_sizes_and_a_slow_value_copy():
    counts = Agent(preset("tia_v2"), (64, 64, 1), 18).parameter_counts()
    assert counts["world_model"] == 30_906_908
    assert counts["actor"] == 1_138_418 and counts["value"] == 1_131_601  # 4 x 400 ELU each
    assert counts["total"] == 30_906_908 + 1_138_418 + 2 * 1_131_601  # the slow value is not trained


def small_agent(**method_changes) -> Agent:
    config = preset("dreamerv2")
    config = dataclasses.replace(config, model=dataclasses.replace(config.model, width=0.125),
                                 method=dataclasses.replace(config.method, **method_changes))
    torch.manual_seed(0)
    return Agent(config, (32, 32, 1), 18)


def test_the_policy_samples_one_hot_actions_and_evaluates_greedily_with_epsilon():
    behavior = small_agent().behavior
    feat = torch.randn(1, behavior.actor.hidden[0].in_features)
    best = behavior.actor(feat).argmax(-1)
    samples = torch.cat([behavior.policy_action(feat, explore=True) for _ in range(200)])
    assert (samples.sum(-1) == 1).all() and len(samples.argmax(-1).unique()) > 1  # samples of the categorical
    greedy = torch.cat([behavior.policy_action(feat, explore=False) for _ in range(200)]).argmax(-1)
    assert (greedy == best).float().mean() > 0.98  # epsilon 0.001 of uniform noise
    behavior.method = dataclasses.replace(behavior.method, eval_noise=1.0)
    uniform = torch.cat([behavior.policy_action(feat, explore=False) for _ in range(400)]).argmax(-1)
    assert len(uniform.unique()) > 12


def test_the_slow_value_is_a_copy_of_the_value_made_every_slow_target_every_updates():
    from tia.agents.behavior import linear_schedule

    assert linear_schedule(0.1, 0.0, 100, 0) == 0.1 and linear_schedule(0.1, 0.0, 100, 50) == 0.05
    assert linear_schedule(3e-3, 3e-4, 100, 500) == 3e-4
    agent = small_agent(slow_target_every=2)
    value, slow = agent.behavior.value, agent.behavior.slow_value
    before = params(value)
    agent.update(batch())  # update 0 copies the value, then the value moves
    assert_same(params(slow), before)
    assert differ(params(value), before)
    agent.update(batch(seed=1))  # update 1 keeps the copy
    assert_same(params(slow), before)
    latest = params(value)
    agent.update(batch(seed=2))  # update 2 copies again
    assert_same(params(slow), latest)
    assert all(not p.requires_grad for p in slow.parameters())
