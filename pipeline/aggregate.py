"""The tidy long table of an experiment: one row per (run or policy, source, step, metric).

Columns: experiment, cell, method, env, task, background, num_videos, distractors, lambda_radv,
lambda_os, width, seed, run, stage (key of the stage that produced the row), source (train | eval |
reference), eval (evaluation name), step (env steps), metric, value. Training curves come from
each run's metrics.jsonl (with ``eval/return_std``, the std over the episodes of each training-time
evaluation) and final returns from the evaluation stages, both labelled by the run's *training*
condition (``eval`` names the env it was evaluated on); reference policies (random, servo) appear
with their policy as the method and the labels of the env they were evaluated on.
``summary.csv`` condenses the final returns per cell (mean +/- std, interquartile mean with a
bootstrap interval); ``sources.json`` maps every run and evaluation key to its files, config hash
and code version; ``runs/<key>/media/`` keeps the last reconstructions of each cell's first seed,
for the reconstruction figures. Only finished stages contribute (in the store, or already in the
aggregates); what is missing is visible as fewer seeds in a cell.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import pandas as pd

from tia import learner_version
from tia.config import is_number
from tia.returns import mean_std
from tia.rundir import (DONE, MEDIA, PROVENANCE, RunDirError, atomic_write_bytes, atomic_write_json, atomic_write_text,
                        is_done, latest_media, read_json, read_metrics)

from pipeline import dag
from pipeline.experiments import Experiment
from pipeline.jobs import EVAL, TRAIN
from pipeline.stats import iqm_confidence_interval
from pipeline.store import Store

RERUN_ADVICE = "restore it from a backup, or delete the run directory to train it again"
COLUMNS = ["experiment", "cell", "method", "env", "task", "background", "num_videos", "distractors", "lambda_radv",
           "lambda_os", "width", "seed", "run", "stage", "source", "eval", "step", "metric", "value"]


def _env_labels(env: dict[str, Any]) -> dict[str, Any]:
    return {"env": env["name"], "task": env.get("task", env.get("game")), "background": env.get("background"),
            "num_videos": env.get("num_videos"), "distractors": env.get("distractors")}


def machine_label(session: dict[str, Any]) -> str | None:
    """What computed one training session of a run (its provenance), in words: the GPU for a CUDA
    session, else the CPU's name with torch's ``cpu_capability`` (one name has come with two
    capabilities, whose kernels round differently); None where the session predates the CPU's record."""
    info = session.get("machine", {})
    if str(session.get("device", "cpu")).startswith("cuda") and info.get("gpu"):
        return info["gpu"]
    if not info.get("cpu"):
        return None
    return f"{info['cpu']} ({info['cpu_capability']})" if info.get("cpu_capability") else info["cpu"]


def collect(experiment: Experiment, store: Store) -> tuple[pd.DataFrame, dict[str, Any]]:
    """(long table, sources): sources says which run and evaluation fed which rows."""
    rows: list[dict[str, Any]] = []
    sources: dict[str, Any] = {"runs": {}, "evaluations": {}}
    base = {"experiment": experiment.output_name}
    for run in experiment.runs:
        run_dir = store.run_dir(run.key)
        if not is_done(run_dir):
            continue
        labels = {**base, "cell": run.cell, **run.labels, "run": run.key, "stage": run.key}
        provenance = read_json(run_dir / PROVENANCE, RERUN_ADVICE)
        done = read_json(run_dir / DONE, RERUN_ADVICE)
        machines = {machine_label(session) for session in provenance.get("sessions", [])} - {None}
        sources["runs"][run.key] = {"cell": run.cell, "seed": run.seed, "run_dir": str(run_dir),
                                    "config_sha256": provenance.get("config_sha256"),
                                    "git_commit": provenance.get("git_commit"),
                                    "learner_version": provenance.get("learner_version"),
                                    "machines": sorted(machines),
                                    **{k: done.get(k) for k in ("wall_time_s", "updates", "env_steps")}}
        for line in read_metrics(run_dir):
            if "eval/returns" in line:  # a training-time evaluation's episodes: their spread (Fig. 6's noise)
                line = {**line, "eval/return_std": mean_std(line["eval/returns"])[1]}
            for metric, value in line.items():
                if metric in ("env_step", "updates") or not is_number(value):
                    continue
                rows.append({**labels, "source": "train", "eval": None, "step": line["env_step"],
                             "metric": metric, "value": float(value)})
    for node in dag.build(experiment):
        result = None if node.kind == TRAIN else store.read_eval(node.key)
        if result is None:
            continue
        if node.kind == EVAL:  # labelled by the training condition; the eval column names the env
            run = experiment.run_by_key()[node.payload.run]
            labels = {**base, "cell": run.cell, **run.labels, "run": run.key, "stage": node.key}
            step, source = run.config.budget.steps, "eval"
        else:  # labelled by the env it was evaluated on
            labels = {**base, "cell": f"policy={node.payload.policy}", "method": node.payload.policy,
                      "seed": node.payload.episode_seed, "run": None, "stage": node.key,
                      **_env_labels(node.payload.env)}
            step, source = 0, "reference"
        sources["evaluations"][node.key] = {"kind": node.kind, "name": node.payload.name,
                                            "run": getattr(node.payload, "run", None),
                                            "policy": getattr(node.payload, "policy", None),
                                            "env": node.payload.env, "episodes": node.payload.episodes,
                                            "path": str(store.eval_path(node.key))}
        # The std over episodes is recomputed from the returns: one definition (tia.returns) for
        # every number of a table, whichever learner version wrote the evaluation.
        values = dict(zip(("return", "return_std"), mean_std(result["returns"])))
        if result.get("background_share"):  # DMC with a background: what share of the pixels it replaced
            values["background_share"] = sum(result["background_share"]) / len(result["background_share"])
        for metric, value in values.items():
            rows.append({**labels, "source": source, "eval": node.payload.name, "step": step,
                         "metric": metric, "value": value})
    frame = pd.DataFrame(rows, columns=COLUMNS)
    return frame, sources


def final_returns(frame: pd.DataFrame) -> pd.DataFrame:
    """The rows of the runs' final evaluations (one return per run and evaluation env)."""
    return frame[(frame["source"] == "eval") & (frame["metric"] == "return")]


def summary(frame: pd.DataFrame, seeds: int) -> pd.DataFrame:
    """Final returns per cell and evaluation: n/N seeds, mean +/- std over seeds, and the interquartile
    mean of the runs with its seeded stratified-bootstrap 95 % interval (strata: tasks)."""
    finals = final_returns(frame)
    rows = []
    for (cell, name), part in finals.groupby(["cell", "eval"], sort=False):
        mean, std = mean_std(part["value"].tolist())
        tasks = part["task"].astype(object).fillna("-")
        strata = {str(task): group["value"].tolist() for task, group in part.groupby(tasks)}
        point, low, high = iqm_confidence_interval(strata, seed=0)
        rows.append({"cell": cell, "eval": name, "method": part["method"].iloc[0], "n": len(part), "N": seeds,
                     "mean": mean, "std": std, "iqm": point, "iqm_ci_low": low, "iqm_ci_high": high})
    return pd.DataFrame(rows, columns=["cell", "eval", "method", "n", "N", "mean", "std", "iqm", "iqm_ci_low",
                                       "iqm_ci_high"])


def write(experiment: Experiment, store: Store) -> Path | None:
    """Aggregate the finished stages of the store. Rows of stages the store lacks but the aggregates
    already hold (the committed results on a fresh clone) are kept while the experiment still has
    those stages: aggregating never drops a number that was computed."""
    frame, sources = collect(experiment, store)
    out = store.experiment_dir(experiment.output_name)
    nodes = dag.build(experiment)
    absent = {node.key for node in nodes} - set(frame["stage"])
    previous = read(experiment, store)
    kept = previous[previous["stage"].isin(absent)]
    if not kept.empty:
        frame = kept if frame.empty else pd.concat([frame, kept], ignore_index=True)
        # Rows in collect's order of stages, wherever each came from, so that the same numbers
        # always give the same file.
        rank = {key: i for i, key in enumerate([run.key for run in experiment.runs]
                                               + [node.key for node in nodes if node.kind != TRAIN])}
        frame = frame.sort_values("stage", key=lambda stages: stages.map(rank), kind="stable", ignore_index=True)
        old_sources = read_json(out / "sources.json", _restore_advice(out / "sources.json"))
        for section in ("runs", "evaluations"):
            sources[section].update({k: v for k, v in old_sources.get(section, {}).items() if k in absent})
    if not out.exists() and (frame.empty or experiment.runs and (frame["source"] == "reference").all()):
        # Nothing of its own finished yet: no empty aggregates in results/, and none of the reference
        # policies alone, whose stages another experiment with the same envs may have run.
        return None
    out.mkdir(parents=True, exist_ok=True)
    _keep_media(experiment, store)
    atomic_write_text(out / "long.csv", frame.to_csv(index=False))
    atomic_write_text(out / "summary.csv", summary(frame, len(experiment.seeds)).to_csv(index=False))
    atomic_write_json(out / "sources.json", sources)
    return out / "long.csv"


def superseded(experiment: Experiment, store: Store) -> str | None:
    """Why the stored aggregates are not the experiment's, when none of the runs they hold is one of
    its runs and the store has none of its runs finished either (a fresh clone after a change of the
    experiment's settings or of a learner version); None otherwise. Such aggregates are left as they
    are and not drawn: aggregating anew would drop every number they hold and put none in its place."""
    stored = read_sources(experiment, store).get("runs", {})
    keys = {run.key for run in experiment.runs}
    if not stored or keys & set(stored) or any(is_done(store.run_dir(key)) for key in keys):
        return None
    theirs = sorted({str(run.get("learner_version")) for run in stored.values()})
    ours = sorted({learner_version(run.config.method.name) for run in experiment.runs})
    if theirs != ours:
        return f"of learner version {', '.join(theirs)}, and this checkout trains version {', '.join(ours)}"
    return "of other settings than the experiment has now"


def media(experiment: Experiment, store: Store, key: str) -> Path | None:
    """The aggregates' copy of a run's last reconstructions (kept for one run per cell)."""
    return latest_media(store.run_copies(experiment.output_name) / key)


def _keep_media(experiment: Experiment, store: Store) -> None:
    """Copy the last reconstructions of each cell's first finished seed that has them, so that the
    reconstruction figures outlive the raw runs as the numbers do; drop copies no cell still chooses."""
    copies = store.run_copies(experiment.output_name)
    chosen: set[str] = set()
    cells: dict[str, list[Any]] = {}
    for run in sorted(experiment.runs, key=lambda r: r.seed):
        cells.setdefault(run.cell, []).append(run)
    for runs in cells.values():
        for run in runs:
            source = latest_media(store.run_dir(run.key)) if is_done(store.run_dir(run.key)) else None
            if source is not None:
                target = copies / run.key / MEDIA / source.name
                if not target.is_file() or target.read_bytes() != source.read_bytes():
                    shutil.rmtree(copies / run.key, ignore_errors=True)
                    atomic_write_bytes(target, source.read_bytes())
            if source is not None or media(experiment, store, run.key) is not None:
                chosen.add(run.key)
                break
    for folder in sorted(copies.glob("*")) if copies.is_dir() else []:
        if folder.name not in chosen:
            shutil.rmtree(folder)


def read_sources(experiment: Experiment, store: Store) -> dict[str, Any]:
    """The experiment's sources.json (which run and evaluation fed which rows); empty before any."""
    path = store.experiment_dir(experiment.output_name) / "sources.json"
    return read_json(path, _restore_advice(path)) if path.is_file() else {}


def read_empty() -> pd.DataFrame:
    return pd.DataFrame(columns=COLUMNS)


def read(experiment: Experiment, store: Store) -> pd.DataFrame:
    path = store.experiment_dir(experiment.output_name) / "long.csv"
    if not path.exists() or path.stat().st_size == 0:
        return read_empty()
    try:
        frame = pd.read_csv(path)
    except (ValueError, UnicodeDecodeError) as error:  # pandas' ParserError is a ValueError
        raise RunDirError(f"{path} is damaged ({' '.join(str(error).split())[:200]}): "
                          f"{_restore_advice(path)}") from None
    missing = {"stage", "source", "metric", "value"} - set(frame.columns)
    if missing:
        raise RunDirError(f"{path} lacks the column '{sorted(missing)[0]}': {_restore_advice(path)}")
    return frame.reindex(columns=COLUMNS)  # a table written before a column was added lacks it


def _restore_advice(path: Path) -> str:
    return (f"restore it (`git checkout -- {path}` for committed results), or delete it to rebuild it from the "
            "stages in the results folder (numbers whose stages are not there are then lost)")
