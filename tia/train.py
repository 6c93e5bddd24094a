"""Train one run into one run directory; calling it again on the same directory resumes it.

    python -m tia.train method=tia env=manyworld env.distractors=2 seed=0 run_dir=runs/tia_mw2 [key=value ...]

Schedule (all in env steps, reference section 1.1): uniform random episodes until ``prefill``; then
episodes of the exploring policy, with ``pretrain`` updates at the first training trigger and
``train_steps`` updates every ``train_every`` env steps after it; ``eval_episodes`` deterministic
episodes every ``eval_every`` env steps and once more at the end; a metrics line every
``log_every``; a checkpoint every ``checkpoint_every`` (at an episode boundary), at the end, and
when ``should_stop`` asks for it or the run reaches ``stop_at``.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
import yaml

from tia.agents.agent import Agent, preprocess_obs
from tia.agents.world_model import Batch
from tia.cli import run_command
from tia.config import (Config, ConfigError, DreamerV2Method, first_difference, from_dict, identity, load,
                        next_threshold, to_dict)
from tia.envs import make_env
from tia.envs.policies import RandomPolicy
from tia.malloc import retain_freed_memory
from tia.media import MEDIA_STEPS, training_dump, write_reconstructions
from tia.provenance import Provenance
from tia.replay import Replay
from tia.rollout import (EVAL_EPISODES, MEDIA_BATCHES, REPLAY_SAMPLING, TRAIN_EPISODES, AgentPolicy, derive_seed,
                         episode_return, run_episode)
from tia.rundir import (CHECKPOINT, CONFIG, DONE, METRICS, REPLAY, TRAIN_LOCK, RunDirError, atomic_write_json,
                        is_done, load_checkpoint, read_config, read_metrics, save_checkpoint, saved_at, training,
                        write_metrics, write_yaml)
from tia.tensorboard_log import TensorBoardLog


@dataclass
class LoopState:
    """Counters and log accumulators; saved in every checkpoint so that a resumed run repeats exactly."""

    env_steps: int = 0
    episodes: int = 0
    updates: int = 0
    evaluations: int = 0
    next_train: int = 0
    next_eval: int = 0
    next_log: int = 0
    next_checkpoint: int = 0
    next_media: int = 0
    pretrained: bool = False
    wall_time: float = 0.0  # seconds spent in train() across sessions
    last_eval_return: float | None = None
    last_eval_step: int = -1
    train_returns: list[float] = field(default_factory=list)  # since the last metrics line
    update_sums: dict[str, float] = field(default_factory=dict)  # since the last metrics line
    # Per metric, the updates since the last metrics line that gave it: fewer for the actor's and
    # value's while the pretraining leaves them out (agent.pretrain_actor, pretrain_value).
    update_counts: dict[str, int] = field(default_factory=dict)
    metrics: list[dict[str, Any]] = field(default_factory=list)  # every metrics line so far


@dataclass
class SessionClock:
    """The bookkeeping of one training session (one call of :func:`train`): its wall time, the part
    of it already added to the run's total (``LoopState.wall_time``), and its updates and their time."""

    env_steps_at_start: int
    started: float = field(default_factory=time.perf_counter)
    accounted_until: float = field(default_factory=time.perf_counter)
    updates: int = 0
    update_seconds: float = 0.0

    def account(self, loop: LoopState) -> None:
        """Add the session's time since the last call to the run's total (before a checkpoint)."""
        now = time.perf_counter()
        loop.wall_time += now - self.accounted_until
        self.accounted_until = now

    def run_wall_time(self, loop: LoopState) -> float:
        """Seconds the run has spent in train() over all its sessions, up to now."""
        return loop.wall_time + time.perf_counter() - self.accounted_until

    def updates_per_s(self, running: float = 0.0) -> float:
        """Updates per second of update time in this session; ``running`` is the time so far of a
        training phase in progress, whose updates are counted but whose time is added at its end."""
        return self.updates / max(self.update_seconds + running, 1e-9)

    def throughput(self, env_steps: int) -> dict[str, float]:
        """This session's rates: updates per second of update time, env steps per second of wall time."""
        session = time.perf_counter() - self.started
        return {"session_wall_s": session, "updates_per_s": self.updates_per_s(),
                "env_steps_per_s": (env_steps - self.env_steps_at_start) / max(session, 1e-9)}


def select_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError(f"device '{name}' requested but CUDA is not available here")
    return torch.device(name)


def to_batch(arrays: dict[str, np.ndarray | torch.Tensor], device: torch.device | str) -> Batch:
    """A replay batch on ``device``; host arrays reach a GPU through pinned memory, without blocking."""
    device = torch.device(device)

    def move(value: np.ndarray | torch.Tensor) -> torch.Tensor:
        if isinstance(value, np.ndarray) and device.type == "cuda":
            return torch.from_numpy(value).pin_memory().to(device, non_blocking=True)
        return torch.as_tensor(value, device=device)

    return Batch(obs=preprocess_obs(move(arrays["obs"]), device), action=move(arrays["action"]),
                 reward=move(arrays["reward"]), discount=move(arrays["discount"]))


def replay_options(config: Config) -> dict[str, Any]:
    """How the method's original samples training windows (:data:`tia.replay.WINDOWS`) and how many
    agent steps it keeps for them (V1: all)."""
    if isinstance(config.method, DreamerV2Method):
        return {"windows": "dreamerv2_ends" if config.method.oversample_ends else "dreamerv2",
                "capacity": config.method.replay_capacity}
    return {"windows": "dreamer", "capacity": None}


def check_run_dir(run_dir: Path, config: Config) -> None:
    """Refuse a run directory that holds another run (finished or not) or is not a run directory."""
    if (run_dir / CONFIG).exists():
        diff = first_difference(identity(read_config(run_dir)), identity(config))
        if diff:
            key, there, here = diff
            raise ConfigError(f"{run_dir} holds a different run ('{key}' is {there!r} there, {here!r} here); "
                              "use another run_dir, or delete it to start over")
    elif run_dir.is_dir() and any(path.name != TRAIN_LOCK for path in run_dir.iterdir()):
        raise ConfigError(f"{run_dir} is not empty and holds no {CONFIG}: it is not a run directory; "
                          "use a new or empty folder")


class Trainer:
    """State of one training session; :func:`train` is the entry point."""

    def __init__(self, config: Config, run_dir: Path, progress: bool):
        self.config, self.run_dir = config, run_dir
        budget = config.budget
        if config.threads:
            torch.set_num_threads(config.threads)
        retain_freed_memory()  # process-wide too: see tia.malloc
        self.device = select_device(config.device)
        print(f"device: {self.device}", file=sys.stderr)
        torch.manual_seed(config.seed)
        # Same construction seed: in-domain evaluation sees the training env's video set.
        self.env, self.eval_env = make_env(config.env, config.seed), make_env(config.env, config.seed)
        obs_shape = self.env.observation_space.shape
        if self.device.type == "cuda":  # process-wide switches: this process trains this run alone
            torch.backends.cuda.matmul.allow_tf32 = torch.backends.cudnn.allow_tf32 = config.cuda.tf32
        self.agent = Agent(config, obs_shape, self.env.action_space.shape[0], self.device)
        on_device = self.device.type == "cuda" and config.cuda.replay_on_device
        self.replay = Replay(run_dir / REPLAY, self.device if on_device else None, **replay_options(config))
        self.sampler = np.random.default_rng(derive_seed(config.seed, REPLAY_SAMPLING))
        self.loop = LoopState(next_train=budget.prefill, next_eval=budget.prefill,
                              next_log=budget.log_every, next_checkpoint=budget.checkpoint_every,
                              next_media=budget.media_every)
        self._restore()
        self.tensorboard = TensorBoardLog(run_dir, self.loop.env_steps, to_dict(config)) \
            if config.logger == "tensorboard" else None
        counts = self.agent.parameter_counts()
        weights = [f"{f.name} {getattr(config.method, f.name):g}" for f in dataclasses.fields(config.method)
                   if f.name.startswith("lambda_")]  # TIA's loss weights, which differ per domain
        print(f"{config.method.name} on {config.env.name}: parameters "
              + ", ".join([*(f"{k} {v:,}" for k, v in counts.items()), *weights]), file=sys.stderr)
        env_info = getattr(self.env.unwrapped, "provenance", dict)()
        self.provenance = Provenance(run_dir, config, counts, env_info)
        self.provenance.start_session(self.loop.env_steps, self.loop.updates, str(self.device))
        self.progress = _Progress(budget.steps, self.loop.env_steps, enabled=progress)
        self.clock = SessionClock(self.loop.env_steps)

    # ---- checkpoints ---------------------------------------------------------------------------
    def _restore(self) -> None:
        loaded = load_checkpoint(self.run_dir, fallback=True)
        if loaded is None:
            self.replay.restore(0)  # a crash before the first checkpoint: start over
            return
        state, path = loaded
        if path != self.run_dir / CHECKPOINT:
            print(f"warning: {self.run_dir / CHECKPOINT} cannot be read; resuming from {path}", file=sys.stderr)
        self.agent.load_training_state(state["agent"])
        loop = state["loop"]
        # A checkpoint of a learner before per-metric counts kept one count: every metric came from every update.
        count = loop.pop("update_count", 0)
        loop.setdefault("update_counts", dict.fromkeys(loop["update_sums"], count))
        self.loop = LoopState(**loop)
        torch.set_rng_state(state["rng"]["torch"])
        if state["rng"].get("cuda") is not None and self.device.type == "cuda":
            torch.cuda.set_rng_state(state["rng"]["cuda"], self.device)
        self.sampler.bit_generator.state = state["rng"]["sampler"]
        self.replay.restore(self.loop.episodes)
        write_metrics(self.run_dir, self.loop.metrics)  # drop lines logged after the checkpoint
        print(f"resuming from env step {self.loop.env_steps:,} (checkpoint of {saved_at(path)})", file=sys.stderr)

    def checkpoint(self) -> None:
        self.clock.account(self.loop)
        cuda = torch.cuda.get_rng_state(self.device) if self.device.type == "cuda" else None
        rng = {"torch": torch.get_rng_state(), "sampler": self.sampler.bit_generator.state, "cuda": cuda}
        save_checkpoint(self.run_dir, {"agent": self.agent.training_state(), "loop": dataclasses.asdict(self.loop),
                                       "rng": rng})

    # ---- collection and updates ----------------------------------------------------------------
    def _after_step(self) -> None:
        loop, budget = self.loop, self.config.budget
        loop.env_steps += self.config.env.action_repeat
        # Not before an episode is stored: an env whose episodes end early (Atari) may pass the prefill
        # in the middle of its first one.
        if loop.env_steps >= loop.next_train and loop.env_steps > budget.prefill and self.replay.episodes:
            updates = budget.train_steps if loop.pretrained else budget.pretrain
            self.train_phase(updates)
            loop.pretrained = True
            loop.next_train = next_threshold(loop.next_train, loop.env_steps, budget.train_every)
            self.progress.update(loop, self.clock)

    def train_phase(self, updates: int) -> None:
        """``updates`` updates. Their metrics stay on the device until the phase ends, so the phase
        waits for the device once (summing the metrics and checking they are finite), not once per
        metric and update. The running sums start from the logged ones and add in the same order, in
        float64, so the numbers are those of summing each update's floats one by one."""
        loop, budget = self.loop, self.config.budget
        start, first = time.perf_counter(), loop.updates
        sums: dict[str, torch.Tensor] = {}
        sample = self.replay.sample_tensors if self.replay.device else self.replay.sample
        cfg = self.config.agent
        in_pretraining = {"actor": cfg.pretrain_actor, "value": cfg.pretrain_value}
        skip = frozenset() if loop.pretrained else frozenset(g for g, trained in in_pretraining.items() if not trained)
        for _ in range(updates):
            batch = to_batch(sample(budget.batch_size, budget.batch_length, self.sampler), self.device)
            for key, value in self.agent.update(batch, loop.env_steps, skip).items():
                if key not in sums:
                    sums[key] = torch.tensor(loop.update_sums.get(key, 0.0), dtype=torch.float64, device=self.device)
                sums[key] += value.double()
                loop.update_counts[key] = loop.update_counts.get(key, 0) + 1
            loop.updates += 1
            self.clock.updates += 1
            if loop.updates % 10 == 0:
                self.progress.update(loop, self.clock, time.perf_counter() - start)
        if sums:
            values = torch.stack(list(sums.values())).tolist()  # the phase's one wait for the device
            bad = [key for key, value in zip(sums, values) if not math.isfinite(value)]
            if bad:
                raise FloatingPointError(f"non-finite {bad[0]} in updates {first} to {loop.updates - 1}")
            loop.update_sums.update(zip(sums, values))
        self.clock.update_seconds += time.perf_counter() - start

    def collect_episode(self) -> None:
        loop = self.loop
        exploring = loop.env_steps >= self.config.budget.prefill
        policy = AgentPolicy(self.agent, explore=True) if exploring else RandomPolicy()
        episode = run_episode(self.env, policy, derive_seed(self.config.seed, TRAIN_EPISODES, loop.episodes),
                              after_step=self._after_step)
        self.replay.add(episode)
        loop.episodes += 1
        loop.train_returns.append(episode_return(episode))
        self.progress.update(loop, self.clock)

    def evaluate(self) -> None:
        loop, cfg = self.loop, self.config
        policy = AgentPolicy(self.agent, explore=False)
        returns = [episode_return(run_episode(self.eval_env, policy, derive_seed(cfg.seed, EVAL_EPISODES,
                                                                                 loop.evaluations, k)))
                   for k in range(cfg.budget.eval_episodes)]
        loop.evaluations += 1
        loop.last_eval_return = float(np.mean(returns))
        loop.last_eval_step = loop.env_steps
        self._append({"eval/return": loop.last_eval_return, "eval/returns": returns,
                      "eval/episodes": len(returns)})

    def log(self) -> None:
        loop = self.loop
        line: dict[str, Any] = {"episodes": loop.episodes}
        if loop.train_returns:
            line["train/return"] = float(np.mean(loop.train_returns))
            line["train/episodes"] = len(loop.train_returns)
        line.update({k: v / loop.update_counts[k] for k, v in loop.update_sums.items()})
        line["time/wall"] = self.clock.run_wall_time(loop)
        line["time/updates_per_s"] = self.clock.updates_per_s()
        loop.train_returns, loop.update_sums, loop.update_counts = [], {}, {}
        self._append(line)

    def _append(self, line: dict[str, Any]) -> None:
        self.loop.metrics.append({"env_step": self.loop.env_steps, "updates": self.loop.updates, **line})
        write_metrics(self.run_dir, self.loop.metrics)
        if self.tensorboard:
            self.tensorboard.metrics(self.loop.metrics[-1])

    def dump_media(self) -> None:
        if self.loop.updates == 0:
            return
        rng = np.random.default_rng(derive_seed(self.config.seed, MEDIA_BATCHES))
        length = min(self.config.budget.batch_length, MEDIA_STEPS)
        batch = to_batch(self.replay.sample(4, length, rng), self.device)
        panels = write_reconstructions(training_dump(self.run_dir, self.loop.env_steps),
                                       self.agent.world_model.reconstruct(batch))
        if self.tensorboard:
            self.tensorboard.reconstructions(self.loop.env_steps, panels)

    # ---- the run -------------------------------------------------------------------------------
    def run(self, should_stop: Callable[[], bool]) -> bool:
        """Train to the end of the budget (True) or until ``should_stop`` or ``stop_at`` (False, checkpointed)."""
        loop, budget, stop_at = self.loop, self.config.budget, self.config.stop_at
        while loop.env_steps < budget.steps:
            if should_stop() or (stop_at is not None and loop.env_steps >= stop_at):
                self.checkpoint()
                self.provenance.end_session(loop.env_steps, loop.updates, False,
                                            self.clock.throughput(loop.env_steps))
                self.close()
                return False
            self.collect_episode()
            if loop.env_steps >= loop.next_eval and loop.pretrained:
                self.evaluate()
                loop.next_eval = next_threshold(loop.next_eval, loop.env_steps, budget.eval_every)
            if loop.env_steps >= loop.next_log:
                self.log()
                loop.next_log = next_threshold(loop.next_log, loop.env_steps, budget.log_every)
            # The run's end dumps its media in finish(), whatever media_every says (0: only there).
            if budget.media_every and loop.next_media <= loop.env_steps < budget.steps:
                self.dump_media()
                loop.next_media = next_threshold(loop.next_media, loop.env_steps, budget.media_every)
            if loop.env_steps >= loop.next_checkpoint:
                self.checkpoint()
                loop.next_checkpoint = next_threshold(loop.next_checkpoint, loop.env_steps, budget.checkpoint_every)
        self.finish()
        return True

    def finish(self) -> None:
        loop = self.loop
        if loop.last_eval_step != loop.env_steps:
            self.evaluate()
        if loop.train_returns or loop.update_counts:
            self.log()
        self.dump_media()
        self.checkpoint()
        self.close()
        self.provenance.end_session(loop.env_steps, loop.updates, True, self.clock.throughput(loop.env_steps))
        atomic_write_json(self.run_dir / DONE, {"final_eval_return": loop.last_eval_return, "updates": loop.updates,
                                                "env_steps": loop.env_steps, "wall_time_s": loop.wall_time})

    def close(self) -> None:
        self.progress.close()
        if self.tensorboard:
            self.tensorboard.close()


class _Progress:
    """One status line: env steps, updates/s, last evaluation return, ETA (tqdm)."""

    def __init__(self, total: int, initial: int, enabled: bool):
        from tqdm import tqdm

        self.bar = tqdm(total=total, initial=initial, unit="step", unit_scale=True, disable=not enabled,
                        dynamic_ncols=True, desc="env steps", file=sys.stderr, mininterval=1.0)

    def update(self, loop: LoopState, clock: SessionClock, phase_seconds: float = 0.0) -> None:
        """Redraw; ``phase_seconds``: the time so far of the training phase in progress."""
        if self.bar.disable:
            return
        self.bar.n = loop.env_steps
        last = loop.last_eval_return
        self.bar.set_postfix_str(f"updates {loop.updates} ({clock.updates_per_s(phase_seconds):.1f}/s) eval "
                                 f"{'-' if last is None else f'{last:.1f}'}")

    def close(self) -> None:
        self.bar.close()


def train(config: Config | dict[str, Any], run_dir: str | Path | None = None, *, progress: bool | None = None,
          should_stop: Callable[[], bool] | None = None) -> bool:
    """Train (or resume) one run; returns True when the run is complete (``DONE`` exists).

    ``config`` is a :class:`Config` or a plain resolved mapping (validated first). ``should_stop`` is
    polled between episodes; when it returns True the run checkpoints and returns False, and a later
    call resumes it. Same seed, same numbers on CPU, whether or not the run was interrupted.
    """
    config = config if isinstance(config, Config) else from_dict(config)
    if run_dir is None and config.run_dir is None:
        raise ConfigError("no run_dir given (pass run_dir=<folder>)")
    run_dir = Path(run_dir if run_dir is not None else config.run_dir)
    config = dataclasses.replace(config, run_dir=str(run_dir))
    check_run_dir(run_dir, config)
    if is_done(run_dir):
        _repair_metrics(run_dir)
        print(f"already finished: {run_dir}", file=sys.stderr)
        return True
    run_dir.mkdir(parents=True, exist_ok=True)
    with training(run_dir):
        write_yaml(run_dir / CONFIG, to_dict(config))
        trainer = Trainer(config, run_dir, progress=sys.stderr.isatty() if progress is None else progress)
        finished = trainer.run(should_stop or (lambda: False))
    print(f"{'done' if finished else 'stopped at a checkpoint'}: {run_dir}", file=sys.stderr)
    return finished


def _repair_metrics(run_dir: Path) -> None:
    """A finished run whose metrics.jsonl was damaged gets it back from its final checkpoint."""
    try:
        read_metrics(run_dir)
    except RunDirError:
        loaded = load_checkpoint(run_dir, fallback=False)
        if loaded is None:
            raise
        write_metrics(run_dir, loaded[0]["loop"]["metrics"])
        print(f"repaired {run_dir / METRICS} from {loaded[1]}", file=sys.stderr)


def _show_config(args: list[str]) -> int:
    print(yaml.safe_dump(to_dict(load(args)), sort_keys=False), end="")
    return 0


def _command(args: list[str]) -> int:
    config = load(args)
    try:
        train(config, progress=True)
    except FloatingPointError as error:
        print(f"error: the run diverged: {error}; it stays at its last checkpoint", file=sys.stderr)
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_command(argv, __doc__, "tia.train", _command, show_config=_show_config)


if __name__ == "__main__":
    sys.exit(main())
