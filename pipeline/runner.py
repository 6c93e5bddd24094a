"""Decides what an experiment still needs, runs it with an executor, then aggregates and renders."""

from __future__ import annotations

import json
import sys
import time
from typing import Any

from tia.rundir import atomic_write_json

from pipeline import dag
from pipeline.dag import Node
from pipeline.executors import Executor, Outcome
from pipeline.experiments import Experiment
from pipeline.jobs import Job
from pipeline.progress import Progress
from pipeline.store import Lock, Store

#: The state of a node that --only-missing does not run: the experiment's aggregates hold its numbers.
HELD = "held"
#: The states whose stages a run neither starts nor counts as still to run.
COUNTS_AS_DONE = ("done", HELD)


def manifest_path(store: Store, experiment: Experiment):
    return store.experiment_dir(experiment.output_name) / "manifest.json"


def read_manifest(store: Store, experiment: Experiment) -> dict[str, Any]:
    """What the last run of the experiment finished, per slot; a damaged manifest only costs the
    reasons of --dry-run (it is rewritten at the end of the next run)."""
    path = manifest_path(store, experiment)
    if not path.exists():
        return {}
    try:
        manifest = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as error:
        print(f"warning: ignoring {path}, which is damaged ({error}); it is rewritten after this run", file=sys.stderr)
        return {}
    return manifest if isinstance(manifest, dict) else {}


def plan(experiment: Experiment, store: Store, only_missing: bool = False) -> list[tuple[Node, str, str]]:
    """Every node with its state and, for those that would run, why; a node that several parts of a
    composed experiment share is listed once, with the reason of the first part that has it.
    ``only_missing``: a node whose numbers the aggregates already hold is "held" (see :func:`held`)."""
    rows: dict[str, tuple[Node, str, str]] = {}
    parts_of: dict[str, list[Experiment]] = {}
    for part in experiment.parts:
        manifest = read_manifest(store, part)
        for node in dag.build(part):
            parts_of.setdefault(node.key, []).append(part)
            if node.key not in rows:
                rows[node.key] = (node, *dag.state(node, store, manifest))
    if only_missing:
        for key in held(rows, parts_of, store):
            part = parts_of[key][0]
            rows[key] = (rows[key][0], HELD, f"its numbers are in {store.experiment_dir(part.output_name)}")
    return list(rows.values())


def held(rows: dict[str, tuple[Node, str, str]], parts_of: dict[str, list[Experiment]], store: Store) -> set[str]:
    """The nodes that would run whose rows the aggregates of every part that has them already hold
    (``sources.json``: the committed results on a fresh clone), so that after a change to one method
    only its runs are trained again. A held run that a stage still to run needs (a new evaluation
    of it) is not held: that stage reads its checkpoint."""
    from pipeline.aggregate import read_sources  # pandas, which only this path needs

    stored: dict[str, set[str]] = {}
    for part in {part.output_name: part for parts in parts_of.values() for part in parts}.values():
        sources = read_sources(part, store)
        stored[part.output_name] = set(sources.get("runs", {})) | set(sources.get("evaluations", {}))
    keys = {key for key, (_, state, _) in rows.items()
            if state == "to run" and all(key in stored[part.output_name] for part in parts_of[key])}
    needed = {dep for key, (node, state, _) in rows.items() if state != "done" and key not in keys for dep in node.deps}
    return keys - needed


def format_plan(rows: list[tuple[Node, str, str]]) -> str:
    lines = []
    for node, state, reason in rows:
        lines.append(f"  [{state:>7}] {node.kind:<9} {node.title}" + (f"  <- {reason}" if reason else "")
                     + f"  ({node.key})")
    counts: dict[str, int] = {}
    for _, state, _ in rows:
        counts[state] = counts.get(state, 0) + 1
    lines.append("  " + ", ".join(f"{n} {s}" for s, n in sorted(counts.items())))
    return "\n".join(lines)


def format_outputs(experiment: Experiment, rows: list[tuple[Node, str, str]]) -> str:
    """Per output: the experiment that defines it, its training runs and their env steps, in all and
    still to run (a run several outputs share counts for each of them)."""
    to_run = {node.key for node, state, _ in rows if state not in COUNTS_AS_DONE}
    lines = [f"  {'output':<18} {'experiment':<32} {'runs':>5} {'to run':>7} {'env steps':>14} {'to run':>14}"]
    for part in experiment.parts:
        pending = [run for run in part.runs if run.key in to_run]
        steps = sum(run.config.budget.steps for run in part.runs)
        steps_left = sum(run.config.budget.steps for run in pending)
        for output in part.outputs:
            lines.append(f"  {output:<18} {part.output_name:<32} {len(part.runs):>5} {len(pending):>7} "
                         f"{steps:>14,} {steps_left:>14,}")
    return "\n".join(lines)


def run(experiment: Experiment, store: Store, executor: Executor, keep_going: bool = False,
        device: str = "auto", only_missing: bool = False) -> dict[str, Any]:
    """Run every node not done (nor held, with ``only_missing``); returns {"failed": {key: error},
    "done": n}."""
    rows = plan(experiment, store, only_missing)
    nodes = {node.key: node for node, _, _ in rows}
    done = {node.key for node, state, _ in rows if state in COUNTS_AS_DONE}
    failed: dict[str, str] = {}
    executor.bind(store)
    locks: dict[str, Lock] = {}
    running: dict[str, Node] = {}
    waiting_elsewhere: set[str] = set()
    for node, state, _ in rows:  # jobs of an earlier pipeline process that are still in the queue
        if state == "running" and executor.follow(node.key, store.read_status(node.key)):
            running[node.key] = node
    progress = Progress(nodes, store, executor.capacity, done)
    for key in running:
        progress.adopted(nodes[key])
    stop_scheduling = False
    try:
        while True:
            ready = [n for k, n in nodes.items() if k not in done and k not in failed and k not in running
                     and all(d in done for d in n.deps)] if not stop_scheduling else []
            blocked = [k for k, n in nodes.items() if k not in done and k not in failed and k not in running
                       and any(d in failed for d in n.deps)]
            for key in blocked:
                failed[key] = "skipped: a stage it depends on failed"
            batch = []
            for node in ready:
                if executor.active() + len(batch) >= executor.capacity:
                    break
                if dag.is_complete(node, store):  # finished meanwhile by another pipeline process
                    done.add(node.key)
                    progress.finished_elsewhere(node)
                    waiting_elsewhere.discard(node.key)
                    continue
                lock = Lock(store.lock_path(node.key))
                if not lock.acquire():
                    waiting_elsewhere.add(node.key)
                    progress.waiting(node, lock)
                    continue
                waiting_elsewhere.discard(node.key)
                if dag.is_complete(node, store):  # finished by another process just before we locked it
                    lock.release()
                    done.add(node.key)
                    progress.finished_elsewhere(node)
                    continue
                locks[node.key] = lock
                running[node.key] = node
                store.write_status(node.key, state="queued", error=None, slurm_job=None)
                progress.started(node)
                batch.append(Job(node.key, node.payload, str(store.root.resolve()), str(store.figures.resolve()),
                                 device))
            if batch:
                executor.submit(batch)
            for outcome in executor.poll():
                _finish(outcome, store, running, locks, done, failed)
                progress.finished(nodes[outcome.key], outcome.ok, outcome.message)
                if not outcome.ok and not keep_going:
                    stop_scheduling = True
            progress.tick()
            if not running and (stop_scheduling or not ready) and not waiting_elsewhere:
                remaining = [k for k in nodes if k not in done and k not in failed]
                if not remaining or stop_scheduling:
                    break
            time.sleep(0.2 if executor.name == "debug" else 1.0)
    finally:
        executor.shutdown()
        for lock in locks.values():
            lock.release()
        progress.close()
    _write_manifest(experiment, store, done)
    return {"failed": failed, "done": len(done), "total": len(nodes)}


def _finish(outcome: Outcome, store: Store, running: dict[str, Node], locks: dict[str, Lock], done: set[str],
            failed: dict[str, str]) -> None:
    running.pop(outcome.key, None)
    lock = locks.pop(outcome.key, None)
    if lock:
        lock.release()
    if outcome.ok:
        done.add(outcome.key)
    else:
        failed[outcome.key] = outcome.message
        if store.read_status(outcome.key).get("state") != "failed":  # e.g. a Slurm job that vanished
            store.write_status(outcome.key, state="failed", error=outcome.message)


def _write_manifest(experiment: Experiment, store: Store, done: set[str]) -> None:
    """The last finished node of each slot of each part of the experiment, so that the next --dry-run
    can say what changed since (a slot whose new node is not done keeps its previous entry)."""
    for part in experiment.parts:
        nodes = read_manifest(store, part).get("nodes", {})
        nodes.update({node.slot: dag.manifest_entry(node) for node in dag.build(part) if node.key in done})
        atomic_write_json(manifest_path(store, part), {"experiment": part.output_name, "nodes": nodes})
