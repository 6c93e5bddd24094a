"""The DAG of one experiment: train -> evaluate (per run and eval env) and reference evaluations,
then aggregate -> tables and figures. Each node knows its key, its output, and why it would run."""

from __future__ import annotations

import dataclasses
from typing import Any

from tia import REFERENCE_VERSION, learner_version
from tia.config import Config, first_difference, identity, to_dict, without_neutral_defaults
from tia.rundir import has_checkpoint, is_done, read_metrics

from pipeline.experiments import Evaluation, Experiment, digest
from pipeline.jobs import TRAIN, EvalPayload, Payload, ReferencePayload, TrainPayload, kind_of
from pipeline.store import Lock, Store


@dataclasses.dataclass(frozen=True)
class Node:
    key: str
    title: str  # what a human reads in --dry-run and status
    deps: list[str]
    payload: Payload  # what the worker needs to run it (pipeline.jobs)
    slot: str  # the node's place in the experiment, stable across config changes
    learner: str  # the version of the numbers it computes (its method's, or the reference policies')

    @property
    def kind(self) -> str:  # train | evaluate | reference
        return kind_of(self.payload)


def eval_env(run_config: Config, evaluation: Evaluation) -> dict[str, Any]:
    return {**without_neutral_defaults("env", to_dict(run_config)["env"]), **evaluation.env}


def build(experiment: Experiment) -> list[Node]:
    nodes: list[Node] = []
    references: dict[str, Node] = {}
    for run in experiment.runs:
        learner = learner_version(run.config.method.name)
        nodes.append(Node(run.key, f"train {run.cell} seed={run.seed}", [], TrainPayload(run.config),
                          f"train|{run.slot}", learner))
        for evaluation in experiment.evaluations:
            env = eval_env(run.config, evaluation)
            # The run's own seed builds the env (an in-domain evaluation plays the training videos);
            # the experiment's evaluation seed draws the episodes, the same for every run and policy.
            spec = {"run": run.key, "env": env, "episodes": evaluation.episodes,
                    "episode_seed": experiment.evaluation_seed, "env_seed": run.seed}
            nodes.append(Node(digest({"evaluate": spec, "learner": learner}),
                              f"evaluate {run.cell} seed={run.seed} on {evaluation.name}", [run.key],
                              EvalPayload(name=evaluation.name, **spec), f"eval|{evaluation.name}|{run.slot}", learner))
            for policy in experiment.references:
                ref = {"policy": policy, "env": env, "episodes": evaluation.episodes,
                       "episode_seed": experiment.evaluation_seed, "env_seed": experiment.evaluation_seed}
                key = digest({"reference": ref, "learner": REFERENCE_VERSION})
                if key not in references:
                    references[key] = Node(key, f"{policy} policy on {evaluation.name} ({_env_title(env)})", [],
                                           ReferencePayload(name=evaluation.name, **ref),
                                           f"reference|{policy}|{evaluation.name}|{_env_title(env)}",
                                           REFERENCE_VERSION)
    return nodes + list(references.values())


def _env_title(env: dict[str, Any]) -> str:
    if env["name"] == "manyworld":
        colours = env.get("distractor_colours")  # present where they are not the default ones
        return f"manyworld, {env['distractors']} distractors" + (f" ({', '.join(colours)})" if colours else "")
    return f"{env['name']} {env.get('task', '')} {env.get('background', '')}".strip()


# ---- state -------------------------------------------------------------------------------------
def is_complete(node: Node, store: Store) -> bool:
    if node.kind == TRAIN:
        return is_done(store.run_dir(node.key))
    return store.eval_problem(node.key) is None


def state(node: Node, store: Store, manifest: dict[str, Any]) -> tuple[str, str]:
    """(state, reason): done | running | failed | to run, with why it would run."""
    if is_complete(node, store):
        return "done", ""
    lock = Lock(store.lock_path(node.key))
    if lock.is_held_elsewhere() and not lock.is_stale():
        return "running", lock.describe()
    status = store.read_status(node.key)
    if status.get("slurm_job") and status.get("state") in ("submitted", "running"):
        return "running", f"slurm job {status['slurm_job']}"
    if status.get("state") == "failed":
        return "failed", f"failed before: {status.get('error', '?').strip().splitlines()[-1][:200]}"
    if node.kind == TRAIN and has_checkpoint(store.run_dir(node.key)):
        lines = read_metrics(store.run_dir(node.key), strict=False)
        step = lines[-1]["env_step"] if lines else 0
        return "to run", f"partial: resumes from its checkpoint (env step {step})"
    if node.kind != TRAIN and store.eval_problem(node.key) != "missing":
        return "to run", f"damaged output, recomputed: {store.eval_problem(node.key)}"
    previous = manifest.get("nodes", {}).get(node.slot)
    if previous and previous["key"] != node.key:
        return "to run", _why_changed(node, previous)
    return "to run", "missing"


def _why_changed(node: Node, previous: dict[str, Any]) -> str:
    if previous.get("learner") != node.learner:
        return f"learner changed ({previous.get('learner')} -> {node.learner})"
    if node.kind == TRAIN and "config" in previous:
        old, new = identity(previous["config"]), identity(node.payload.config)
        diff = first_difference(old, new)
        return f"config changed ({diff[0]}: {diff[1]!r} -> {diff[2]!r})" if diff else "config changed"
    diff = first_difference(previous["payload"], dataclasses.asdict(node.payload)) if "payload" in previous else None
    if diff and diff[0] == "run":
        return "the run it evaluates changed"
    if diff:
        return f"config changed ({diff[0]}: {diff[1]!r} -> {diff[2]!r})"
    return "config changed (an input changed)"


def manifest_entry(node: Node) -> dict[str, Any]:
    entry: dict[str, Any] = {"key": node.key, "kind": node.kind, "learner": node.learner}
    if node.kind == TRAIN:
        entry["config"] = to_dict(node.payload.config)
    else:  # what the stage evaluates, so that a change can be named
        entry["payload"] = dataclasses.asdict(node.payload)
    return entry
