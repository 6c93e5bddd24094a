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
