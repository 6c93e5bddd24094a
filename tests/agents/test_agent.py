import copy

import numpy as np
import pytest
import torch

from tests.agents.helpers import assert_same, differ, grads, params, random_batch, small_agent


@pytest.mark.parametrize("method", ["dreamer", "tia", "inverse"])
def test_actor_update_never_changes_world_model_weights(method):
    agent = small_agent(method)
    twin = copy.deepcopy(agent)  # TIA's adversary moves inside the update: start both from one state
    torch.manual_seed(0)
    twin.optimizers.zero_grad()
    twin.world_model.compute_gradients(random_batch(), twin.optimizers, 0)
    world_model_only = grads(twin.world_model)
    torch.manual_seed(0)
    agent.compute_gradients(random_batch())  # world model, then actor and value through imagination
    assert_same(grads(agent.world_model), world_model_only)
    assert differ(grads(agent.behavior.actor), {k: torch.zeros_like(v) for k, v in grads(agent.behavior.actor).items()})


@pytest.mark.parametrize("method", ["dreamer", "tia", "inverse"])
def test_all_gradients_are_taken_before_any_parameter_moves(method):
    agent = small_agent(method)
    before = params(agent)
    agent.compute_gradients(random_batch())
    inner = [n for n in before if n.startswith("world_model.adversary.")]
    assert_same({k: v for k, v in params(agent).items() if k not in inner},
                {k: v for k, v in before.items() if k not in inner})
    agent.apply_gradients()
    assert differ(params(agent.world_model), {k[len("world_model."):]: v for k, v in before.items()
                                              if k.startswith("world_model.")})


@pytest.mark.parametrize("starts", [0, 4])
def test_imagination_starts_from_every_posterior_state_or_a_random_subset_of_them(starts):
    agent = small_agent("dreamer", f"agent.imagine_starts={starts}")
    post, _ = agent.world_model.compute_gradients(random_batch(batch=3, length=6), agent.optimizers, 0)
    every = agent.behavior.start_states(post).deter  # (3 * 6, D)
    torch.manual_seed(1)
    start = agent.imagination_start_states(post).deter
    assert start.shape == (starts or 3 * 6, every.shape[1])
    rows = [int(torch.nonzero((every == row).all(1))[0]) for row in start]  # each a state of the batch, once
    assert len(set(rows)) == len(start)
    torch.manual_seed(2)
    assert starts == 0 or not torch.equal(agent.imagination_start_states(post).deter, start)


@pytest.mark.parametrize("method", ["dreamer", "tia", "inverse"])
def test_same_seed_same_update(method):
    results = []
    for _ in range(2):
        agent = small_agent(method, seed=5)
        results.append([agent.update(random_batch(seed=s)) for s in range(2)])
    assert results[0] == results[1]


def test_policy_explores_in_training_and_not_in_evaluation():
    from tia.models.distributions import TanhNormal

    agent = small_agent("dreamer")
    obs = random_batch().obs[0, 0].add(0.5).mul(255).to(torch.uint8).numpy()
    action, state = agent.act(obs, agent.initial_policy_state(), explore=True)
    assert action.shape == (2,) and abs(action).max() <= 1
    assert state.latent.deter.shape == (1, agent.world_model.task.rssm.deter_size)
    # A narrow actor centred on 0.2, whatever the state: what each mode does with it shows alone.
    agent.behavior.actor.forward = lambda feat: TanhNormal(torch.full((len(feat), 2), 0.2),
                                                           torch.full((len(feat), 2), 0.01))

    def actions(explore: bool) -> np.ndarray:
        drawn = []
        for seed in range(50):
            torch.manual_seed(seed)
            drawn.append(agent.act(obs, agent.initial_policy_state(), explore=explore)[0])
        return np.stack(drawn)

    exploring, evaluating = actions(explore=True), actions(explore=False)
    # Exploring adds Gaussian noise (agent.expl_amount = 0.3) to a sample; evaluating takes the most
    # likely of many samples: close to tanh(0.2) every time.
    assert 0.2 < exploring.std(0).min() < 0.4
    np.testing.assert_allclose(evaluating, np.tanh(0.2), atol=0.01)
    torch.manual_seed(1)
    a, _ = agent.act(obs, agent.initial_policy_state(), explore=False)
    torch.manual_seed(1)
    b, _ = agent.act(obs, agent.initial_policy_state(), explore=False)
    assert (a == b).all()


class ReadsOfTheDevice(torch.utils._python_dispatch.TorchDispatchMode):
    """Counts the tensor reads that make the host wait for the device (``.item()``, ``float()``,
    ``bool()``, ``.tolist()``: aten's _local_scalar_dense), except those of ``host_tensors``."""

    def __init__(self, host_tensors):
        super().__init__()
        self.host_tensors, self.reads = host_tensors, 0

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        if func is torch.ops.aten._local_scalar_dense.default and not any(args[0] is t for t in self.host_tensors):
            self.reads += 1
        return func(*args, **(kwargs or {}))


@pytest.mark.parametrize("method", ["dreamer", "tia", "inverse"])
def test_an_update_never_waits_for_the_device(method):
    agent = small_agent(method)
    agent.update(random_batch())  # creates the optimisers' state
    # Adam's step counters live on the host whatever the device (reading them waits for nothing).
    steps = [state["step"] for adam in agent.optimizers.adams.values() for state in adam.state.values()]
    with ReadsOfTheDevice(steps) as reads:
        metrics = agent.update(random_batch(seed=1))
    assert reads.reads == 0
    assert metrics and all(isinstance(v, torch.Tensor) and v.dim() == 0 for v in metrics.values())
    with ReadsOfTheDevice(steps) as check:
        float(metrics[next(iter(metrics))])
    assert check.reads == 1  # the counter sees a read when there is one


def test_bf16_autocast_keeps_likelihoods_kl_returns_and_the_actor_in_float32():
    from tia.agents.behavior import lambda_return
    from tia.models.distributions import TanhNormal, diag_gaussian_kl, unit_normal_log_prob

    half = torch.randn(4, 3).bfloat16()
    with torch.autocast("cpu", torch.bfloat16):
        assert unit_normal_log_prob(half, half, 1).dtype == torch.float32
        assert diag_gaussian_kl(half, half.exp(), half, half.exp()).dtype == torch.float32
        assert lambda_return(half, half, half[0], 0.99, 0.95).dtype == torch.float32
        assert TanhNormal(half, half.exp()).log_prob(half.tanh()).dtype == torch.float32
        assert (torch.ones(4, 4) @ torch.ones(4, 4)).dtype == torch.bfloat16  # the networks do run in bf16


@pytest.mark.parametrize("method", ["dreamer", "tia"])
def test_a_bf16_update_is_finite_and_its_likelihood_terms_match_the_float32_ones(method):
    """The image log-likelihood (a sum over 55,296 terms per batch) agrees to 1 %. The KL and the
    actor loss are differences of nearly equal quantities at initialisation (prior and posterior
    almost alike; returns near zero), and the reward NLL is a mean of only 18 terms: over eight
    random draws bf16 moved Dreamer's by -4 % to +5.5 %; these are only checked finite."""
    full, half = small_agent(method), small_agent(method)
    half.autocast_bf16 = True  # what cuda.bf16 selects on a GPU; CPU autocast runs the same code path
    torch.manual_seed(0)
    expected = full.update(random_batch())
    torch.manual_seed(0)
    got = half.update(random_batch())
    assert all(torch.isfinite(v) and v.dtype == torch.float32 for v in got.values())
    assert float(got["image_loss"]) == pytest.approx(float(expected["image_loss"]), rel=0.01)
