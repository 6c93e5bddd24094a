"""Gradient routing of TIA (reference sections 2.3-2.4)."""

import torch

from tests.agents.helpers import assert_same, differ, grads, params, random_batch, small_agent
from tia.agents.tia import JointDecoder


def world_model_grads(agent, seed=0, env_steps=0):
    torch.manual_seed(seed)
    agent.optimizers.zero_grad()
    agent.world_model.compute_gradients(random_batch(), agent.optimizers, env_steps)
    return grads(agent.world_model)


def test_one_backward_pass_equals_the_three_separate_losses():
    agent = small_agent("tia", "method.lambda_radv=600", "method.lambda_os=2.0")
    wm = agent.world_model
    start = params(wm)
    fused = world_model_grads(agent)
    wm.load_state_dict({**wm.state_dict(), **start}, strict=False)
    agent.optimizers = type(agent.optimizers)(agent.groups, 1e-7, 100.0)  # fresh adversary Adam
    torch.manual_seed(0)
    terms = wm.losses(random_batch(), agent.optimizers, 0)
    groups = {g.name: g.parameters() for g in agent.groups}
    expected = {}
    for group, loss in [("model", terms["task_loss"]), ("distractor", terms["distractor_loss"]),
                        ("decode", terms["task_loss"] + terms["distractor_loss"])]:
        for p, g in zip(groups[group], torch.autograd.grad(loss, groups[group], retain_graph=True,
                                                           allow_unused=True)):
            expected[id(p)] = torch.zeros_like(p) if g is None else g
    for name, p in wm.named_parameters():
        if id(p) in expected:
            torch.testing.assert_close(fused[name], expected[id(p)], msg=name, rtol=1e-4, atol=1e-6)


def test_adversary_is_never_moved_by_the_distractor_loss():
    agent = small_agent("tia", "method.adversary_iters=0", "method.lambda_radv=600")
    before = params(agent.world_model.adversary)
    agent.update(random_batch())
    assert all(p.grad is None for p in agent.world_model.adversary.parameters())
    assert_same(params(agent.world_model.adversary), before)


def test_adversary_is_fitted_on_its_own_reward_loss():
    unfitted = small_agent("tia", "method.adversary_iters=0").update(random_batch())["adversary_reward_loss"]
    agent = small_agent("tia", "method.adversary_iters=5")
    before = params(agent.world_model.adversary)
    metrics = agent.update(random_batch())
    assert differ(params(agent.world_model.adversary), before)
    # Same weights and batch, five Adam steps on its reward NLL: the NLL it reports is lower.
    assert metrics["adversary_reward_loss"] < unfitted


def test_distractor_model_receives_the_adversarial_term():
    no_adversary = world_model_grads(small_agent("tia", "method.lambda_radv=0"))
    adversarial = world_model_grads(small_agent("tia", "method.lambda_radv=1000"))
    for prefix in ("distractor.encoder.", "distractor.rssm."):
        part = lambda g: {k: v for k, v in g.items() if k.startswith(prefix)}  # noqa: E731
        assert differ(part(no_adversary), part(adversarial)), prefix
    task = lambda g: {k: v for k, v in g.items() if k.startswith(("task.", "reward."))}  # noqa: E731
    assert_same(task(no_adversary), task(adversarial))


def test_task_model_gets_no_gradient_from_the_distractor_only_decoder():
    without = world_model_grads(small_agent("tia", "method.lambda_os=0"))
    weighted = world_model_grads(small_agent("tia", "method.lambda_os=10"))
    task = lambda g: {k: v for k, v in g.items() if k.startswith(("task.", "reward."))}  # noqa: E731
    assert_same(task(without), task(weighted))
    assert differ({k: v for k, v in without.items() if k.startswith("distractor.")},
                  {k: v for k, v in weighted.items() if k.startswith("distractor.")})


def test_lambda_os_warmup_weighs_the_distractor_only_term_in_linearly():
    half = world_model_grads(small_agent("tia", "method.lambda_os=1.0"))
    warming = world_model_grads(small_agent("tia", "method.lambda_os=2.0", "method.lambda_os_warmup=1000"),
                                env_steps=500)
    full = world_model_grads(small_agent("tia", "method.lambda_os=2.0"))
    warmed = world_model_grads(small_agent("tia", "method.lambda_os=2.0", "method.lambda_os_warmup=1000"),
                               env_steps=3000)
    assert_same(warming, half)  # halfway through the warm-up: half the weight
    assert_same(warmed, full)  # after it: the full weight
    assert differ(half, full)


def test_joint_decoder_equals_its_mask_conv_on_the_concatenated_mask_features():
    decoder = JointDecoder(10, 4, 12, 5, 32, 3)
    feat, distractor_feat = torch.randn(2, 3, 10), torch.randn(2, 3, 12)
    params = list(decoder.parameters())

    def unfolded():  # the module as the original defines it
        task_mean, task_features = decoder.task_decoder(feat).split(3, -1)
        distractor_mean, distractor_features = decoder.distractor_decoder(distractor_feat).split(3, -1)
        mask = torch.sigmoid(decoder.mask_conv(torch.cat([task_features, distractor_features], -1)))
        return {"joint": mask * task_mean + (1 - mask) * distractor_mean, "task": task_mean,
                "distractor": distractor_mean, "mask": mask}

    expected, folded = unfolded(), decoder(feat, distractor_feat)
    for key in expected:
        torch.testing.assert_close(folded[key], expected[key], rtol=1e-5, atol=1e-6, msg=key)
    weights = torch.randn_like(expected["joint"])
    expected_grads = torch.autograd.grad((expected["joint"] * weights).sum(), params)
    folded_grads = torch.autograd.grad((folded["joint"] * weights).sum(), params)
    for (name, _), want, got in zip(decoder.named_parameters(), expected_grads, folded_grads):
        torch.testing.assert_close(got, want, rtol=1e-4, atol=1e-5, msg=name)


def test_joint_decoder_mask_is_a_sigmoid_mix():
    agent = small_agent("tia")
    panels = agent.world_model.reconstruct(random_batch())
    mask = panels["mask"]
    assert mask.shape == (3, 6, 32, 32, 1) and (mask > 0).all() and (mask < 1).all()
    torch.testing.assert_close(panels["joint"], mask * panels["task"] + (1 - mask) * panels["distractor"])
    assert set(panels) == {"observation", "joint", "task", "distractor", "mask", "distractor_only"}
