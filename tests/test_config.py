import pytest

from tia.config import ConfigError, TIAMethod, compose, from_dict, identity, load, to_dict


def test_presets_compose_into_a_valid_config():
    config = load(["method=tia", "env.distractors=2", "seed=3"])
    assert isinstance(config.method, TIAMethod)
    assert config.env.distractors == 2 and config.seed == 3
    # The model preset follows the env family and the method.
    assert (config.model.cnn_depth, config.model.distractor_deter) == (16, 120)
    assert load(["method=dreamer"]).model.cnn_depth == 28


@pytest.mark.parametrize("overrides, lambdas", [
    (["env.distractors=2"], (150.0, 2.0)),  # Table 2's ManyWorld, 2 Distractor
    (["env=dmc", "env.task=walker_walk"], (20000.0, 0.25)),
    (["env.distractors=1", "method.lambda_os=3"], (600.0, 3.0)),  # what the command line sets stays
    (["env.distractors=1", "++method.lambda_radv=5"], (5.0, 2.0)),
    (["env.distractors=0"], (20000.0, 1.5)),  # no entry: the method preset's values
])
def test_a_tia_run_gets_table_2s_lambdas_for_its_domain_unless_it_sets_them(overrides, lambdas):
    method = load(["method=tia", *overrides]).method
    assert (method.lambda_radv, method.lambda_os) == lambdas


def test_round_trip_through_a_plain_mapping():
    config = load(["method=inverse", "budget=smoke"])
    assert from_dict(to_dict(config)) == config


def test_identity_ignores_where_and_how_a_run_executes():
    a = load(["run_dir=/tmp/a", "threads=1"])
    b = load(["run_dir=/tmp/b", "threads=2", "device=auto"])
    assert identity(a) == identity(b)
    assert identity(a) != identity(load(["seed=1"]))


@pytest.mark.parametrize("section, key, changed", [("method", "lambda_os_warmup", 1000),
                                                  ("model", "width_scale", 0.25),
                                                  ("env", "distractor_colours", "[yellow,green,black]")])
def test_a_key_at_its_neutral_default_leaves_the_identity_of_older_runs_unchanged(section, key, changed):
    tia = ["method=tia", "model=manyworld_tia"]
    older = to_dict(load(tia))
    del older[section][key]  # a config.yaml written before the key existed
    assert identity(load(tia)) == identity(older)
    assert identity(load([*tia, f"{section}.{key}={changed}"])) != identity(older)


@pytest.mark.parametrize("overrides, message", [
    (["method=foo"], "unknown method preset 'foo'; valid choices: dreamer, dreamerv2, inverse, tia, tia_v2"),
    (["budget=huge"], "unknown budget preset 'huge'; valid choices: cpu, mini, paper, smoke"),
    (["env.colour=1"], "unknown config key 'env.colour'; valid keys under 'env': name, distractors"),
    (["agent.lr=1"], "unknown config key 'agent.lr'; valid keys under 'agent': model_lr"),
    (["method.lambda_radv=1"], "unknown config key 'method.lambda_radv'; valid keys under 'method': name"),
    (["seed=abc"], "'seed' must be an integer, got 'abc'"),
    (["env.distractors=7"], "'env.distractors' must be in 0..3, got 7"),
    (["method=inverse", "method.inverse_target=late"],
     "invalid value 'late' for 'method.inverse_target'; valid choices: original, corrected"),
    (["model=dmc_tia"], "'model.distractor_cnn_depth' only applies to method tia, not dreamer"),
    (["method=tia", "model=manyworld_tia", "model.distractor_deter=null"], "method tia needs 'model.distractor_deter'"),
    (["budget.batch_length=400"], "'budget.batch_length' (400) exceeds an episode"),
    (["device=tpu"], "invalid value 'tpu' for 'device'"),
    (["method=dreamerv2", "env=atari", "method.replay_capacity=0"], "'method.replay_capacity' must be positive, got 0"),
    (["method=tia", "model=manyworld_tia", "method.lambda_os_warmup=-5"],
     "'method.lambda_os_warmup' must be 0 (none) or positive, got -5"),
    (["model.width_scale=0"], "'model.width_scale' must be positive, got 0"),
    (["stop_at=0"], "'stop_at' must be positive, got 0"),
    (["env.distractor_colours=[yellow,red]"],
     "invalid value 'red' for 'env.distractor_colours[1]'; valid choices: yellow, green, purple, black"),
    (["env.distractor_colours=green"], "'env.distractor_colours' must be a list, got 'green'"),
    (["env.distractors=3", "env.distractor_colours=[yellow]"],
     "'env.distractor_colours' names 1 colours for 3 distractors; give one per block (from yellow, green, purple"),
])
def test_bad_input_names_the_key_and_the_valid_choices(overrides, message):
    with pytest.raises(ConfigError) as error:
        load(overrides)
    assert message in str(error.value)


def test_from_dict_rejects_unknown_and_missing_keys():
    values = compose()
    values["budget"]["stepz"] = 1
    with pytest.raises(ConfigError, match="unknown config key 'budget.stepz'"):
        from_dict(values)
    values = compose()
    del values["agent"]["horizon"]
    with pytest.raises(ConfigError, match="missing config key 'agent.horizon'"):
        from_dict(values)
    values = compose()
    values["method"]["name"] = "planet"
    with pytest.raises(ConfigError, match="unknown method 'planet'; valid choices: dreamer, tia, inverse"):
        from_dict(values)


def test_every_registered_method_and_env_has_its_presets_and_builds():
    from tia.agents.agent import build_world_model
    from tia.agents.world_model import WorldModel
    from tia.config import ENVS, METHODS, config_dir, env_from_dict, env_preset, resolve
    from tia.envs import make_env

    assert sorted(METHODS) == sorted(p.stem for p in (config_dir() / "method").glob("*.yaml"))
    assert sorted(ENVS) == sorted(p.stem for p in (config_dir() / "env").glob("*.yaml"))
    for name, entry in METHODS.items():
        v1 = (config_dir() / "model" / f"manyworld_{name}.yaml").is_file()  # the V2 methods are for Atari
        config = load([f"method={name}", "model.width=0.25", *([] if v1 else ["env=atari"])])
        assert isinstance(config.method, entry.config)
        world_model = build_world_model(config, (32, 32, 3) if v1 else (64, 64, 1), 2 if v1 else 18)
        assert type(world_model) is resolve(entry.world_model) and isinstance(world_model, WorldModel)
    for name, entry in ENVS.items():
        config = env_from_dict({**env_preset(name), "time_limit": 1000})
        assert isinstance(config, entry.config)
        env = make_env(config, seed=0)
        assert env.spec.id == entry.gym_id and env.spec.max_episode_steps == 1000 // config.action_repeat
        env.close()


def test_a_methods_model_keys_are_refused_for_other_methods_by_its_entry():
    values = compose(["method=inverse"])
    values["model"]["distractor_stoch"] = 4
    with pytest.raises(ConfigError, match="'model.distractor_stoch' only applies to method tia, not inverse"):
        from_dict(values)
