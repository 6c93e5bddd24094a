"""Figures drawn from curves and final returns: learning curves (Figs. 6, 9a, 10, 11), reward
dissociation (Fig. 8), model capacity (Figs. 1 and 9c), final returns per game (Fig. 7) and per
number of videos (Fig. 9b)."""

from __future__ import annotations

import dataclasses
import math
import textwrap
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tia.models import HALF_LOG_2PI

from pipeline.renderers import Context, register
from pipeline.renderers.claims import (ALPHA, FAILS, HOLDS, MIN_RUNS, NO_DATA, Finding, claim, compare, matches,
                                       paper_cell)
from pipeline.renderers.common import (first_evaluation_returns, mean_band, method_colour, panel_key, policy_label,
                                       pyplot, save_figure, seaborn)
from pipeline.stats import expected_range

if TYPE_CHECKING:
    import pandas as pd


def panel_grid(panels: int, columns: int = 5) -> tuple[Any, list[Any]]:
    """A figure with one axes per panel, at most ``columns`` to a row (Fig. 10 has ten tasks)."""
    width = min(panels, columns)
    rows = -(-panels // width)
    fig, axes = pyplot().subplots(rows, width, figsize=(4.2 * width, 3.2 * rows), squeeze=False)
    flat = list(axes.flat)
    for ax in flat[panels:]:
        ax.set_visible(False)
    return fig, flat[:panels]


def finish_figure(fig, axes: list[Any], xlabel: str, ylabel: str, title: str) -> None:
    """Axis labels once (y on each row's first panel, x on each column's last), one legend for the
    whole figure with every line of every panel, and the title."""
    width = len({round(ax.get_position().x0, 3) for ax in axes})
    entries: dict[str, Any] = {}
    for i, ax in enumerate(axes):
        ax.set_ylabel(ylabel if i % width == 0 else "")
        ax.set_xlabel(xlabel if i + width >= len(axes) else "")
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
        if ax.get_legend() is not None:
            ax.get_legend().remove()
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.legend(list(entries.values()), list(entries), loc="upper center", bbox_to_anchor=(0.5, 0.0),
               ncol=min(len(entries), 5), fontsize=8, frameon=False)


def _panel_title(key: str, value: Any, rows: pd.DataFrame) -> str:
    if key == "distractors":
        return f"ManyWorld, {int(value)} distractor{'s' if int(value) != 1 else ''}"
    backgrounds = ", ".join(sorted(rows["background"].dropna().astype(str).unique()))
    return f"{str(value).replace('_', ' ').title()} ({backgrounds})"


def _seeds(rows: pd.DataFrame, keys: list[str]) -> str:
    """How many runs each curve of a panel averages: '2 seeds', or '1-2 seeds' when they differ."""
    counts = rows.groupby(keys, dropna=False)["run"].nunique()
    low, high = int(counts.min()), int(counts.max())
    return f"{low if low == high else f'{low}-{high}'} seed{'s' if high != 1 else ''}"


def _contents(frame: pd.DataFrame, key: str) -> str:
    """What the panels of a figure hold, for its title."""
    if key == "distractors":
        return "ManyWorld, one panel per number of distractors"
    backgrounds = " / ".join(sorted(frame["background"].dropna().astype(str).unique()))
    return f"DeepMind Control ({backgrounds} background), one panel per task"


#: Training-condition columns that may tell two curves of one method apart, and how a legend says them.
CONDITIONS = {"background": "{}", "num_videos": "{:.0f} videos", "distractors": "{:.0f} distractors",
              "lambda_radv": "λRadv {:g}", "lambda_os": "λOs {:g}", "width": "width {:g}"}


def _line_keys(rows: pd.DataFrame) -> list[str]:
    """method, plus every condition column that varies within one method's rows: two conditions of
    one method (Dreamer with and without background) are two curves, never one pooled curve (drawn
    in the method's colour, one line style per condition)."""
    varying = [c for c in CONDITIONS if (rows.groupby("method")[c].nunique(dropna=False) > 1).any()]
    return ["method", *varying]


def _line_label(keys: list[str], values: tuple) -> str:
    import pandas as pd

    method, *conditions = values
    extra = [CONDITIONS[k].format(v) for k, v in zip(keys[1:], conditions) if not pd.isna(v)]
    return policy_label(method) + (f" ({', '.join(extra)})" if extra else "")


#: Line styles of the training conditions one method is drawn in (colours stay the method's).
STYLES = ("-", "--", ":", "-.")
#: Characters of a 7-point caption per inch of figure width, where it wraps.
CAPTION_CHARS_PER_INCH = 17
#: A learning curve has converged when its mean over seeds moves (max - min) by less than this share
#: of its final value over the last fifth of training (the evaluations at or after 80 % of its last step).
CONVERGED_MOVE = 0.05


#: The spread of a training-time evaluation's episodes (the aggregate's, from the runs' eval/returns)
#: and their number: what :func:`evaluation_noise` reads beside the eval/return curves.
EPISODE_SPREAD, EPISODES = "eval/return_std", "eval/episodes"


def _last_fifth(part: pd.DataFrame) -> tuple[pd.Series, float]:
    """A curve's mean over seeds at its evaluations at or after 80 % of its last step, and the
    absolute value of its final mean."""
    mean = part.groupby("step")["value"].mean().sort_index()  # (evaluation steps,)
    return mean[mean.index >= 0.8 * mean.index.max()], abs(float(mean.iloc[-1]))


def last_fifth_move(part: pd.DataFrame) -> float:
    """How far a curve's mean over seeds moves over the last fifth of training, as a share of its
    final value (inf when the final value is 0 and the curve still moves)."""
    last, final = _last_fifth(part)
    move = float(last.max() - last.min())
    return move / final if final else (0.0 if move == 0 else float("inf"))


def final_standard_error(part: pd.DataFrame) -> float | None:
    """The standard error over seeds of a curve's final mean, as a share of it (None with one seed
    or a final mean of 0): shown beside ``last_fifth_move``, it says how precisely the seeds pin
    down the value that move is a share of (the move itself, over the same seeds, is free of their
    fixed offsets, not of their evaluation-to-evaluation swings)."""
    last = part[part["step"] == part["step"].max()]["value"]  # (seeds,)
    final = abs(float(last.mean()))
    if len(last) < 2 or not final:
        return None
    return float(last.std(ddof=1)) / math.sqrt(len(last)) / final


def seeds_for_converged_move(part: pd.DataFrame) -> int | None:
    """About how many seeds a mean curve would need for its move over the last fifth of training to
    stay under ``CONVERGED_MOVE`` on average, were it flat and its seeds to scatter there as these
    do: each seed's evaluations about their own mean over the last fifth (the policy's wander and
    the episodes' scatter, without the seed's fixed offset, which the mean's move does not see
    either), pooled into one std s; k points of a mean over n seeds range over
    :func:`expected_range` (k) s / sqrt(n) of it. A rise or fall within the last fifth counts as
    scatter here, so for a curve still moving this overstates. None where no seed has two points
    there or the final value is 0."""
    last, final = _last_fifth(part)
    points = part[part["step"].isin(last.index)]
    deviations = points["value"] - points.groupby("run")["value"].transform("mean")  # (seeds x points,)
    freedom = len(points) - points["run"].nunique()
    if not final or freedom < 1:
        return None
    scatter = math.sqrt(float((deviations**2).sum()) / freedom)
    return max(1, math.ceil((expected_range(len(last)) * scatter / (CONVERGED_MOVE * final)) ** 2))


def evaluation_noise(part: pd.DataFrame, spread: pd.DataFrame) -> float | None:
    """The move over the last fifth of training that the scatter of evaluation episodes alone gives
    a flat mean curve, on average, on :func:`last_fifth_move`'s scale: each of its k points, a mean
    over seeds of evaluations of n_s episodes with spread std_s, has the standard error
    sqrt(sum_s std_s^2 / n_s) / seeds, and k such points range over :func:`expected_range` (k) times
    their root-mean-square error. A move well above it is the policy's. ``spread`` holds the
    curve's runs' ``EPISODE_SPREAD`` and ``EPISODES`` rows; None where a point's runs lack them or
    an evaluation had one episode (no spread), or the final value is 0."""
    last, final = _last_fifth(part)
    wide = spread[spread["step"].isin(last.index)].pivot_table(index=["step", "run"], columns="metric",
                                                               values="value")  # (step x run, 2)
    points = part[part["step"].isin(last.index)].groupby("step")["run"].nunique()  # seeds per point
    if not final or set(wide.columns) != {EPISODE_SPREAD, EPISODES} or wide.isna().any().any():
        return None
    if (wide[EPISODES] < 2).any() or not wide.groupby("step").size().reindex(points.index).equals(points):
        return None
    variance = (wide[EPISODE_SPREAD] ** 2 / wide[EPISODES]).groupby("step").sum() / points**2  # (k,)
    return expected_range(len(last)) * math.sqrt(float(variance.mean())) / final


def curve_figure(ctx: Context, paper_id: str, metric: str, ylabel: str, heading: str,
                 select: dict[str, Any] | None = None) -> list[Path]:
    """One panel per task (or distractor count), one curve per training condition; ``select`` keeps
    the rows whose columns have the given values (Fig. 10: Dreamer only)."""
    frame = _select(ctx.frame[(ctx.frame["source"] == "train") & (ctx.frame["metric"] == metric)], select)
    key = panel_key(frame)
    panels = list(dict.fromkeys(frame[key].dropna()))
    keys = [k for k in _line_keys(frame) if k != key]  # the panel says it
    conditions = list(dict.fromkeys(tuple(map(str, v)) for v in frame[keys[1:]].itertuples(index=False)))
    fig, axes = panel_grid(len(panels))
    spread = _select(ctx.frame[(ctx.frame["source"] == "train")
                               & ctx.frame["metric"].isin([EPISODE_SPREAD, EPISODES])], select)
    provenance: dict[str, Any] = {"metric": metric, "select": select or {}, "panels": {}, "last_fifth_move": {},
                                  "final_standard_error": {}, "evaluation_noise": {}, "seeds_for_converged_move": {}}
    for ax, panel in zip(axes, panels):
        rows = frame[frame[key] == panel]
        provenance["panels"][str(panel)], moves, errors, noises, seeds = {}, {}, {}, {}, {}
        for values, part in rows.groupby(keys, sort=False, dropna=False):
            label = _line_label(keys, values)
            style = STYLES[conditions.index(tuple(map(str, values[1:]))) % len(STYLES)]
            mean_band(ax, part, label, color=method_colour(values[0]), linestyle=style)
            provenance["panels"][str(panel)][label] = sorted(part["run"].dropna().unique().tolist())
            moves[label], errors[label] = last_fifth_move(part), final_standard_error(part)
            noises[label] = evaluation_noise(part, spread[spread["run"].isin(part["run"])])
            seeds[label] = seeds_for_converged_move(part)
        provenance["last_fifth_move"][str(panel)] = moves
        provenance["final_standard_error"][str(panel)] = errors
        provenance["evaluation_noise"][str(panel)] = noises
        provenance["seeds_for_converged_move"][str(panel)] = seeds
        ax.text(0.98, 0.02, "\n".join(f"{label}: {move:.1%}{' converged' if move < CONVERGED_MOVE else ''}"
                                       f"{_bracket(errors[label], noises[label], seeds[label])}"
                                       for label, move in moves.items()),
                transform=ax.transAxes, ha="right", va="bottom", fontsize=6, color="dimgrey")
        ax.set_title(f"{_panel_title(key, panel, rows)}; {_seeds(rows, keys)}", fontsize=9)
    finish_figure(fig, axes, "env steps", ylabel, f"{heading}: {_contents(frame, key)}")
    caption = ("Bottom right of each panel: how far each mean curve moves over the last fifth of training, as a "
               f"share of its final value (converged: under {CONVERGED_MOVE:.0%}), and in brackets the standard "
               "error over seeds of that final value, the move that the scatter of evaluation episodes alone would "
               "give a flat curve (noise), on the same scale, and about how many seeds a flat curve whose seeds "
               f"scatter over the last fifth as these do would need to move under {CONVERGED_MOVE:.0%}")
    fig.text(0.5, -0.08, textwrap.fill(caption, int(CAPTION_CHARS_PER_INCH * fig.get_figwidth())),
             ha="center", va="top", fontsize=7, color="dimgrey")
    return save_figure(ctx, paper_id, fig, provenance)


def _bracket(error: float | None, noise: float | None, seeds: int | None) -> str:
    parts = []
    if error is not None:
        parts.append(f"s.e. {error:.1%}")
    if noise is not None:
        parts.append(f"noise {noise:.1%}")
    if seeds is not None:
        parts.append(f"seeds for {CONVERGED_MOVE:.0%}: {seeds}")
    return f" ({'; '.join(parts)})" if parts else ""


def _select(frame: pd.DataFrame, select: dict[str, Any] | None) -> pd.DataFrame:
    for column, value in (select or {}).items():
        frame = frame[frame[column] == value]
    return frame


def _has_train(metric: str, select: dict[str, Any] | None = None):
    def check(ctx: Context) -> bool:
        return not _select(ctx.frame[(ctx.frame["source"] == "train") & (ctx.frame["metric"] == metric)], select).empty
    return check


LEARNING = "evaluation return (mean ± std over seeds)"


def _learning_curves(paper_id: str, title: str, heading: str, select: dict[str, Any] | None = None) -> None:
    needs = "eval/return curves in the runs' metrics.jsonl"
    if select:
        needs += f" ({', '.join(f'{k}={v}' for k, v in select.items())})"
    register(paper_id, title, "figure", needs, _has_train("eval/return", select))(
        lambda ctx: curve_figure(ctx, paper_id, "eval/return", LEARNING, heading, select))


_learning_curves("fig6", "Learning curves of TIA, Dreamer and Dreamer-Inverse (ManyWorld; DMC with natural video)",
                 "Learning curves")
_learning_curves("fig9a", "Cheetah Run with 16 background videos", "Learning curves with 16 background videos",
                 {"num_videos": 16})
_learning_curves("fig10", "Dreamer with and without video background on the DMC domains",
                 "Dreamer with and without background", {"method": "dreamer"})
_learning_curves("fig11", "TIA against Dreamer on the DMC domains (natural video)", "TIA against Dreamer",
                 {"background": "video"})


@register("fig8", "Reward dissociation: reward NLL of the task head, the adversary and a mean predictor", "figure",
          "TIA runs' reward_loss / adversary_reward_loss / mean_predictor_loss",
          _has_train("adversary_reward_loss", {"method": "tia"}))
def fig8(ctx: Context) -> list[Path]:
    frame = ctx.frame[(ctx.frame["source"] == "train") & (ctx.frame["method"] == "tia")]
    metrics = {"reward_loss": "task model", "adversary_reward_loss": "distractor model (adversary)",
               "mean_predictor_loss": "mean predictor"}
    frame = frame[frame["metric"].isin(metrics)].copy()
    frame["metric"] = frame["metric"].map(metrics)
    key = panel_key(frame)
    panels = list(dict.fromkeys(frame[key].dropna()))
    fig, axes = panel_grid(len(panels))
    provenance: dict[str, Any] = {"panels": {}}
    for ax, panel in zip(axes, panels):
        rows = frame[frame[key] == panel]
        for name, part in rows.groupby("metric", sort=False):
            mean_band(ax, part, name)
        ax.axhline(HALF_LOG_2PI, color="grey", linestyle=":", linewidth=1, label=f"lower bound {HALF_LOG_2PI:.3f}")
        ax.set_title(f"{_panel_title(key, panel, rows)}; {_seeds(rows, ['metric'])}", fontsize=9)
        provenance["panels"][str(panel)] = sorted(rows["run"].dropna().unique().tolist())
    finish_figure(fig, axes, "env steps", "reward NLL, -ln p(r)",
                  f"Reward dissociation during learning (TIA, mean ± std over seeds): {_contents(frame, key)}")
    return save_figure(ctx, "fig8", fig, provenance)


def _has_finals(column: str | None = None):
    def check(ctx: Context) -> bool:
        finals = first_evaluation_returns(ctx)
        return not finals.empty and (column is None or finals[column].nunique() > 1)
    return check


def final_returns_against(ctx: Context, paper_id: str, x: str, title: str, xlabel: str) -> list[Path]:
    finals = first_evaluation_returns(ctx)
    backgrounds = finals["background"].astype(object).fillna("-")  # missing (float NaN) on ManyWorld
    groups = list(dict.fromkeys(backgrounds))
    fig, axes = panel_grid(len(groups))
    provenance: dict[str, Any] = {}
    for ax, group in zip(axes, groups):
        part = finals[backgrounds == group]
        for method, rows in part.groupby("method", sort=False):
            stats = rows.groupby(x)["value"].agg(["mean", "std"]).reset_index()
            ax.errorbar(stats[x].astype(str), stats["mean"], yerr=stats["std"].fillna(0), marker="o", capsize=3,
                        label=policy_label(method), color=method_colour(method))
            provenance[f"{group}/{method}"] = rows["run"].tolist()
        background = f"background: {group}; " if group != "-" else ""
        ax.set_title(f"{background}{_seeds(part, ['method', x])}", fontsize=9)
    finish_figure(fig, axes, xlabel, "final return (mean ± std over seeds)", title)
    return save_figure(ctx, paper_id, fig, provenance)


for _id in ("fig1", "fig9c"):
    register(_id, "Final return against model size (width multiplier), clean vs video background", "figure",
             "final evaluations of runs at several model.width values", _has_finals("width"))(
        lambda ctx, _id=_id: final_returns_against(ctx, _id, "width", "Model capacity", "model width multiplier"))


#: Line styles of Fig. 7's published baselines, in the order results/paper_reference.yaml lists them.
BASELINE_STYLES = ("--", ":", "-.")


@register("fig7", "Final returns per game (Atari in the paper), beside published baselines", "figure",
          "final evaluations on several tasks", _has_finals("task"))
def fig7(ctx: Context) -> list[Path]:
    """One panel per game (scores differ by orders of magnitude between games): a bar per method
    (mean and std over seeds, each seed a dot) and a line per baseline the paper draws beside its
    bars, from ``fig7.baselines`` of the reference file, where it has one for the game."""
    finals = first_evaluation_returns(ctx).assign(policy=lambda f: f["method"].map(policy_label))
    games = list(dict.fromkeys(finals["task"]))
    order = list(dict.fromkeys(finals["policy"]))
    palette = {policy_label(m): method_colour(m) for m in dict.fromkeys(finals["method"])}
    baselines = (ctx.reference("fig7") or {}).get("baselines", [])
    sns = seaborn()
    fig, axes = panel_grid(len(games))
    provenance: dict[str, Any] = {"runs": {}, "baselines": {}}
    for ax, game in zip(axes, games):
        rows = finals[finals["task"] == game]
        sns.barplot(data=rows, x="policy", y="value", hue="policy", order=order, palette=palette, errorbar="sd",
                    capsize=0.1, legend=False, ax=ax)
        sns.stripplot(data=rows, x="policy", y="value", order=order, color="black", size=3, jitter=False, ax=ax)
        drawn = {b["label"]: b["scores"][game] for b in baselines if game in b["scores"]}
        for style, (label, score) in zip(BASELINE_STYLES, drawn.items()):
            ax.axhline(score, color="grey", linestyle=style, linewidth=1, label=label)
        ax.set_title(f"{game}; {_seeds(rows, ['method'])}", fontsize=9)
        provenance["baselines"][game] = drawn
        for method, part in rows.groupby("method", sort=False):
            provenance["runs"][f"{game}/{method}"] = part["run"].tolist()
    finish_figure(fig, axes, "", "final return (mean ± std over seeds)", "Final return per game")
    return save_figure(ctx, "fig7", fig, provenance)


@register("fig9b", "Final returns against the number of background videos (box plot)", "figure",
          "final evaluations of runs with several env.num_videos values", _has_finals("num_videos"))
def fig9b(ctx: Context) -> list[Path]:
    finals = first_evaluation_returns(ctx).sort_values(["method", "num_videos"], kind="stable")
    fig, ax = pyplot().subplots(figsize=(5, 3.2))
    labels, data = [], []
    for (method, videos), rows in finals.groupby(["method", "num_videos"], sort=False):
        labels.append(f"{policy_label(method)}\n{videos:.0f} videos")
        data.append(rows["value"].tolist())
    ax.boxplot(data)
    ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=7)
    ax.set_ylabel("final return")
    fig.tight_layout()
    return save_figure(ctx, "fig9b", fig, {"cells": dict(zip(labels, data))})


@claim("fig10", "Dreamer returns less when the natural-video background is added (in-domain, per task).")
def dreamer_loses_return_under_video(ctx: Context) -> list[Finding]:
    tasks = dict.fromkeys(run.labels["task"] for run in ctx.experiment.runs if run.labels["method"] == "dreamer")
    return [compare(ctx, str(task), None, {"task": task, "method": "dreamer", "background": "none"},
                    {"task": task, "method": "dreamer", "background": "video"}, "table3") for task in tasks]


@claim("fig11", "On natural-video backgrounds TIA returns more than Dreamer (in-domain, per task).")
def tia_beats_dreamer_under_video(ctx: Context) -> list[Finding]:
    findings = []
    for task in dict.fromkeys(run.labels["task"] for run in ctx.experiment.runs if run.labels["method"] == "tia"):
        finding = compare(ctx, str(task), None, {"task": task, "method": "tia", "background": "video"},
                          {"task": task, "method": "dreamer", "background": "video"})
        test = paper_cell(ctx, "text_ttest", task=task)
        findings.append(dataclasses.replace(finding, paper=f"t={test['t']}, p={test['p']}" if test else ""))
    return findings


@claim("fig1", "Dreamer's return grows with model size under the natural-video background, and not without it.")
def return_grows_with_size_only_under_video(ctx: Context) -> list[Finding]:
    """A least-squares line of final return on log2(width) per background: under video its slope must
    be positive at ALPHA, without background it must not be."""
    from scipy import stats as scipy_stats

    findings = []
    for background, grows in (("video", True), ("none", False)):
        rows = first_evaluation_returns(ctx)
        rows = rows[(rows["method"] == "dreamer") & matches(rows["background"], background)]
        counts = rows.groupby("width").size()
        scope = f"background {background}: return {'grows' if grows else 'does not grow'} with width"
        if len(counts) < 3 or counts.min() < MIN_RUNS:
            findings.append(Finding(scope, f"{len(counts)} widths, {counts.min() if len(counts) else 0} runs at the "
                                           f"least (needs 3 widths, {MIN_RUNS} runs each)", "", NO_DATA))
            continue
        fit = scipy_stats.linregress(np.log2(rows["width"].astype(float)), rows["value"].astype(float))
        significant = fit.slope > 0 and fit.pvalue < ALPHA
        ours = (f"{fit.slope:+.1f} return per doubling of width (p={fit.pvalue:.3f}); means "
                + ", ".join(f"{w:g}x {v:.1f}" for w, v in rows.groupby("width")["value"].mean().items()))
        findings.append(Finding(scope, ours, "", HOLDS if significant == grows else FAILS))
    return findings


#: How much of the task head's gain over the mean predictor the adversary may recover for the
#: distractor's features to count as reward-independent (Fig. 8).
ADVERSARY_SHARE = 0.25


@claim("fig8", "The adversary's reward NLL stays at the mean predictor's while the task model's falls below it.")
def adversary_stays_at_the_mean_predictor(ctx: Context) -> list[Finding]:
    """Over the last fifth of training: the task head beats the mean predictor, and the adversary
    recovers at most ADVERSARY_SHARE of that gain."""
    frame = ctx.frame[(ctx.frame["source"] == "train") & (ctx.frame["method"] == "tia")]
    metrics = ("reward_loss", "adversary_reward_loss", "mean_predictor_loss")
    frame = frame[frame["metric"].isin(metrics)]
    key = panel_key(frame) if not frame.empty else "task"
    findings = []
    for panel in dict.fromkeys(frame[key].dropna()):
        rows = frame[frame[key] == panel]
        rows = rows[rows["step"] >= 0.8 * rows["step"].max()]
        scope = _panel_title(key, panel, rows)
        means = rows.groupby("metric")["value"].mean()
        if rows["run"].nunique() < MIN_RUNS or len(means) < len(metrics):
            findings.append(Finding(scope, f"{rows['run'].nunique()} runs (needs {MIN_RUNS})", "", NO_DATA))
            continue
        task, adversary, mean = (means[m] for m in metrics)
        task_gain, adversary_gain = mean - task, mean - adversary
        ours = (f"last fifth of training: task head {task:.3f}, adversary {adversary:.3f}, mean predictor "
                f"{mean:.3f} (n={rows['run'].nunique()})")
        holds = task_gain > 0 and adversary_gain <= ADVERSARY_SHARE * task_gain
        findings.append(Finding(scope, ours, "", HOLDS if holds else FAILS))
    return findings
