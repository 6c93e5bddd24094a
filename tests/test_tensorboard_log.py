import pytest

from tests.conftest import tiny_config
from tia.config import is_number
from tia.rundir import read_metrics
from tia.train import train

event_accumulator = pytest.importorskip("tensorboard.backend.event_processing.event_accumulator")


def test_tensorboard_holds_every_metric_once_and_the_reconstruction_panels_after_a_resume(tmp_path):
    run = tmp_path / "run"
    config = tiny_config("method=tia", "logger=tensorboard", "budget.media_every=250")
    calls = iter(range(100))
    assert not train(config, run, progress=False, should_stop=lambda: next(calls) >= 2)
    # What a session killed after its checkpoint would have left: an event the resume must purge.
    from torch.utils.tensorboard import SummaryWriter

    with SummaryWriter(str(run / "tensorboard")) as stray:
        stray.add_scalar("eval/return", 999.0, 600)
    assert train(config, run, progress=False)
    events = event_accumulator.EventAccumulator(str(run / "tensorboard"), size_guidance={"scalars": 0, "images": 0})
    events.Reload()
    lines = read_metrics(run)
    expected = {}
    for line in lines:
        for key, value in line.items():
            if key != "env_step" and is_number(value):
                expected.setdefault(key, []).append((line["env_step"], float(value)))
    assert set(events.Tags()["scalars"]) == set(expected)
    for key, points in expected.items():
        logged = [(e.step, e.value) for e in events.Scalars(key)]
        assert logged == [(step, pytest.approx(value, rel=1e-6)) for step, value in points], key
    panels = {"observation", "joint", "task", "distractor", "mask", "distractor_only"}
    assert set(events.Tags()["images"]) == {f"reconstruction/{name}" for name in panels}
    assert events.Tags()["tensors"] == ["config/text_summary"]


def test_a_run_without_the_logger_writes_no_event_files(tmp_path):
    train(tiny_config(), tmp_path / "run", progress=False)
    assert not (tmp_path / "run" / "tensorboard").exists()
