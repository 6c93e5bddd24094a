import torch
import torch.nn.functional as F

from tia.models.rssm import RSSM, State


def test_observe_shapes_and_state_fields():
    rssm = RSSM(stoch=5, deter=7, hidden=7, action_dim=2, embed_dim=11)
    post, prior = rssm.observe(torch.randn(3, 4, 11), torch.randn(3, 4, 2))
    for state in (post, prior):
        assert state.mean.shape == state.std.shape == state.stoch.shape == (3, 4, 5)
        assert state.deter.shape == (3, 4, 7)
        assert (state.stoch != state.mean).all()  # a sample of the state, not its mean
    torch.testing.assert_close(post.deter, prior.deter)  # the posterior keeps the prior's deter
    assert RSSM.feat(post).shape == (3, 4, 12)


def test_split_first_layers_equal_the_concatenated_dense_layers():
    torch.manual_seed(0)
    rssm = RSSM(stoch=5, deter=7, hidden=6, action_dim=2, embed_dim=11)
    prev = rssm.initial(3).map(lambda x: x + torch.randn_like(x))
    prev = State(prev.mean, prev.std.abs() + 0.1, prev.stoch, prev.deter)
    action, embed = torch.randn(3, 2), torch.randn(3, 11)
    torch.manual_seed(1)
    post, prior = rssm.obs_step(prev, action, embed)
    # The same computation written with the concatenated inputs of the original.
    torch.manual_seed(1)
    x = F.elu(rssm.img_in(torch.cat([prev.stoch, action], -1)))
    deter = rssm.cell(x, prev.deter)
    mean, pre_std = rssm.img_dist(F.elu(rssm.img_out(deter))).chunk(2, -1)
    prior_stoch = mean + (F.softplus(pre_std) + 0.1) * torch.randn_like(mean)
    post_mean, post_pre_std = rssm.obs_dist(F.elu(rssm.obs_in(torch.cat([deter, embed], -1)))).chunk(2, -1)
    torch.testing.assert_close(prior.deter, deter)
    torch.testing.assert_close(prior.mean, mean)
    torch.testing.assert_close(prior.stoch, prior_stoch)
    torch.testing.assert_close(post.mean, post_mean)
    torch.testing.assert_close(post.std, F.softplus(post_pre_std) + 0.1)


def test_kl_matches_torch_distributions():
    post = State(torch.randn(4, 5), torch.rand(4, 5) + 0.1, torch.zeros(4, 5), torch.zeros(4, 3))
    prior = State(torch.randn(4, 5), torch.rand(4, 5) + 0.1, torch.zeros(4, 5), torch.zeros(4, 3))
    expected = torch.distributions.kl_divergence(torch.distributions.Normal(post.mean, post.std),
                                                 torch.distributions.Normal(prior.mean, prior.std)).sum(-1)
    torch.testing.assert_close(RSSM.kl(post, prior), expected)
    torch.testing.assert_close(RSSM.kl(post, post), torch.zeros(4))


def test_glorot_and_orthogonal_initialisation():
    rssm = RSSM(stoch=30, deter=200, hidden=200, action_dim=6, embed_dim=832)
    hh = rssm.cell.weight_hh  # (3D, D): orthonormal columns
    torch.testing.assert_close(hh.T @ hh, torch.eye(200), atol=1e-4, rtol=0)
    assert rssm.cell.bias_ih.abs().sum() == 0 and rssm.obs_in.bias.abs().sum() == 0
    limit = (6 / (832 + 200 + 200)) ** 0.5  # glorot-uniform on the (in, out) kernel
    assert rssm.obs_in.weight.abs().max() <= limit
