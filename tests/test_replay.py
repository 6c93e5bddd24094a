import numpy as np
import pytest
import torch

from tia.replay import Replay


def episode(length: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {"obs": rng.integers(0, 256, (length, 8, 8, 3), dtype=np.uint8),
            "action": rng.uniform(-1, 1, (length, 2)).astype(np.float32),
            "reward": rng.uniform(0, 1, length).astype(np.float32), "discount": np.ones(length, np.float32)}


def test_a_device_resident_replay_draws_the_same_batches(tmp_path):
    host, resident = Replay(tmp_path / "host"), Replay(tmp_path / "resident", torch.device("cpu"))
    for k in range(4):
        host.add(episode(20 + k, k))
        resident.add(episode(20 + k, k))
    a, b = np.random.default_rng(7), np.random.default_rng(7)
    for _ in range(3):
        expected, got = host.sample(5, 6, a), resident.sample_tensors(5, 6, b)
        assert set(got) == set(expected)
        for key in expected:
            assert isinstance(got[key], torch.Tensor)
            np.testing.assert_array_equal(got[key].numpy(), expected[key])
    assert a.integers(1 << 30) == b.integers(1 << 30)  # the generators moved alike


def test_restore_keeps_the_checkpointed_episodes_and_their_resident_copy(tmp_path):
    replay = Replay(tmp_path, torch.device("cpu"))
    for k in range(3):
        replay.add(episode(10, k))
    restored = Replay(tmp_path, torch.device("cpu"))
    restored.restore(2)  # the checkpoint counted two: the third was written after it
    assert len(restored.episodes) == len(restored.resident) == 2 and len(list(tmp_path.glob("*.npz"))) == 2
    np.testing.assert_array_equal(restored.resident[1]["obs"].numpy(), episode(10, 1)["obs"])
    with pytest.raises(RuntimeError, match="lacks episodes the checkpoint counts"):
        Replay(tmp_path).restore(3)


def test_windows_never_end_at_the_last_entry_as_the_original(tmp_path):
    replay = Replay(tmp_path)
    replay.add(episode(10, 0))
    starts = {start for _, start in replay.draw(2000, 4, np.random.default_rng(0))}
    assert starts == set(range(6))  # 0..5: the window 6..9 is never drawn


def test_episodes_stored_without_discounts_restore_with_ones(tmp_path):
    old = episode(10, 0)
    del old["discount"]
    Replay(tmp_path).add(old)  # as a learner before discounts wrote it
    restored = Replay(tmp_path)
    restored.restore(1)
    np.testing.assert_array_equal(restored.episodes[0]["discount"], np.ones(10))
    assert restored.sample(2, 4, np.random.default_rng(0))["discount"].shape == (2, 4)


def test_dreamerv2_windows_skip_short_episodes_reach_the_end_and_can_oversample_it(tmp_path):
    lengths = {"dreamerv2": [], "dreamerv2_ends": []}
    for windows in lengths:
        replay = Replay(tmp_path / windows, windows=windows)
        replay.add(episode(3, 0))  # shorter than a window: never drawn
        replay.add(episode(10, 1))
        starts = [start for index, start in replay.draw(4000, 4, np.random.default_rng(0)) if index == 1]
        assert len(starts) == 4000 and set(starts) == set(range(7))  # the last window (start 6) included
        lengths[windows] = np.bincount(starts)
    uniform, ends = lengths["dreamerv2"], lengths["dreamerv2_ends"]
    assert uniform.max() < 1.2 * uniform.min()  # every start alike
    assert ends[6] > 3 * ends[0]  # starts 6..9 of [0, 10) all become 6
    with pytest.raises(RuntimeError, match="no episode in the replay is as long as a training window .20 entries"):
        replay.draw(1, 20, np.random.default_rng(0))
    with pytest.raises(ValueError, match="unknown windows 'random'; valid choices: dreamer, dreamerv2, dreamerv2_ends"):
        Replay(tmp_path / "x", windows="random")


def test_a_capacity_keeps_the_newest_episodes_for_draws_and_a_restore_keeps_the_same(tmp_path):
    replay = Replay(tmp_path, torch.device("cpu"), capacity=20)
    for k, length in enumerate([11, 6, 8, 9, 30, 5]):  # agent steps: one fewer than the entries
        replay.add(episode(length, k))
        kept = [len(e["reward"]) for e in replay.episodes]
        expected = {0: [11], 1: [11, 6], 2: [6, 8], 3: [6, 8, 9], 4: [30], 5: [5]}[k]
        assert kept == expected and len(replay.resident) == len(kept)
        assert len(list(tmp_path.glob("*.npz"))) == k + 1  # evicted episodes stay on disk
        restored = Replay(tmp_path, capacity=20)
        restored.restore(k + 1)
        assert [len(e["reward"]) for e in restored.episodes] == kept
        np.testing.assert_array_equal(restored.episodes[-1]["obs"], episode(length, k)["obs"])
    restored.add(episode(7, 6))
    assert sorted(p.name for p in tmp_path.glob("*.npz"))[-1] == "000006-7.npz"  # numbering goes on
    assert {index for index, _ in restored.draw(200, 4, np.random.default_rng(0))} == {0, 1}
