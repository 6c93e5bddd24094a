import pytest
import torch
import torch.nn.functional as F

from tia.models.rssm import RSSM, DiscreteRSSM, State, observe_jointly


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


def test_observe_equals_one_obs_step_after_another():
    # observe runs the prior's layers once on the whole sequence; each step must still be obs_step's.
    torch.manual_seed(0)
    rssm = RSSM(stoch=5, deter=7, hidden=6, action_dim=2, embed_dim=11)
    embed, action = torch.randn(3, 4, 11), torch.randn(3, 4, 2)
    post, prior = rssm.observe(embed, action)
    prev = rssm.initial(3)
    for t in range(4):
        step_post, step_prior = rssm.obs_step(prev, action[:, t], embed[:, t])
        for field in ("mean", "std", "deter"):
            torch.testing.assert_close(getattr(step_post, field), getattr(post, field)[:, t])
            torch.testing.assert_close(getattr(step_prior, field), getattr(prior, field)[:, t])
        prev = post.map(lambda x: x[:, t])  # the sample observe fed forward


@pytest.mark.parametrize("rssm", [RSSM(stoch=5, deter=7, hidden=6, action_dim=2, embed_dim=11),
                                  DiscreteRSSM(latents=3, classes=4, deter=7, hidden=6, action_dim=2, embed_dim=11)],
                         ids=["gaussian", "discrete"])
def test_the_posterior_step_is_obs_steps_posterior_bit_for_bit_and_leaves_the_same_random_stream(rssm):
    prev = rssm.obs_step(rssm.initial(1), torch.randn(1, 2), torch.randn(1, 11))[0]
    action, embed = torch.randn(1, 2), torch.randn(1, 11)
    torch.manual_seed(3)
    post, _ = rssm.obs_step(prev, action, embed)
    after_obs_step = torch.rand(4)
    torch.manual_seed(3)
    alone = rssm.posterior_step(prev, action, embed)
    for field, value in zip(type(post)._fields, alone):
        assert torch.equal(value, getattr(post, field)), field
    assert torch.equal(torch.rand(4), after_obs_step)  # the next draws, as a policy's next step makes them


def test_rssms_filtered_jointly_equal_each_filtered_on_its_own(monkeypatch):
    # Noise off, so that the joint loop's samples (drawn for both models at once) equal separate ones.
    monkeypatch.setattr(torch, "randn_like", torch.zeros_like)
    torch.manual_seed(0)
    rssms = [RSSM(stoch=5, deter=7, hidden=6, action_dim=2, embed_dim=11),
             RSSM(stoch=3, deter=4, hidden=8, action_dim=2, embed_dim=9)]  # unequal sizes: real blocks
    embeds, action = [torch.randn(3, 4, 11), torch.randn(3, 4, 9)], torch.randn(3, 4, 2)
    params = [p for rssm in rssms for p in rssm.parameters()]

    def loss(filtered):
        return sum((post.stoch * torch.arange(post.stoch.shape[-1])).sum() + prior.mean.square().sum()
                   + post.deter.sin().sum() for post, prior in filtered)

    joint = observe_jointly(rssms, embeds, action)
    alone = [rssm.observe(embed, action) for rssm, embed in zip(rssms, embeds)]
    for (joint_post, joint_prior), (post, prior) in zip(joint, alone):
        for got, want in zip(joint_post + joint_prior, post + prior):
            torch.testing.assert_close(got, want)
    for name, got, want in zip([n for r in rssms for n, _ in r.named_parameters()],
                               torch.autograd.grad(loss(joint), params), torch.autograd.grad(loss(alone), params)):
        torch.testing.assert_close(got, want, msg=name)


def test_discrete_rssms_are_not_filtered_jointly():
    rssm = DiscreteRSSM(latents=2, classes=3, deter=4, hidden=4, action_dim=2, embed_dim=5)
    with pytest.raises(TypeError, match="DiscreteRSSM"):
        observe_jointly([rssm], [torch.randn(1, 2, 5)], torch.randn(1, 2, 2))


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


# ---- DreamerV2's discrete RSSM ------------------------------------------------------------------
def test_discrete_rssm_has_the_original_parameter_counts():
    from tia.models.networks import count_parameters
    from tia.models.rssm import DiscreteRSSM

    # 32 x 32 classes, deter and hidden 600, 18 Atari actions; embeddings of the depth-48 and depth-16 encoders.
    assert count_parameters(DiscreteRSSM(32, 32, 600, 600, action_dim=18, embed_dim=1536)) == 5_664_848
    assert count_parameters(DiscreteRSSM(32, 32, 600, 600, action_dim=18, embed_dim=512)) == 5_050_448


def test_discrete_states_are_one_hot_samples_with_straight_through_gradients():
    from tia.models.rssm import DiscreteRSSM

    torch.manual_seed(0)
    rssm = DiscreteRSSM(latents=4, classes=5, deter=7, hidden=6, action_dim=3, embed_dim=11)
    post, prior = rssm.observe(torch.randn(2, 6, 11), torch.randn(2, 6, 3))
    for state in (post, prior):
        assert state.logits.shape == state.stoch.shape == (2, 6, 20) and state.deter.shape == (2, 6, 7)
        grouped = rssm.grouped(state.stoch.detach())  # (2, 6, 4, 5)
        assert set(grouped.unique().tolist()) == {0.0, 1.0} and (grouped.sum(-1) == 1).all()
    assert RSSM.feat(post).shape == (2, 6, 27)
    # d sample / d logits is that of the probabilities: a loss on the sample reaches the logits.
    logits = torch.randn(3, 4, 5, requires_grad=True)
    from tia.models.distributions import one_hot_sample

    weights = torch.randn(3, 4, 5)
    (one_hot_sample(logits) * weights).sum().backward()
    expected, = torch.autograd.grad((logits.softmax(-1) * weights).sum(), logits)
    torch.testing.assert_close(logits.grad, expected)


def test_layer_norm_gru_keeps_most_of_its_state_through_the_update_bias():
    from tia.models.rssm import LayerNormGRUCell

    cell = LayerNormGRUCell(4, 3)
    torch.nn.init.zeros_(cell.layer.weight), torch.nn.init.zeros_(cell.layer.bias)
    state = torch.randn(2, 3)
    # All gate inputs 0: reset 0.5, candidate tanh(0) = 0, update sigmoid(0 - 1).
    torch.testing.assert_close(cell(torch.randn(2, 4), state), (1 - torch.sigmoid(torch.tensor(-1.0))) * state)


def test_categorical_kl_matches_torch_distributions():
    from tia.models.distributions import categorical_kl

    p, q = torch.randn(6, 4, 5), torch.randn(6, 4, 5)
    expected = torch.distributions.kl_divergence(torch.distributions.Categorical(logits=p),
                                                 torch.distributions.Categorical(logits=q)).sum(-1)
    torch.testing.assert_close(categorical_kl(p, q), expected)
    torch.testing.assert_close(categorical_kl(p, p), torch.zeros(6), atol=1e-6, rtol=0)


def test_kl_balancing_weighs_the_prior_and_posterior_terms_in_either_direction():
    from tia.models.distributions import categorical_kl
    from tia.models.rssm import DiscreteRSSM, DiscreteState

    rssm = DiscreteRSSM(latents=4, classes=5, deter=3, hidden=3, action_dim=1, embed_dim=2)
    for direction, (first, second) in {"original": ("prior", "post"), "paper": ("post", "prior")}.items():
        logits = {"post": torch.randn(8, 20, requires_grad=True), "prior": torch.randn(8, 20, requires_grad=True)}
        states = {k: DiscreteState(v, torch.zeros(8, 20), torch.zeros(8, 3)) for k, v in logits.items()}
        loss, value = rssm.balanced_kl(states["post"], states["prior"], 0.8, 0.0, direction)
        grads = torch.autograd.grad(loss, [logits["prior"], logits["post"]])
        kl = categorical_kl(rssm.grouped(logits[first]), rssm.grouped(logits[second])).mean()
        torch.testing.assert_close(loss, kl)
        torch.testing.assert_close(value.mean(), kl.detach())
        full = torch.autograd.grad(kl, [logits["prior"], logits["post"]])
        torch.testing.assert_close(grads[0], 0.8 * full[0])  # the prior learns with weight 0.8
        torch.testing.assert_close(grads[1], 0.2 * full[1])
    floored, _ = rssm.balanced_kl(states["post"], states["prior"], 0.8, 1e3, "paper")
    torch.testing.assert_close(floored, torch.tensor(1e3))
    with pytest.raises(ValueError, match="unknown KL direction 'forward'; valid choices: original, paper"):
        rssm.balanced_kl(states["post"], states["prior"], 0.8, 0.0, "forward")
