"""The reproduction report: ``paper_figs/README.md``, the page a reader opens without running anything.

It is rebuilt by ``python -m pipeline figures`` (no argument) from what that command rendered:

- the claims table: every claim of :mod:`pipeline.renderers.claims` checked on the aggregates of
  each experiment that has data for its output, with the paper's evidence beside ours;
- one section per paper output, in the paper's order: the paper's statement or numbers, then per
  experiment that lists the output either our table or figure with the budget, runs n/N, seeds and
  commit that produced it, or the command that produces it and what it costs.

Nothing in it depends on the machine or the time it was built on: the same aggregates give the
same bytes.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path
from typing import Any

from tia.rundir import atomic_write_text

from pipeline.experiments import Experiment, ExperimentError, load, read_spec
from pipeline.store import Store

REPORT = "README.md"
#: The cheaper budgets whose costs the report names beside the experiment's own: cpu where the
#: experiment declares what it changes there (``budgets: {cpu: ...}``), smoke wherever it loads.
VARIANTS = ("cpu", "smoke")


@dataclasses.dataclass
class Rendered:
    """What ``pipeline figures`` made of one experiment."""

    experiment: Experiment
    files: list[Path]  # every file it wrote (or found up to date)
    superseded: str | None = None  # why its stored results were not drawn (pipeline.aggregate.superseded)

    def has(self, paper_id: str) -> bool:
        return any(path.stem == paper_id for path in self.files)


def _cost(experiment: Experiment) -> str:
    steps = sum(run.config.budget.steps for run in experiment.runs)
    count = len(experiment.runs)
    return f"{count} run{'s' if count != 1 else ''}, {steps:,} env steps"


@functools.lru_cache(maxsize=None)
def _variant_cost(name: str, budget: str) -> str | None:
    """An experiment's cost at one of :data:`VARIANTS` (loaded once, however many outputs list it)."""
    if budget == "cpu" and "cpu" not in (read_spec(name).get("budgets") or {}):
        return None
    try:
        return _cost(load(name, [f"budget={budget}"]))
    except ExperimentError:
        return None  # an experiment whose cells that schedule cannot hold: its own cost is enough


def _command(experiment: Experiment) -> str:
    """The command that produces an experiment's outputs, with its cost at its budget and the cheaper ones."""
    costs = [_cost(experiment)]
    for budget in VARIANTS:
        cost = _variant_cost(experiment.name, budget) if budget != experiment.budget else None
        costs += [f"`budget={budget}`: {cost}"] if cost else []
    return f"`{experiment.command}` ({'; '.join(costs)})"


def _provenance(experiment: Experiment, store: Store) -> str:
    """What produced an output, with the finished runs n/N (from sources.json)."""
    from pipeline.aggregate import read_sources
    from pipeline.renderers.common import origin

    sources = read_sources(experiment, store)
    if not experiment.runs:
        return origin(experiment, sources)
    return f"{origin(experiment, sources)}, {len(sources.get('runs', {}))}/{len(experiment.runs)} runs"


def _claims_table(rendered: list[Rendered], store: Store) -> list[str]:
    from pipeline.renderers import Context
    from pipeline.renderers.claims import CLAIMS, NO_DATA, Finding

    contexts: dict[str, Context] = {}  # each experiment's aggregates, read once for all its claims
    lines = ["| claim | output | experiment | scope | ours | paper | verdict |", "|---|---|---|---|---|---|---|"]
    for claim in CLAIMS:
        first = len(lines)  # the claim's text on its first row only
        listing = [r for r in rendered if claim.output in r.experiment.outputs]
        with_data = [r for r in listing if r.has(claim.output)]
        for item in with_data:
            experiment = item.experiment
            if experiment.output_name not in contexts:
                contexts[experiment.output_name] = Context.of(experiment, store)
            ctx = contexts[experiment.output_name]
            findings = claim.check(ctx) or [Finding("", "no run in a condition this claim compares", "", NO_DATA)]
            for finding in findings:
                lines.append(f"| {claim.text if len(lines) == first else ''} | {claim.output} | "
                             f"`{experiment.output_name}` | {finding.scope or '-'} | {finding.ours} | "
                             f"{finding.paper or '-'} | **{finding.verdict}** |")
        if not with_data:
            where = ", ".join(f"`{r.experiment.command}`" for r in listing) or "no experiment lists this output"
            lines.append(f"| {claim.text} | {claim.output} | - | - | no data: run {where} | - | **{NO_DATA}** |")
    return lines


def heading(paper_id: str) -> str:
    """How the report names an output: Fig. 6, Table 4, Text."""
    if paper_id.startswith("text_"):
        return "Text"
    return paper_id.replace("fig", "Fig. ").replace("table", "Table ")


def _section(paper_id: str, rendered: list[Rendered], store: Store) -> list[str]:
    from pipeline.renderers import RENDERERS, paper_reference

    renderer = RENDERERS[paper_id]
    lines = [f"## {heading(paper_id)}: {renderer.title}", ""]
    reference: dict[str, Any] = paper_reference(paper_id) or {}
    if reference.get("shows"):
        lines += [f"*The paper* ({reference['source']}): {reference['shows']}", ""]
    elif reference.get("source"):
        lines += [f"*The paper* ({reference['source']}): its numbers stand beside ours, marked [paper] or in the "
                  "'paper' column.", ""]
    listing = [r for r in rendered if paper_id in r.experiment.outputs]
    for item in [r for r in listing if r.has(paper_id)]:
        experiment = item.experiment
        lines += [f"**Ours**: {_provenance(experiment, store)}.", ""]
        if renderer.kind == "table":
            lines += [(store.figure_dir(experiment.output_name) / f"{paper_id}.md").read_text().rstrip(), ""]
        else:
            lines += [f"![{heading(paper_id)}, {experiment.output_name}]({experiment.output_name}/{paper_id}.png)", ""]
    missing = [r for r in listing if not r.has(paper_id)]
    if missing:
        lines += ["Not yet run:" if len(missing) < len(listing) else "**Ours**: no data yet; not yet run:", ""]
        lines += [f"- `{r.experiment.output_name}`, budget `{r.experiment.budget}`: {_command(r.experiment)}"
                  + (f"; its stored results are {r.superseded}: kept, not shown" if r.superseded else "")
                  for r in missing] + [""]
    if not listing:
        lines += ["**Ours**: no experiment produces it yet.", ""]
    return lines


def write(rendered: list[Rendered], store: Store) -> Path:
    """Write ``<figures>/README.md`` from what was rendered; returns its path."""
    from pipeline.renderers import PAPER_ORDER

    lines = ["# Reproduction report", "",
             "Every output of \"Learning Task Informed Abstractions\" (Fu et al., ICML 2021, arXiv 2106.15612) that "
             "this project reproduces, built by `python -m pipeline figures` from the aggregates in `results/`. "
             "Each number comes from a run this project made; the paper's own numbers come from "
             "`results/paper_reference.yaml` and stand beside ours, never instead. The whole paper is "
             "`python -m pipeline run paper` (`paper_dmc`, `paper_manyworld`, `paper_atari`).", "",
             "## Claims", "",
             "Each claim is a check computed from our aggregates: a comparison holds when Welch's two-sided t-test "
             "finds the claimed difference at p < 0.05 (needs 2 runs a side); otherwise it does not hold, or has "
             "not enough data. The scope is the task, distractor count or evaluation it tests.", "",
             *_claims_table(rendered, store), ""]
    for paper_id in PAPER_ORDER:
        lines += _section(paper_id, rendered, store)
    path = store.figures / REPORT
    atomic_write_text(path, "\n".join(lines).rstrip() + "\n")
    return path
