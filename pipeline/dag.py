"""The DAG of one experiment: train -> evaluate (per run and eval env) and reference evaluations,
then aggregate -> tables and figures. Each node knows its key, its output, and why it would run."""

from __future__ import annotations

import dataclasses
from typing import Any

from tia import LEARNER_VERSION
from tia.config import from_dict, identity
from tia.rundir import is_done, read_metrics

from pipeline.experiments import Evaluation, Experiment, digest
from pipeline.store import Lock, Store

TRAIN, EVAL, REFERENCE = "train", "evaluate", "reference"


@dataclasses.dataclass
class Node:
    key: str
    kind: str  # train | evaluate | reference
    title: str  # what a human reads in --dry-run and status
    deps: list[str]
    payload: dict[str, Any]  # what the worker needs to run it
    slot: str  # the node's place in the experiment, stable across config changes


def eval_env(run_config: dict[str, Any], evaluation: Evaluation) -> dict[str, Any]:
    return {**run_config["env"], **evaluation.env}


def build(experiment: Experiment) -> list[Node]:
    nodes: list[Node] = []
    references: dict[str, Node] = {}
    for run in experiment.runs:
        nodes.append(Node(run.key, TRAIN, f"train {run.cell} seed={run.seed}", [],
                          {"config": run.config}, f"train|{run.slot}"))
        for evaluation in experiment.evaluations:
            env = eval_env(run.config, evaluation)
            spec = {"run": run.key, "env": env, "episodes": evaluation.episodes, "seed": experiment.evaluation_seed}
            nodes.append(Node(digest({"evaluate": spec, "learner": LEARNER_VERSION}), EVAL,
                              f"evaluate {run.cell} seed={run.seed} on {evaluation.name}", [run.key],
                              {**spec, "name": evaluation.name}, f"eval|{evaluation.name}|{run.slot}"))
            for policy in experiment.references:
                ref = {"policy": policy, "env": env, "episodes": evaluation.episodes,
                       "seed": experiment.evaluation_seed}
                key = digest({"reference": ref, "learner": LEARNER_VERSION})
                if key not in references:
                    references[key] = Node(key, REFERENCE, f"{policy} policy on {evaluation.name} ({_env_title(env)})",
                                           [], {**ref, "name": evaluation.name},
                                           f"reference|{policy}|{evaluation.name}|{_env_title(env)}")
    return nodes + list(references.values())


def _env_title(env: dict[str, Any]) -> str:
    if env["name"] == "manyworld":
        return f"manyworld, {env['distractors']} distractors"
    return f"{env['name']} {env.get('task', '')} {env.get('background', '')}".strip()


# ---- state -------------------------------------------------------------------------------------
def is_complete(node: Node, store: Store) -> bool:
    if node.kind == TRAIN:
        return is_done(store.run_dir(node.key))
    return store.eval_path(node.key).is_file()


def state(node: Node, store: Store, manifest: dict[str, Any]) -> tuple[str, str]:
    """(state, reason): done | running | failed | to run, with why it would run."""
    if is_complete(node, store):
        return "done", ""
    if Lock(store.lock_path(node.key)).is_held_elsewhere():
        holder = Lock(store.lock_path(node.key)).holder() or {}
        return "running", f"by pid {holder.get('pid')} on {holder.get('host')}"
    status = store.read_status(node.key)
    if status.get("slurm_job") and status.get("state") in ("submitted", "running"):
        return "running", f"slurm job {status['slurm_job']}"
    if status.get("state") == "failed":
        return "failed", f"failed before: {status.get('error', '?').strip().splitlines()[-1][:200]}"
    if node.kind == TRAIN and store.run_dir(node.key).joinpath("checkpoints", "latest.pt").exists():
        lines = read_metrics(store.run_dir(node.key))
        step = lines[-1]["env_step"] if lines else 0
        return "to run", f"partial: resumes from its checkpoint (env step {step})"
    previous = manifest.get("nodes", {}).get(node.slot)
    if previous and previous["key"] != node.key:
        return "to run", _why_changed(node, previous)
    return "to run", "missing"


def _why_changed(node: Node, previous: dict[str, Any]) -> str:
    if previous.get("learner") != LEARNER_VERSION:
        return f"learner changed ({previous.get('learner')} -> {LEARNER_VERSION})"
    if node.kind == TRAIN and "config" in previous:
        old, new = identity(from_dict(previous["config"])), identity(from_dict(node.payload["config"]))
        diff = _difference(old, new)
        return f"config changed ({diff})" if diff else "config changed"
    return "config changed (an input changed)"


def _difference(a: Any, b: Any, prefix: str = "") -> str:
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            if a.get(key) != b.get(key):
                return _difference(a.get(key), b.get(key), f"{prefix}{key}.")
        return ""
    return f"{prefix.rstrip('.')}: {a!r} -> {b!r}"


def manifest_entry(node: Node) -> dict[str, Any]:
    entry: dict[str, Any] = {"key": node.key, "kind": node.kind, "learner": LEARNER_VERSION}
    if node.kind == TRAIN:
        entry["config"] = node.payload["config"]
    return entry
