"""Evaluate a trained run, or a scripted policy, on an env (in-domain or transfer).

    python -m tia.evaluate run_dir=<dir> [env.distractors=3 ...] [episodes=10] [episode_seed=0] [env_seed=<n>]
                           [media=<n>]
    python -m tia.evaluate policy=servo|random env=manyworld [env.distractors=3 ...] [episodes=10] [episode_seed=0]

A trained run is evaluated with its deterministic policy (the actor's sample-based mode, no noise)
and its last checkpoint; ``env.*`` keys change the run's own env config (e.g. more distractors), so
the agent is untouched. The returns are printed and, for a run, written to
``<run_dir>/evals/<env name>-<hash>.json``. ``media=<n>`` also writes the world model's
reconstructions of the first ``MEDIA_STEPS`` steps of the first ``n`` episodes beside it (``.npz`` and
``.png`` of the same name, :mod:`tia.media`): what the task and the distractor model make of, say, a
third distractor never seen in training.

Two seeds, two questions. ``env_seed`` says which env is built: its construction-time draws (which
videos of a folder a video background plays, and in which order); it defaults to the run's own seed,
so an in-domain evaluation plays the videos the run was trained on. ``episode_seed`` says which
episodes are played: episode k of episode seed s starts from the same state for every policy, so
agent, random and servo rows of a table see the same episodes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from tia.agents.agent import Agent
from tia.cli import run_command
from tia.config import (Config, ConfigError, EnvConfig, env_from_dict, env_preset, from_dict, is_int,
                        parse_command_options, to_dict, without_neutral_defaults)
from tia.envs import make_env
from tia.envs.policies import SCRIPTED_POLICIES, Policy
from tia.media import MEDIA_STEPS, write_reconstructions
from tia.returns import mean_std
from tia.rollout import EVALUATION_EPISODES, MEDIA_BATCHES, AgentPolicy, derive_seed, episode_return, run_episode
from tia.rundir import EVALS, atomic_write_json, is_done, load_checkpoint, read_config
from tia.train import select_device, to_batch


@dataclass(frozen=True)
class Returns:
    """The outcome of one evaluation: per-episode returns, and what the env played."""

    returns: list[float]
    env_info: dict[str, Any]  # the env's provenance, e.g. the videos of a video background
    background_share: list[float] | None = None  # per episode, the share of pixels a DMC background replaced
    reconstructions: dict[str, torch.Tensor] = field(default_factory=dict, repr=False)  # media=<n>: (n, T, H, W, C)

    def summary(self) -> dict[str, Any]:
        """Returns with their mean and sample std over the episodes (the evaluation JSON)."""
        mean, std = mean_std(self.returns)
        summary = {"returns": self.returns, "mean": mean, "std": std, "episodes": len(self.returns),
                   "env_info": self.env_info}
        return summary if self.background_share is None else {**summary, "background_share": self.background_share}


def _with_env(config: Config, env_overrides: dict[str, Any]) -> Config:
    values = to_dict(config)
    values["env"] = {**values["env"], **env_overrides}
    return from_dict(values)


def _check_counts(episodes: int, episode_seed: int, env_seed: int | None) -> None:
    if not is_int(episodes) or episodes < 1:
        raise ConfigError(f"'episodes' must be a positive integer, got {episodes!r}")
    for key, value in (("episode_seed", episode_seed), ("env_seed", env_seed)):
        if value is not None and (not is_int(value) or value < 0):
            raise ConfigError(f"'{key}' must be a non-negative integer, got {value!r}")


def run_policy(policy: Policy, env: gym.Env, episodes: int, episode_seed: int, keep: int = 0
               ) -> tuple[Returns, list[dict[str, np.ndarray]]]:
    """``episodes`` episodes of ``policy`` on ``env``, and the first ``keep`` of them (replay layout)."""
    share = getattr(env.unwrapped, "episode_background_share", lambda: None)
    returns, shares, kept = [], [], []
    for k in range(episodes):
        episode = run_episode(env, policy, derive_seed(episode_seed, EVALUATION_EPISODES, k))
        returns.append(episode_return(episode))
        shares.append(share())
        kept += [episode] if k < keep else []
    return Returns(returns, getattr(env.unwrapped, "provenance", dict)(), None if None in shares else shares), kept


def load_agent(run_dir: str | Path, config: Config, env: gym.Env, device: str = "cpu") -> Agent:
    """The run's agent for ``env``'s observation and action spaces, with the weights of its last
    checkpoint, on ``device``."""
    loaded = load_checkpoint(run_dir, fallback=False)
    if loaded is None:
        raise FileNotFoundError(f"{Path(run_dir) / 'checkpoints'} holds no checkpoint: the run has not saved one yet")
    agent = Agent(config, env.observation_space.shape, env.action_space.shape[0], device)
    agent.load_state_dict(loaded[0]["agent"]["modules"])
    return agent


def evaluate(run_dir: str | Path, env: dict[str, Any] | None = None, episodes: int = 10, episode_seed: int = 0,
             device: str = "auto", env_seed: int | None = None, media: int = 0) -> Returns:
    """The run's deterministic policy on its env with ``env`` keys replaced. ``env_seed`` (default:
    the run's seed) builds the env, ``episode_seed`` draws the episodes (see the module docstring);
    ``media`` episodes (the first) are reconstructed by the world model after all are played."""
    _check_counts(episodes, episode_seed, env_seed)
    if not is_int(media) or not 0 <= media <= episodes:
        raise ConfigError(f"'media' must be an integer in 0..episodes ({episodes}), got {media!r}")
    config = _with_env(from_dict(read_config(run_dir)), env or {})
    with make_env(config.env, config.seed if env_seed is None else env_seed) as built:
        agent = load_agent(run_dir, config, built, str(select_device(device)))
        torch.manual_seed(derive_seed(episode_seed, EVALUATION_EPISODES))  # the mode is picked among actor samples
        result, kept = run_policy(AgentPolicy(agent, explore=False), built, episodes, episode_seed, keep=media)
    if not kept:
        return result
    steps = min(MEDIA_STEPS, *(len(e["reward"]) for e in kept))
    batch = {key: np.stack([e[key][:steps] for e in kept]) for key in kept[0]}  # obs (n, T, H, W, C)
    torch.manual_seed(derive_seed(episode_seed, MEDIA_BATCHES))  # the posterior samples of the panels
    return dataclasses.replace(result, reconstructions=agent.world_model.reconstruct(to_batch(batch, agent.device)))


def evaluate_policy(policy: str, env: EnvConfig, episodes: int = 10, episode_seed: int = 0,
                    env_seed: int | None = None) -> Returns:
    """A scripted policy ("random" or "servo"); the env is built with ``env_seed`` (default: ``episode_seed``)."""
    if policy not in SCRIPTED_POLICIES:
        raise ConfigError(f"unknown policy '{policy}'; valid choices: {', '.join(SCRIPTED_POLICIES)}")
    _check_counts(episodes, episode_seed, env_seed)
    with make_env(env, episode_seed if env_seed is None else env_seed) as built:
        return run_policy(SCRIPTED_POLICIES[policy](), built, episodes, episode_seed)[0]


def eval_file(run_dir: str | Path, env: EnvConfig, episodes: int, episode_seed: int, env_seed: int) -> Path:
    """Where an evaluation of a run is stored: named by env and a hash of what determines it."""
    key = json.dumps({"env": without_neutral_defaults("env", dataclasses.asdict(env)), "episodes": episodes,
                      "episode_seed": episode_seed, "env_seed": env_seed}, sort_keys=True)
    return Path(run_dir) / EVALS / f"{env.name}-{hashlib.sha256(key.encode()).hexdigest()[:12]}.json"


# ---- command line --------------------------------------------------------------------------------
OPTIONS = ("run_dir", "policy", "env", "episodes", "episode_seed", "env_seed", "device", "media")
INTEGER_OPTIONS = ("episodes", "episode_seed", "env_seed", "media")


def _parse(args: list[str]) -> tuple[dict[str, Any], dict[str, Any]]:
    options, env_overrides = parse_command_options(args, OPTIONS, INTEGER_OPTIONS)
    if ("run_dir" in options) == ("policy" in options):
        raise ConfigError("give exactly one of run_dir=<dir> or policy=<random|servo>")
    return options, env_overrides


def _command(args: list[str]) -> int:
    options, env_overrides = _parse(args)
    episodes, episode_seed = options.get("episodes", 10), options.get("episode_seed", 0)
    env_seed = options.get("env_seed")
    _check_counts(episodes, episode_seed, env_seed)
    if "run_dir" in options:
        run_dir = options["run_dir"]
        if "env" in options:
            raise ConfigError("env=<preset> applies to policy=...; for a run, change keys with env.<key>=...")
        media = options.get("media", 0)
        config = _with_env(from_dict(read_config(run_dir)), env_overrides)
        if not is_done(run_dir):
            print(f"warning: {run_dir} is not finished; evaluating its last checkpoint", file=sys.stderr)
        env_seed = config.seed if env_seed is None else env_seed
        device = select_device(options.get("device", "auto"))
        print(f"device: {device}", file=sys.stderr)
        result = evaluate(run_dir, env_overrides, episodes, episode_seed, str(device), env_seed, media)
        path = eval_file(run_dir, config.env, episodes, episode_seed, env_seed)
        atomic_write_json(path, {"env": dataclasses.asdict(config.env), "episode_seed": episode_seed,
                                 "env_seed": env_seed, **result.summary()})
        print(f"wrote {path}", file=sys.stderr)
        if result.reconstructions:
            write_reconstructions(path.with_suffix(""), result.reconstructions)
            print(f"wrote {path.with_suffix('.png')} and .npz", file=sys.stderr)
    else:
        if "media" in options:
            raise ConfigError("media=<n> reconstructs with a run's world model; a scripted policy has none")
        env_config = env_from_dict({**env_preset(options.get("env", "manyworld")), **env_overrides})
        result = evaluate_policy(options["policy"], env_config, episodes, episode_seed, env_seed)
    summary = result.summary()
    print(f"return {summary['mean']:.1f} +/- {summary['std']:.1f} (sample std) over {summary['episodes']} episodes: "
          + " ".join(f"{r:.1f}" for r in result.returns))
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_command(argv, __doc__, "tia.evaluate", _command)


if __name__ == "__main__":
    sys.exit(main())
