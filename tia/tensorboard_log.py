"""TensorBoard event files beside ``metrics.jsonl`` (``logger=tensorboard``), which stays the source
of truth: every numeric value of every metrics line as a scalar at its env step, the resolved config
as text, and each reconstruction dump as images (one strip over time per panel: observation and
Dreamer's reconstruction, or TIA's joint, task, distractor, mask and distractor-only images).

    tensorboard --logdir results/runs      # every run of the pipeline (a run's folder is its key)
    tensorboard --logdir runs/tia_mw2      # one run of python -m tia.train

A resumed run purges the events its previous session logged after the checkpoint it resumes from,
as it rewrites ``metrics.jsonl``, so a curve never shows a step twice.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tia.config import ConfigError, is_number
from tia.rundir import TENSORBOARD


class TensorBoardLog:
    def __init__(self, run_dir: Path, resume_step: int, config: dict[str, Any]):
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:
            raise ConfigError("logger=tensorboard needs the tensorboard package: pip install tensorboard") from None
        # purge_step hides what an earlier session logged after the step it resumes from (the lines
        # at that step came before the checkpoint, which holds them).
        self.writer = SummaryWriter(str(run_dir / TENSORBOARD), purge_step=resume_step + 1 if resume_step else None)
        if not resume_step:
            self.writer.add_text("config", "```\n" + yaml.safe_dump(config, sort_keys=False) + "```", 0)

    def metrics(self, line: dict[str, Any]) -> None:
        for key, value in line.items():
            if key != "env_step" and is_number(value):
                self.writer.add_scalar(key, value, line["env_step"])
        self.writer.flush()

    def reconstructions(self, env_step: int, panels: dict[str, np.ndarray]) -> None:
        """``panels``: uint8 (B, T, H, W, 3) per name; logs the first sequence, time left to right."""
        for name, frames in panels.items():
            self.writer.add_image(f"reconstruction/{name}", np.concatenate(list(frames[0]), axis=1), env_step,
                                  dataformats="HWC")
        self.writer.flush()

    def close(self) -> None:
        self.writer.close()
