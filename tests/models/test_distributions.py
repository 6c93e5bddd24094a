import torch
from torch.distributions import Normal, TransformedDistribution
from torch.distributions.transforms import TanhTransform

from tia.models.distributions import TanhNormal, image_log_likelihood, unit_normal_log_prob


def test_tanh_normal_log_prob_matches_torch():
    mean, std = torch.randn(6, 3), torch.rand(6, 3) + 0.2
    dist = TanhNormal(mean, std)
    y = dist.rsample()
    reference = TransformedDistribution(Normal(mean, std), [TanhTransform()]).log_prob(y).sum(-1)
    torch.testing.assert_close(dist.log_prob(y), reference, atol=1e-4, rtol=1e-4)


def test_tanh_normal_samples_are_reparameterised_and_bounded():
    mean = torch.zeros(4, 2, requires_grad=True)
    sample = TanhNormal(mean, torch.ones(4, 2)).rsample()
    assert sample.abs().max() < 1
    sample.sum().backward()
    assert mean.grad is not None and mean.grad.abs().sum() > 0


def test_mode_is_the_most_likely_sample_and_near_the_mean():
    dist = TanhNormal(torch.full((5, 2), 0.3), torch.full((5, 2), 0.05))
    mode = dist.mode(100)
    assert mode.shape == (5, 2)
    torch.testing.assert_close(mode, torch.tanh(torch.full((5, 2), 0.3)), atol=0.03, rtol=0)


def test_unit_normal_log_prob_includes_the_constant():
    x = torch.zeros(2, 4, 4, 3)
    torch.testing.assert_close(unit_normal_log_prob(x, x, 3), torch.full((2,), -0.5 * 48 * 1.8378770664093453))


def test_image_log_likelihood_is_the_batch_mean_of_the_summed_unit_normal():
    target, mean = torch.rand(2, 3, 4, 5, 3) - 0.5, torch.randn(2, 3, 4, 5, 3, requires_grad=True)
    fused = image_log_likelihood(target, mean)
    (grad,) = torch.autograd.grad(fused, mean)
    expected = unit_normal_log_prob(target, mean, 3).mean()
    torch.testing.assert_close(fused, expected)
    torch.testing.assert_close(grad, torch.autograd.grad(expected, mean)[0])


def test_bernoulli_log_prob_takes_soft_targets():
    from tia.models.distributions import bernoulli_log_prob

    logits, target = torch.randn(5), torch.tensor([0.0, 1.0, 0.995, 0.5, 0.3])
    p = torch.sigmoid(logits)
    torch.testing.assert_close(bernoulli_log_prob(target, logits), target * p.log() + (1 - target) * (1 - p).log())
