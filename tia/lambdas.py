"""The paper's Table 2 (``configs/lambdas.yaml``): TIA's lambda_radv and lambda_os per domain.

A TIA config that sets no lambdas gets those of the first entry whose selectors (every key but the
values and the label) all match it: an experiment's cell (where no entry is an error), and a run of
``python -m tia.train`` (where no entry leaves the method preset's values). Table 2 itself is
rendered from the same file.
"""

from __future__ import annotations

import copy
import functools
from pathlib import Path
from typing import Any, Collection

import yaml

from tia.config import ConfigError, config_dir

VALUE_KEYS = ("lambda_radv", "lambda_os")


def table() -> list[dict[str, Any]]:
    """The entries of ``configs/lambdas.yaml``: selectors, a ``label`` and the two values."""
    path = config_dir() / "lambdas.yaml"
    return copy.deepcopy(_read_yaml(path, path.stat().st_mtime_ns))


@functools.lru_cache(maxsize=8)
def _read_yaml(path: Path, mtime_ns: int) -> Any:
    """A YAML file, parsed once per process and version of the file (every TIA cell reads Table 2)."""
    return yaml.safe_load(path.read_text())


def _matches(selector: dict[str, Any], config: dict[str, Any]) -> bool:
    for key, want in selector.items():
        node: Any = config
        for part in key.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        if isinstance(node, dict):
            node = node.get("name")
        if node != want:
            return False
    return True


def overrides(config: dict[str, Any], explicit: Collection[str] = (), *, required: bool = True) -> list[str]:
    """Hydra overrides setting the Table 2 values of a composed TIA config (a plain mapping), but for
    the keys in ``explicit`` (such as ``method.lambda_os``: set by a cell or a command line).

    Without a matching entry: an error if ``required``, else no overrides.
    """
    for entry in table():
        selector = {k: v for k, v in entry.items() if k not in ("label", *VALUE_KEYS)}
        if _matches(selector, config):
            return [f"method.{key}={entry[key]}" for key in VALUE_KEYS if f"method.{key}" not in explicit]
    if not required:
        return []
    env = config["env"]
    raise ConfigError(f"no {'/'.join(VALUE_KEYS)} in configs/lambdas.yaml for TIA on {env['name']} "
                      f"({env.get('task', env.get('distractors'))}); add an entry or set them in the cell")
