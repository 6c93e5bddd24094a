"""The shell that the learner's ``key=value`` commands share (``tia.train``, ``tia.evaluate``,
``tia.branch``): ``--help``, Hydra's flags, and one ``error: ...`` line with exit status 2 for a bad
config or run directory or a failed read or write, whether before the work or during it."""

from __future__ import annotations

import sys
from typing import Callable

from tia.config import ConfigError, hydra_flags
from tia.rundir import RunDirError, os_error_message


def run_command(argv: list[str] | None, doc: str, command: str, body: Callable[[list[str]], int],
                lists: bool = False, show_config: Callable[[list[str]], int] | None = None) -> int:
    """``body(overrides)``'s exit status, or ``show_config(overrides)``'s on ``--cfg job``, which only
    a command with a ``show_config`` takes; ``argv`` defaults to the process's arguments. A command
    whose options take comma lists (``lists``) lets them through; elsewhere a comma is a Hydra sweep,
    refused."""
    args = sys.argv[1:] if argv is None else argv
    if any(a in ("-h", "--help") for a in args):
        print(doc)
        return 0
    try:
        overrides, show = hydra_flags(args, f"python -m {command}", refuse_sweeps=not lists,
                                      cfg=show_config is not None)
        return show_config(overrides) if show else body(overrides)
    except (ConfigError, RunDirError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"error: {os_error_message(error)}", file=sys.stderr)
        return 2
