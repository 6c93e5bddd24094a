"""Tables: the transfer tables (paper Tables 3 and 4), the lambda table (Table 2) and the t-tests."""

from __future__ import annotations

import functools
import hashlib
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tia import lambdas
from tia.config import config_dir
from tia.returns import mean_std
from tia.rundir import atomic_write_json, atomic_write_text

from pipeline import dag
from pipeline.aggregate import final_returns
from pipeline.renderers import Context, register
from pipeline.renderers.claims import FAILS, HOLDS, NO_DATA, Finding, claim, compare
from pipeline.renderers.common import first_evaluation, first_evaluation_returns, origin, panel_key, policy_label
from pipeline.stats import iqm_confidence_interval, welch_interval, welch_t_test

if TYPE_CHECKING:
    import pandas as pd

BACKGROUND_NAMES = {"none": "No Bg", "video": "Video", "noise": "Noise"}
EVAL_NAMES = {"in_domain": "In-domain", "transfer": "Transfer"}


def _fmt(mean: float, std: float) -> str:
    return f"{mean:.1f} ± {std:.1f}"


def write_table(ctx: Context, paper_id: str, header: list[str], rows: list[list[str]], caption: str,
                provenance: dict[str, Any]) -> list[Path]:
    """Markdown, LaTeX (booktabs) and a JSON sidecar with the data behind every cell."""
    out = ctx.out_dir
    caption = f"{caption} Ours: {origin(ctx.experiment, ctx.sources)}."
    md = [f"**{caption}**", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    md += ["| " + " | ".join(row) + " |" for row in rows]
    atomic_write_text(out / f"{paper_id}.md", "\n".join(md) + "\n")

    def tex(cell: str) -> str:
        return (cell.replace("±", r"$\pm$").replace("_", r"\_").replace("%", r"\%").replace("λ", r"$\lambda$")
                .replace("&", r"\&"))

    latex = [r"\begin{table}[h]", r"\centering", rf"\caption{{{tex(caption)}}}", rf"\label{{tab:{paper_id}}}",
             r"\begin{tabular}{l" + "l" * (len(header) - 1) + "}", r"\toprule",
             " & ".join(tex(h) for h in header) + r" \\", r"\midrule"]
    latex += [" & ".join(tex(c) for c in row) + r" \\" for row in rows]
    latex += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    atomic_write_text(out / f"{paper_id}.tex", "\n".join(latex) + "\n")
    atomic_write_json(out / f"{paper_id}.json", {"caption": caption, "header": header, "rows": rows,
                                                  "cells": provenance})
    return [out / f"{paper_id}.md", out / f"{paper_id}.tex", out / f"{paper_id}.json"]


def _iqm_cell(values: list[float]) -> str:
    if not values:
        return "-"
    point, low, high = iqm_confidence_interval({"": values}, seed=0)
    return f"{point:.1f} [{low:.1f}, {high:.1f}]"


def _welch_cell(tia: list[float], dreamer: list[float]) -> str:
    if len(tia) < 2 or len(dreamer) < 2:
        return "-" if not tia or not dreamer else f"- ({len(tia)}/{len(dreamer)} seeds)"
    t, p, _ = welch_t_test(tia, dreamer)
    return f"t = {t:.2f}, p = {p:.3f}"


def _difference_cell(tia: list[float], dreamer: list[float], paper: tuple | None, paper_dreamer: tuple | None) -> str:
    if len(tia) < 2 or len(dreamer) < 2:
        return "-"
    difference, low, high = welch_interval(tia, dreamer)
    cell = f"{difference:.1f} [{low:.1f}, {high:.1f}]"
    return cell + (f" [paper {paper[0] - paper_dreamer[0]:.1f}]" if paper and paper_dreamer else "")


def _has_evals(ctx: Context) -> bool:
    return not final_returns(ctx.frame).empty


def _column_label(labels: dict[str, Any], keys: tuple[str, ...]) -> str:
    parts = [policy_label(labels["method"])]
    for key in keys:
        value = labels[key]
        parts.append(BACKGROUND_NAMES.get(value, str(value)) if key == "background" else str(value))
    return ", ".join(parts)


def _budget_caption(ctx: Context) -> str:
    experiment = ctx.experiment
    runs = ctx.sources.get("runs", {})
    steps = sorted({r.config.budget.steps for r in experiment.runs})
    updates = [v["updates"] for v in runs.values() if v.get("updates") is not None]
    wall = [v["wall_time_s"] for v in runs.values() if v.get("wall_time_s") is not None]
    widths = sorted({r.config.model.width for r in experiment.runs})
    text = (f"budget '{experiment.budget}': {', '.join(f'{s:,}' for s in steps)} env steps per run, "
            f"seeds {', '.join(map(str, experiment.seeds))}, model width {', '.join(map(str, widths))}")
    if updates:
        text += f", {sum(updates) / len(updates):,.0f} updates per run"
    if wall:
        text += f", {sum(wall) / 60:.1f} CPU-job minutes in all ({sum(wall) / len(wall) / 60:.1f} per run)"
    if experiment.overrides:
        text += f"; settings changed from the presets: {', '.join(experiment.overrides)}"
    return text


def _reference(frame: pd.DataFrame, policy: str, eval_name: str, env: dict[str, Any]) -> tuple[float, float] | None:
    """(mean, std over episodes) of a scripted policy evaluated on ``env``, if it was."""
    match = (frame["source"] == "reference") & (frame["method"] == policy) & (frame["eval"] == eval_name)
    for key in ("task", "background", "distractors"):
        if env.get(key) is not None:
            match &= frame[key].astype(str) == str(env[key])
    match &= frame["env"] == env["name"]
    values = dict(zip(frame[match]["metric"], frame[match]["value"]))
    return (values["return"], values.get("return_std", math.nan)) if "return" in values else None


def transfer_table(ctx: Context, paper_id: str, column_keys: tuple[str, ...], group_key: str | None,
                   title: str) -> list[Path]:
    experiment, frame = ctx.experiment, ctx.frame
    evals = final_returns(frame)
    paper = {(c["method"], *(c.get(k) for k in column_keys), c.get(group_key) if group_key else None, c["eval"]):
             (c["mean"], c["std"]) for c in (ctx.reference(paper_id) or {}).get("cells", [])}
    eval_keys = {(v["run"], v["name"]): k for k, v in ctx.sources.get("evaluations", {}).items() if v.get("run")}
    columns: list[tuple] = []
    column_runs: dict[tuple, list] = {}
    for run in experiment.runs:
        column = (run.labels["method"], *(run.labels[k] for k in column_keys))
        group = run.labels[group_key] if group_key else None
        if (column, group) not in column_runs:
            column_runs[(column, group)] = []
            if column not in columns:
                columns.append(column)
        column_runs[(column, group)].append(run)
    groups = list(dict.fromkeys(run.labels[group_key] if group_key else None for run in experiment.runs))
    header = ["Training condition"] + [_column_label(dict(zip(("method", *column_keys), c)), column_keys)
                                       for c in columns]
    rows, provenance = [], {}
    total = len(experiment.seeds)
    # Each TIA column against the Dreamer column trained in the same condition.
    paired = {c: ("dreamer", *c[1:]) for c in columns if c[0] == "tia" and ("dreamer", *c[1:]) in columns}

    def returns(column: tuple, group: Any, eval_name: str) -> pd.DataFrame:
        runs = column_runs.get((column, group), [])
        return evals[(evals["eval"] == eval_name) & evals["run"].isin([r.key for r in runs])]

    for group in groups:
        for evaluation in experiment.evaluations:
            label = EVAL_NAMES.get(evaluation.name, evaluation.name)
            row = [f"{group}: {label}" if group else label]
            for column in columns:
                values = returns(column, group, evaluation.name)
                if values.empty:
                    cell = f"missing (0/{total} seeds)"
                else:
                    cell = _fmt(*mean_std(values["value"].tolist()))
                    if len(values) < total:
                        cell += f" ({len(values)}/{total} seeds)"
                    elif total == 1:
                        cell += " (1 seed)"
                reference = paper.get((*column, group, evaluation.name))
                if reference:
                    cell += f" [paper {_fmt(*reference)}]"
                row.append(cell)
                provenance[f"{row[0]} / {_column_label(dict(zip(('method', *column_keys), column)), column_keys)}"] = {
                    "values": values["value"].tolist(), "runs": values["run"].tolist(),
                    "evaluations": [eval_keys.get((r, evaluation.name)) for r in values["run"]],
                    "paper": reference}
            rows.append(row)
        # Below the means: the interquartile mean with its bootstrap interval, and TIA against the
        # Dreamer column trained in the same condition (Welch's two-sided test).
        prefix = f"{group}: " if group else ""
        for evaluation in experiment.evaluations:
            label = EVAL_NAMES.get(evaluation.name, evaluation.name).lower()
            rows.append([f"{prefix}IQM [95 % bootstrap CI], {label}"]
                        + [_iqm_cell(returns(c, group, evaluation.name)["value"].tolist()) for c in columns])
        for evaluation in experiment.evaluations if paired else ():
            label = EVAL_NAMES.get(evaluation.name, evaluation.name).lower()
            rows.append([f"{prefix}Welch's t-test, TIA vs Dreamer, {label}"]
                        + [_welch_cell(returns(c, group, evaluation.name)["value"].tolist(),
                                       returns(paired[c], group, evaluation.name)["value"].tolist())
                           if c in paired else "-" for c in columns])
        for evaluation in experiment.evaluations if paired else ():
            label = EVAL_NAMES.get(evaluation.name, evaluation.name).lower()
            rows.append([f"{prefix}TIA - Dreamer [95 % CI], {label}"]
                        + [_difference_cell(returns(c, group, evaluation.name)["value"].tolist(),
                                            returns(paired[c], group, evaluation.name)["value"].tolist(),
                                            paper.get((*c, group, evaluation.name)),
                                            paper.get((*paired[c], group, evaluation.name)))
                           if c in paired else "-" for c in columns])
        for policy in experiment.references:
            for evaluation in experiment.evaluations:
                row = [f"{policy_label(policy)}, {EVAL_NAMES.get(evaluation.name, evaluation.name).lower()}"
                       + (f" ({group})" if group else "")]
                for column in columns:
                    runs = column_runs.get((column, group), [])
                    if not runs:
                        row.append("-")
                        continue
                    found = _reference(frame, policy, evaluation.name, dag.eval_env(runs[0].config, evaluation))
                    row.append(_fmt(*found) if found else "missing")
                rows.append(row)
    settings = []
    for column in columns:
        run = next(r for (c, _), runs in column_runs.items() if c == column for r in runs)
        extra = {k: v for k, v in run.cell_values.items()
                 if k not in ("method", "env") and k.split(".")[-1] not in (*column_keys, group_key)}
        if extra:
            label = _column_label(dict(zip(("method", *column_keys), column)), column_keys)
            settings.append(f"{label}: {', '.join(f'{k}={v}' for k, v in extra.items())}")
    caption = (f"{title} Ours: mean ± sample std over seeds of each run's mean return over "
               f"{', '.join(f'{e.episodes} {e.name}' for e in experiment.evaluations)} episodes "
               f"(references: mean ± sample std over episodes); [paper] = the paper's value; IQM: interquartile "
               f"mean over seeds with its 95 % bootstrap percentile interval (2,000 resamples of the seeds)"
               + ("; Welch's t-test: two-sided, TIA against Dreamer trained in the same condition; TIA - Dreamer: "
                  "the difference of their means with its 95 % confidence interval (Welch's), [paper] the paper's "
                  "difference" if paired else "")
               + f". {_budget_caption(ctx)}"
               + (f"; per column: {'; '.join(settings)}" if settings else "") + ".")
    return write_table(ctx, paper_id, header, rows, caption, provenance)


@register("table4", "ManyWorld transfer to three distractors (Dreamer 0/1/2, TIA 1/2)", "table",
          "final evaluations of ManyWorld runs, in-domain and with 3 distractors", _has_evals)
def table4(ctx: Context) -> list[Path]:
    return transfer_table(ctx, "table4", ("distractors",), None,
                          "ManyWorld transfer performance: transfer to three distraction blocks.")


@register("table3", "DMC transfer to another video class (Hopper Stand, Walker Run, Cheetah Run)", "table",
          "final evaluations of DMC runs trained without/with video/noise backgrounds, in-domain and on "
          "the transfer video class", _has_evals)
def table3(ctx: Context) -> list[Path]:
    return transfer_table(ctx, "table3", ("background",), "task",
                          "DeepMind Control transfer performance: transfer to another video class as background.")


@register("table2", "TIA's lambda_Radv / lambda_Os per domain (from configs/lambdas.yaml)", "table",
          "configs/lambdas.yaml", lambda ctx: True, from_configs=True)
def table2(ctx: Context) -> list[Path]:
    rows = [[e["label"], f"{e['lambda_radv']:g}", f"{e['lambda_os']:g}"] for e in lambdas.table()]
    return write_table(ctx, "table2", ["Domain and Task", "λ_Radv", "λ_Os"], rows,
                       "Hyperparameters of TIA per domain, as configured (configs/lambdas.yaml).",
                       # Which file, by content: an absolute path would differ between checkouts.
                       {"source": "configs/lambdas.yaml",
                        "sha256": hashlib.sha256((config_dir() / "lambdas.yaml").read_bytes()).hexdigest()})


@register("text_ttest", "Welch's t-test, TIA vs Dreamer, final in-domain returns per task", "table",
          "final in-domain evaluations of TIA and Dreamer runs on the same tasks",
          lambda ctx: final_returns(ctx.frame)["method"].isin(["tia"]).any()
          and final_returns(ctx.frame)["method"].isin(["dreamer"]).any())
def text_ttest(ctx: Context) -> list[Path]:
    """TIA against Dreamer trained in the same condition (task or distractor count, and background):
    a Dreamer without background is never pooled with one trained on video."""
    finals = first_evaluation_returns(ctx)
    key = panel_key(finals)
    paper = {c["task"]: c for c in (ctx.reference("text_ttest") or {}).get("cells", [])}
    rows, provenance = [], {}
    for (group, background), part in finals.groupby([key, "background"], sort=False, dropna=False):
        tia, dreamer = part[part["method"] == "tia"]["value"], part[part["method"] == "dreamer"]["value"]
        if tia.empty or dreamer.empty:
            continue
        if len(tia) >= 2 and len(dreamer) >= 2:
            t, p, dof = welch_t_test(tia.tolist(), dreamer.tolist())
            stat = [f"{t:.2f}", f"{p:.3f}", f"{dof:.1f}"]
        else:
            stat = ["-"] * 3  # fewer than 2 seeds on a side: the row says so, no statistic
        ref = paper.get(group) if background == "video" else None  # the paper tested on video backgrounds
        condition = [str(group)] + ([str(background)] if key == "task" else [])
        rows.append([*condition, *stat, f"{len(tia)}/{len(dreamer)}", f"t={ref['t']}, p={ref['p']}" if ref else "-"])
        provenance[", ".join(condition)] = {"tia": tia.tolist(), "dreamer": dreamer.tolist()}
    header = [key] + (["background"] if key == "task" else [])
    return write_table(ctx, "text_ttest", [*header, "t", "p (two-sided)", "dof", "seeds TIA/Dreamer", "paper"], rows,
                       "Welch's t-test of TIA against Dreamer on the final in-domain return.", provenance)


@claim("table4", "With 2 distractors TIA returns more than Dreamer, in-domain and on transfer to 3 distractors.")
def tia_beats_dreamer_with_two_distractors(ctx: Context) -> list[Finding]:
    return [compare(ctx, e.name, e.name, {"method": "tia", "distractors": 2}, {"method": "dreamer", "distractors": 2},
                    "table4") for e in ctx.experiment.evaluations if e.name in EVAL_NAMES]  # the claim's two


@claim("table3", "Trained on natural video, TIA transfers better than Dreamer to an unseen video class.")
def tia_transfers_better_on_dmc(ctx: Context) -> list[Finding]:
    tasks = dict.fromkeys(run.labels["task"] for run in ctx.experiment.runs)
    return [compare(ctx, task, "transfer", {"task": task, "method": "tia", "background": "video"},
                    {"task": task, "method": "dreamer", "background": "video"}, "table3") for task in tasks]


#: Frames of a uniform-random episode per domain for the shares measured at render time.
PIXEL_SHARE_FRAMES = 100
#: How far (in percentage points) a measured share may lie from the paper's for the claim to hold.
PIXEL_SHARE_TOLERANCE = 10.0


@functools.lru_cache(maxsize=None)
def random_frame_shares() -> dict[str, float]:
    """Per DMC domain, the share of pixels the background replaces (colour rule, the original's) in
    PIXEL_SHARE_FRAMES frames of a uniform-random episode, rendered now (tia.envs.pixel_share)."""
    from tia.envs.pixel_share import DOMAIN_TASKS, pixel_share

    return {domain: pixel_share(task, "color", PIXEL_SHARE_FRAMES, 0) for domain, task in DOMAIN_TASKS.items()}


def evaluation_shares(ctx: Context) -> dict[tuple[str, str], list[float]]:
    """(domain, policy) -> the background share of each in-domain evaluation (trained runs and the
    reference policies) that recorded one."""
    from tia.envs.dmc import TASKS

    rows = ctx.frame[(ctx.frame["metric"] == "background_share") & (ctx.frame["eval"] == first_evaluation(ctx))]
    shares: dict[tuple[str, str], list[float]] = {}
    for (task, method), part in rows.groupby(["task", "method"], sort=False):
        shares.setdefault((TASKS[task][0], method), []).extend(part["value"].tolist())
    return shares


def _percent(values: list[float]) -> str:
    mean, std = mean_std([100 * v for v in values])
    return f"{mean:.0f} %" if len(values) == 1 else f"{mean:.0f} ± {std:.0f} % (n={len(values)})"


@register("text_pixel_share", "Share of pixels the background replaces, per DMC domain", "table",
          "DMC evaluations with a background (trained runs or the random reference policy)",
          lambda ctx: not ctx.experiment.runs or bool(evaluation_shares(ctx)), from_configs=True)
def text_pixel_share(ctx: Context) -> list[Path]:
    paper = {c["domain"]: c["percent"] for c in (ctx.reference("text_pixel_share") or {}).get("cells", [])}
    measured = random_frame_shares()
    evaluations = evaluation_shares(ctx)
    policies = list(dict.fromkeys(policy for _, policy in evaluations))
    header = ["domain", "paper", f"random policy, {PIXEL_SHARE_FRAMES} frames rendered now",
              *(f"{policy_label(p)}, in-domain evaluation episodes" for p in policies)]
    rows, provenance = [], {}
    for domain in sorted(measured, key=lambda d: (d not in paper, d)):
        row = [domain, f"{paper[domain]} %" if domain in paper else "-", f"{100 * measured[domain]:.0f} %"]
        row += [_percent(evaluations[(domain, p)]) if (domain, p) in evaluations else "-" for p in policies]
        rows.append(row)
        # Three decimals: a pixel more or less in a software renderer's frame must not change the file.
        provenance[domain] = {"random_frames": round(measured[domain], 3),
                              **{p: evaluations.get((domain, p)) for p in policies}}
    caption = ("Share of the pixels of an observation that the background replaces (colour rule: the original "
               "code's mask on its recoloured assets), per domain: from frames of a uniform-random episode rendered "
               "when this table was drawn, and, where the results hold them, the mean over each evaluation's "
               "episodes of the policy named (one evaluation per run; mean ± std over runs).")
    return write_table(ctx, "text_pixel_share", header, rows, caption, provenance)


@claim("text_pixel_share", "The background replaces the share of the pixels the paper gives per domain (within "
                           f"{PIXEL_SHARE_TOLERANCE:g} points).")
def pixel_shares_match_the_paper(ctx: Context) -> list[Finding]:
    findings = []
    cells = (ctx.reference("text_pixel_share") or {}).get("cells", [])
    evaluations = evaluation_shares(ctx) if ctx.experiment.runs else {}
    for cell in cells:
        domain, percent = cell["domain"], cell["percent"]
        measurements = {f"{PIXEL_SHARE_FRAMES} random-policy frames": [random_frame_shares()[domain]]} \
            if not ctx.experiment.runs else {}
        measurements.update({f"{policy_label(p)} evaluations": v for (d, p), v in evaluations.items() if d == domain})
        for frames, values in measurements.items():
            ours = 100 * sum(values) / len(values)
            verdict = HOLDS if abs(ours - percent) <= PIXEL_SHARE_TOLERANCE else FAILS
            count = f" (mean of {len(values)} evaluation{'s' * (len(values) != 1)})" if ctx.experiment.runs else ""
            findings.append(Finding(f"{domain}, {frames}", f"{ours:.0f} %{count}", f"{percent} %", verdict))
        if not measurements:
            findings.append(Finding(domain, "no evaluation with a background on this domain", f"{percent} %", NO_DATA))
    return findings
