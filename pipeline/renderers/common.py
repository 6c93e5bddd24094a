"""What the renderers share: names and colours of methods, the long table's final returns, the
panel rule of curve figures, the mean-and-band curve, what produced an output, and how a figure is
saved."""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tia.config import METHODS
from tia.envs.policies import SCRIPTED_POLICIES
from tia.rundir import atomic_write_bytes, atomic_write_json

from pipeline.aggregate import final_returns
from pipeline.renderers import Context

if TYPE_CHECKING:
    import pandas as pd

    from pipeline.experiments import Experiment


def policy_label(name: str) -> str:
    """A method's or a scripted reference policy's name in tables and figures, as its registry says."""
    if name in METHODS:
        return METHODS[name].label
    return SCRIPTED_POLICIES[name].label if name in SCRIPTED_POLICIES else name


def method_colour(name: str) -> str | None:
    """A method's colour in figures (None: matplotlib's next colour)."""
    return METHODS[name].colour if name in METHODS else None


def pyplot():
    """matplotlib.pyplot on the file-only Agg backend, imported when a figure is drawn (importing it
    costs most of a second, which commands that draw nothing should not pay)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def origin(experiment: Experiment, sources: dict[str, Any]) -> str:
    """Which experiment, budget, seeds and commit produced an output (the commits that trained its runs,
    each with the methods it trained when there are several: after one method's learner version
    moved, only its runs were trained again)."""
    if not experiment.runs:
        return "drawn from configs/ and the envs, no runs"
    methods = {run.key: run.config.method.name for run in experiment.runs}
    trained: dict[str, set[str]] = {}
    for key, run in sources.get("runs", {}).items():
        trained.setdefault((run.get("git_commit") or "unknown")[:7], set()).add(methods.get(key, "?"))
    commits = sorted(trained) if len(trained) < 2 else [
        f"{commit} ({', '.join(sorted(policy_label(m) for m in trained[commit]))})" for commit in sorted(trained)]
    # A budget's width scale shrinks every model, the widths a figure's axis names included.
    scales = "".join(f"model widths x{scale:g}, " for scale in
                     sorted({run.config.model.width_scale for run in experiment.runs} - {1.0}))
    # The same run key computes other numbers on another kind of CPU, so the machines are part of
    # where a number came from (runs made before they were recorded name none).
    recorded = [run["machines"] for run in sources.get("runs", {}).values() if run.get("machines")]
    machines = sorted(set().union(*recorded))
    unrecorded = len(sources.get("runs", {})) - len(recorded)
    not_recorded = f" (not recorded for {unrecorded} run{'s' * (unrecorded != 1)})" if unrecorded else ""
    trained_on = f", trained on {', '.join(machines)}{not_recorded}" if machines else ""
    return (f"experiment {experiment.output_name}, budget {experiment.budget}, seeds "
            f"{', '.join(map(str, experiment.seeds))}, {scales}commit {', '.join(commits) or '-'}{trained_on}")


def save_figure(ctx: Context, paper_id: str, figure, provenance: dict[str, Any]) -> list[Path]:
    # Above the title (which hangs from just below the top edge): what produced the figure.
    figure.text(0.0, 1.0, f"ours: {origin(ctx.experiment, ctx.sources)}", fontsize=6, color="grey",
                ha="left", va="bottom")
    out = ctx.out_dir
    paths = []
    for suffix in ("png", "pdf"):
        buffer = io.BytesIO()
        # No creation date in the PDF: the same data renders to the same bytes.
        metadata = {"CreationDate": None} if suffix == "pdf" else {}
        figure.savefig(buffer, format=suffix, dpi=150, bbox_inches="tight", metadata=metadata)
        atomic_write_bytes(out / f"{paper_id}.{suffix}", buffer.getvalue())
        paths.append(out / f"{paper_id}.{suffix}")
    pyplot().close(figure)
    atomic_write_json(out / f"{paper_id}.json", provenance)
    return paths + [out / f"{paper_id}.json"]


def panel_key(frame: pd.DataFrame) -> str:
    """What tells the panels (and t-test rows) apart: the DMC task, else the distractor count."""
    return "task" if frame["task"].notna().any() else "distractors"


def first_evaluation(ctx: Context) -> str:
    """The name of the experiment's first evaluation (in-domain)."""
    return ctx.experiment.evaluations[0].name if ctx.experiment.evaluations else "in_domain"


def first_evaluation_returns(ctx: Context) -> pd.DataFrame:
    """The runs' final returns on the experiment's first evaluation (in-domain)."""
    finals = final_returns(ctx.frame)
    return finals[finals["eval"] == first_evaluation(ctx)]


def seaborn():
    """seaborn on matplotlib's file-only Agg backend, imported when a figure is drawn."""
    pyplot()
    import seaborn as sns

    return sns


def mean_band(ax, rows: pd.DataFrame, label: str, **style: Any) -> None:
    """The mean over runs per step as a line, one (sample) std either side as a band (seaborn)."""
    seaborn().lineplot(data=rows, x="step", y="value", estimator="mean", errorbar="sd", ax=ax, label=label, **style)
