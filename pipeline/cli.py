"""``python -m pipeline``: list, run, status and figures of the experiments in configs/experiment/.

    python -m pipeline list
    python -m pipeline run <experiment> [key=value ...] [--dry-run] [--executor local|slurm|debug]
                                        [--jobs N] [--threads T] [--keep-going] [--only-missing]
    python -m pipeline status <experiment> [--only-missing]
    python -m pipeline figures [<experiment> ...]

Overrides: ``budget=<preset>``, ``seeds=[0,1]`` and ``evaluation_seed=<n>`` change the experiment;
any other ``key=value`` (Hydra syntax) changes every run's config.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile
from pathlib import Path
from typing import Any, NamedTuple

from tia.config import SWEEP_HINT, ConfigError, config_dir
from tia.rundir import RunDirError, os_error_message

from pipeline import report, runner, stamps
from pipeline.executors import DebugExecutor, Executor, LocalExecutor
from pipeline.experiments import Experiment, ExperimentError, available, load, output_name, read_spec
from pipeline.slurm import SLURM_FLAGS, SlurmExecutor, SlurmSettings, minimum_of, settings_error
from pipeline.store import Store

# The presentation layer (pandas, matplotlib, scipy: about a second to import) is loaded only by
# the commands that aggregate or render, so that list, status and --dry-run answer at once.


def _store(args: argparse.Namespace) -> Store:
    return Store.at(args.results, args.figures)


def check_writable(*folders: Path) -> None:
    """Fail before any work when an output folder cannot be written (read-only, missing parent)."""
    for folder in folders:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            # A probe of its own: pipelines started together on one results folder must not
            # remove each other's.
            fd, probe = tempfile.mkstemp(dir=folder, prefix=".write-test.")
            os.close(fd)
            os.unlink(probe)
        except OSError as error:
            raise RuntimeError(f"cannot write to {folder}: {os_error_message(error)} (--results / --figures)") \
                from None


def check_outputs(experiment: Experiment) -> None:
    from pipeline.renderers import RENDERERS

    for part in experiment.parts:
        bad = [o for o in part.outputs if o not in RENDERERS]
        if bad:
            raise ExperimentError(f"experiment '{part.name}': unknown output '{bad[0]}'; valid paper ids: "
                                  f"{', '.join(sorted(RENDERERS))}")


def cmd_list(args: argparse.Namespace) -> int:
    print(f"{'experiment':<24} {'runs':>5} {'env steps':>14}  outputs / description")
    for name in available():
        try:
            experiment = load(name)
        except ExperimentError as error:
            print(f"{name:<24} {'-':>5} {'-':>14}  invalid: {error}")
            continue
        steps = sum(run.config.budget.steps for run in experiment.runs)
        what = (f"{', '.join(experiment.outputs)}" if not experiment.members
                else f"composed of {', '.join(part.name for part in experiment.parts)}")
        print(f"{name:<24} {len(experiment.runs):>5} {steps:>14,}  {what}")
        if experiment.description:
            text = " ".join(experiment.description.split())
            print(f"{'':<46}{text[:110] + ('...' if len(text) > 110 else '')}")
    return 0


def slurm_settings(experiment: Experiment, args: argparse.Namespace) -> SlurmSettings:
    """Resources per job: configs/slurm/<budget>.yaml, then the experiment's slurm block, then the
    flags; the parts of a composed experiment must agree on them (one executor serves them all)."""
    settings = {part.name: _slurm_settings(part, args) for part in experiment.parts}
    first = next(iter(settings.values()))
    if any(value != first for value in settings.values()):
        listed = "; ".join(f"{name}: {value}" for name, value in settings.items())
        raise ExperimentError(f"the experiments of '{experiment.name}' ask for different Slurm resources ({listed}); "
                              "run them one by one, or give the resources as flags (--timeout-min ...)")
    return first


def _slurm_settings(experiment: Experiment, args: argparse.Namespace) -> SlurmSettings:
    import yaml

    values: dict[str, Any] = {}
    preset = config_dir() / "slurm" / f"{experiment.budget}.yaml"
    if preset.exists():
        values.update(yaml.safe_load(preset.read_text()) or {})
        problem = settings_error(values)
        if problem:
            raise ExperimentError(f"{preset}: {problem}")
    values.update(experiment.slurm)
    for flag in SLURM_FLAGS:
        if getattr(args, flag.name, None) is not None:
            values[flag.name] = getattr(args, flag.name)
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
    if not args.dry_run:
        check_outputs(experiment)
        check_writable(store.root, store.figures)
    rows = runner.plan(experiment, store, args.only_missing)
    print(f"experiment {experiment.name}: {len(experiment.runs)} runs, {len(rows)} stages")
    print(runner.format_plan(rows))
    print(runner.format_outputs(experiment, rows))
    if args.dry_run:
        return 0
    executor = make_executor(args, experiment, store)
    # `kill` stops the workers as Ctrl-C does (the runner ends them on the way out), where the default
    # action would end this process alone.
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    result = runner.run(experiment, store, executor, keep_going=args.keep_going, device=args.device,
                        only_missing=args.only_missing)
    for part in experiment.parts:
        render(part, store)
    for key, error in result["failed"].items():
        print(f"failed: {key}: {error}", file=sys.stderr)
    folders = ", ".join(str(store.figure_dir(part.output_name)) for part in experiment.parts)
    print(f"{result['done']}/{result['total']} stages done; tables and figures in {folders}")
    return 1 if result["failed"] else 0


def cmd_status(args: argparse.Namespace) -> int:
    store = _store(args)
    experiment = load(args.experiment, args.overrides)
    rows = runner.plan(experiment, store, args.only_missing)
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


class Rendering(NamedTuple):
    """What :func:`render` did for one experiment."""

    written: list[Path]  # the tables and figures, written now or, when up to date, before
    missing: list[str]  # per output that could not be drawn: why, and the command that would make its data
    current: bool  # up to date: nothing was rendered
    superseded: str | None  # why the stored results were kept and not drawn (pipeline.aggregate.superseded)


def render(experiment: Experiment, store: Store) -> Rendering:
    """Aggregate and render every output of an experiment that has data, unless nothing they are
    made from changed since the last time (:mod:`pipeline.stamps`)."""
    with store.render_lock(experiment.output_name).held(f"the tables and figures of {experiment.output_name}"):
        return _render(experiment, store)


def _render(experiment: Experiment, store: Store) -> Rendering:
    stamp = stamps.up_to_date(experiment, store)
    if stamp is not None:  # rendered from the results as they are, so not superseded
        return Rendering([Path(p) for p in stamp["outputs"]], list(stamp.get("missing", [])), True, None)
    from pipeline import aggregate
    from pipeline.renderers import RENDERERS, Context

    superseded = aggregate.superseded(experiment, store)
    if superseded is not None:
        folder = store.experiment_dir(experiment.output_name)
        return Rendering([], [f"{paper_id} ({RENDERERS[paper_id].title}): the results in {folder} are {superseded}; "
                              f"kept as they are and not drawn; run: {experiment.command}"
                              for paper_id in experiment.outputs], False, superseded)
    aggregate.write(experiment, store)
    ctx = Context.of(experiment, store)
    written, missing = [], []
    for paper_id in experiment.outputs:
        renderer = RENDERERS[paper_id]
        if renderer.has_data(ctx):
            written += renderer.render(ctx)
        else:
            missing.append(f"{paper_id} ({renderer.title}): needs {renderer.needs}; "
                           f"run: {experiment.command}")
    stamps.record(experiment, store, written, missing)
    return Rendering(written, missing, False, None)


def cmd_figures(args: argparse.Namespace) -> int:
    """Render the experiments named (default: all, and each budget of their ``budgets`` whose results
    folder exists); with none named, also Table 2 and the report."""
    store = _store(args)
    names = args.experiments or available()
    parts: dict[str, Experiment] = {}  # every plain experiment once, however many composed ones include it
    for name in names:
        experiment = load(name, args.overrides if args.experiments else [])
        check_outputs(experiment)
        parts.update({part.output_name: part for part in experiment.parts if part.output_name not in parts})
    if not args.experiments:  # the report also shows the budgets an experiment declares, where results hold them
        for part in list(parts.values()):
            for budget in read_spec(part.name).get("budgets") or {}:
                cli = [f"budget={budget}"]
                folder = output_name(part.name, cli)
                if (store.root / folder).is_dir() and folder not in parts:
                    parts[folder] = load(part.name, cli)
    check_writable(store.root, store.figures)
    rendered = []
    for experiment in parts.values():
        result = render(experiment, store)
        rendered.append(report.Rendered(experiment, result.written, result.superseded))
        print(f"{experiment.output_name}: {'up to date' if result.current else 'wrote'} {len(result.written)} "
              f"files under {store.figure_dir(experiment.output_name)}")
        for line in result.missing:
            print(f"  missing {line}")
    if args.experiments:
        return 0
    from pipeline import aggregate
    from pipeline.renderers import RENDERERS

    # Table 2 and the random-policy pixel shares: drawn from configs/ and the envs alone, no runs.
    configs = Experiment("configs", "", [r.paper_id for r in RENDERERS.values() if r.from_configs], "", [], [], [],
                         [], 0, {})
    stamp = stamps.up_to_date(configs, store)
    if stamp is None:
        from pipeline.renderers import Context

        written = []
        for paper_id in configs.outputs:
            written += RENDERERS[paper_id].render(Context(configs, aggregate.read_empty(), store, {}))
        stamps.record(configs, store, written, [])
    else:
        written = [Path(p) for p in stamp["outputs"]]
    rendered.append(report.Rendered(configs, written))
    print(f"configs: {', '.join(configs.outputs)} under {store.figure_dir('configs')}")
    print(f"report: {report.write(rendered, store)}")
    return 0


def count(minimum: int):
    """An argparse type: an integer of at least ``minimum``."""
    def parse(text: str) -> int:
        try:
            value: int | None = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got '{text}'")
        return value
    return parse


def parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--results", default="results", help="results folder (default: results)")
    common.add_argument("--figures", default="paper_figs", help="figures folder (default: paper_figs)")
    only_missing = argparse.ArgumentParser(add_help=False)
    only_missing.add_argument("--only-missing", action="store_true",
                              help="only the stages whose numbers results/<experiment> lacks: the others are "
                                   "'held' (default: every stage this store has not done, the committed "
                                   "results' included)")
    top = argparse.ArgumentParser(prog="python -m pipeline", description=__doc__,
                                  formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = top.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="experiments with their size", parents=[common])
    run = sub.add_parser("run", help="run what an experiment still needs", parents=[common, only_missing])
    run.add_argument("experiment")
    run.add_argument("overrides", nargs="*", help="key=value overrides")
    run.add_argument("--dry-run", action="store_true", help="print the DAG with states and reasons; touch nothing")
    run.add_argument("--executor", choices=("local", "slurm", "debug"), default="local")
    run.add_argument("--jobs", type=count(0), default=0, help="local: parallel jobs (default: cores / threads)")
    run.add_argument("--threads", type=count(0), default=0, help="local: torch threads per job (default 1)")
    run.add_argument("--keep-going", action="store_true", help="continue after a failed stage")
    run.add_argument("--device", default="auto", help="cpu, cuda, cuda:N or auto (CUDA when present; default)")
    for flag in SLURM_FLAGS:
        minimum = minimum_of(flag)
        run.add_argument("--" + flag.name.replace("_", "-"), type=str if minimum is None else count(minimum),
                         default=None, help=f"slurm: per job (default {flag.default})")
    status = sub.add_parser("status", help="done / running / failed / pending per stage",
                            parents=[common, only_missing])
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
    hydra = [arg for arg in (sys.argv[1:] if argv is None else argv) if arg in ("-m", "--multirun", "--cfg")]
    if hydra:
        top.error(f"'{hydra[0]}' is a Hydra flag of single runs; the pipeline runs grids itself: {SWEEP_HINT}")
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
    except (ExperimentError, ConfigError, RunDirError, RuntimeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted: finished stages are kept, and the next `pipeline run` resumes unfinished runs from "
              "their last checkpoint", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `python -m pipeline list | head`: the reader has what it wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as error:
        print(f"error: {os_error_message(error)}", file=sys.stderr)
        return 2
