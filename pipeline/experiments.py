"""Experiments: ``configs/experiment/<name>.yaml`` expanded into training runs and evaluations.

An experiment file declares (every key below; configs/README.md maps the config folders):

    description: what it reproduces
    outputs: [table4, fig6, ...]        # paper ids of the renderers it feeds (pipeline/renderers)
    budget: mini                        # configs/budget preset for every run
    seeds: [0, 1]
    overrides: ["model.width=0.5"]      # applied to every run at every budget (so no budget.* key)
    grid: {method: [dreamer, tia], env.distractors: [1, 2]}   # cartesian product of cell values, and/or
    cells: [{method: dreamer, env.distractors: 0}, ...]       # explicit cells
    conditions: [{method: tia, env.background: video}, ...]   # every cell above crossed with each of these
    exclude: [{method: tia, env.task: cup_catch}]             # cells matching every key of a rule are dropped
    evaluations: [{name: in_domain, episodes: 10}, {name: transfer, episodes: 10, env: {distractors: 3}}]
    references: [random, servo]         # scripted policies evaluated on the same envs, for scale
    evaluation_seed: 0                  # episode k of every evaluation starts from the same state
    slurm: {timeout_min: 60, cpus_per_task: 2, mem_gb: 8, gpus_per_node: 0}
    budgets: {smoke: {seeds: [0], episodes: 2, overrides: ["model.width=0.25"]},  # what a budget also changes
              mini: {overrides: ["budget.steps=22500"]}}
    extends: mini_manyworld             # its budget, overrides and budgets come first (below)

An experiment that ``extends`` another trains its runs the other's way: it takes that one's
``budget``, ``overrides`` and ``budgets`` (its own ``budget`` replaces the one taken, its own
``overrides`` follow those taken, and its own ``budgets`` entry for a budget replaces the one taken
for that budget, whole). Everything else (what it trains, evaluates and reports) it states itself.
So experiments that must share runs (the same keys) share one copy of the settings.

A paper-level experiment is composed of others and holds nothing else:

    description: every DMC output of the paper
    include: [dmc_transfer, dmc_all_domains, ...]   # experiments (plain or composed) it runs and renders

Each output stays defined in the one experiment that lists it; the composed experiment runs the
union of its members' stages (a run two members share trains once) and renders every member into
its own folder. Command-line overrides apply to every member.

A cell key is a config group (``method``, ``env``, ``model``) or a dotted config key. TIA cells
without explicit lambdas get those of the paper's Table 2 (``configs/lambdas.yaml``). Each cell
and seed becomes a run whose config is composed with Hydra from the presets, exactly as
``python -m tia.train`` would, and whose key hashes its resolved config and the learner version.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import re
from pathlib import Path
from typing import Any

import yaml

from tia import lambdas, learner_version
from tia.config import Config, ConfigError, compose, config_dir, from_dict, identity, is_int, is_sweep
from tia.envs.policies import SCRIPTED_POLICIES

from pipeline.slurm import settings_error

GROUPS = ("method", "env", "model")
EXPERIMENT_KEYS = ("description", "outputs", "budget", "seeds", "overrides", "grid", "cells", "conditions", "exclude",
                   "evaluations", "references", "evaluation_seed", "slurm", "budgets", "include", "extends")
#: What an entry of ``budgets`` may change when its budget is chosen.
BUDGET_KEYS = ("seeds", "episodes", "overrides")
#: The keys of a composed experiment (one with ``include``).
COMPOSED_KEYS = ("description", "include")
#: Keys of an experiment that a command-line ``key=value`` may change (the rest go to every run).
EXPERIMENT_OVERRIDES = ("budget", "seeds", "evaluation_seed")
#: label: (config section, key or keys tried in turn); an Atari game is a run's task.
LABEL_KEYS = {"method": ("method", "name"), "env": ("env", "name"), "task": ("env", ("task", "game")),
              "background": ("env", "background"), "num_videos": ("env", "num_videos"),
              "distractors": ("env", "distractors"),
              "lambda_radv": ("method", "lambda_radv"), "lambda_os": ("method", "lambda_os"),
              "width": ("model", "width")}


class ExperimentError(ValueError):
    """An experiment that cannot be expanded; the message names the problem and the valid choices."""


def digest(value: Any) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True, default=str).encode()).hexdigest()[:16]


@dataclasses.dataclass(frozen=True)
class Evaluation:
    name: str
    episodes: int
    env: dict[str, Any]  # env keys changed from the run's own env (empty: in-domain)


@dataclasses.dataclass
class Run:
    """One training run of an experiment: a cell and a seed."""

    cell: str  # stable id of the cell, e.g. "method=tia,env.distractors=1"
    seed: int
    config: Config  # resolved and validated
    key: str
    labels: dict[str, Any]
    cell_values: dict[str, Any] = dataclasses.field(default_factory=dict)  # the cell as the experiment wrote it

    @property
    def slot(self) -> str:
        """Where this run sits in the experiment, whatever its config: the cell and the seed."""
        return f"{self.cell}|seed={self.seed}"


@dataclasses.dataclass
class Experiment:
    name: str
    description: str
    outputs: list[str]
    budget: str
    seeds: list[int]
    runs: list[Run]
    evaluations: list[Evaluation]
    references: list[str]
    evaluation_seed: int
    slurm: dict[str, Any]
    overrides: list[str] = dataclasses.field(default_factory=list)  # the experiment's own, for captions
    cli: list[str] = dataclasses.field(default_factory=list)  # the command line's overrides
    members: list[Experiment] = dataclasses.field(default_factory=list)  # a composed one's plain experiments

    @property
    def parts(self) -> list[Experiment]:
        """The plain experiments it consists of: its members when composed, else itself."""
        return self.members or [self]

    @property
    def output_name(self) -> str:
        """The folder of its aggregates and figures (:func:`output_name`)."""
        return output_name(self.name, self.cli)

    @property
    def command(self) -> str:
        return " ".join(["python -m pipeline run", self.name, *self.cli])

    def run_by_key(self) -> dict[str, Run]:
        return {run.key: run for run in self.runs}


def output_name(name: str, cli: list[str]) -> str:
    """The folder of an experiment's aggregates and figures: the name, plus the command-line
    overrides when there are any, so that ``mini_manyworld budget=smoke`` never overwrites
    ``mini_manyworld``."""
    return f"{name}+{variant_name(cli)}" if cli else name


def variant_name(cli: list[str]) -> str:
    """Command-line overrides as a folder-safe name: ``budget=smoke seeds=[0,1]`` -> ``budget-smoke+seeds-0_1``."""
    parts = [re.sub(r"[^A-Za-z0-9._-]", "", arg.replace("=", "-").replace(",", "_").replace("/", "_")) for arg in cli]
    name = "+".join(parts)
    return name if len(name) <= 80 else digest(cli)


def experiment_dir() -> Path:
    return config_dir() / "experiment"


def available() -> list[str]:
    return sorted(p.stem for p in experiment_dir().glob("*.yaml"))


def read_spec(name: str, chain: tuple[str, ...] = ()) -> dict[str, Any]:
    """The experiment file's keys, with what it takes from the experiment it ``extends`` (``chain``:
    the experiments that extend this one, to catch a loop)."""
    path = experiment_dir() / f"{name}.yaml"
    if not path.is_file():
        raise ExperimentError(f"unknown experiment '{name}'; valid choices: {', '.join(available())}")
    spec = yaml.safe_load(path.read_text()) or {}
    unknown = sorted(set(spec) - set(EXPERIMENT_KEYS))
    if unknown:
        raise ExperimentError(f"{path}: unknown key '{unknown[0]}'; valid keys: {', '.join(EXPERIMENT_KEYS)}")
    for override in spec.get("overrides") or []:
        if str(override).lstrip("+~").startswith("budget."):
            # The shared overrides apply whatever budget is chosen: a budget key there would make
            # `budget=smoke` train the experiment's full schedule.
            raise ExperimentError(f"{path}: overrides: '{override}' would change every budget, budget=smoke "
                                  f"included; put it under budgets.{spec.get('budget', 'paper')}.overrides")
    if "include" in spec:
        extra = sorted(set(spec) - set(COMPOSED_KEYS))
        if extra:
            raise ExperimentError(f"{path}: a composed experiment (with 'include') holds only "
                                  f"{', '.join(COMPOSED_KEYS)}; '{extra[0]}' belongs in the experiments it includes")
        included = spec["include"]
        if not isinstance(included, list) or not included or not all(isinstance(n, str) for n in included):
            raise ExperimentError(f"{path}: 'include' must be a non-empty list of experiment names, got {included!r}")
    if "extends" in spec:
        return _extended(name, spec, (*chain, name))
    return spec


def _extended(name: str, spec: dict[str, Any], chain: tuple[str, ...]) -> dict[str, Any]:
    """``spec`` with the ``budget``, ``overrides`` and ``budgets`` of the experiment it extends."""
    base_name = spec.pop("extends")
    if not isinstance(base_name, str) or not base_name:
        raise ExperimentError(f"experiment '{name}': 'extends' must name one experiment, got {base_name!r}; "
                              f"valid choices: {', '.join(available())}")
    if base_name in chain:
        raise ExperimentError(f"experiment '{chain[0]}' extends itself: {' -> '.join([*chain, base_name])}")
    try:
        base = read_spec(base_name, chain)
    except ExperimentError as error:
        raise ExperimentError(f"experiment '{name}' extends '{base_name}': {error}") from None
    if "include" in base:
        raise ExperimentError(f"experiment '{name}' extends '{base_name}', a composed experiment (with 'include'), "
                              f"which has no run settings to take; extend one of its members")
    own_budgets = spec.get("budgets") or {}
    if not isinstance(own_budgets, dict):
        return spec  # _with_budget names the problem
    taken_budget = {"budget": base["budget"]} if "budget" in base else {}
    return {**taken_budget, **spec,
            "overrides": [*(base.get("overrides") or []), *(spec.get("overrides") or [])],
            "budgets": {**(base.get("budgets") or {}), **own_budgets}}


def split_overrides(args: list[str]) -> tuple[dict[str, Any], list[str]]:
    """Command-line overrides: experiment keys (budget, seeds, evaluation_seed) and run overrides."""
    experiment, runs = {}, []
    for arg in args:
        key, sep, value = arg.partition("=")
        if not sep:
            raise ExperimentError(f"expected key=value, got '{arg}'")
        if is_sweep(arg):
            raise ExperimentError(f"'{arg}' is a sweep: put the values in the experiment file's grid or cells "
                                  f"(configs/experiment/<name>.yaml); a command line sets one value per key")
        if key in EXPERIMENT_OVERRIDES:
            experiment[key] = yaml.safe_load(value)
        else:
            runs.append(arg)
    return experiment, runs


def _cells(spec: dict[str, Any], name: str) -> list[dict[str, Any]]:
    cells = [dict(c) for c in spec.get("cells") or []]
    grid = spec.get("grid") or {}
    if grid:
        axes = list(grid)
        for values in itertools.product(*(grid[a] if isinstance(grid[a], list) else [grid[a]] for a in axes)):
            cells.append(dict(zip(axes, values)))
    if spec.get("conditions"):
        cells = [{**cell, **condition} for cell in cells for condition in spec["conditions"]]
    excluded = spec.get("exclude") or []
    cells = [c for c in cells if not any(all(c.get(k) == v for k, v in rule.items()) for rule in excluded)]
    if not cells:
        raise ExperimentError(f"experiment '{name}' expands to no runs: give 'cells' or a non-empty 'grid'")
    return cells


def cell_id(cell: dict[str, Any]) -> str:
    return ",".join(f"{k}={cell[k]}" for k in sorted(cell))


def cell_overrides(cell: dict[str, Any]) -> list[str]:
    groups = [f"{k}={v}" for k, v in cell.items() if k in GROUPS]
    keys = [f"{k}={json.dumps(v) if isinstance(v, (list, dict)) else v}" for k, v in cell.items() if k not in GROUPS]
    return groups + keys


def run_key(config: Config) -> str:
    """Identity of a training run: its resolved config without paths/execution keys, and the version of
    its method's numbers."""
    return digest({"config": identity(config), "learner": learner_version(config.method.name)})


def labels(config: Config) -> dict[str, Any]:
    """The columns of a run's rows in the long table (None where its method or env has no such key)."""
    out: dict[str, Any] = {"seed": config.seed}
    for label, (section, keys) in LABEL_KEYS.items():
        values = (getattr(getattr(config, section), key, None) for key in ((keys,) if isinstance(keys, str) else keys))
        out[label] = next((value for value in values if value is not None), None)
    return out


def load(name: str, cli: list[str] | tuple[str, ...] = ()) -> Experiment:
    """Expand an experiment with command-line overrides; every run config is validated here."""
    spec = read_spec(name)
    if "include" in spec:
        return _compose(name, spec, list(cli), (name,))
    return _expand(name, spec, list(cli))


def _compose(name: str, spec: dict[str, Any], cli: list[str], chain: tuple[str, ...]) -> Experiment:
    """A composed experiment: its members flattened in order (each once), their runs without repeats."""
    members: list[Experiment] = []
    for member in spec["include"]:
        if member in chain:
            raise ExperimentError(f"experiment '{chain[0]}' includes itself: {' -> '.join([*chain, member])}")
        try:
            member_spec = read_spec(member)
            found = (_compose(member, member_spec, cli, (*chain, member)).members if "include" in member_spec
                     else [_expand(member, member_spec, cli)])
        except ExperimentError as error:
            raise ExperimentError(f"experiment '{name}' includes '{member}': {error}") from None
        members += [m for m in found if m.output_name not in {known.output_name for known in members}]
    runs = list({run.key: run for member in members for run in member.runs}.values())
    outputs = list(dict.fromkeys(output for member in members for output in member.outputs))
    budgets = list(dict.fromkeys(member.budget for member in members))
    seeds = sorted({seed for member in members for seed in member.seeds})
    return Experiment(name, spec.get("description", ""), outputs, ", ".join(budgets), seeds, runs, [], [], 0, {},
                      cli=cli, members=members)


def _with_budget(spec: dict[str, Any], budget: str, cli: dict[str, Any]) -> dict[str, Any]:
    """The spec with its ``budgets`` entry for ``budget`` applied: its seeds (unless the command line
    gives some), its episodes for every evaluation and its overrides after the experiment's own."""
    entries = spec.get("budgets") or {}
    presets = sorted(p.stem for p in (config_dir() / "budget").glob("*.yaml"))
    if not isinstance(entries, dict) or any(name not in presets for name in entries):
        bad = next(iter(entries)) if isinstance(entries, dict) else entries
        raise ExperimentError(f"'budgets' maps budget presets to what they change; unknown budget {bad!r}; "
                              f"valid choices: {', '.join(presets)}")
    entry = entries.get(budget) or {}
    unknown = sorted(set(entry) - set(BUDGET_KEYS))
    if unknown:
        raise ExperimentError(f"budgets.{budget}: unknown key '{unknown[0]}'; valid keys: {', '.join(BUDGET_KEYS)}")
    seeds = cli.get("seeds", entry.get("seeds", spec.get("seeds", [0])))
    evaluations = spec.get("evaluations")
    if "episodes" in entry:
        evaluations = [{**e, "episodes": entry["episodes"]} if isinstance(e, dict) else e
                       for e in evaluations or [{"name": "in_domain"}]]
    return {**spec, "seeds": seeds, "evaluations": evaluations,
            "overrides": [*spec.get("overrides", []), *entry.get("overrides", [])]}


def _expand(name: str, spec: dict[str, Any], cli: list[str]) -> Experiment:
    experiment_overrides, run_overrides = split_overrides(cli)
    spec.update(experiment_overrides)
    budget = spec.get("budget", "paper")
    spec = _with_budget(spec, budget, experiment_overrides)
    seeds = spec.get("seeds", [0])
    if not isinstance(seeds, list) or not seeds or not all(is_int(s) for s in seeds):
        raise ExperimentError(f"'seeds' must be a non-empty list of integers, got {seeds!r}")
    evaluation_seed = spec.get("evaluation_seed", 0)
    if not is_int(evaluation_seed):
        raise ExperimentError(f"'evaluation_seed' must be an integer, got {evaluation_seed!r}")
    slurm = dict(spec.get("slurm") or {})
    problem = settings_error(slurm)
    if problem:
        raise ExperimentError(problem)
    runs: list[Run] = []
    for cell in _cells(spec, name):
        groups = [f"{k}={v}" for k, v in cell.items() if k in GROUPS]
        keys = [o for o in cell_overrides(cell) if o not in groups]
        # Precedence, lowest first: presets, the experiment's overrides, Table 2's lambdas, the
        # cell's own values, the command line.
        shared = [*groups, f"budget={budget}", *spec.get("overrides", [])]
        try:
            config = compose([*shared, *keys, *run_overrides])
            table = lambdas.overrides(config, cell) if config["method"]["name"] == "tia" else []
            overrides = [*shared, *table, *keys, *run_overrides]
            cell_config = compose(overrides) if table else config
            for seed in seeds:  # the seed is a plain top-level key: no need to compose again
                config = from_dict({**cell_config, "seed": seed})
                runs.append(Run(cell_id(cell), seed, config, run_key(config), labels(config), dict(cell)))
        except ConfigError as error:
            raise ExperimentError(f"experiment '{name}', cell {cell_id(cell)}: {error}") from None
    evaluations = []
    entries = spec.get("evaluations")
    for entry in [{"name": "in_domain", "episodes": 10}] if entries is None else entries:
        extra = sorted(set(entry) - {"name", "episodes", "env"})
        if extra or "name" not in entry:
            raise ExperimentError(f"evaluation {entry!r}: needs 'name'; valid keys: name, episodes, env")
        episodes = entry.get("episodes", 10)
        if not is_int(episodes) or episodes < 1:
            raise ExperimentError(f"evaluation '{entry['name']}': 'episodes' must be a positive integer, "
                                  f"got {episodes!r}")
        evaluations.append(Evaluation(entry["name"], episodes, dict(entry.get("env") or {})))
    references = list(spec.get("references") or [])
    bad = [r for r in references if r not in SCRIPTED_POLICIES]
    if bad:
        raise ExperimentError(f"unknown reference policy '{bad[0]}'; valid choices: {', '.join(SCRIPTED_POLICIES)}")
    if "servo" in references and any(r.config.env.name != "manyworld" for r in runs):
        raise ExperimentError("the servo reference policy needs ManyWorld's true state; it has none on DMC")
    outputs = list(spec.get("outputs") or [])
    return Experiment(name, spec.get("description", ""), outputs, budget, seeds, runs, evaluations, references,
                      evaluation_seed, slurm, [*spec.get("overrides", []), *run_overrides], cli)
