import numpy as np
import torch

from tia.agents.agent import Agent
from tia.config import load
from tia.train import to_batch


def small_agent(method: str, *overrides: str, action_dim: int = 2, seed: int = 0) -> Agent:
    """A narrow agent, initialised from ``seed`` (so that two calls build the same weights)."""
    config = load([f"method={method}", "model.width=0.25", "agent.imagine_starts=32", *overrides])
    torch.manual_seed(seed)
    return Agent(config, (32, 32, 3), action_dim)


def random_batch(batch: int = 3, length: int = 6, action_dim: int = 2, seed: int = 0, channels: int = 3,
                 one_hot: bool = False):
    """Random 32x32 frames, actions (uniform in [-1, 1], or one-hot for the V2 methods) and rewards."""
    rng = np.random.default_rng(seed)
    obs = rng.integers(0, 256, (batch, length, 32, 32, channels), dtype=np.uint8)
    action = (np.eye(action_dim, dtype=np.float32)[rng.integers(action_dim, size=(batch, length))] if one_hot
              else rng.uniform(-1, 1, (batch, length, action_dim)).astype(np.float32))
    return to_batch({"obs": obs, "action": action,
                     "reward": rng.uniform(0, 1, (batch, length)).astype(np.float32),
                     "discount": np.ones((batch, length), np.float32)}, "cpu")


def grads(module: torch.nn.Module) -> dict[str, torch.Tensor]:
    return {name: (p.grad.clone() if p.grad is not None else torch.zeros_like(p))
            for name, p in module.named_parameters()}


def params(module: torch.nn.Module) -> dict[str, torch.Tensor]:
    return {name: p.detach().clone() for name, p in module.named_parameters()}


def assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for name in a:
        torch.testing.assert_close(a[name], b[name], msg=name)


def differ(a: dict, b: dict) -> bool:
    return any(not torch.allclose(a[name], b[name]) for name in a)
