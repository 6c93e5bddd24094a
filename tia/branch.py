"""Branch a run: a new run directory that resumes from a run's checkpoint with parts of the learner
replaced, to ask what in a run's state decides its future (which part, re-drawn, changes it).

    python -m tia.train <overrides> run_dir=runs/a stop_at=10250     # a checkpoint to branch from
    python -m tia.branch run_dir=runs/a out=runs/a_value reinit=value [reset_optimizer=actor,value]
                         [seed=1000] [reseed=<n>] [budget.steps=<n>] [agent.<key>=<value> ...]
    python -m tia.train <the same overrides> run_dir=runs/a_value     # trains the branch on

A part is an optimiser group of the run's agent: ``model`` (for TIA the task model), TIA's
``distractor``, ``decode`` and ``adversary``, and ``actor`` and ``value``. ``reinit`` gives a part
the weights a new run with seed ``seed`` starts with, and a fresh Adam state; ``reset_optimizer``
gives a part a fresh Adam state and keeps its weights. ``reseed`` replaces the run's random state
(torch's generator and the replay sampler's) with that of seed ``reseed``: other draws from the same
state. ``agent.<key>=<value>`` changes how the agent learns from here on (``agent.imagine_starts=256``,
``agent.actor_lr=4e-5``: any key of the config's agent section; a re-drawn part is drawn with the
changed settings). ``budget.steps=<n>`` moves the run's end: a finished run branched with more env
steps than it has trains on past its end (do its curves still move?). Everything else (the replay,
the counters, the metrics so far, the rest of the weights and their Adam states) is the
checkpoint's, so that a branch with nothing replaced trains on as the run itself would. The branch
records what it changed in ``branch.json``; its ``config.yaml`` is the run's with the agent's and the
budget's changes, so that the run's own command, with those changes added, resumes it.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch

from tia.agents.agent import Agent
from tia.cli import run_command
from tia.config import ConfigError, from_dict, parse_command_options, to_dict
from tia.envs import make_env
from tia.rollout import REPLAY_SAMPLING, derive_seed
from tia.rundir import (CHECKPOINT, CONFIG, METRICS, PROVENANCE, REPLAY, RunDirError, atomic_write_json, is_done,
                        load_checkpoint, read_config, save_checkpoint, write_yaml)

BRANCH = "branch.json"
#: What a branch starts from besides its checkpoint and config: the run's files, the replay linked, not copied.
COPIED = (PROVENANCE, METRICS)
#: The config section a branch may change (``agent.<key>=<value>``).
CHANGEABLE = "agent"
DEFAULT_SEED = 1000


def build_agents(config_values: dict[str, Any], seed: int) -> tuple[Agent, Agent]:
    """Two agents of the run's config on the CPU, for its env's observation and action spaces: one to
    load the checkpoint into, and one with the weights a new run of ``seed`` starts with (the
    generator seeded as the trainer seeds it; building the env draws nothing from it)."""
    config = from_dict(config_values)
    with make_env(config.env, config.seed) as env:
        spaces = env.observation_space.shape, env.action_space.shape[0]
    agent = Agent(config, *spaces, "cpu")
    with torch.random.fork_rng():  # the run's own generator is restored from the checkpoint anyway
        torch.manual_seed(seed)
        fresh = Agent(from_dict({**config_values, "seed": seed}), *spaces, "cpu")
    return agent, fresh


def _check_parts(names: list[str], valid: list[str], key: str) -> None:
    for name in names:
        if name not in valid:
            raise ConfigError(f"unknown part '{name}' in '{key}'; valid choices: {', '.join(valid)}")


def branch(run_dir: str | Path, out: str | Path, reinit: list[str] = (), reset_optimizer: list[str] = (),
           seed: int = DEFAULT_SEED, reseed: int | None = None, agent: dict[str, Any] | None = None,
           steps: int | None = None) -> dict[str, Any]:
    """Write the branch of ``run_dir``'s latest checkpoint to ``out`` (see the module docstring), with
    the agent settings ``agent`` changed and, with ``steps``, the budget's env steps; returns what
    ``branch.json`` records."""
    run_dir, out = Path(run_dir), Path(out)
    config_values = read_config(run_dir)
    agent = dict(agent or {})
    config_values = {**config_values, CHANGEABLE: {**config_values[CHANGEABLE], **agent}}
    if is_done(run_dir) and steps is None:
        raise ConfigError(f"{run_dir} is finished: a branch of its last state would have nothing left to train; "
                          "give budget.steps=<more env steps> to train on past its end, or stop the run earlier "
                          "(python -m tia.train ... stop_at=<env step>) and branch that")
    if out.exists() and any(out.iterdir()):
        raise ConfigError(f"{out} is not empty; a branch goes to a new folder")
    loaded = load_checkpoint(run_dir, fallback=False)
    if loaded is None:
        raise RunDirError(f"{run_dir / CHECKPOINT} does not exist: the run has no state to branch from yet")
    state = loaded[0]
    if steps is not None:
        if steps <= state["loop"]["env_steps"]:
            raise ConfigError(f"budget.steps={steps} leaves nothing to train: the checkpoint of {run_dir} is at env "
                              f"step {state['loop']['env_steps']:,}")
        config_values["budget"] = {**config_values["budget"], "steps": steps}
    learner, fresh = build_agents(config_values, seed)  # the agent keys are checked here, before anything is written
    parts = [group.name for group in learner.groups]
    _check_parts(list(reinit), parts, "reinit")
    _check_parts(list(reset_optimizer), parts, "reset_optimizer")
    learner.load_training_state(state["agent"])
    fresh_groups = {group.name: group for group in fresh.groups}
    for group in learner.groups:
        if group.name in reinit:
            for module, new in zip(group.modules, fresh_groups[group.name].modules):
                module.load_state_dict(new.state_dict())
        if group.name in reinit or group.name in reset_optimizer:
            learner.optimizers.adams[group.name].state.clear()
    if "value" in reinit and hasattr(learner.behavior, "slow_value"):  # DreamerV2's target follows the new head
        learner.behavior.slow_value.load_state_dict(learner.behavior.value.state_dict())
    if reseed is not None:
        state["rng"]["torch"] = torch.Generator().manual_seed(reseed).get_state()
        state["rng"]["sampler"] = np.random.default_rng(derive_seed(reseed, REPLAY_SAMPLING)).bit_generator.state
    state["agent"] = learner.training_state()

    out.mkdir(parents=True, exist_ok=True)
    write_yaml(out / CONFIG, to_dict(from_dict(config_values)))
    for name in COPIED:
        if (run_dir / name).exists():
            shutil.copy2(run_dir / name, out / name)
    (out / REPLAY).mkdir(exist_ok=True)
    for episode in sorted((run_dir / REPLAY).iterdir()):
        try:  # an episode file is written once and never changed: a link is a copy
            os.link(episode, out / REPLAY / episode.name)
        except OSError:
            shutil.copy2(episode, out / REPLAY / episode.name)
    save_checkpoint(out, state)
    record = {"source": str(run_dir.resolve()), "env_step": state["loop"]["env_steps"],
              "updates": state["loop"]["updates"], "reinit": list(reinit), "reset_optimizer": list(reset_optimizer),
              "seed": seed if reinit else None, "reseed": reseed, CHANGEABLE: agent, "budget_steps": steps}
    atomic_write_json(out / BRANCH, record)
    return record


STEPS = "budget.steps"
OPTIONS = ("run_dir", "out", "reinit", "reset_optimizer", "seed", "reseed", STEPS)


def _names(value: str | None) -> list[str]:
    return [name.strip() for name in (value or "").strip("[]").split(",") if name.strip()]


def _override_value(value: str) -> Any:
    """A value as ``tia.train``'s command line (Hydra's grammar) reads it: 2e-5 a number."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    try:
        return OverridesParser.create().parse_override(f"{CHANGEABLE}.key={value}").value()
    except HydraException as error:
        raise ConfigError(f"cannot read '{value}': {error}") from None


def _command(args: list[str]) -> int:
    if any(arg.startswith("env.") for arg in args):
        raise ConfigError("a branch keeps its run's env; env.<key> is not an option here")
    options, agent = parse_command_options(args, OPTIONS, ("seed", "reseed", STEPS), CHANGEABLE, _override_value)
    if any(key not in options for key in ("run_dir", "out")):
        raise ConfigError("give run_dir=<run> and out=<new folder>")
    record = branch(options["run_dir"], options["out"], _names(options.get("reinit")),
                    _names(options.get("reset_optimizer")), options.get("seed", DEFAULT_SEED), options.get("reseed"),
                    agent, options.get(STEPS))
    settings = [arg for arg in args if arg.startswith((f"{CHANGEABLE}.", f"{STEPS}="))]  # as given, for the command
    changed = ", ".join([*(f"{p} re-drawn" for p in record["reinit"]),
                         *(f"{p}'s Adam state fresh" for p in record["reset_optimizer"]),
                         *([f"random state of seed {record['reseed']}"] if record["reseed"] is not None else []),
                         *settings])
    print(f"branched {options['run_dir']} at env step {record['env_step']:,} into {options['out']}: "
          f"{changed or 'nothing replaced'}; train it on with the run's command"
          f"{''.join(f' {setting}' for setting in settings)} and run_dir={options['out']}", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_command(argv, __doc__, "tia.branch", _command, lists=True)


if __name__ == "__main__":
    sys.exit(main())
