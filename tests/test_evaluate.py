import dataclasses
import json

import numpy as np
import pytest

from tests.conftest import tiny_config
from tia.config import ConfigError
from tia.envs import make_env
from tia.evaluate import evaluate, evaluate_policy, main
from tia.media import MEDIA_STEPS
from tia.rollout import EVALUATION_EPISODES, derive_seed
from tia.train import train

#: A DMC run on two of the eight embedded training videos, a few seconds long.
DMC_VIDEO = ("env=dmc", "env.background=video", "env.num_videos=2", "env.time_limit=100", "budget.prefill=100",
             "budget.steps=200", "budget.log_every=100", "budget.eval_every=200", "budget.checkpoint_every=100")


def test_in_domain_evaluation_plays_the_videos_the_run_was_trained_on(tmp_path):
    run = tmp_path / "run"
    config = tiny_config(*DMC_VIDEO, "seed=3")
    train(config, run, progress=False)
    trained = json.loads((run / "provenance.json").read_text())["env"]["background"]
    other = make_env(config.env, seed=0).unwrapped.provenance()["background"]
    assert other["videos"] != trained["videos"]  # the evaluation seed alone would draw other videos
    result = evaluate(run, episodes=1, episode_seed=0)  # the pipeline's evaluation seed
    assert result.env_info["background"]["videos"] == trained["videos"]
    assert result.env_info["background"]["frames_sha256"] == trained["frames_sha256"]
    # Which episodes are played is the episode seed's business, not the env's.
    assert evaluate(run, episodes=1, episode_seed=1).returns != result.returns


def test_dmc_evaluations_record_per_episode_the_share_of_pixels_the_background_replaced():
    video = tiny_config("env=dmc", "env.background=video", "env.num_videos=2", "env.time_limit=40").env
    result = evaluate_policy("random", video, episodes=2)
    assert len(result.background_share) == 2 and all(0.3 < share < 1.0 for share in result.background_share)
    assert result.summary()["background_share"] == result.background_share
    clean = evaluate_policy("random", tiny_config("env=dmc", "env.time_limit=40").env, episodes=1)
    assert clean.background_share is None and "background_share" not in clean.summary()


def test_meaningless_counts_and_seeds_fail_with_the_key(tmp_path, capsys):
    for args, message in ((["episodes=0"], "'episodes' must be a positive integer, got 0"),
                          (["episodes=ten"], "'episodes' must be an integer, got 'ten'"),
                          (["episode_seed=-1"], "'episode_seed' must be a non-negative integer, got -1"),
                          (["seed=1"], "unknown option 'seed'; valid: run_dir, policy, env, episodes, episode_seed"),
                          (["media=1"], "media=<n> reconstructs with a run's world model; a scripted policy has none")):
        assert main(["policy=servo", "env=manyworld", *args]) == 2
        assert message in capsys.readouterr().err
    with pytest.raises(ConfigError, match="'episodes' must be a positive integer"):
        evaluate_policy("random", tiny_config().env, episodes=0)


def test_a_damaged_final_checkpoint_says_how_to_recover(tmp_path, capsys):
    run = tmp_path / "run"
    train(tiny_config(), run, progress=False)
    (run / "checkpoints" / "latest.pt").write_bytes(b"\0" * 64)
    assert main([f"run_dir={run}", "episodes=1"]) == 2
    err = capsys.readouterr().err
    assert f"{run / 'checkpoints' / 'latest.pt'} cannot be read" in err
    assert f"delete {run / 'checkpoints' / 'latest.pt'} and {run / 'DONE'}, then rerun" in err
    assert not (run / "evals").exists()


def test_a_run_evaluates_from_the_command_line_into_its_evals_folder(tmp_path, capsys):
    run = tmp_path / "run"
    train(tiny_config(), run, progress=False)
    assert main([f"run_dir={run}", "episodes=2", "env.distractors=3"]) == 0
    assert "over 2 episodes" in capsys.readouterr().out
    (path,) = (run / "evals").glob("manyworld-*.json")
    saved = json.loads(path.read_text())
    assert saved["env"]["distractors"] == 3 and saved["episodes"] == 2 and saved["env_seed"] == 0
    assert saved["episode_seed"] == 0


def test_media_reconstructs_the_first_episodes_of_the_evaluation_env_beside_its_returns(tmp_path, capsys):
    run = tmp_path / "run"
    config = tiny_config("method=tia", "env.distractors=1")
    train(config, run, progress=False)
    assert main([f"run_dir={run}", "episodes=3", "env.distractors=3", "media=2"]) == 0
    (path,) = (run / "evals").glob("manyworld-*.json")
    assert path.with_suffix(".png").is_file()
    panels = np.load(path.with_suffix(".npz"))
    assert {"observation", "task", "distractor", "mask"} <= set(panels)
    assert panels["task"].shape == (2, MEDIA_STEPS, 32, 32, 3)
    # The panels show the transfer env's episodes, from their first frame on.
    transfer = make_env(dataclasses.replace(config.env, distractors=3), seed=config.seed)
    first, _ = transfer.reset(seed=derive_seed(0, EVALUATION_EPISODES, 1))
    np.testing.assert_array_equal(panels["observation"][1, 0], first)
    # Reconstructing after the episodes leaves their returns as they are.
    assert json.loads(path.read_text())["returns"] == evaluate(run, {"distractors": 3}, episodes=3).returns
    assert main([f"run_dir={run}", "episodes=2", "media=3"]) == 2
    assert "'media' must be an integer in 0..episodes (2), got 3" in capsys.readouterr().err
