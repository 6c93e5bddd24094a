"""The run directory: a run's identity and everything a later stage reads from it.

Layout (the contract with the pipeline)::

    config.yaml        resolved config (tia.config.Config); rerunning with it resumes the run
    provenance.json    code version, packages, machine, parameter counts, sessions, throughput
    metrics.jsonl      one JSON object per line; every line has "env_step" and "updates"
    checkpoints/latest.pt    weights, optimisers, RNG states, counters (taken at episode boundaries)
    checkpoints/previous.pt  the checkpoint before it, the fallback when latest.pt cannot be read
    replay/            training episodes, one .npz each
    media/             reconstructions (recon_<env step>.npz and .png)
    tensorboard/       event files, with logger=tensorboard (metrics.jsonl stays the source of truth)
    evals/             evaluations made later by tia.evaluate (<name>.json)
    branch.json        in a branch of another run (tia.branch): that run, the env step, what was replaced
    train.lock         flock held by the process training the run, so that no two do at once
    DONE               written last: the run is complete

Every file is written to a temporary name in the same folder and renamed into place, so a crash
(even ``kill -9``) or a full disk leaves either the old or the new file, never a truncated one. A
file damaged in another way (a copy cut short, a disk error) is reported by :class:`RunDirError`,
which names the file and what to do.
"""

from __future__ import annotations

import contextlib
import datetime
import errno
import fcntl
import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Iterator

import yaml

CONFIG = "config.yaml"
PROVENANCE = "provenance.json"
METRICS = "metrics.jsonl"
DONE = "DONE"
CHECKPOINT = Path("checkpoints") / "latest.pt"
PREVIOUS_CHECKPOINT = Path("checkpoints") / "previous.pt"
TENSORBOARD = "tensorboard"
MEDIA = "media"
REPLAY = "replay"
EVALS = "evals"
TRAIN_LOCK = "train.lock"


class RunDirError(ValueError):
    """A run-directory file that exists but cannot be used; the message names it and what to do."""


_UMASK = os.umask(0)
os.umask(_UMASK)


def os_error_message(error: OSError) -> str:
    """A failed read or write (full disk, read-only or missing folder) in one line: the file, the
    cause, and what to do."""
    where = f"{error.filename}: " if error.filename else ""
    text = f"{where}{error.strerror or error}"
    if error.errno in (errno.ENOSPC, errno.EDQUOT):
        return (f"{text}. Nothing finished was lost (every file is written under a temporary name and renamed "
                "into place); free some space and rerun the same command: it resumes")
    if error.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        return f"{text}. Make the folder writable, or point the command at another folder"
    return text


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)  # mkstemp creates 0600; a run's files are meant to be shared
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def atomic_write_json(path: str | Path, value: Any) -> None:
    atomic_write_text(path, json.dumps(value, indent=2, sort_keys=True, default=str) + "\n")


def atomic_torch_save(path: str | Path, value: Any) -> None:
    import torch

    buffer = io.BytesIO()
    torch.save(value, buffer)
    atomic_write_bytes(path, buffer.getvalue())


@contextlib.contextmanager
def training(run_dir: str | Path) -> Iterator[None]:
    """Hold the run's training lock for the block, or fail at once if another process holds it: two
    processes resuming one run would write over each other's checkpoints and metrics. The kernel drops
    the lock when its holder ends, even by ``kill -9``. A file system without flock (some network
    mounts) cannot hold it, and training goes on unguarded there."""
    path = Path(run_dir) / TRAIN_LOCK
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666 & ~_UMASK)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RunDirError(f"{run_dir} is being trained by another process (it holds {path}); wait for it "
                              "to end or stop it, then rerun to resume") from None
        except OSError:
            pass
        yield
    finally:
        os.close(fd)  # drops the flock


# ---- checkpoints ---------------------------------------------------------------------------------
def has_checkpoint(run_dir: str | Path) -> bool:
    return any((Path(run_dir) / name).is_file() for name in (CHECKPOINT, PREVIOUS_CHECKPOINT))


def save_checkpoint(run_dir: str | Path, state: dict[str, Any]) -> None:
    """Write ``latest.pt``; the checkpoint it replaces becomes ``previous.pt``."""
    latest, previous = Path(run_dir) / CHECKPOINT, Path(run_dir) / PREVIOUS_CHECKPOINT
    if latest.exists():
        os.replace(latest, previous)
    atomic_torch_save(latest, state)


def _load(path: Path) -> dict[str, Any]:
    import pickle
    import zipfile

    import torch

    try:
        # Always onto the CPU: RNG states must stay CPU byte tensors and Adam's step counters CPU
        # scalars; load_state_dict moves weights and moments onto the device of the module.
        return torch.load(path, map_location="cpu", weights_only=False)
    except (RuntimeError, EOFError, OSError, pickle.UnpicklingError, zipfile.BadZipFile, ValueError) as error:
        raise RunDirError(f"{path} cannot be read ({type(error).__name__}: {str(error).splitlines()[0][:200]})") \
            from None


def saved_at(path: str | Path) -> str:
    """When a file was last written, as local ISO time (for messages)."""
    return datetime.datetime.fromtimestamp(Path(path).stat().st_mtime).isoformat(sep=" ", timespec="seconds")


def load_checkpoint(run_dir: str | Path, fallback: bool) -> tuple[dict[str, Any], Path] | None:
    """(state, path) of the run's checkpoint, None when it has none yet.

    ``fallback``: when ``latest.pt`` cannot be read, use ``previous.pt`` (training resumes from it;
    the replay and metrics written after it are dropped as after any crash). Without it (evaluation,
    which must see the final weights) an unreadable ``latest.pt`` is an error.
    """
    run_dir = Path(run_dir)
    latest, previous = run_dir / CHECKPOINT, run_dir / PREVIOUS_CHECKPOINT
    candidates = [p for p in ((latest, previous) if fallback else (latest,)) if p.is_file()]
    if not candidates:
        return None
    errors = []
    for path in candidates:
        try:
            return _load(path), path
        except RunDirError as error:
            errors.append(str(error))
    advice = (f"delete {run_dir / CHECKPOINT.parent} to train the run again from the start" if fallback else
              f"delete {latest} and {run_dir / DONE}, then rerun `python -m tia.train run_dir={run_dir}`: it "
              f"resumes from {PREVIOUS_CHECKPOINT} and trains the last stretch again")
    raise RunDirError("; ".join(errors) + f". To recover: {advice}")


# ---- metrics -------------------------------------------------------------------------------------
def read_metrics(run_dir: str | Path, strict: bool = True) -> list[dict[str, Any]]:
    """All metric lines of a run (empty list when it has none yet).

    ``strict``: a line that is not a JSON object raises :class:`RunDirError`; otherwise such lines are
    skipped (progress displays, which must not fail on a file another process is rewriting)."""
    path = Path(run_dir) / METRICS
    if not path.exists():
        return []
    lines = []
    for number, text in enumerate(path.read_text(errors="replace").splitlines(), 1):
        if not text.strip():
            continue
        try:
            line = json.loads(text)
            if not isinstance(line, dict) or "env_step" not in line:
                raise ValueError("not a metrics object with an env_step")
        except ValueError as error:
            if not strict:
                continue
            raise RunDirError(f"{path} line {number} is damaged ({error}); the run's checkpoint holds every line: "
                              f"rerun `python -m tia.train run_dir={run_dir}` to rewrite it") from None
        lines.append(line)
    return lines


def write_metrics(run_dir: str | Path, lines: list[dict[str, Any]]) -> None:
    """Rewrite the whole metrics file atomically (a run logs a few hundred lines at most)."""
    atomic_write_text(Path(run_dir) / METRICS, "".join(json.dumps(line, sort_keys=True) + "\n" for line in lines))


def read_json(path: str | Path, advice: str) -> Any:
    """A JSON file that must be readable; a damaged one raises :class:`RunDirError` with ``advice``."""
    try:
        return json.loads(Path(path).read_text())
    except (ValueError, UnicodeDecodeError) as error:
        raise RunDirError(f"{path} is damaged ({error}): {advice}") from None


def latest_media(run_dir: str | Path) -> Path | None:
    """The run's last reconstruction dump (``media/recon_<env step>.npz``, :mod:`tia.media`), if any."""
    files = sorted((Path(run_dir) / MEDIA).glob("recon_*.npz"))
    return files[-1] if files else None


def is_done(run_dir: str | Path) -> bool:
    return (Path(run_dir) / DONE).is_file()


def read_config(run_dir: str | Path) -> dict[str, Any]:
    path = Path(run_dir) / CONFIG
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist: {run_dir} is not a run directory")
    try:
        values = yaml.safe_load(path.read_text())
    except yaml.YAMLError:
        values = None
    if not isinstance(values, dict):
        raise RunDirError(f"{path} is damaged (not a YAML mapping): restore it, or train the run again in a new "
                          f"run_dir (the config is the run's identity and cannot be rebuilt from its other files)")
    return values


def write_yaml(path: str | Path, value: dict[str, Any]) -> None:
    atomic_write_text(path, yaml.safe_dump(value, sort_keys=False))
