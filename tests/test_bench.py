import json

import pytest

from pipeline import experiments
from tests.conftest import copy_configs, write_experiment
from tia.bench import PRESETS, config_overrides, main, preset_overrides
from tia.config import load


def test_bench_prints_every_figure_of_the_update(capsys, tmp_path):
    path = tmp_path / "bench.json"
    assert main(["--sizes", "manyworld", "--methods", "dreamer,tia", "--batch", "2x8", "--repeats", "1",
                 "--env-steps", "20", "--sections", "learner", "--devices", "cpu", "--json", str(path)]) == 0
    out = capsys.readouterr().out
    for column in ("updates_per_s", "world_model_share", "adversary_share", "imagination_share", "optimizer_share",
                   "train_step_s", "achieved_gflops", "matmul_gflops", "fraction_of_matmul",
                   "collect_env_steps_per_s", "peak_rss_gib"):
        assert column in out
    assert out.count("| manyworld |") == 2 and "error" not in out
    dreamer, tia = json.loads(path.read_text())
    parts = ("world_model_share", "adversary_share", "imagination_share", "optimizer_share")
    for result in (dreamer, tia):
        assert sum(result[p] for p in parts) == pytest.approx(1.0)
    assert dreamer["adversary_share"] == 0 and tia["adversary_share"] > 0


def test_the_mini_preset_measures_the_miniature_experiments_settings():
    config = load(["method=dreamer", "model=manyworld_dreamer", *preset_overrides("mini", "dreamer")])
    assert PRESETS["mini"]["experiment"] == "mini_manyworld"
    assert (config.budget.batch_size, config.budget.batch_length) == (16, 32)
    assert (config.model.width, config.agent.imagine_starts, config.agent.free_nats) == (0.5, 64, 0.1)
    assert config.agent.model_lr == 1.0e-3


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_preset_measures_its_experiments_schedule_learning_settings_and_sizes(name):
    """The runs' schedule too, which an experiment may set for one budget only (budgets.<budget>),
    and the model a cell names for its method (the miniature's TIA at Dreamer's size)."""
    preset = PRESETS[name]
    runs = experiments.load(preset["experiment"], [f"budget={preset['budget']}"] if "budget" in preset else []).runs
    for method in sorted({run.config.method.name for run in runs}):
        config = load(config_overrides(method, preset["size"], preset_overrides(name, method)))
        for run in (r for r in runs if r.config.method.name == method):
            assert (run.config.budget, run.config.agent, run.config.model) == (config.budget, config.agent,
                                                                                config.model)


def test_a_preset_refuses_an_experiment_whose_cells_of_one_method_name_two_models(tmp_path, monkeypatch, capsys):
    configs = copy_configs(tmp_path / "configs")
    spec = {"budget": "mini", "cells": [{"method": "tia", "model": "manyworld_tia"},
                                        {"method": "tia", "model": "manyworld_tia_dreamer_size"}]}
    write_experiment(configs, "two_sizes", spec)
    monkeypatch.setenv("TIA_CONFIG_DIR", str(configs))
    monkeypatch.setitem(PRESETS, "two_sizes", {"experiment": "two_sizes", "size": "manyworld", "threads": 1})
    with pytest.raises(ValueError, match="name several models .*manyworld_tia, manyworld_tia_dreamer_size"):
        preset_overrides("two_sizes", "tia")
    with pytest.raises(SystemExit):  # before anything is measured
        main(["--preset", "two_sizes", "--methods", "dreamer,tia"])
    err = capsys.readouterr().err
    assert "name several models" in err and "measuring" not in err


def test_a_preset_refuses_an_experiment_that_extends_another(monkeypatch):
    # manyworld_cpu extends mini_manyworld: read alone, its file would measure neither's settings.
    monkeypatch.setitem(PRESETS, "fidelity", {"experiment": "manyworld_cpu", "size": "manyworld", "threads": 1})
    with pytest.raises(ValueError, match="experiment manyworld_cpu extends mini_manyworld"):
        preset_overrides("fidelity", "dreamer")


def test_bench_measures_the_v2_methods_at_the_atari_size_and_skips_what_has_no_preset(capsys, tmp_path):
    path = tmp_path / "bench.json"
    assert main(["--sizes", "atari", "--methods", "dreamer,tia_v2", "--batch", "2x8", "--repeats", "1",
                 "--env-steps", "20", "--sections", "learner", "--devices", "cpu", "--threads", "1",
                 "--json", str(path)]) == 0
    captured = capsys.readouterr()
    assert "skipping dreamer at the atari size: no model preset" in captured.err
    row = next(line for line in captured.out.splitlines() if line.startswith("tia_v2 "))
    assert "| 30,906,908 " in row and "| 0% " not in row.split("|")[8]  # the adversaries' share is measured
    [result] = json.loads(path.read_text())
    assert result["collect_env_steps_per_s"] > 0  # Atari collection with the paper-size TIA-V2 policy


def test_an_override_changes_what_every_configuration_measures(tmp_path):
    path = tmp_path / "bench.json"
    args = ["--preset", "mini", "--methods", "tia", "--repeats", "1", "--env-steps", "20", "--sections", "learner",
            "--devices", "cpu", "--json", str(path)]
    assert main([*args, "--override", "model=manyworld_tia"]) == 0
    [result] = json.loads(path.read_text())
    assert result["world_model_params"] < 300_000  # matched capacity, not the preset's Dreamer-size TIA (0.60 M)


@pytest.mark.parametrize("flag, value, named", [("--methods", "dreamer,tai", "unknown method 'tai'"),
                                                ("--sizes", "minecraft", "unknown size 'minecraft'"),
                                                ("--sections", "updates", "unknown section 'updates'"),
                                                ("--devices", "auto,gpu", "unknown device 'gpu'; valid choices: auto,"),
                                                ("--batch", "50", "--batch '50' is not BxT"),
                                                ("--override", "agent.free_nat=1",
                                                 "unknown config key 'agent.free_nat'")])
def test_bad_arguments_are_refused_with_the_valid_choices_before_anything_is_measured(capsys, flag, value, named):
    with pytest.raises(SystemExit) as exit_info:
        main([flag, value])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and named in err and "measuring" not in err


def test_cuda_asked_for_without_a_cuda_device_is_refused(capsys, monkeypatch):
    import torch

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    with pytest.raises(SystemExit):
        main(["--devices", "cpu,cuda"])
    assert "torch sees no CUDA device" in capsys.readouterr().err
