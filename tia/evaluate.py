"""Evaluate a trained run, or a scripted policy, on an env (in-domain or transfer).

    python -m tia.evaluate run_dir=<dir> [env.distractors=3 ...] [episodes=10] [seed=0]
    python -m tia.evaluate policy=servo|random env=manyworld [env.distractors=3 ...] [episodes=10] [seed=0]

A trained run is evaluated with its deterministic policy (the actor's sample-based mode, no noise)
and its last checkpoint; ``env.*`` keys change the run's own env config (e.g. more distractors), so
the agent is untouched. The returns are printed and, for a run, written to
``<run_dir>/evals/<env name>-<hash>.json``. Episode k of seed s starts from the same state for every
policy, so agent, random and servo rows of a table see the same episodes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from tia.agents.agent import Agent
from tia.config import Config, ConfigError, EnvConfig, compose, from_dict, to_dict
from tia.envs import make_env
from tia.envs.policies import SCRIPTED_POLICIES, Policy
from tia.rollout import AgentPolicy, derive_seed, episode_return, run_episode
from tia.rundir import CHECKPOINT, atomic_write_json, is_done, read_config
from tia.train import select_device

EVALUATION_EPISODES = 4  # seed stream of tia.evaluate (apart from a run's own training/eval streams)


def _with_env(config: Config, env_overrides: dict[str, Any]) -> Config:
    values = to_dict(config)
    values["env"] = {**values["env"], **env_overrides}
    return from_dict(values)


def run_policy(policy: Policy, env_config: EnvConfig, episodes: int, seed: int) -> list[float]:
    env = make_env(env_config, seed)
    try:
        return [episode_return(run_episode(env, policy, derive_seed(seed, EVALUATION_EPISODES, k)))
                for k in range(episodes)]
    finally:
        env.close()


def load_agent(run_dir: str | Path, config: Config, device: str = "cpu") -> Agent:
    path = Path(run_dir) / CHECKPOINT
    if not path.exists():
        raise FileNotFoundError(f"{path} does not exist: the run has not checkpointed yet")
    env = make_env(config.env)
    agent = Agent(config, env.observation_space.shape, env.action_space.shape[0])
    env.close()
    state = torch.load(path, map_location=device, weights_only=False)
    agent.load_state_dict(state["agent"]["modules"])
    return agent.to(device)


def evaluate(run_dir: str | Path, env: dict[str, Any] | None = None, episodes: int = 10, seed: int = 0,
             device: str = "cpu") -> list[float]:
    """Per-episode returns of the run's deterministic policy on its env with ``env`` keys replaced."""
    config = _with_env(from_dict(read_config(run_dir)), env or {})
    agent = load_agent(run_dir, config, str(select_device(device)))
    torch.manual_seed(derive_seed(seed, EVALUATION_EPISODES))  # the mode is picked among actor samples
    return run_policy(AgentPolicy(agent, explore=False), config.env, episodes, seed)


def evaluate_policy(policy: str, env: EnvConfig, episodes: int = 10, seed: int = 0) -> list[float]:
    """Per-episode returns of a scripted policy ("random" or "servo")."""
    if policy not in SCRIPTED_POLICIES:
        raise ConfigError(f"unknown policy '{policy}'; valid choices: {', '.join(SCRIPTED_POLICIES)}")
    return run_policy(SCRIPTED_POLICIES[policy](), env, episodes, seed)


def summary(returns: list[float]) -> dict[str, Any]:
    return {"returns": returns, "mean": float(np.mean(returns)), "std": float(np.std(returns)),
            "episodes": len(returns)}


def eval_file(run_dir: str | Path, env: EnvConfig, episodes: int, seed: int) -> Path:
    """Where an evaluation of a run is stored: named by env and a hash of what determines it."""
    key = json.dumps({"env": dataclasses.asdict(env), "episodes": episodes, "seed": seed}, sort_keys=True)
    return Path(run_dir) / "evals" / f"{env.name}-{hashlib.sha256(key.encode()).hexdigest()[:12]}.json"


# ---- command line --------------------------------------------------------------------------------
OPTIONS = ("run_dir", "policy", "env", "episodes", "seed", "device")


def _parse(args: list[str]) -> tuple[dict[str, str], dict[str, Any]]:
    options, env_overrides = {}, {}
    for arg in args:
        key, sep, value = arg.partition("=")
        if not sep:
            raise ConfigError(f"expected key=value, got '{arg}'")
        if key.startswith("env."):
            env_overrides[key[4:]] = yaml.safe_load(value)
        elif key in OPTIONS:
            options[key] = value
        else:
            raise ConfigError(f"unknown option '{key}'; valid: {', '.join(OPTIONS)}, env.<key>")
    if ("run_dir" in options) == ("policy" in options):
        raise ConfigError("give exactly one of run_dir=<dir> or policy=<random|servo>")
    return options, env_overrides


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if any(a in ("-h", "--help") for a in args):
        print(__doc__)
        return 0
    try:
        options, env_overrides = _parse(args)
        episodes, seed = int(options.get("episodes", 10)), int(options.get("seed", 0))
        if "run_dir" in options:
            run_dir = options["run_dir"]
            if "env" in options:
                raise ConfigError("env=<preset> applies to policy=...; for a run, change keys with env.<key>=...")
            config = _with_env(from_dict(read_config(run_dir)), env_overrides)
            if not is_done(run_dir):
                print(f"warning: {run_dir} is not finished; evaluating its last checkpoint", file=sys.stderr)
            returns = evaluate(run_dir, env_overrides, episodes, seed, options.get("device", "cpu"))
            path = eval_file(run_dir, config.env, episodes, seed)
            atomic_write_json(path, {"env": dataclasses.asdict(config.env), "seed": seed, **summary(returns)})
            print(f"wrote {path}", file=sys.stderr)
        else:
            values = compose([f"env={options.get('env', 'manyworld')}"])
            values["env"].update(env_overrides)
            env_config = from_dict(values).env
            returns = evaluate_policy(options["policy"], env_config, episodes, seed)
    except (ConfigError, FileNotFoundError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    result = summary(returns)
    print(f"return {result['mean']:.1f} +/- {result['std']:.1f} over {len(returns)} episodes: "
          + " ".join(f"{r:.1f}" for r in returns))
    return 0


if __name__ == "__main__":
    sys.exit(main())
