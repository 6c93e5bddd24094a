"""What ``pipeline run`` shows while it works, and its estimate of the time left.

On a terminal: one bar redrawn in place with the stages done, the ETA and every running stage with
its own progress. In a log (stderr not a terminal): a line when a stage starts and when it ends,
and every few minutes a line naming the running stages.

The ETA counts every stage still to run, not only the running ones. Each stage gets a predicted
duration: a training run from the wall time of runs of the same cell (finished, or extrapolated
from a running one's share of its planned updates), else scaled by planned updates from any run
measured so far; an evaluation from the measured seconds per env step of evaluations of its kind.
The time left is the larger of the longest remaining stage and the remaining work spread over the
executor's parallel jobs. Until a first measurement exists it says so instead of guessing.
"""

from __future__ import annotations

import json
import shutil
import sys
import time
from dataclasses import dataclass, field
from typing import TextIO

from tia.config import identity, planned_updates
from tia.rundir import DONE, read_metrics

from pipeline.dag import Node
from pipeline.jobs import TRAIN
from pipeline.store import Lock, Store

HEARTBEAT_S = 300.0  # in a log, a line naming the running stages this often
REDRAW_S = 1.0  # on a terminal, the bar is redrawn at most this often
BAR_WIDTH = 16
#: Evaluation cost before any evaluation was timed: a worker's start-up plus seconds per env step.
FIRST_GUESS_EVAL_S = 5.0
FIRST_GUESS_EVAL_S_PER_STEP = 1e-3


def _minutes(seconds: float) -> str:
    return f"{seconds / 60:.1f} min"


@dataclass
class _TrainShape:
    cell: str  # the run's config without its seed: runs of one cell cost the same
    planned_updates: int
    steps: int


def _train_shape(node: Node) -> _TrainShape:
    config = node.payload.config
    cell = json.dumps({k: v for k, v in identity(config).items() if k != "seed"}, sort_keys=True, default=str)
    return _TrainShape(cell, planned_updates(config.budget, config.env.action_repeat, config.env.time_limit),
                       config.budget.steps)


def _eval_steps(node: Node) -> int:
    return node.payload.episodes * node.payload.env["time_limit"]


@dataclass
class Estimator:
    """Predicted durations of the stages of one ``pipeline run``, from what it has measured."""

    nodes: dict[str, Node]
    store: Store
    capacity: int
    eval_seconds: dict[str, list[tuple[float, int]]] = field(default_factory=dict)  # kind -> (seconds, env steps)
    _shapes: dict[str, _TrainShape] = field(default_factory=dict)
    _finished: dict[str, tuple[float, float]] = field(default_factory=dict)  # a finished run never changes

    def shape(self, node: Node) -> _TrainShape:
        if node.key not in self._shapes:
            self._shapes[node.key] = _train_shape(node)
        return self._shapes[node.key]

    def timed(self, node: Node, seconds: float) -> None:
        """An evaluation stage finished after ``seconds``."""
        if node.kind != TRAIN:
            self.eval_seconds.setdefault(node.kind, []).append((seconds, _eval_steps(node)))

    def train_progress(self, node: Node) -> tuple[float, float]:
        """(wall seconds so far, fraction done) of a training run, from its run directory."""
        if node.key in self._finished:
            return self._finished[node.key]
        run_dir = self.store.run_dir(node.key)
        done = run_dir / DONE
        if done.is_file():
            try:
                self._finished[node.key] = float(json.loads(done.read_text())["wall_time_s"]), 1.0
            except (ValueError, KeyError, TypeError):
                self._finished[node.key] = 0.0, 1.0
            return self._finished[node.key]
        lines = [line for line in read_metrics(run_dir, strict=False) if "time/wall" in line]
        if not lines:
            return 0.0, 0.0
        shape, last = self.shape(node), lines[-1]
        if shape.planned_updates:
            return float(last["time/wall"]), min(1.0, last.get("updates", 0) / shape.planned_updates)
        return float(last["time/wall"]), min(1.0, last["env_step"] / max(shape.steps, 1))

    def _train_totals(self, keys: list[str]) -> tuple[dict[str, list[float]], list[float]]:
        """Measured or extrapolated total wall time per cell, and seconds per planned update overall."""
        per_cell: dict[str, list[float]] = {}
        per_update: list[float] = []
        for key in keys:
            node = self.nodes[key]
            wall, fraction = self.train_progress(node)
            if fraction < 0.05 or wall <= 0:
                continue  # too early to extrapolate (prefill is not representative)
            total, shape = wall / fraction, self.shape(node)
            per_cell.setdefault(shape.cell, []).append(total)
            if shape.planned_updates:
                per_update.append(total / shape.planned_updates)
        return per_cell, per_update

    def remaining(self, done: set[str], running: dict[str, float]) -> float | None:
        """Seconds until every stage is done, None before anything could be measured.
        ``running``: key -> the time the stage started."""
        trains = [k for k, n in self.nodes.items() if n.kind == TRAIN and (k in running or k in done)]
        per_cell, per_update = self._train_totals(trains)
        measured = [s / n for pairs in self.eval_seconds.values() for s, n in pairs if n]
        now, left = time.time(), []
        for key, node in self.nodes.items():
            if key in done:
                continue
            if node.kind == TRAIN:
                shape = self.shape(node)
                if shape.cell in per_cell:
                    total = sum(per_cell[shape.cell]) / len(per_cell[shape.cell])
                elif per_update:
                    total = sum(per_update) / len(per_update) * shape.planned_updates
                else:
                    return None
                spent = self.train_progress(node)[0] if key in running else 0.0
            else:
                pairs = self.eval_seconds.get(node.kind)
                if pairs or measured:
                    rate = (sum(s for s, _ in pairs) / sum(n for _, n in pairs) if pairs else
                            sum(measured) / len(measured))
                    total = rate * _eval_steps(node)
                else:
                    total = FIRST_GUESS_EVAL_S + FIRST_GUESS_EVAL_S_PER_STEP * _eval_steps(node)
                spent = now - running[key] if key in running else 0.0
            left.append(max(total - spent, 0.0))
        if not left:
            return 0.0
        return max(max(left), sum(left) / max(1, min(self.capacity, len(left))))


class Progress:
    """The display of one ``pipeline run`` (see the module docstring)."""

    def __init__(self, nodes: dict[str, Node], store: Store, capacity: int, done: set[str],
                 stream: TextIO | None = None, interactive: bool | None = None):
        self.nodes, self.store = nodes, store
        self.stream = stream or sys.stderr
        self.interactive = self.stream.isatty() if interactive is None else interactive
        self.estimator = Estimator(nodes, store, capacity)
        self.done = set(done)
        self.running: dict[str, float] = {}
        self.start = time.time()
        self._last_line = self.start
        self._last_draw = 0.0
        self._warned: set[str] = set()
        self._status = ""  # the line redrawn in place on a terminal

    # ---- events --------------------------------------------------------------------------------
    def started(self, node: Node) -> None:
        self.running[node.key] = time.time()
        self._line(f"start  {node.kind:<9} {node.title}  ({node.key})")

    def finished(self, node: Node, ok: bool, message: str = "") -> None:
        began = self.running.pop(node.key, None)
        took = f" after {_minutes(time.time() - began)}" if began is not None else ""
        if ok:
            self.done.add(node.key)
            if began is not None:
                self.estimator.timed(node, time.time() - began)
            self._line(f"done   {node.kind:<9} {node.title}{took} | {self.summary()}")
        else:
            self._line(f"failed {node.kind:<9} {node.title}{took}: {message}")

    def finished_elsewhere(self, node: Node) -> None:
        """A stage that another pipeline process on the same results folder finished."""
        self.done.add(node.key)
        self._line(f"done   {node.kind:<9} {node.title} by another pipeline process | {self.summary()}")

    def adopted(self, node: Node) -> None:
        """A stage an earlier pipeline process submitted, followed from now on."""
        self.running[node.key] = time.time()
        self._line(f"follow {node.kind:<9} {node.title} (submitted earlier)  ({node.key})")

    def waiting(self, node: Node, lock: Lock) -> None:
        if node.key not in self._warned:
            self._warned.add(node.key)
            self._line(f"wait   {node.kind:<9} {node.title}: locked {lock.describe()}")

    # ---- display -------------------------------------------------------------------------------
    def summary(self) -> str:
        eta = self.estimator.remaining(self.done, self.running)
        left = "ETA: measuring" if eta is None else f"ETA {_minutes(eta)}"
        return f"{len(self.done)}/{len(self.nodes)} stages done, {_minutes(time.time() - self.start)}, {left}"

    def _running_text(self) -> str:
        parts = []
        for key in self.running:
            node = self.nodes[key]
            if node.kind == TRAIN:
                _, fraction = self.estimator.train_progress(node)
                parts.append(f"{node.title} {fraction:.0%}")
            else:
                parts.append(node.title)
        return "; ".join(parts)

    def tick(self, force: bool = False) -> None:
        now = time.time()
        if self.interactive:
            if force or now - self._last_draw >= REDRAW_S:
                self._last_draw = now
                filled = round(BAR_WIDTH * len(self.done) / max(len(self.nodes), 1))
                bar = "#" * filled + "." * (BAR_WIDTH - filled)
                text = f"[pipeline] {bar} {self.summary()}" + (f" | running: {self._running_text()}"
                                                              if self.running else "")
                width = shutil.get_terminal_size((120, 20)).columns - 1
                self._status = text if len(text) <= width else text[:max(width - 3, 10)] + "..."
                self._redraw()
        elif force or now - self._last_line >= HEARTBEAT_S:
            self._line(self.summary() + (f" | running: {self._running_text()}" if self.running else ""))

    def _redraw(self) -> None:
        if self._status:
            self.stream.write("\r\x1b[K" + self._status)  # carriage return, clear the line, draw it again
            self.stream.flush()

    def _line(self, text: str) -> None:
        self._last_line = time.time()
        if self.interactive:  # the line goes above the status line, which is drawn again below it
            self.stream.write(f"\r\x1b[K[pipeline] {text}\n")
            self._redraw()
        else:
            print(f"[pipeline] {text}", file=self.stream, flush=True)

    def close(self) -> None:
        self._status = ""  # the summary line below replaces the status line for good
        self._line(self.summary())
