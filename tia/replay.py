"""Replay: training episodes stored on disk, one ``.npz`` per episode, sampled with a seeded generator.

An episode of L agent steps holds L + 1 entries: the reset observation with action 0, reward 0 and
discount 1, then for each step the observation after it, the action that produced it, the reward
received and the discount: 0 if the episode terminated there (an Atari game over), else 1
(reference section 1.2). Files are named ``<index>-<L+1>.npz`` with a zero-padded running index, so
a resumed run can drop the episodes a crashed session wrote after its last checkpoint.
"""

from __future__ import annotations

import io
import re
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import torch

from tia.rundir import atomic_write_bytes

EPISODE_FILE = re.compile(r"^(\d{6})-(\d+)\.npz$")


#: How training windows are drawn from an episode of L entries, after the episode is drawn uniformly:
#: dreamer: start uniform in [0, L - length), as the original V1 sampler, which never draws the window
#: ending at the last entry; dreamerv2: episodes shorter than a window are skipped, start uniform in
#: [0, L - length]; dreamerv2_ends: the same, start min(uniform [0, L), L - length), so windows
#: ending at the episode's end come more often (the original's oversample_ends).
WINDOWS = ("dreamer", "dreamerv2", "dreamerv2_ends")


class Replay:
    """Episodes on disk and in memory. With ``device`` (a CUDA device, ``cuda.replay_on_device``)
    every episode is also kept in that device's memory and :meth:`sample_tensors` gathers batches
    there: the same generator draws as :meth:`sample`, so the same batches, without a host copy.
    ``windows`` is one of :data:`WINDOWS`. With ``capacity`` (agent steps, DreamerV2's dataset size)
    draws come from the newest episodes that together hold at most ``capacity`` steps (always at
    least the newest one): older ones leave memory but stay on disk, so a resumed run that
    re-reads its episodes from the files keeps exactly the same ones."""

    def __init__(self, directory: str | Path, device: "torch.device | None" = None, windows: str = "dreamer",
                 capacity: int | None = None):
        if windows not in WINDOWS:
            raise ValueError(f"unknown windows '{windows}'; valid choices: {', '.join(WINDOWS)}")
        self.windows = windows
        self.capacity = capacity
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.written = 0  # episodes written to the directory, evicted ones included: the next file's index
        self.episodes: list[dict[str, np.ndarray]] = []  # the episodes draws come from, oldest first
        self.device = device
        self.resident: list[dict[str, "torch.Tensor"]] = []  # the episodes on ``device``

    def _files(self) -> list[tuple[int, Path]]:
        found = [(int(m.group(1)), p) for p in self.directory.iterdir() if (m := EPISODE_FILE.match(p.name))]
        return sorted(found)

    def restore(self, num_episodes: int) -> None:
        """Keep the first ``num_episodes`` episodes, loading those within the capacity; delete any
        later ones (written after the checkpoint)."""
        files = self._files()
        indices = [i for i, _ in files[:num_episodes]]
        if indices != list(range(num_episodes)):
            raise RuntimeError(f"replay in {self.directory} lacks episodes the checkpoint counts "
                               f"({num_episodes} expected, found indices {indices[:5]}...)")
        for _, path in files[num_episodes:]:
            path.unlink()
        kept = files[:num_episodes]
        if self.capacity is not None:  # the file names carry the lengths: load only what adds would keep
            lengths = [int(EPISODE_FILE.match(path.name).group(2)) for _, path in kept]
            kept = kept[len(kept) - self._newest_within_capacity(lengths):]
        self.written = num_episodes
        self.episodes = [_with_discount(dict(np.load(path))) for _, path in kept]
        self.resident = [self._to_device(episode) for episode in self.episodes] if self.device else []

    def _newest_within_capacity(self, lengths: list[int]) -> int:
        """How many of the newest episodes (of ``lengths`` entries each, oldest first) draws use: the
        most whose agent steps (entries - 1 each) fit the capacity, and at least one."""
        kept, steps = 0, 0
        for length in reversed(lengths):
            steps += length - 1
            if kept and steps > self.capacity:
                break
            kept += 1
        return kept

    def _to_device(self, episode: dict[str, np.ndarray]) -> dict[str, "torch.Tensor"]:
        import torch

        return {key: torch.as_tensor(value, device=self.device) for key, value in episode.items()}

    def add(self, episode: dict[str, np.ndarray]) -> None:
        buffer = io.BytesIO()
        np.savez(buffer, **episode)
        atomic_write_bytes(self.directory / f"{self.written:06d}-{len(episode['reward'])}.npz", buffer.getvalue())
        self.written += 1
        self.episodes.append(episode)
        if self.device:
            self.resident.append(self._to_device(episode))
        if self.capacity is not None:
            evicted = len(self.episodes) - self._newest_within_capacity([len(e["reward"]) for e in self.episodes])
            del self.episodes[:evicted], self.resident[:evicted]

    def draw(self, batch_size: int, length: int, rng: np.random.Generator) -> list[tuple[int, int]]:
        """(episode, start) of ``batch_size`` windows of ``length`` entries: an episode uniformly, then a
        start as :data:`WINDOWS` says for this replay's ``windows``."""
        if not self.episodes:
            raise RuntimeError("replay is empty")
        if self.windows == "dreamer":  # every episode: the original V1 sampler keeps short ones too
            eligible = list(range(len(self.episodes)))
        else:
            eligible = [i for i, episode in enumerate(self.episodes) if len(episode["reward"]) >= length]
            if not eligible:
                raise RuntimeError(f"no episode in the replay is as long as a training window ({length} entries)")
        windows = []
        for _ in range(batch_size):
            index = eligible[int(rng.integers(len(eligible)))]
            total = len(self.episodes[index]["reward"])
            if self.windows == "dreamer":
                start = int(rng.integers(0, max(total - length, 1)))
            elif self.windows == "dreamerv2_ends":
                start = min(int(rng.integers(0, total)), total - length)
            else:
                start = int(rng.integers(0, total - length + 1))
            windows.append((index, start))
        return windows

    def sample(self, batch_size: int, length: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """A batch of windows (see :meth:`draw`), each array (batch_size, length, ...)."""
        windows = self.draw(batch_size, length, rng)
        return {key: np.stack([self.episodes[i][key][s:s + length] for i, s in windows]) for key in self.episodes[0]}

    def sample_tensors(self, batch_size: int, length: int, rng: np.random.Generator) -> dict[str, "torch.Tensor"]:
        """:meth:`sample` gathered on the replay's device from its resident copy."""
        import torch

        windows = self.draw(batch_size, length, rng)
        return {key: torch.stack([self.resident[i][key][s:s + length] for i, s in windows])
                for key in self.resident[0]}


def _with_discount(episode: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Episodes written before discounts were stored come from envs that only truncate: all ones."""
    episode.setdefault("discount", np.ones_like(episode["reward"]))
    return episode
