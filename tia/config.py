"""The typed configuration of one run, and its composition from the YAML presets in ``configs/``.

A run is described by one resolved :class:`Config`. YAML files under ``configs/`` (Hydra config
groups ``method``, ``env``, ``model``, ``budget``) provide the values; :func:`compose` merges a preset
choice with command-line overrides, and :func:`from_dict` checks every key and value against the
dataclasses below, so a typo fails with the valid choices before any work starts.

Units: every schedule key counts *env steps* (simulator control steps, what the paper reports);
one agent step is ``env.action_repeat`` env steps.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import re
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Literal, Union


class ConfigError(ValueError):
    """A config key or value that is not valid; the message names it and the valid choices."""


# ---- environments --------------------------------------------------------------------------------
DistractorColour = Literal["yellow", "green", "purple", "black"]  # tia.envs.manyworld.PALETTE has their RGBA
DISTRACTOR_COLOURS = ("yellow", "green", "purple")  # ManyWorld's distractor blocks 1, 2, 3 by default


@dataclass(kw_only=True)
class ManyWorldConfig:
    """ManyWorld (ours, see :mod:`tia.envs.manyworld`): 32x32x3, a target block, a goal, distractors."""

    name: Literal["manyworld"] = "manyworld"
    distractors: int  # distractor blocks, 0..3 ("1 distractor" = one block besides the target)
    image_size: int  # square observation size in pixels
    time_limit: int  # env steps per episode
    action_repeat: int  # env steps per agent decision (rewards summed)
    goal_range: float  # the goal is placed uniformly in [-goal_range, goal_range]^2 metres (0: always centred)
    # the colours of distractor blocks 1, 2, ... (the first ``distractors`` are in the scene); the
    # default is the paper's, with the transfer env's third block purple
    distractor_colours: list[DistractorColour] = dataclasses.field(default_factory=lambda: list(DISTRACTOR_COLOURS))


@dataclass(kw_only=True)
class DMCConfig:
    """DeepMind Control from pixels with a distracting background (see :mod:`tia.envs.dmc`)."""

    name: Literal["dmc"] = "dmc"
    task: str  # a paper task, e.g. cheetah_run (list: tia.envs.dmc.TASKS)
    image_size: int  # square observation size in pixels (64 in the paper)
    time_limit: int  # env steps per episode (1000)
    action_repeat: int  # env steps per agent decision (2)
    background: Literal["none", "noise", "video"]  # what replaces the background pixels
    video_source: str  # folder or glob of videos, or embedded:train / embedded:transfer[_crops] (offline, not Kinetics)
    num_videos: int  # how many videos of the source to use (0: all); chosen with the run seed
    video_mode: Literal["buffer", "episode"]  # buffer: the original's looping frame buffer; episode: per-episode draw
    video_frames: int  # buffer length in frames (the original: 1000)
    # reset: reset(seed) restarts the noise / the buffer's start from the seed; continuous: the original's one stream
    background_stream: Literal["reset", "continuous"]
    mask: Literal["color", "segmentation"]  # which pixels are background: the original's colour rule, or exact
    assets: Literal["original", "stock"]  # original: the TIA code's recoloured floors/sky (needed by mask=color)
    camera: int  # camera id (the original: 0 for every domain)


@dataclass(kw_only=True)
class AtariConfig:
    """Atari 2600 from pixels through ale-py, preprocessed as the original (see :mod:`tia.envs.atari`)."""

    name: Literal["atari"] = "atari"
    game: str  # an ale-py game id, e.g. demon_attack (list: tia.envs.atari.games())
    image_size: int  # square observation size in pixels (64)
    time_limit: int  # frames per episode (108,000 = 27,000 agent steps)
    action_repeat: int  # frames per agent decision, the last two max-pooled (4)
    sticky_actions: float  # probability that the previous action repeats on a frame (0.25)
    full_action_space: bool  # all 18 actions, whatever the game uses (true)
    noop_max: int  # at most this many random no-ops after a reset (30)
    grayscale: bool  # one channel (true) or RGB
    life_done: bool  # whether a lost life ends the episode (the original: false)


# ---- methods -------------------------------------------------------------------------------------
@dataclass(kw_only=True)
class DreamerMethod:
    """Dreamer (V1): one world model trained on image reconstruction, reward and KL."""

    name: Literal["dreamer"] = "dreamer"


@dataclass(kw_only=True)
class TIAMethod:
    """TIA: task and distractor world models, mask-mixed joint decoder, adversarial reward head."""

    name: Literal["tia"] = "tia"
    lambda_radv: float  # weight of the adversary's reward log-likelihood in the distractor loss
    lambda_os: float  # weight of the distractor-only reconstruction in the distractor loss
    lambda_os_warmup: int  # env steps over which lambda_os rises linearly from 0 (0: lambda_os from the start)
    adversary_iters: int  # Adam steps of the adversarial reward head per update (num_reward_opt_iters)
    adversary_lr: float  # learning rate of the adversarial reward head (disen_reward_lr)
    distractor_kl_scale: float  # weight of the distractor model's KL term
    reward_scale: float  # weight of the task reward log-likelihood


@dataclass(kw_only=True)
class InverseMethod:
    """Dreamer-Inverse: the image decoder replaced by an inverse-dynamics head on (s_t, s_t+1)."""

    name: Literal["inverse"] = "inverse"
    # "original": predict action[t], the action that led *into* o_t, as the original code does
    # (reference section 3: it is an input of s_t, so the head can read it from s_t alone);
    # "corrected": predict action[t+1], the action that connects s_t to s_t+1.
    inverse_target: Literal["original", "corrected"]


@dataclass(kw_only=True)
class DreamerV2Method:
    """DreamerV2 (Atari; reference section 5): discrete latents, KL balancing, a discount head, and its
    own behaviour learner (one-hot actor, mixed dynamics/REINFORCE gradients, a slow value target).
    Of the ``agent`` keys it reads the learning rates, Adam epsilon, clip, kl_scale, horizon,
    discount, disclam and imagine_starts; the V1 actor's keys (free_nats, expl_amount, action_*,
    eval_samples) do not apply."""

    name: Literal["dreamerv2"] = "dreamerv2"
    classes: int  # classes of each categorical latent (32); model.stoch counts the latents (32)
    kl_balance: float  # weight of the KL term that trains the prior (0.8); the posterior's term gets 1 - it
    # original: the TIA code's KL(prior || post) in both terms; paper: the DreamerV2 paper's KL(post || prior)
    kl_direction: Literal["original", "paper"]
    kl_free: float  # free nats of each balanced KL term (0: none)
    discount_scale: float  # weight of the discount log-likelihood (5)
    reward_transform: Literal["tanh", "none"]  # the reward heads' target: tanh(r) (the original's clip_rewards) or r
    weight_decay: float  # decoupled: every parameter times (1 - weight_decay) before each Adam step (1e-6)
    # Linear schedules from start to end over schedule_env_steps env steps (the original: 2.5e6 agent steps).
    actor_entropy_start: float  # weight of the actor's entropy bonus (3e-3 -> 3e-4)
    actor_entropy_end: float
    imag_gradient_mix_start: float  # weight of the dynamics gradient; REINFORCE gets 1 - it (0.1 -> 0)
    imag_gradient_mix_end: float
    schedule_env_steps: int
    slow_target_every: int  # updates between hard copies of the value into its slow target (100)
    train_noise: float  # epsilon of the uniform action mixed into the actor's sample while collecting (0)
    eval_noise: float  # epsilon mixed into the greedy action while evaluating (0.001)
    oversample_ends: bool  # training windows that end at an episode's end drawn more often (the original: true)
    replay_capacity: int  # agent steps kept for training draws, oldest episodes evicted (the original's 2e6)


@dataclass(kw_only=True)
class TIAV2Method(DreamerV2Method):
    """TIA on DreamerV2: a distractor model as large as the task model's RSSM, a joint decoder, and
    two adversaries (reward and discount) fitted on the distractor features."""

    name: Literal["tia_v2"] = "tia_v2"  # type: ignore[assignment]
    lambda_radv: float  # weight of the adversarial reward term in J_S (disen_reward_scale, 2000)
    lambda_discount_adv: float  # weight of the adversarial discount term in J_S (disen_discount_scale, 2000)
    lambda_os: float  # weight of the distractor-only reconstruction (disen_only_scale, 1.0)
    adversary_iters: int  # inner Adam steps of each adversary per update (num_reward_opt_iters, 20)
    adversary_lr: float  # learning rate of both adversaries (the model's, 2e-4)


# ---- networks, learning, budget ------------------------------------------------------------------
@dataclass(kw_only=True)
class ModelConfig:
    """Network sizes. For TIA, cnn_depth/deter/stoch size the task model and distractor_* the distractor model."""

    cnn_depth: int  # conv channel multiplier d: layers have d, 2d, 4d, 8d channels
    deter: int  # GRU (deterministic) state size; the RSSM's hidden layers have the same width
    stoch: int  # Gaussian stochastic state size
    units: int  # width of the reward, value, actor and inverse MLPs
    distractor_cnn_depth: int | None = None  # TIA only: distractor encoder/decoder depth
    distractor_deter: int | None = None  # TIA only: distractor GRU size
    distractor_stoch: int | None = None  # TIA only: distractor stochastic size
    width: float  # multiplies every width above (model-capacity experiment); params grow ~ width^2
    width_scale: float  # multiplies them again: a budget's scale-down that an experiment's width grid keeps


#: The keys that size TIA's distractor model: every one required by TIA, none allowed otherwise.
DISTRACTOR_SIZE_KEYS = ("distractor_cnn_depth", "distractor_deter", "distractor_stoch")


# ---- the registry of methods and envs ------------------------------------------------------------
# Implementations are named "module:attribute" and imported only where they are used (the agent's
# world model, make_env's env, the env's own checks when its config is validated): the config names
# what implements a method or an env without importing torch, and no env is imported at import time.
@dataclass(frozen=True)
class MethodEntry:
    """One method: what reads its config, trains it and names it in tables and figures."""

    config: type  # its ``method:`` section, a dataclass whose ``name`` is the registry key
    world_model: str  # "module:Class" of its WorldModel (a subclass with ``from_config``)
    label: str  # its name in tables and figures
    colour: str  # its matplotlib colour in figures
    model_keys: tuple[str, ...] = ()  # ModelConfig keys only this method reads: required here, refused elsewhere
    behavior: str = "tia.agents.behavior:Behavior"  # "module:Class" of its behaviour learner (actor and value)


@dataclass(frozen=True)
class EnvEntry:
    """One env: its config section, its Gymnasium registration and the checks only it can make."""

    config: type  # its ``env:`` section, a dataclass whose ``name`` is the registry key
    gym_id: str  # its Gymnasium id
    entry_point: str  # "module:Class" of its gym.Env
    check: str  # "module:function" raising ConfigError on values the env cannot build (tasks, videos...)
    seeded: bool  # whether construction takes the run seed (e.g. to choose background videos)
    # Episodes may end before the time limit (a game over); the prefill then need not span a whole
    # time limit, as collection always finishes the episode it started.
    ends_early: bool = False


METHODS: dict[str, MethodEntry] = {
    "dreamer": MethodEntry(DreamerMethod, "tia.agents.dreamer:DreamerWorldModel", "Dreamer", "tab:blue"),
    "tia": MethodEntry(TIAMethod, "tia.agents.tia:TIAWorldModel", "TIA", "tab:red", DISTRACTOR_SIZE_KEYS),
    "inverse": MethodEntry(InverseMethod, "tia.agents.inverse:InverseWorldModel", "Dreamer-Inverse", "tab:green"),
    "dreamerv2": MethodEntry(DreamerV2Method, "tia.agents.dreamerv2:DreamerV2WorldModel", "DreamerV2", "tab:purple",
                             behavior="tia.agents.behavior:BehaviorV2"),
    "tia_v2": MethodEntry(TIAV2Method, "tia.agents.tia_v2:TIAV2WorldModel", "TIA (V2)", "tab:orange",
                          DISTRACTOR_SIZE_KEYS, "tia.agents.behavior:BehaviorV2"),
}
ENVS: dict[str, EnvEntry] = {
    "manyworld": EnvEntry(ManyWorldConfig, "tia/ManyWorld-v0", "tia.envs.manyworld:ManyWorldEnv",
                          "tia.envs.manyworld:check_config", seeded=False),
    "dmc": EnvEntry(DMCConfig, "tia/DMC-v0", "tia.envs.dmc:DMCEnv", "tia.envs.dmc:check_config", seeded=True),
    "atari": EnvEntry(AtariConfig, "tia/Atari-v0", "tia.envs.atari:AtariEnv", "tia.envs.atari:check_config",
                      seeded=False, ends_early=True),
}
# The config sections a run may hold, as the registry lists them.
MethodConfig = Union[tuple(entry.config for entry in METHODS.values())]  # type: ignore[valid-type]
EnvConfig = Union[tuple(entry.config for entry in ENVS.values())]  # type: ignore[valid-type]


def resolve(path: str) -> Any:
    """The attribute a registry entry names as "module:attribute"."""
    import importlib

    module, _, attribute = path.partition(":")
    return getattr(importlib.import_module(module), attribute)


@dataclass(kw_only=True)
class AgentConfig:
    """Learning hyper-parameters shared by every method (reference section 1.11)."""

    model_lr: float  # world-model Adam learning rate (TIA: task, distractor and decoder groups)
    actor_lr: float
    value_lr: float
    adam_eps: float  # TF/Keras default epsilon
    grad_clip: float  # global-norm clip, per optimiser
    free_nats: float  # applied to the batch-mean KL, as the original
    kl_scale: float
    horizon: int  # imagination horizon
    discount: float
    disclam: float  # lambda of the lambda-returns
    expl_amount: float  # std of the additive Gaussian exploration noise while collecting
    action_init_std: float  # tanh-normal actor: initial std before the tanh
    action_mean_scale: float  # tanh-normal actor: mean = scale * tanh(raw / scale)
    action_min_std: float
    eval_samples: int  # evaluation action = most likely of this many actor samples ("mode")
    imagine_starts: int  # imagination start states per update (0: every posterior state of the batch)
    # Whether the pretraining updates (``budget.pretrain``) train the actor and the value head too, as
    # the original's do; false leaves that part at its initial weights until the first phase after them.
    pretrain_actor: bool = True
    pretrain_value: bool = True


@dataclass(kw_only=True)
class BudgetConfig:
    """How much to collect and train (all schedule keys in env steps)."""

    steps: int  # env steps to collect with the training env
    prefill: int  # env steps of uniform random actions before training starts
    pretrain: int  # updates at the first training trigger
    train_every: int  # env steps between training phases
    train_steps: int  # updates per training phase
    batch_size: int  # sequences per batch
    batch_length: int  # agent steps per sequence
    eval_every: int  # env steps between evaluations
    eval_episodes: int  # episodes per evaluation (deterministic policy)
    log_every: int  # env steps between metric lines
    checkpoint_every: int  # env steps between checkpoints (always at an episode boundary)
    media_every: int  # env steps between reconstruction dumps (0: only at the end)


@dataclass(kw_only=True)
class CudaConfig:
    """How updates run on a CUDA device; ignored on the CPU, not part of a run's identity (like the
    device itself, these change float rounding, not what is computed)."""

    tf32: bool = True  # TensorFloat-32 matmuls and convolutions
    bf16: bool = False  # bfloat16 autocast of the networks; KL, log-likelihoods, returns and the actor stay float32
    fused_adam: bool = True  # one fused kernel per Adam step instead of one per parameter
    replay_on_device: bool = True  # replay kept in GPU memory, batches gathered there (the same draws)


def is_int(value: Any) -> bool:
    """An integer and not a bool (YAML's and JSON's true/false load as bools, which Python counts as ints)."""
    return isinstance(value, int) and not isinstance(value, bool)


def is_number(value: Any) -> bool:
    """An int or a float, not a bool."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def next_threshold(threshold: int, step: int, every: int) -> int:
    """The first threshold of the schedule threshold + k * every that lies beyond ``step``."""
    return threshold + every * (1 + (step - threshold) // every)


def planned_updates(budget: BudgetConfig, action_repeat: int, time_limit: int) -> int:
    """Updates a run of this budget makes: ``pretrain`` at the first collected step past the prefill,
    then ``train_steps`` each time the env-step count reaches the next ``train_every`` threshold, up
    to the end of the episode in which ``steps`` is reached (the schedule of :mod:`tia.train`)."""
    last = -(-budget.steps // time_limit) * time_limit
    step = (budget.prefill // action_repeat + 1) * action_repeat
    if step > last:
        return 0
    updates, threshold = budget.pretrain, budget.prefill
    while True:
        threshold = next_threshold(threshold, step, budget.train_every)
        step = -(-threshold // action_repeat) * action_repeat  # the first agent step at or past it
        if step > last:
            return updates
        updates += budget.train_steps


@dataclass(kw_only=True)
class Config:
    """One run: what to train, on what, for how long, with which seed."""

    method: MethodConfig
    env: EnvConfig
    model: ModelConfig
    agent: AgentConfig
    budget: BudgetConfig
    seed: int
    run_dir: str | None  # where the run lives; not part of the run's identity
    device: str  # "cpu", "cuda" or "auto"; not part of the run's identity
    threads: int  # torch intra-op threads (0: torch's default); not part of the run's identity
    logger: Literal["none", "tensorboard"] = "none"  # tensorboard: event files too; not part of the identity
    cuda: CudaConfig = dataclasses.field(default_factory=CudaConfig)  # speed options on CUDA; not the identity
    # Stop, checkpointed, at the first episode boundary at or past this env step (a later call without
    # it resumes): a state to branch from (tia.branch); not part of the run's identity.
    stop_at: int | None = None


#: Keys that say where and how a run executes, not what it computes.
EXECUTION_KEYS = ("run_dir", "device", "threads", "logger", "cuda", "stop_at")
#: Keys added after runs had been made, at the default that computes what those runs computed, bit
#: for bit: at that default a key stays out of a run's identity, so that the runs keep their keys
#: (and resume) and their committed results stay current.
NEUTRAL_DEFAULTS = {("method", "lambda_os_warmup"): 0, ("model", "width_scale"): 1.0,
                    ("env", "distractor_colours"): list(DISTRACTOR_COLOURS), ("agent", "pretrain_actor"): True,
                    ("agent", "pretrain_value"): True}
TAGGED_UNIONS = {"method": {name: entry.config for name, entry in METHODS.items()},
                 "env": {name: entry.config for name, entry in ENVS.items()}}


# ---- validation ----------------------------------------------------------------------------------
def _check_value(value: Any, annotation: Any, key: str) -> Any:
    origin = typing.get_origin(annotation)
    if origin is Literal:
        choices = typing.get_args(annotation)
        if value not in choices:
            raise ConfigError(f"invalid value {value!r} for '{key}'; valid choices: {', '.join(map(str, choices))}")
        return value
    if origin is list:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"'{key}' must be a list, got {value!r}")
        (item,) = typing.get_args(annotation)
        return [_check_value(v, item, f"{key}[{i}]") for i, v in enumerate(value)]
    if origin in (Union, types.UnionType):
        arms = typing.get_args(annotation)
        if value is None and type(None) in arms:
            return None
        return _check_value(value, next(a for a in arms if a is not type(None)), key)
    if annotation is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"'{key}' must be true or false, got {value!r}")
        return value
    if annotation is int:
        if not is_int(value):
            raise ConfigError(f"'{key}' must be an integer, got {value!r}")
        return value
    if annotation is float:
        if not is_number(value):
            raise ConfigError(f"'{key}' must be a number, got {value!r}")
        return float(value)
    if annotation is str:
        if not isinstance(value, str):
            raise ConfigError(f"'{key}' must be a string, got {value!r}")
        return value
    raise TypeError(f"unsupported annotation {annotation!r} for '{key}'")


@functools.lru_cache(maxsize=None)
def _type_hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _build(cls: type, values: dict[str, Any], prefix: str) -> Any:
    if not isinstance(values, dict):
        raise ConfigError(f"'{prefix.rstrip('.')}' must be a mapping, got {values!r}")
    hints = _type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise ConfigError(f"unknown config key '{prefix}{unknown[0]}'; valid keys: {', '.join(names)}")
    kwargs = {}
    for f in dataclasses.fields(cls):
        name, key = f.name, prefix + f.name
        if name not in values:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(f"missing config key '{key}'")
            continue
        if name in TAGGED_UNIONS and cls is Config:
            kwargs[name] = _build_tagged(values[name], TAGGED_UNIONS[name], key)
        elif dataclasses.is_dataclass(hints[name]):
            kwargs[name] = _build(hints[name], values[name], key + ".")
        else:
            kwargs[name] = _check_value(values[name], hints[name], key)
    return cls(**kwargs)


def _build_tagged(values: Any, registry: dict[str, type], key: str) -> Any:
    if not isinstance(values, dict) or "name" not in values:
        raise ConfigError(f"'{key}' needs a 'name'; valid choices: {', '.join(registry)}")
    name = values["name"]
    if name not in registry:
        raise ConfigError(f"unknown {key} {name!r}; valid choices: {', '.join(registry)}")
    return _build(registry[name], values, key + ".")


def from_dict(values: dict[str, Any]) -> Config:
    """Validated :class:`Config` from a plain (resolved) mapping, e.g. a run's ``config.yaml``."""
    config = _build(Config, values, "")
    _check_consistency(config)
    return config


def _check_consistency(config: Config) -> None:
    budget = config.budget
    positive = {"budget.steps": budget.steps, "budget.train_every": budget.train_every,
                "budget.batch_size": budget.batch_size, "budget.batch_length": budget.batch_length,
                "budget.eval_every": budget.eval_every, "budget.log_every": budget.log_every,
                "budget.checkpoint_every": budget.checkpoint_every, "agent.horizon": config.agent.horizon,
                "env.action_repeat": config.env.action_repeat, "model.width": config.model.width,
                "model.width_scale": config.model.width_scale}
    if isinstance(config.method, DreamerV2Method):
        positive["method.replay_capacity"] = config.method.replay_capacity
    if config.stop_at is not None:
        positive["stop_at"] = config.stop_at
    for key, value in positive.items():
        if value <= 0:
            raise ConfigError(f"'{key}' must be positive, got {value}")
    warmup = getattr(config.method, "lambda_os_warmup", 0)
    if warmup < 0:
        raise ConfigError(f"'method.lambda_os_warmup' must be 0 (none) or positive, got {warmup}")
    episode_agent_steps = config.env.time_limit // config.env.action_repeat
    if budget.batch_length > episode_agent_steps + 1:
        raise ConfigError(f"'budget.batch_length' ({budget.batch_length}) exceeds an episode "
                          f"({episode_agent_steps + 1} stored agent steps)")
    if budget.prefill < config.env.time_limit and not ENVS[config.env.name].ends_early:
        raise ConfigError(f"'budget.prefill' ({budget.prefill}) must cover at least one episode "
                          f"(env.time_limit = {config.env.time_limit})")
    if config.device not in ("cpu", "cuda", "auto") and not config.device.startswith("cuda:"):
        raise ConfigError(f"invalid value {config.device!r} for 'device'; valid choices: cpu, cuda, cuda:N, auto")
    entry = METHODS[config.method.name]
    missing = [key for key in entry.model_keys if getattr(config.model, key) is None]
    if missing:
        raise ConfigError(f"method {config.method.name} needs 'model.{missing[0]}'")
    for name, other in METHODS.items():
        stray = [key for key in other.model_keys
                 if key not in entry.model_keys and getattr(config.model, key) is not None]
        if stray:
            raise ConfigError(f"'model.{stray[0]}' only applies to method {name}, not {config.method.name}")
    check_env(config.env)


def check_env(env: EnvConfig) -> None:
    """The env's own checks of its values (an unknown task, a missing video folder...), made by the
    function its registry entry names, before anything is built."""
    resolve(ENVS[env.name].check)(env)


def env_from_dict(values: dict[str, Any]) -> EnvConfig:
    """A validated env config alone (e.g. an evaluation env), from its plain mapping."""
    env = _build_tagged(values, TAGGED_UNIONS["env"], "env")
    check_env(env)
    return env


def parse_command_options(args: list[str], options: tuple[str, ...], integers: tuple[str, ...] = (),
                          section: str = "env", read: Callable[[str], Any] | None = None
                          ) -> tuple[dict[str, Any], dict[str, Any]]:
    """(options, ``section`` key overrides) of a command's ``key=value`` arguments: ``<section>.<key>=<value>``
    changes a key of that config section (its value read by ``read``, YAML by default), a key of
    ``options`` is an option (those in ``integers`` parsed as integers), anything else fails with
    the valid keys."""
    import yaml

    read = read or yaml.safe_load
    prefix = f"{section}."
    found: dict[str, Any] = {}
    overrides: dict[str, Any] = {}
    for arg in args:
        key, sep, value = arg.partition("=")
        if not sep:
            raise ConfigError(f"expected {prefix}<key>=<value>, got '{arg}'" if key.startswith(prefix)
                              else f"expected key=value, got '{arg}'")
        if key.startswith(prefix):
            overrides[key[len(prefix):]] = read(value)
        elif key in integers:
            try:
                found[key] = int(value)
            except ValueError:
                raise ConfigError(f"'{key}' must be an integer, got {value!r}") from None
        elif key in options:
            found[key] = value
        else:
            raise ConfigError(f"unknown option '{key}'; valid: {', '.join(options)}, {prefix}<key>")
    return found, overrides


def env_preset(name: str) -> dict[str, Any]:
    """The values of an env preset (``configs/env/<name>.yaml``) alone: an env without a method or
    model sizes (a scripted policy's, the preview's)."""
    import yaml

    folder = config_dir() / "env"
    if not (folder / f"{name}.yaml").is_file():
        valid = ", ".join(sorted(p.stem for p in folder.glob("*.yaml")))
        raise ConfigError(f"unknown env preset '{name}'; valid choices: {valid} (files under configs/env/)")
    return yaml.safe_load((folder / f"{name}.yaml").read_text())


def to_dict(config: Config) -> dict[str, Any]:
    """Plain mapping of a config (what ``config.yaml`` holds)."""
    return dataclasses.asdict(config)


def identity(config: Config | dict[str, Any]) -> dict[str, Any]:
    """The part of a config that determines a run's results (no paths, no execution settings). A
    plain mapping is taken as it is, unvalidated (a config.yaml written by an older learner)."""
    values = to_dict(config) if isinstance(config, Config) else config
    return {key: without_neutral_defaults(key, value) if isinstance(value, dict) else value
            for key, value in values.items() if key not in EXECUTION_KEYS}


def without_neutral_defaults(section: str, values: dict[str, Any]) -> dict[str, Any]:
    """A config section without the keys that sit at their neutral default (``NEUTRAL_DEFAULTS``): what
    hashes a run or an evaluation, so that a key added later leaves the earlier ones' hashes alone."""
    return {key: value for key, value in values.items()
            if (section, key) not in NEUTRAL_DEFAULTS or value != NEUTRAL_DEFAULTS[section, key]}


def first_difference(a: Any, b: Any, prefix: str = "") -> tuple[str, Any, Any] | None:
    """(dotted key, value in a, value in b) of the first key where two nested mappings differ, a
    section's ``name`` first (another method explains the rest), then in sorted order; None when equal."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b), key=lambda k: (k != "name", k)):
            if a.get(key) != b.get(key):
                return first_difference(a.get(key), b.get(key), f"{prefix}{key}.")
        return None
    return (prefix.rstrip("."), a, b) if a != b else None


# ---- composition from configs/ -------------------------------------------------------------------
def config_dir() -> Path:
    """The ``configs/`` folder: ``$TIA_CONFIG_DIR``, else the checkout's (beside this package), else
    the copy an installed wheel ships as ``tia/presets``."""
    package = Path(__file__).resolve().parent
    checkout = package.parent / "configs"
    default = checkout if (checkout / "train.yaml").is_file() else package / "presets"
    path = Path(os.environ.get("TIA_CONFIG_DIR", default))
    if not (path / "train.yaml").is_file():
        raise ConfigError(f"no configs/train.yaml under {path}; set TIA_CONFIG_DIR to the project's configs folder")
    return path


class _ComposeCache:
    """Composed configs on disk, keyed by the bytes of every file under ``configs/`` and the overrides.

    Hydra takes ~0.1 s per composition and an experiment needs one per cell, so commands that train
    nothing (``pipeline list``, ``status``, ``--dry-run``) would spend seconds composing. Any edit
    under ``configs/`` changes the key, so an entry can never be stale. ``$TIA_CACHE_DIR`` (default
    ``~/.cache/tia-repro``) holds one JSON file per state of ``configs/``; an unwritable cache is skipped.
    """

    def __init__(self) -> None:
        self._entries: dict[str, Any] = {}
        self._path: Path | None = None
        self._dirty = False
        self._stamp: tuple = ()
        self._digest = ""

    @staticmethod
    def _folder() -> Path:
        default = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "tia-repro"
        return Path(os.environ.get("TIA_CACHE_DIR", default))

    def _open(self) -> None:
        import hashlib
        import importlib.metadata
        import json

        root = config_dir()
        files = sorted(p for p in root.rglob("*") if p.is_file())
        stamp = (str(root), tuple((str(p), s.st_mtime_ns, s.st_size) for p in files for s in (p.stat(),)))
        if stamp != self._stamp:  # hash the bytes again only when a file may have changed
            digest = hashlib.sha256(importlib.metadata.version("hydra-core").encode())
            for path in files:
                digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes() + b"\0")
            self._stamp, self._digest = stamp, digest.hexdigest()[:20]
        path = self._folder() / f"compose-{self._digest}.json"
        if path != self._path:
            self._path, self._dirty = path, False
            try:
                self._entries = json.loads(path.read_text())
            except (OSError, ValueError):
                self._entries = {}

    def get(self, key: str) -> Any:
        self._open()
        return self._entries.get(key)

    def put(self, key: str, value: Any) -> None:
        self._entries[key] = value
        if not self._dirty:
            self._dirty = True
            import atexit

            atexit.register(self.save)

    def save(self) -> None:
        if not self._dirty or self._path is None:
            return
        from tia.rundir import atomic_write_json

        try:
            atomic_write_json(self._path, self._entries)
        except OSError:
            pass  # a cache, not a result
        self._dirty = False


_COMPOSE_CACHE = _ComposeCache()


def compose(overrides: list[str] | tuple[str, ...] = (), config_name: str = "train") -> dict[str, Any]:
    """Resolved mapping for ``configs/<config_name>.yaml`` with Hydra ``key=value`` overrides applied
    (memoised on disk, see :class:`_ComposeCache`).

    Raises :class:`ConfigError` naming the bad key or option and the valid choices.
    """
    import copy
    import json

    key = json.dumps([config_name, list(overrides)])
    cached = _COMPOSE_CACHE.get(key)
    if cached is None:
        cached = _compose(list(overrides), config_name)
        _COMPOSE_CACHE.put(key, cached)
    return copy.deepcopy(cached)


def _compose(overrides: list[str], config_name: str) -> dict[str, Any]:
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import ConfigCompositionException, MissingConfigException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    def run(overrides: list[str]) -> dict[str, Any]:
        GlobalHydra.instance().clear()
        try:
            with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
                return OmegaConf.to_container(hydra_compose(config_name=config_name, overrides=overrides),
                                              resolve=True)  # type: ignore[return-value]
        finally:
            GlobalHydra.instance().clear()

    try:
        return run(list(overrides))
    except MissingConfigException as error:
        raise ConfigError(_explain_missing_option(str(error))) from None
    except (ConfigCompositionException, OmegaConfBaseException) as error:
        cause = error.__cause__
        if cause is None or "not in struct" not in str(cause):
            raise ConfigError(" ".join(str(error).split()) + (f" ({cause})" if cause else "")) from None
        key = getattr(cause, "full_key", "")
        parent, _, _ = key.rpartition(".")
        # List what the chosen presets do define, by composing with the preset choices alone.
        choices = [o for o in overrides if "." not in o.split("=", 1)[0] and o.split("=", 1)[0] != key]
        node: Any = run(choices)
        for part in [p for p in parent.split(".") if p]:
            node = node.get(part, {}) if isinstance(node, dict) else {}
        valid = ", ".join(node) if isinstance(node, dict) else ""
        raise ConfigError(f"unknown config key '{key}'; valid keys under '{parent or 'top level'}': {valid}") from None


def _explain_missing_option(message: str) -> str:
    """Hydra's "Could not find 'method/foo' ... Available options in 'method': a b" in one line."""
    missing = re.search(r"Could not find '([^']+)'", message)
    options = re.search(r"Available options in '[^']+':(.*?)(Config search path|$)", message, re.S)
    if not missing:
        return " ".join(message.split())
    group, _, option = missing.group(1).rpartition("/")
    if options:
        return (f"unknown {group} preset '{option}'; valid choices: "
                f"{', '.join(options.group(1).split())} (files under configs/{group}/)")
    return f"no config '{missing.group(1)}' under configs/"


SWEEP_HINT = ("a command trains or evaluates one config; for several values (methods, seeds, lambdas), write them "
              "in an experiment file (configs/experiment/<name>.yaml, keys grid or cells) and run "
              "`python -m pipeline run <name>`")


def is_sweep(override: str) -> bool:
    """Whether a ``key=value`` is a Hydra sweep: a comma outside brackets and quotes (``method=tia,dreamer``)."""
    depth, quote = 0, ""
    for char in override.partition("=")[2]:
        if quote:
            quote = "" if char == quote else quote
        elif char in "'\"":
            quote = char
        elif char in "[{(":
            depth += 1
        elif char in "]})":
            depth -= 1
        elif char == "," and depth == 0:
            return True
    return False


def check_not_sweep(override: str) -> None:
    if is_sweep(override):
        raise ConfigError(f"'{override}' is a sweep: {SWEEP_HINT}")


def hydra_flags(args: list[str], command: str, refuse_sweeps: bool = True,
                cfg: bool = True) -> tuple[list[str], bool]:
    """Hydra's command-line habits on a single-run command: ``--cfg job`` (print the resolved config
    and exit) is supported where the command composes a config (``cfg``); ``-m``/``--multirun`` and
    (where ``refuse_sweeps``: a command whose options take no comma lists) comma sweeps are refused
    with what to do instead. Returns the remaining ``key=value`` overrides and whether ``--cfg job``
    was given."""
    overrides, show = [], False
    flags = "--cfg job and --help" if cfg else "--help (it composes no config for --cfg job to print)"
    rest = list(args)
    while rest:
        arg = rest.pop(0)
        if cfg and (arg in ("--cfg", "-c") or arg.startswith("--cfg=")):
            value = arg.partition("=")[2] if "=" in arg else (rest.pop(0) if rest else None)
            if value != "job":
                raise ConfigError(f"'{arg}' takes 'job' here (print the resolved config), got {value!r}")
            show = True
        elif arg in ("-m", "--multirun"):
            raise ConfigError(f"{command} has no '{arg}': {SWEEP_HINT}")
        elif arg.startswith("-"):
            raise ConfigError(f"unknown flag '{arg}'; {command} takes key=value options and {flags}")
        else:
            if refuse_sweeps:
                check_not_sweep(arg)
            overrides.append(arg)
    return overrides, show


def load(overrides: list[str] | tuple[str, ...] = ()) -> Config:
    """Compose and validate in one go: what ``python -m tia.train <overrides>`` runs.

    TIA on a domain of the paper's Table 2 gets its lambdas (``configs/lambdas.yaml``) where the
    overrides do not set them, as it does in an experiment: the method preset's values are the
    original code's Cheetah Run defaults, wrong elsewhere.
    """
    from tia import lambdas  # tia.lambdas reads its table through this module

    config = compose(overrides)
    if config["method"]["name"] != "tia":
        return from_dict(config)
    explicit = {o.lstrip("+").split("=", 1)[0] for o in overrides}
    table = lambdas.overrides(config, explicit, required=False)
    return from_dict(compose([*overrides, *table]) if table else config)
