import socket

import numpy as np
import pytest

from tia.config import ConfigError, compose, env_from_dict, load
from tia.envs import make_env
from tia.envs.backgrounds import (
    CROP_CLIPS,
    CROP_FRAMES,
    BackgroundError,
    crop_clip,
    embedded_clip,
    embedded_labels,
    load_videos,
    video_files,
)
from tia.envs.dmc import GREY_FLOOR_DOMAINS, TASKS, DMCEnv


def dmc(task="cheetah_run", **kwargs):
    values = compose(["env=dmc", f"env.task={task}", *(f"env.{k}={v}" for k, v in kwargs.items())])["env"]
    return make_env(env_from_dict(values), seed=0)


@pytest.mark.parametrize("task", list(TASKS))
@pytest.mark.parametrize("background", ["none", "noise", "video"])
def test_every_paper_task_makes_resets_and_steps_with_every_background(task, background):
    env = dmc(task, background=background, time_limit=6)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (64, 64, 3) and obs.dtype == np.uint8
    total, steps, done = 0.0, 0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        total, steps, done = total + reward, steps + 1, terminated or truncated
    assert steps == 3  # 6 env steps at action repeat 2
    assert obs.shape == (64, 64, 3) and np.isfinite(total)
    env.close()


@pytest.mark.parametrize("background", ["noise", "video"])
def test_same_seed_same_frames(background):
    def frames(seed):
        env = dmc(background=background)
        out = [env.reset(seed=seed)[0]]
        out += [env.step(np.full(6, 0.3))[0] for _ in range(5)]
        return np.stack(out)

    np.testing.assert_array_equal(frames(3), frames(3))


def test_noise_frames_differ_every_step_and_wrap_like_the_original():
    env = dmc(background="noise")
    first = env.reset(seed=0)[0]
    second = env.step(np.zeros(6))[0]
    mask = env.unwrapped.background_mask(env.unwrapped.render_raw())
    assert mask.mean() > 0.3
    assert (first[mask] != second[mask]).mean() > 0.9


@pytest.mark.parametrize("task", ["cheetah_run", "walker_run", "hopper_stand", "cartpole_swingup",
                                  "finger_spin", "reacher_easy", "cup_catch"])
@pytest.mark.parametrize("mask", ["color", "segmentation"])
def test_mask_covers_the_sky_and_never_the_agent(task, mask):
    import mujoco

    env = dmc(task, background="video", mask=mask).unwrapped
    env.reset(seed=0)
    for _ in range(3):
        env.step(env.action_space.sample())
    image = env.render_raw()
    background = env.background_mask(image)
    seg = mujoco.Renderer(env.physics.model.ptr, 64, 64)
    seg.enable_segmentation_rendering()
    seg.update_scene(env.physics.data.ptr, camera=0)
    geoms = seg.render()[..., 0]
    model = env.physics.model.ptr
    floors = set(env._floor_geoms.tolist()) | {i for i in range(model.ngeom)
                                              if model.geom_type[i] == mujoco.mjtGeom.mjGEOM_PLANE}
    body = (geoms >= 0) & ~np.isin(geoms, list(floors))
    sky = geoms == -1
    assert not (background & body).any(), "a pixel of the agent would be replaced"
    if sky.any():
        assert background[sky].mean() > 0.95, "the sky is not replaced"
    if env.domain not in GREY_FLOOR_DOMAINS and mask == "segmentation":
        assert background[np.isin(geoms, list(env._floor_geoms))].all()


@pytest.mark.parametrize("background", ["noise", "video"])
def test_an_episode_reports_the_share_of_pixels_its_background_replaced(background):
    env = dmc("walker_run", background=background).unwrapped
    env.reset(seed=0)
    shares = [env.background_mask(env.render_raw()).mean()]
    for _ in range(3):
        env.step(np.ones(env.action_space.shape, np.float32))
        shares.append(env.background_mask(env.render_raw()).mean())
    assert env.episode_background_share() == pytest.approx(np.mean(shares))
    env.reset(seed=1)
    assert env.episode_background_share() == pytest.approx(env.background_mask(env.render_raw()).mean())
    assert dmc("walker_run").unwrapped.episode_background_share() is None  # nothing replaced


def test_missing_or_empty_video_folder_names_the_path(tmp_path):
    with pytest.raises(ConfigError, match=f"video folder {tmp_path / 'nope'} does not exist"):
        load(["env=dmc", "env.background=video", f"env.video_source={tmp_path / 'nope'}"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match=f"video folder {tmp_path / 'empty'} holds no video files"):
        load(["env=dmc", "env.background=video", f"env.video_source={tmp_path / 'empty'}"])
    with pytest.raises(BackgroundError, match="matches no video files"):
        video_files(str(tmp_path / "*.mp4"))


def test_a_user_video_folder_is_decoded_gray_and_resized(tmp_path):
    import av

    for name, colour in (("a.mp4", 200), ("b.mp4", 50)):
        with av.open(str(tmp_path / name), "w") as container:
            stream = container.add_stream("libx264", rate=25)
            stream.width, stream.height, stream.pix_fmt = 96, 80, "yuv420p"
            for i in range(12):
                frame = av.VideoFrame.from_ndarray(np.full((80, 96, 3), colour, np.uint8), format="rgb24")
                container.mux(stream.encode(frame))
            container.mux(stream.encode(None))
    env = dmc(background="video", video_source=str(tmp_path), num_videos=1)
    provenance = env.unwrapped.provenance()["background"]
    assert len(provenance["videos"]) == 1 and provenance["frames_sha256"]
    obs = env.reset(seed=0)[0]
    mask = env.unwrapped.background_mask(env.unwrapped.render_raw())
    values = obs[mask]
    assert (values[:, 0] == values[:, 1]).all()  # gray, broadcast to RGB
    assert abs(int(np.median(values[:, 0])) - (200 if "a.mp4" in provenance["videos"][0] else 50)) < 15


def test_embedded_default_works_offline(monkeypatch):
    def no_network(*args, **kwargs):
        raise OSError("network unplugged")

    monkeypatch.setattr(socket, "socket", no_network)
    monkeypatch.setattr(socket, "create_connection", no_network)
    for source in ("embedded:train", "embedded:transfer"):
        env = dmc(background="video", video_source=source)
        env.reset(seed=0)
        info = env.unwrapped.provenance()["background"]
        assert info["source"] == source and info["kinetics"] is False and len(info["videos"]) >= 5


def test_train_and_transfer_classes_share_no_content():
    train = dmc(background="video", video_source="embedded:train").unwrapped.provenance()["background"]
    transfer = dmc(background="video", video_source="embedded:transfer").unwrapped.provenance()["background"]
    assert not set(train["videos"]) & set(transfer["videos"])
    assert train["frames_sha256"] != transfer["frames_sha256"]


def test_crops_classes_hold_enough_distinct_clips_for_the_video_count_experiment():
    labels = embedded_labels("train_crops")
    assert len(labels) == CROP_CLIPS >= 737 and len(set(labels)) == CROP_CLIPS
    sources = set(embedded_labels("train"))
    assert {label.partition("#crop")[0] for label in labels} == sources  # every source is used
    assert not {label.partition("#crop")[0] for label in embedded_labels("transfer_crops")} & sources
    clips = load_videos("embedded:train_crops", 64, 24, np.random.default_rng(0))
    assert all(frames.shape == (CROP_FRAMES, 64, 64) for _, frames in clips)
    assert len({frames.tobytes() for _, frames in clips}) == 24
    assert all((frames[0] != frames[-1]).mean() > 0.2 for _, frames in clips)  # they move
    # The clips are data: the run seed chooses which, never what they show.
    crop_clip.cache_clear()
    label, frames = clips[0]
    assert np.array_equal(embedded_clip(label, 64), frames)
    env = load(["env=dmc", "env.background=video", "env.video_source=embedded:train_crops", "env.num_videos=737"]).env
    assert env.num_videos == 737
    with pytest.raises(ConfigError, match="'env.num_videos' is 9 but embedded:train holds 8 videos; .*_crops"):
        load(["env=dmc", "env.background=video", "env.num_videos=9"])
    with pytest.raises(ConfigError, match="valid choices: embedded:train, embedded:transfer, embedded:train_crops"):
        load(["env=dmc", "env.background=video", "env.video_source=embedded:kinetics"])


def test_unknown_task_lists_the_valid_ones():
    message = "unknown DMC task 'cheetah_fly' for 'env.task'; valid choices: cartpole_swingup"
    with pytest.raises(ConfigError, match=message):
        load(["env=dmc", "env.task=cheetah_fly"])
    with pytest.raises(ValueError, match="unknown DMC task"):
        DMCEnv("cheetah_fly")
