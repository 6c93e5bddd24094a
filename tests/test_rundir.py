"""The run directory's files: checkpoint rotation and fallback, metrics lines, the config."""

import pytest
import torch

from tia.rundir import (CHECKPOINT, METRICS, PREVIOUS_CHECKPOINT, RunDirError, has_checkpoint, load_checkpoint,
                        read_config, read_metrics, save_checkpoint, write_metrics, write_yaml)


def test_saving_a_checkpoint_keeps_the_one_it_replaces(tmp_path):
    assert not has_checkpoint(tmp_path) and load_checkpoint(tmp_path, fallback=True) is None
    save_checkpoint(tmp_path, {"step": torch.tensor(1)})
    save_checkpoint(tmp_path, {"step": torch.tensor(2)})
    state, path = load_checkpoint(tmp_path, fallback=False)
    assert (int(state["step"]), path) == (2, tmp_path / CHECKPOINT)
    assert int(torch.load(tmp_path / PREVIOUS_CHECKPOINT)["step"]) == 1
    assert sorted(p.name for p in (tmp_path / CHECKPOINT).parent.iterdir()) == ["latest.pt", "previous.pt"]


def test_a_damaged_latest_checkpoint_falls_back_only_when_asked(tmp_path):
    save_checkpoint(tmp_path, {"step": torch.tensor(1)})
    save_checkpoint(tmp_path, {"step": torch.tensor(2)})
    (tmp_path / CHECKPOINT).write_bytes(b"torn")
    state, path = load_checkpoint(tmp_path, fallback=True)
    assert (int(state["step"]), path) == (1, tmp_path / PREVIOUS_CHECKPOINT)
    with pytest.raises(RunDirError, match="latest.pt cannot be read.*To recover: delete"):
        load_checkpoint(tmp_path, fallback=False)
    (tmp_path / PREVIOUS_CHECKPOINT).write_bytes(b"torn too")
    with pytest.raises(RunDirError, match="previous.pt cannot be read"):
        load_checkpoint(tmp_path, fallback=True)


def test_a_damaged_metrics_line_fails_strict_readers_and_is_skipped_by_displays(tmp_path):
    write_metrics(tmp_path, [{"env_step": 0, "x": 1.0}, {"env_step": 500, "x": 2.0}])
    assert [line["env_step"] for line in read_metrics(tmp_path)] == [0, 500]
    with open(tmp_path / METRICS, "a") as handle:
        handle.write('{"env_step": 1000, "x"')  # a line cut by a crash mid-write
    with pytest.raises(RunDirError, match="line 3 is damaged"):
        read_metrics(tmp_path)
    assert [line["env_step"] for line in read_metrics(tmp_path, strict=False)] == [0, 500]


def test_the_config_is_required_and_must_be_a_mapping(tmp_path):
    with pytest.raises(FileNotFoundError, match="is not a run directory"):
        read_config(tmp_path)
    write_yaml(tmp_path / "config.yaml", {"seed": 3})
    assert read_config(tmp_path) == {"seed": 3}
    (tmp_path / "config.yaml").write_text("- just\n- a list\n")
    with pytest.raises(RunDirError, match="not a YAML mapping"):
        read_config(tmp_path)
