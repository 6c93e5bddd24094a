"""``python -m pipeline``: list, run, status and figures of the experiments in configs/experiment/.

    python -m pipeline list
    python -m pipeline run <experiment> [key=value ...] [--dry-run] [--executor local|slurm|debug]
                                        [--jobs N] [--threads T] [--keep-going]
    python -m pipeline status <experiment>
    python -m pipeline figures [<experiment> ...]

Overrides: ``budget=<preset>``, ``seeds=[0,1]`` and ``evaluation_seed=<n>`` change the experiment;
any other ``key=value`` (Hydra syntax) changes every run's config.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from tia.config import ConfigError, config_dir

from pipeline import aggregate, runner
from pipeline.executors import DebugExecutor, Executor, LocalExecutor, SlurmExecutor, SlurmSettings
from pipeline.experiments import Experiment, ExperimentError, available, load
from pipeline.renderers import RENDERERS, Context
from pipeline.store import Store


def _store(args: argparse.Namespace) -> Store:
    return Store.at(args.results, args.figures)


def cmd_list(args: argparse.Namespace) -> int:
    print(f"{'experiment':<24} {'runs':>5} {'env steps':>14}  outputs / description")
    for name in available():
        try:
            experiment = load(name)
        except ExperimentError as error:
            print(f"{name:<24} {'-':>5} {'-':>14}  invalid: {error}")
            continue
        steps = sum(run.config["budget"]["steps"] for run in experiment.runs)
        print(f"{name:<24} {len(experiment.runs):>5} {steps:>14,}  {', '.join(experiment.outputs)}")
        if experiment.description:
            text = " ".join(experiment.description.split())
            print(f"{'':<46}{text[:110] + ('...' if len(text) > 110 else '')}")
    return 0


def slurm_settings(experiment: Experiment, args: argparse.Namespace) -> SlurmSettings:
    """Resources per job: configs/slurm/<budget>.yaml, then the experiment's slurm block, then the flags."""
    import yaml

    values: dict[str, Any] = {}
    preset = config_dir() / "slurm" / f"{experiment.budget}.yaml"
    if preset.exists():
        values.update(yaml.safe_load(preset.read_text()) or {})
    values.update(experiment.slurm)
    for key in ("timeout_min", "cpus_per_task", "mem_gb", "gpus_per_node", "partition", "signal_delay_s"):
        if getattr(args, key, None) is not None:
            values[key] = getattr(args, key)
    return SlurmSettings(**values)


def make_executor(args: argparse.Namespace, experiment: Experiment, store: Store) -> Executor:
    if args.executor == "debug":
        return DebugExecutor()
    if args.executor == "slurm":
        return SlurmExecutor(slurm_settings(experiment, args), store.root / "slurm")
    cores = os.cpu_count() or 1
    threads = args.threads or 1
    jobs = args.jobs or max(1, cores // threads)
    if jobs * threads > cores:
        print(f"warning: {jobs} jobs x {threads} threads oversubscribe {cores} cores", file=sys.stderr)
    return LocalExecutor(jobs, threads, store.root / "logs")


def cmd_run(args: argparse.Namespace) -> int:
    store = _store(args)
    experiment = load(args.experiment, args.overrides)
    rows = runner.plan(experiment, store)
    print(f"experiment {experiment.name}: {len(experiment.runs)} runs, {len(rows)} stages")
    print(runner.format_plan(rows))
    if args.dry_run:
        return 0
    executor = make_executor(args, experiment, store)
    result = runner.run(experiment, store, executor, keep_going=args.keep_going, device=args.device)
    render(experiment, store)
    for key, error in result["failed"].items():
        print(f"failed: {key}: {error}", file=sys.stderr)
    print(f"{result['done']}/{result['total']} stages done; tables and figures in "
          f"{store.figure_dir(experiment.output_name)}")
    return 1 if result["failed"] else 0


def cmd_status(args: argparse.Namespace) -> int:
    store = _store(args)
    experiment = load(args.experiment, args.overrides)
    rows = runner.plan(experiment, store)
    counts: dict[str, int] = {}
    for node, state, reason in rows:
        counts[state] = counts.get(state, 0) + 1
        line = f"  [{state:>7}] {node.kind:<9} {node.title}"
        if state == "failed":
            error = store.read_status(node.key).get("error", "").strip()
            line += f"\n            error: {error.splitlines()[-1] if error else '?'}\n            log: " \
                    f"{store.root / 'logs' / (node.key + '.log')}"
        elif reason:
            line += f"  ({reason})"
        print(line)
    print("  " + ", ".join(f"{n} {s}" for s, n in sorted(counts.items())))
    return 0


def render(experiment: Experiment, store: Store) -> tuple[list[Path], list[str]]:
    """Aggregate and render every output of an experiment that has data; list the missing ones."""
    aggregate.write(experiment, store)
    sources_path = store.experiment_dir(experiment.output_name) / "sources.json"
    sources = json.loads(sources_path.read_text()) if sources_path.exists() else {}
    ctx = Context(experiment, aggregate.read(experiment, store), store, sources)
    written, missing = [], []
    for paper_id in experiment.outputs:
        renderer = RENDERERS[paper_id]
        if renderer.has_data(ctx):
            written += renderer.render(ctx)
        else:
            missing.append(f"{paper_id} ({renderer.title}): needs {renderer.needs}; "
                           f"run: {experiment.command}")
    return written, missing


def cmd_figures(args: argparse.Namespace) -> int:
    store = _store(args)
    names = args.experiments or available()
    for name in names:
        experiment = load(name, args.overrides if args.experiments else [])
        written, missing = render(experiment, store)
        print(f"{name}: wrote {len(written)} files under {store.figure_dir(experiment.output_name)}")
        for line in missing:
            print(f"  missing {line}")
    configs_only = [r for r in RENDERERS.values() if r.from_configs]
    for renderer in configs_only:
        ctx = Context(Experiment("configs", "", [], "", [], [], [], [], 0, {}), aggregate.read_empty(), store, {})
        renderer.render(ctx)
        print(f"configs: wrote {renderer.paper_id} under {store.figure_dir('configs')}")
    return 0


def parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--results", default="results", help="results folder (default: results)")
    common.add_argument("--figures", default="paper_figs", help="figures folder (default: paper_figs)")
    top = argparse.ArgumentParser(prog="python -m pipeline", description=__doc__,
                                  formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = top.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="experiments with their size", parents=[common])
    run = sub.add_parser("run", help="run what an experiment still needs", parents=[common])
    run.add_argument("experiment")
    run.add_argument("overrides", nargs="*", help="key=value overrides")
    run.add_argument("--dry-run", action="store_true", help="print the DAG with states and reasons; touch nothing")
    run.add_argument("--executor", choices=("local", "slurm", "debug"), default="local")
    run.add_argument("--jobs", type=int, default=0, help="local: parallel jobs (default: cores / threads)")
    run.add_argument("--threads", type=int, default=0, help="local: torch threads per job (default 1)")
    run.add_argument("--keep-going", action="store_true", help="continue after a failed stage")
    run.add_argument("--device", default="cpu", help="cpu, cuda or auto for every stage")
    for flag, kind in (("--timeout-min", int), ("--cpus-per-task", int), ("--mem-gb", int),
                       ("--gpus-per-node", int), ("--partition", str), ("--signal-delay-s", int)):
        run.add_argument(flag, type=kind, default=None, help="slurm: per-job resource")
    status = sub.add_parser("status", help="done / running / failed / pending per stage", parents=[common])
    status.add_argument("experiment")
    status.add_argument("overrides", nargs="*")
    figures = sub.add_parser("figures", help="render every table and figure that has data", parents=[common])
    figures.add_argument("experiments", nargs="*")
    figures.add_argument("--override", dest="overrides", action="append", default=[],
                         help="key=value override of the experiments named")
    return top


def parse(argv: list[str] | None) -> argparse.Namespace:
    """The command line, with flags and positionals in any order (``run <experiment> --dry-run
    seeds=[0]`` as well as ``run <experiment> seeds=[0] --dry-run``)."""
    top = parser()
    args, rest = top.parse_known_args(argv)
    stray = [arg for arg in rest if arg.startswith("-")]
    if stray or (rest and args.command == "list"):
        top.error(f"unrecognized arguments: {' '.join(stray or rest)}")
    positionals = "experiments" if args.command == "figures" else "overrides"
    if rest:
        setattr(args, positionals, [*getattr(args, positionals), *rest])
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    commands = {"list": cmd_list, "run": cmd_run, "status": cmd_status, "figures": cmd_figures}
    try:
        return commands[args.command](args)
    except (ExperimentError, ConfigError, RuntimeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
