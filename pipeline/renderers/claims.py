"""The paper's claims that our data can test, as checks computed from an output's aggregates.

A claim is declared next to the renderer of the output it reads (``@claim("table4", ...)``); its
check returns one :class:`Finding` per scope it tests (a task, an evaluation), each with our
evidence in numbers, the paper's beside it, and a verdict that the numbers decide: a comparison
holds when Welch's t-test finds the difference in the claimed direction at ``ALPHA``, and has not
enough data with fewer than ``MIN_RUNS`` runs on either side. A verdict is never typed in.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any, Callable, Sequence

from tia.config import is_number
from tia.returns import mean_std

from pipeline.aggregate import final_returns
from pipeline.renderers.common import first_evaluation_returns
from pipeline.stats import welch_t_test

if TYPE_CHECKING:
    import pandas as pd

    from pipeline.renderers import Context

HOLDS, FAILS, NO_DATA = "holds", "does not hold", "not enough data"
ALPHA = 0.05  # two-sided significance of every comparison
MIN_RUNS = 2  # per side of a comparison: Welch's test needs two


@dataclasses.dataclass(frozen=True)
class Finding:
    scope: str  # what part of the output it tests ("cheetah_run", "transfer"); "" for the whole
    ours: str  # our evidence, in numbers
    paper: str  # the paper's evidence for the same scope ("" where the paper gives none)
    verdict: str  # HOLDS | FAILS | NO_DATA


@dataclasses.dataclass(frozen=True)
class Claim:
    output: str  # paper id of the output whose aggregates it reads
    text: str  # the paper's claim, in one sentence
    check: Callable[[Context], list[Finding]]


CLAIMS: list[Claim] = []


def claim(output: str, text: str):
    """Register ``check(ctx) -> [Finding]`` as the test of a claim on ``output``'s data."""
    def wrap(check: Callable[[Context], list[Finding]]):
        CLAIMS.append(Claim(output, text, check))
        return check
    return wrap


def _mean_std(mean: float, std: float) -> str:
    return f"{mean:.1f} ± {std:.1f}"


def _summary(values: Sequence[float]) -> str:
    return f"{_mean_std(*mean_std(list(values)))} (n={len(values)})"


def greater(higher: Sequence[float], lower: Sequence[float], scope: str, paper: str = "") -> Finding:
    """Whether the runs of ``higher`` return more than those of ``lower`` (Welch, two-sided)."""
    higher, lower = [float(v) for v in higher], [float(v) for v in lower]
    if min(len(higher), len(lower)) < MIN_RUNS:
        return Finding(scope, f"{len(higher)} vs {len(lower)} runs (needs {MIN_RUNS} each)", paper, NO_DATA)
    t, p, _ = welch_t_test(higher, lower)
    ours = f"{_summary(higher)} vs {_summary(lower)}; t={t:.2f}, p={p:.3f}"
    return Finding(scope, ours, paper, HOLDS if t > 0 and p < ALPHA else FAILS)


def matches(column: pd.Series, value: Any) -> pd.Series:
    """Rows whose label equals ``value`` (numbers compare as numbers: the long table reads 2 as 2.0)."""
    import pandas as pd

    if is_number(value):
        return pd.to_numeric(column, errors="coerce") == value
    return column.astype(str) == str(value)


def finals(ctx: Context, eval_name: str | None = None, **labels: Any) -> list[float]:
    """Final returns of the runs trained as ``labels`` on one evaluation (default: the first, in-domain)."""
    if eval_name is None:
        rows = first_evaluation_returns(ctx)
    else:
        rows = final_returns(ctx.frame)
        rows = rows[rows["eval"] == eval_name]
    for column, value in labels.items():
        rows = rows[matches(rows[column], value)]
    return rows["value"].tolist()


def paper_cell(ctx: Context, paper_id: str, **labels: Any) -> dict[str, Any] | None:
    """The first cell of the paper's output ``paper_id`` (results/paper_reference.yaml) with these labels."""
    cells = (ctx.reference(paper_id) or {}).get("cells", [])
    return next((c for c in cells if all(c.get(k) == v for k, v in labels.items())), None)


def compare(ctx: Context, scope: str, eval_name: str | None, higher: dict[str, Any], lower: dict[str, Any],
            paper_id: str | None = None) -> Finding:
    """Whether the runs trained as ``higher`` return more than those trained as ``lower`` on one
    evaluation, beside the same two cells of the paper's table ``paper_id``."""
    cells = [paper_cell(ctx, paper_id, **labels, eval=eval_name or "in_domain") for labels in (higher, lower)] \
        if paper_id else []
    paper = " vs ".join(_mean_std(c["mean"], c["std"]) for c in cells) if cells and all(cells) else ""
    return greater(finals(ctx, eval_name, **higher), finals(ctx, eval_name, **lower), scope, paper)
