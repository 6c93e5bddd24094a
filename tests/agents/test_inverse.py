import torch

from tests.agents.helpers import random_batch, small_agent


def test_original_target_is_the_action_into_s_t_and_corrected_the_one_after():
    action = torch.arange(10.0).reshape(1, 5, 2)  # action[:, t] led into o_t
    original = small_agent("inverse").world_model
    corrected = small_agent("inverse", "method.inverse_target=corrected").world_model
    torch.testing.assert_close(original.inverse_target(action), action[:, :-1])
    torch.testing.assert_close(corrected.inverse_target(action), action[:, 1:])


def test_inverse_model_has_no_decoder_and_learns_the_inverse_loss():
    agent = small_agent("inverse")
    assert not any("decoder" in name for name, _ in agent.named_parameters())
    losses = [float(agent.update(random_batch())["inverse_loss"]) for _ in range(15)]
    assert "image_loss" not in agent.update(random_batch())
    assert losses[-1] < losses[0] - 0.1  # fitting one batch: the action predictions improve
