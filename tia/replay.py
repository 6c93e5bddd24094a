"""Replay: training episodes stored on disk, one ``.npz`` per episode, sampled with a seeded generator.

An episode of L agent steps holds L + 1 entries: the reset observation with action 0 and reward 0,
then for each step the observation after it, the action that produced it and the reward received
(reference section 1.2). Files are named ``<index>-<L+1>.npz`` with a zero-padded running index, so
a resumed run can drop the episodes a crashed session wrote after its last checkpoint.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np

from tia.rundir import atomic_write_bytes

EPISODE_FILE = re.compile(r"^(\d{6})-(\d+)\.npz$")


class Replay:
    def __init__(self, directory: str | Path):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.episodes: list[dict[str, np.ndarray]] = []

    @property
    def num_steps(self) -> int:
        """Agent steps stored (entries minus the reset entry of each episode)."""
        return sum(len(ep["reward"]) - 1 for ep in self.episodes)

    def _files(self) -> list[tuple[int, Path]]:
        found = [(int(m.group(1)), p) for p in self.directory.iterdir() if (m := EPISODE_FILE.match(p.name))]
        return sorted(found)

    def restore(self, num_episodes: int) -> None:
        """Load the first ``num_episodes`` episodes; delete any later ones (written after the checkpoint)."""
        files = self._files()
        indices = [i for i, _ in files[:num_episodes]]
        if indices != list(range(num_episodes)):
            raise RuntimeError(f"replay in {self.directory} lacks episodes the checkpoint counts "
                               f"({num_episodes} expected, found indices {indices[:5]}...)")
        for _, path in files[num_episodes:]:
            path.unlink()
        self.episodes = [dict(np.load(path)) for _, path in files[:num_episodes]]

    def add(self, episode: dict[str, np.ndarray]) -> None:
        index = len(self.episodes)
        buffer = io.BytesIO()
        np.savez(buffer, **episode)
        atomic_write_bytes(self.directory / f"{index:06d}-{len(episode['reward'])}.npz", buffer.getvalue())
        self.episodes.append(episode)

    def sample(self, batch_size: int, length: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """``batch_size`` windows of ``length`` entries: an episode uniformly, then a start uniformly in
        [0, len - length), as the original (whose sampler never draws the window ending at the last entry)."""
        if not self.episodes:
            raise RuntimeError("replay is empty")
        chunks: dict[str, list[np.ndarray]] = {key: [] for key in self.episodes[0]}
        for _ in range(batch_size):
            episode = self.episodes[rng.integers(len(self.episodes))]
            total = len(episode["reward"])
            start = rng.integers(0, max(total - length, 1))
            for key, value in episode.items():
                chunks[key].append(value[start:start + length])
        return {key: np.stack(values) for key, values in chunks.items()}
