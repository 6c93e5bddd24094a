"""provenance.json: what produced a run (code, packages, machine, sizes) and each session's throughput."""

from __future__ import annotations

import datetime
import hashlib
import importlib.metadata
import json
import os
import platform
import socket
import subprocess
from pathlib import Path
from typing import Any

import torch

from tia.config import Config, identity
from tia.rundir import PROVENANCE, atomic_write_json

PACKAGES = ("torch", "numpy", "mujoco", "dm-control", "gymnasium", "hydra-core", "av", "ale-py")


def config_hash(config: Config) -> str:
    """SHA-256 of the config's identity (no paths, no execution settings)."""
    return hashlib.sha256(json.dumps(identity(config), sort_keys=True).encode()).hexdigest()


def code_version(method: str) -> dict[str, Any]:
    """The version of ``method``'s numbers and the git commit (and whether tia/ or configs/ differ from it)."""
    from tia import learner_version

    root = Path(__file__).resolve().parents[1]
    version: dict[str, Any] = {"learner_version": learner_version(method)}
    try:
        version["git_commit"] = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                                               text=True, check=True, timeout=10).stdout.strip()
        status = subprocess.run(["git", "status", "--porcelain", "--", "tia", "configs"], cwd=root,
                                capture_output=True, text=True, check=True, timeout=10).stdout
        version["git_dirty"] = bool(status.strip())
    except (OSError, subprocess.SubprocessError):
        version["git_commit"] = None
    return version


def package_versions() -> dict[str, str | None]:
    versions: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def cpu_name() -> str:
    """The CPU's model name as ``lscpu`` prints it (Linux), else what the platform says."""
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("model name"):
                    return line.partition(":")[2].strip()
    except OSError:
        pass
    return platform.processor()


def machine() -> dict[str, Any]:
    """Where a session ran. Runs repeat their numbers bit for bit only on the same kind of CPU: one
    ``lscpu`` name has been seen with AVX2 and with AVX-512 (torch's ``cpu_capability``), whose
    kernels round differently, so both are kept."""
    info: dict[str, Any] = {"host": socket.gethostname(), "platform": platform.platform(),
                            "python": platform.python_version(), "cpus": os.cpu_count(), "cpu": cpu_name(),
                            "cpu_capability": torch.backends.cpu.get_cpu_capability(),
                            "torch_threads": torch.get_num_threads()}
    if torch.cuda.is_available():
        info["gpu"] = torch.cuda.get_device_name()
    return info


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


class Provenance:
    def __init__(self, run_dir: Path, config: Config, parameters: dict[str, int], env_info: dict[str, Any]):
        self.path = run_dir / PROVENANCE
        previous = json.loads(self.path.read_text()) if self.path.exists() else {}
        self.data = {**code_version(config.method.name), "packages": package_versions(),
                     "config_sha256": config_hash(config), "parameters": parameters, "env": env_info,
                     "sessions": previous.get("sessions", [])}

    def start_session(self, env_steps: int, updates: int, device: str) -> None:
        self.data["sessions"].append({"start": _now(), "machine": machine(), "device": device,
                                      "env_steps_start": env_steps, "updates_start": updates})
        atomic_write_json(self.path, self.data)

    def end_session(self, env_steps: int, updates: int, finished: bool, throughput: dict[str, float]) -> None:
        self.data["sessions"][-1].update(end=_now(), env_steps_end=env_steps, updates_end=updates,
                                         finished=finished, **throughput)
        atomic_write_json(self.path, self.data)
