"""The contracts between the pipeline's stages: what each kind of node of the DAG carries (its
payload) and the job an executor hands to a worker. They stay typed objects, the run's config a
:class:`tia.config.Config`, until they cross a process boundary (a local worker's job file, a Slurm
job's pickle), where :meth:`Job.to_json` / :meth:`Job.from_json` convert them.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from typing import Any, Union

from tia.config import Config, from_dict, to_dict

TRAIN, EVAL, REFERENCE = "train", "evaluate", "reference"


@dataclass(frozen=True)
class TrainPayload:
    """Train one run into its run directory (``results/runs/<key>``)."""

    config: Config  # resolved and validated; its identity (and the learner version) is the stage key


@dataclass(frozen=True)
class EvalPayload:
    """Evaluate a finished run's policy on an env; writes ``results/evals/<key>.json``."""

    run: str  # key of the training stage
    name: str  # the experiment's name for this evaluation (in_domain, transfer, ...)
    env: dict[str, Any]  # the evaluation env: the run's env config with the evaluation's keys replaced
    episodes: int
    episode_seed: int  # draws the episodes (the experiment's evaluation seed)
    env_seed: int  # builds the env (the run's own seed: in-domain plays the training videos)


@dataclass(frozen=True)
class ReferencePayload:
    """Evaluate a scripted policy (random, servo) on an env, for scale."""

    policy: str
    name: str
    env: dict[str, Any]
    episodes: int
    episode_seed: int
    env_seed: int


Payload = Union[TrainPayload, EvalPayload, ReferencePayload]
PAYLOADS: dict[str, type] = {TRAIN: TrainPayload, EVAL: EvalPayload, REFERENCE: ReferencePayload}


def kind_of(payload: Payload) -> str:
    return next(kind for kind, cls in PAYLOADS.items() if isinstance(payload, cls))


@dataclass(frozen=True)
class Job:
    """One stage instance as an executor runs it."""

    key: str
    payload: Payload
    results: str  # the results folder, absolute
    figures: str  # the figures folder, absolute
    device: str = "auto"  # cpu, cuda, cuda:N or auto, for the learner
    threads: int = 0  # torch threads of the worker (0: torch's default)
    signal_delay_s: int = 60  # Slurm: seconds between the pre-timeout signal and the kill

    @property
    def kind(self) -> str:
        return kind_of(self.payload)

    def to_json(self) -> str:
        values = dataclasses.asdict(self)
        if isinstance(self.payload, TrainPayload):
            values["payload"] = {"config": to_dict(self.payload.config)}
        return json.dumps({**values, "kind": self.kind})

    @classmethod
    def from_json(cls, text: str) -> "Job":
        values = json.loads(text)
        kind, payload = values.pop("kind"), values.pop("payload")
        if kind == TRAIN:
            payload = {"config": from_dict(payload["config"])}
        return cls(payload=PAYLOADS[kind](**payload), **values)
