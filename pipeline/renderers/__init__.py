"""Renderers: one per table or figure of the paper, keyed by its paper id, fed from aggregates only.

Tables are written as Markdown and LaTeX (booktabs), figures as PNG and PDF, into
``paper_figs/<experiment>/<id>.*``, each with a ``<id>.json`` sidecar naming the runs and
evaluations behind every number. Where the paper gives numbers (``results/paper_reference.yaml``),
a table shows them beside ours.

Claims (:mod:`pipeline.renderers.claims`) are the paper's statements that our data can test, each
declared next to the output whose data it reads and computed from that output's aggregates; the
reproduction report (:mod:`pipeline.report`) shows every output and every claim's verdict.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import yaml

from pipeline.experiments import Experiment
from pipeline.store import PAPER_REFERENCE, Store

if TYPE_CHECKING:
    import pandas as pd


@dataclasses.dataclass
class Context:
    experiment: Experiment
    frame: pd.DataFrame
    store: Store
    sources: dict[str, Any]

    @property
    def out_dir(self) -> Path:
        path = self.store.figure_dir(self.experiment.output_name)
        path.mkdir(parents=True, exist_ok=True)
        return path

    @classmethod
    def of(cls, experiment: Experiment, store: Store) -> Context:
        """An experiment's aggregates as they stand in the results folder."""
        from pipeline import aggregate

        return cls(experiment, aggregate.read(experiment, store), store, aggregate.read_sources(experiment, store))

    def reference(self, paper_id: str) -> dict[str, Any] | None:
        return paper_reference(paper_id)


def paper_reference(paper_id: str) -> dict[str, Any] | None:
    """The paper's own numbers (or, for a figure, what it shows) for one output: its entry in
    results/paper_reference.yaml of the checkout."""
    return yaml.safe_load(PAPER_REFERENCE.read_text()).get(paper_id)


@dataclasses.dataclass
class Renderer:
    paper_id: str
    title: str
    kind: str  # table | figure
    needs: str  # what data it is drawn from (printed when missing)
    render: Callable[[Context], list[Path]]
    has_data: Callable[[Context], bool]
    from_configs: bool = False  # drawn from configs/, needs no runs (Table 2)


RENDERERS: dict[str, Renderer] = {}
#: The paper's outputs in the order the reproduction report shows them: figures, tables, text.
PAPER_ORDER = ("fig1", "fig4", "fig5", "fig6", "fig7", "fig8", "fig9a", "fig9b", "fig9c", "fig10", "fig11", "fig12",
               "table2", "table3", "table4", "text_ttest", "text_pixel_share")


def register(paper_id: str, title: str, kind: str, needs: str, has_data: Callable[[Context], bool],
             from_configs: bool = False):
    def wrap(render: Callable[[Context], list[Path]]):
        RENDERERS[paper_id] = Renderer(paper_id, title, kind, needs, render, has_data, from_configs)
        return render
    return wrap


# Registration (of renderers and their claims) happens on import of the renderer modules.
from pipeline.renderers import curves, media, tables  # noqa: E402,F401
