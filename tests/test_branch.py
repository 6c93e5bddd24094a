import json

import pytest
import torch

from tests.conftest import tiny_config
from tests.test_train import deterministic, tree
from tia.branch import branch, build_agents, main
from tia.config import ConfigError, to_dict
from tia.rundir import read_metrics
from tia.train import Trainer, train


@pytest.fixture
def stopped(tmp_path):
    """A TIA run stopped at 500 of its 750 env steps, and its config."""
    config = tiny_config("method=tia", "env.distractors=1")
    assert not train(tiny_config("method=tia", "env.distractors=1", "stop_at=500"), tmp_path / "run", progress=False)
    return tmp_path / "run", config


def checkpoint(run_dir):
    return torch.load(run_dir / "checkpoints" / "latest.pt", weights_only=False)


def group_weights(run_dir, config, name):
    """The parameters of one optimiser group in a run's latest checkpoint."""
    agent, _ = build_agents(to_dict(config), config.seed)
    agent.load_training_state(checkpoint(run_dir)["agent"])
    return [p.detach().clone() for p in next(g for g in agent.groups if g.name == name).parameters()]


def adam_state(run_dir, name):
    return checkpoint(run_dir)["agent"]["optimizers"][name]["state"]


def same(a, b):
    return len(a) == len(b) and all(torch.equal(x, y) for x, y in zip(a, b))


def test_a_branch_with_nothing_replaced_trains_on_as_the_run_and_leaves_it_alone(stopped, tmp_path):
    run, config = stopped
    before = tree(run)
    record = branch(run, tmp_path / "branch")
    assert record["env_step"] == 500 and record["reinit"] == [] and record["reseed"] is None
    assert json.loads((tmp_path / "branch" / "branch.json").read_text()) == record
    assert train(config, tmp_path / "branch", progress=False)
    assert tree(run) == before  # the branch links the run's replay episodes and never touches them
    assert train(config, run, progress=False)
    assert deterministic(read_metrics(tmp_path / "branch")) == deterministic(read_metrics(run))


def test_reinit_draws_a_new_runs_weights_and_a_fresh_adam_state_for_that_part_alone(stopped, tmp_path):
    run, config = stopped
    branch(run, tmp_path / "branch", reinit=["value"], reset_optimizer=["actor"], seed=7)
    (tmp_path / "seed7").mkdir()
    new_run = Trainer(tiny_config("method=tia", "env.distractors=1", "seed=7"), tmp_path / "seed7", progress=False)
    new_value = [p.detach() for p in next(g for g in new_run.agent.groups if g.name == "value").parameters()]
    assert same(group_weights(tmp_path / "branch", config, "value"), new_value)
    assert not same(group_weights(run, config, "value"), new_value)
    for name in ("model", "distractor", "decode", "adversary", "actor"):
        assert same(group_weights(tmp_path / "branch", config, name), group_weights(run, config, name)), name
    assert adam_state(run, "value") and adam_state(run, "actor")
    assert adam_state(tmp_path / "branch", "value") == {} and adam_state(tmp_path / "branch", "actor") == {}
    assert adam_state(tmp_path / "branch", "model").keys() == adam_state(run, "model").keys()
    assert train(config, tmp_path / "branch", progress=False)  # and it trains on
    assert train(config, run, progress=False)
    assert deterministic(read_metrics(tmp_path / "branch")) != deterministic(read_metrics(run))


def test_reseed_gives_other_draws_from_the_same_state(stopped, tmp_path):
    run, config = stopped
    branch(run, tmp_path / "branch", reseed=5)
    assert not torch.equal(checkpoint(tmp_path / "branch")["rng"]["torch"], checkpoint(run)["rng"]["torch"])
    for name in ("model", "actor", "value"):
        assert same(group_weights(tmp_path / "branch", config, name), group_weights(run, config, name))
    assert train(config, tmp_path / "branch", progress=False)
    assert train(config, run, progress=False)
    assert deterministic(read_metrics(tmp_path / "branch")) != deterministic(read_metrics(run))


def test_a_branch_may_change_how_the_agent_learns_and_trains_on_with_the_changed_command(stopped, tmp_path):
    run, config = stopped
    record = branch(run, tmp_path / "branch", agent={"imagine_starts": 4, "actor_lr": 1e-3})
    assert record["agent"] == {"imagine_starts": 4, "actor_lr": 1e-3}
    with pytest.raises(ConfigError, match="holds a different run .'agent.actor_lr'"):  # the run's command alone
        train(config, tmp_path / "branch", progress=False)
    changed = tiny_config("method=tia", "env.distractors=1", "agent.imagine_starts=4", "agent.actor_lr=1e-3")
    trainer = Trainer(changed, tmp_path / "branch", progress=False)
    assert trainer.agent.optimizers.adams["actor"].param_groups[0]["lr"] == 1e-3
    assert adam_state(tmp_path / "branch", "actor").keys() == adam_state(run, "actor").keys()
    assert train(changed, tmp_path / "branch", progress=False)
    assert train(config, run, progress=False)
    assert deterministic(read_metrics(tmp_path / "branch")) != deterministic(read_metrics(run))


def test_a_finished_run_branched_with_more_steps_trains_on_past_its_end(stopped, tmp_path, capsys):
    run, config = stopped
    assert train(config, run, progress=False)  # finished at its 750 env steps
    assert main([f"run_dir={run}", f"out={tmp_path / 'longer'}", "budget.steps=1250"]) == 0
    assert f"the run's command budget.steps=1250 and run_dir={tmp_path / 'longer'}" in capsys.readouterr().err
    assert json.loads((tmp_path / "longer" / "branch.json").read_text())["budget_steps"] == 1250
    longer = tiny_config("method=tia", "env.distractors=1", "budget.steps=1250")
    assert train(longer, tmp_path / "longer", progress=False)
    past, continued = deterministic(read_metrics(run)), deterministic(read_metrics(tmp_path / "longer"))
    assert continued[:len(past)] == past  # the branch's first 750 env steps are the run's
    assert max(line["env_step"] for line in continued) == 1250
    assert max(line.get("updates", 0) for line in continued) > max(line.get("updates", 0) for line in past)


def test_a_learning_rate_of_zero_freezes_that_part_while_the_rest_learns_on(stopped, tmp_path):
    run, config = stopped
    branch(run, tmp_path / "branch", agent={"value_lr": 0.0})
    start = {name: group_weights(tmp_path / "branch", config, name) for name in ("value", "actor")}
    frozen_value = tiny_config("method=tia", "env.distractors=1", "agent.value_lr=0")
    assert train(frozen_value, tmp_path / "branch", progress=False)
    assert same(group_weights(tmp_path / "branch", config, "value"), start["value"])
    assert not same(group_weights(tmp_path / "branch", config, "actor"), start["actor"])


def test_bad_branches_are_refused_with_what_to_do_before_anything_is_written(stopped, tmp_path, capsys):
    run, config = stopped
    with pytest.raises(ConfigError, match="unknown part 'critic' in 'reinit'; valid choices: model, distractor, "
                                          "decode, adversary, actor, value"):
        branch(run, tmp_path / "a", reinit=["critic"])
    assert not (tmp_path / "a").exists()
    assert main([f"run_dir={run}", f"out={tmp_path / 'a'}", "reset_optimizer=[actor,vlaue]"]) == 2
    assert "unknown part 'vlaue' in 'reset_optimizer'" in capsys.readouterr().err
    assert main([f"run_dir={run}"]) == 2
    assert "give run_dir=<run> and out=<new folder>" in capsys.readouterr().err
    assert main([f"run_dir={run}", f"out={tmp_path / 'a'}", "agent.imagine_strats=4"]) == 2
    assert "unknown config key 'agent.imagine_strats'; valid keys: model_lr" in capsys.readouterr().err
    assert main([f"run_dir={run}", f"out={tmp_path / 'a'}", "agent.imagine_starts"]) == 2
    assert "expected agent.<key>=<value>, got 'agent.imagine_starts'" in capsys.readouterr().err
    assert main([f"run_dir={run}", f"out={tmp_path / 'a'}", "agnet.imagine_starts=4"]) == 2
    assert "unknown option 'agnet.imagine_starts'; valid: run_dir, out, reinit, reset_optimizer, seed, reseed, " \
           "budget.steps, agent.<key>" in capsys.readouterr().err
    assert main([f"run_dir={run}", f"out={tmp_path / 'a'}", "budget.steps=lots"]) == 2
    assert "'budget.steps' must be an integer, got 'lots'" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="budget.steps=500 leaves nothing to train: the checkpoint of .* is at env "
                                          "step 500"):
        branch(run, tmp_path / "a", steps=500)
    assert not (tmp_path / "a").exists()
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match="is not empty"):
        branch(run, tmp_path / "full")
    assert train(config, run, progress=False)
    with pytest.raises(ConfigError, match="is finished.*give budget.steps=<more env steps>.*stop_at=<env step>"):
        branch(run, tmp_path / "b")


def test_the_command_line_branches_and_says_how_to_train_on(stopped, tmp_path, capsys):
    run, _ = stopped
    assert main([f"run_dir={run}", f"out={tmp_path / 'b'}", "reinit=actor,value", "seed=3", "reseed=4",
                 "agent.imagine_starts=4", "agent.actor_lr=2e-5"]) == 0
    err = capsys.readouterr().err
    assert "at env step 500" in err and "actor re-drawn, value re-drawn, random state of seed 4" in err
    assert f"the run's command agent.imagine_starts=4 agent.actor_lr=2e-5 and run_dir={tmp_path / 'b'}" in err
    record = json.loads((tmp_path / "b" / "branch.json").read_text())
    assert record["reinit"] == ["actor", "value"] and record["seed"] == 3 and record["reseed"] == 4
    assert record["agent"] == {"imagine_starts": 4, "actor_lr": 2e-5}  # read as tia.train reads it
