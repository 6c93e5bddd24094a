import torch

from tia.agents.behavior import lambda_return


def test_lambda_return_by_hand():
    reward = torch.tensor([[1.0], [2.0]])
    value = torch.tensor([[0.5], [1.0]])
    returns = lambda_return(reward, value, torch.tensor([2.0]), discount=0.9, lam=0.5)
    # R_1 = 2 + 0.9 (0.5 * 2 + 0.5 * 2) = 3.8 ; R_0 = 1 + 0.9 (0.5 * 1 + 0.5 * 3.8) = 3.16
    torch.testing.assert_close(returns, torch.tensor([[3.16], [3.8]]))


def test_lambda_one_is_the_discounted_sum_plus_bootstrap():
    reward = torch.ones(3, 2)
    returns = lambda_return(reward, torch.zeros(3, 2), torch.full((2,), 10.0), discount=0.5, lam=1.0)
    torch.testing.assert_close(returns[0], torch.full((2,), 1 + 0.5 + 0.25 + 0.125 * 10))
