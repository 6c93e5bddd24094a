"""Figures drawn from curves and final returns: learning curves (Figs. 6, 9a, 10, 11), reward
dissociation (Fig. 8), model capacity (Figs. 1 and 9c), final returns per task (Fig. 7) and per
number of videos (Fig. 9b)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from tia.models import HALF_LOG_2PI

from pipeline.renderers import Context, register
from pipeline.renderers.common import (first_evaluation_returns, mean_band, method_colour, panel_key, policy_label,
                                       pyplot, save_figure)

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


def _panel_title(key: str, value: Any, rows: pd.DataFrame) -> str:
    if key == "distractors":
        return f"ManyWorld, {int(value)} distractor{'s' if int(value) != 1 else ''}"
    backgrounds = ", ".join(sorted(rows["background"].dropna().astype(str).unique()))
    return f"{str(value).replace('_', ' ').title()} ({backgrounds})"


#: Training-condition columns that may tell two curves of one method apart, and how a legend says them.
CONDITIONS = {"background": "{}", "num_videos": "{:.0f} videos", "distractors": "{:.0f} distractors",
              "lambda_radv": "λRadv {:g}", "lambda_os": "λOs {:g}", "width": "width {:g}"}


def _line_keys(rows: pd.DataFrame) -> list[str]:
    """method, plus every condition column that varies within one method's rows: two conditions of
    one method (Dreamer with and without background) are two curves, never one pooled curve."""
    varying = [c for c in CONDITIONS if (rows.groupby("method")[c].nunique(dropna=False) > 1).any()]
    return ["method", *varying]


def _line_label(keys: list[str], values: tuple) -> str:
    import pandas as pd

    method, *conditions = values
    extra = [CONDITIONS[k].format(v) for k, v in zip(keys[1:], conditions) if not pd.isna(v)]
    return policy_label(method) + (f" ({', '.join(extra)})" if extra else "")


def curve_figure(ctx: Context, paper_id: str, metric: str, ylabel: str, title: str,
                 select: dict[str, Any] | None = None) -> list[Path]:
    """One panel per task (or distractor count), one curve per training condition; ``select`` keeps
    the rows whose columns have the given values (Fig. 10: Dreamer only)."""
    frame = _select(ctx.frame[(ctx.frame["source"] == "train") & (ctx.frame["metric"] == metric)], select)
    key = panel_key(frame)
    panels = list(dict.fromkeys(frame[key].dropna()))
    fig, axes = panel_grid(len(panels))
    provenance: dict[str, Any] = {"metric": metric, "select": select or {}, "panels": {}}
    for ax, panel in zip(axes, panels):
        rows = frame[frame[key] == panel]
        provenance["panels"][str(panel)] = {}
        keys = _line_keys(rows)
        for values, part in rows.groupby(keys, sort=False, dropna=False):
            colour = method_colour(values[0]) if len(keys) == 1 else None
            label = _line_label(keys, values)
            mean_band(ax, part, f"{label} (n={part['run'].nunique()})", color=colour)
            provenance["panels"][str(panel)][label] = sorted(part["run"].dropna().unique().tolist())
        ax.set_title(_panel_title(key, panel, rows))
        ax.set_xlabel("env steps")
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(ctx, paper_id, fig, provenance)


def _select(frame: pd.DataFrame, select: dict[str, Any] | None) -> pd.DataFrame:
    for column, value in (select or {}).items():
        frame = frame[frame[column] == value]
    return frame


def _has_train(metric: str, select: dict[str, Any] | None = None):
    def check(ctx: Context) -> bool:
        return not _select(ctx.frame[(ctx.frame["source"] == "train") & (ctx.frame["metric"] == metric)], select).empty
    return check


LEARNING = "evaluation return (mean ± std over seeds)"


def _learning_curves(paper_id: str, title: str, select: dict[str, Any] | None = None) -> None:
    needs = "eval/return curves in the runs' metrics.jsonl"
    if select:
        needs += f" ({', '.join(f'{k}={v}' for k, v in select.items())})"
    register(paper_id, title, "figure", needs, _has_train("eval/return", select))(
        lambda ctx: curve_figure(ctx, paper_id, "eval/return", LEARNING, title, select))


_learning_curves("fig6", "Learning curves (ManyWorld; DMC with natural video)")
_learning_curves("fig9a", "Cheetah Run with 16 background videos", {"num_videos": 16})
_learning_curves("fig10", "Dreamer with and without video background on the DMC domains", {"method": "dreamer"})
_learning_curves("fig11", "TIA against Dreamer on the DMC domains (natural video)", {"background": "video"})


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
        ax.set_title(_panel_title(key, panel, rows))
        ax.set_xlabel("env steps")
        ax.set_ylabel("reward NLL, -ln p(r)")
        ax.legend(fontsize=7)
        provenance["panels"][str(panel)] = sorted(rows["run"].dropna().unique().tolist())
    fig.suptitle("Reward dissociation during learning (TIA)", fontsize=10)
    fig.tight_layout()
    return save_figure(ctx, "fig8", fig, provenance)


def _has_finals(column: str | None = None):
    def check(ctx: Context) -> bool:
        finals = first_evaluation_returns(ctx)
        return not finals.empty and (column is None or finals[column].nunique() > 1)
    return check


def final_bars(ctx: Context, paper_id: str, x: str, title: str, xlabel: str) -> list[Path]:
    finals = first_evaluation_returns(ctx)
    groups = list(dict.fromkeys(finals["background"].fillna("-")))
    fig, axes = pyplot().subplots(1, len(groups), figsize=(4.5 * len(groups), 3.2), squeeze=False)
    provenance: dict[str, Any] = {}
    for ax, group in zip(axes[0], groups):
        part = finals[finals["background"].fillna("-") == group]
        for method, rows in part.groupby("method", sort=False):
            stats = rows.groupby(x)["value"].agg(["mean", "std"]).reset_index()
            ax.errorbar(stats[x].astype(str), stats["mean"], yerr=stats["std"].fillna(0), marker="o", capsize=3,
                        label=policy_label(method), color=method_colour(method))
            provenance[f"{group}/{method}"] = rows["run"].tolist()
        ax.set_title(f"background: {group}")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("final return")
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(ctx, paper_id, fig, provenance)


for _id in ("fig1", "fig9c"):
    register(_id, "Final return against model size (width multiplier), clean vs video background", "figure",
             "final evaluations of runs at several model.width values", _has_finals("width"))(
        lambda ctx, _id=_id: final_bars(ctx, _id, "width", "Model capacity", "model width multiplier"))


@register("fig7", "Final returns per task (Atari games in the paper)", "figure",
          "final evaluations on several tasks", _has_finals("task"))
def fig7(ctx: Context) -> list[Path]:
    return final_bars(ctx, "fig7", "task", "Final return per task", "task")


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
