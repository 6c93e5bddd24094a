"""DeepMind Control from pixels with distracting backgrounds (reference section 4).

64x64x3 observations rendered from camera 0 of every domain, action repeat 2 (rewards summed, one
frame per agent step), 1000 env steps per episode; the background (sky, and for some domains the
floor) replaced by a :mod:`~tia.envs.backgrounds` source.

Which pixels are background, by ``mask``:

* ``color`` (the original): pixels with B > G and B > R on the rendered image. It relies on the
  original's recoloured assets (``assets=original``): a blue checker floor for cartpole, finger,
  reacher and cup (so their floor is replaced too), a dark grey floor for cheetah, walker and hopper
  (only their sky is replaced), and black instead of white marks in the sky.
* ``segmentation``: MuJoCo's segmentation rendering: the sky, plus the floor plane for the domains
  whose floor the original made blue. Exact, colour-independent, one extra render per frame.

Rendering uses ``mujoco.Renderer`` with shadows, reflections and multisampling off (the settings
that make software rendering fast; reference machine notes); the sky texture stays on.
"""

from __future__ import annotations

from typing import Any

from tia.envs import rendering

rendering.configure()

import gymnasium as gym
import numpy as np

from tia.config import ConfigError, DMCConfig
from tia.envs import check_render_mode
from tia.envs.backgrounds import (CROP_SUFFIX, EMBEDDED_PREFIX, STREAMS, Background, BackgroundError, NoiseBackground,
                                  VideoBackground, embedded_classes, embedded_labels, load_videos, video_files)

#: The paper's tasks: name -> (dm_control domain, task).
TASKS = {
    "cartpole_swingup": ("cartpole", "swingup"),
    "hopper_stand": ("hopper", "stand"),
    "hopper_hop": ("hopper", "hop"),
    "cheetah_run": ("cheetah", "run"),
    "walker_run": ("walker", "run"),
    "walker_walk": ("walker", "walk"),
    "walker_stand": ("walker", "stand"),
    "finger_spin": ("finger", "spin"),
    "reacher_easy": ("reacher", "easy"),
    "cup_catch": ("ball_in_cup", "catch"),
}
#: Domains whose floor the original recoloured dark grey (materials_white_floor.xml): sky replaced only.
GREY_FLOOR_DOMAINS = ("cheetah", "walker", "hopper")
BACKGROUNDS = ("none", "noise", "video")


def check_config(env: DMCConfig) -> None:
    """Fail early on a DMC env that cannot be built: unknown task, missing or empty video folder."""
    if env.task not in TASKS:
        raise ConfigError(f"unknown DMC task '{env.task}' for 'env.task'; valid choices: {', '.join(TASKS)}")
    if env.background != "video":
        return
    if env.video_source.startswith(EMBEDDED_PREFIX):
        name = env.video_source[len(EMBEDDED_PREFIX):]
        if name not in embedded_classes():
            raise ConfigError(f"unknown embedded video class '{name}' for 'env.video_source'; valid choices: "
                              + ", ".join(EMBEDDED_PREFIX + c for c in embedded_classes()))
        available = len(embedded_labels(name))
        if env.num_videos > available:
            raise ConfigError(f"'env.num_videos' is {env.num_videos} but {env.video_source} holds {available} "
                              "videos; point env.video_source at a folder of videos (e.g. a Kinetics class) "
                              f"or use {EMBEDDED_PREFIX}{name.removesuffix(CROP_SUFFIX)}{CROP_SUFFIX}")
        return
    try:
        files = video_files(env.video_source)
    except BackgroundError as error:
        raise ConfigError(f"'env.video_source': {error}") from None
    if env.num_videos > len(files):
        raise ConfigError(f"'env.num_videos' is {env.num_videos} but {env.video_source} holds {len(files)} videos")


_STOCK_GRID = 'rgb1=".1 .2 .3" rgb2=".2 .3 .4" width="300" height="300" mark="edge" markrgb=".2 .3 .4"'
_BLUE_GRID = 'rgb1=".1 .1 .4" rgb2=".2 .2 .8" width="300" height="300" mark="edge" markrgb=".1 .1 .4"'
_GREY_GRID = 'rgb1=".1 .1 .1" rgb2=".2 .2 .2" width="300" height="300" mark="edge" markrgb=".2 .2 .2"'
_STOCK_DECORATION = '<material name="decoration" rgba=".3 .5 .7 1"/>'
_ORANGE_DECORATION = '<material name="decoration" rgba=".7 .5 .3 1"/>'


def original_assets(domain: str, assets: dict[str, Any]) -> dict[str, Any]:
    """The TIA code's recoloured common assets for ``domain`` (reference section 4.3). Its narrower
    floors for cheetah (0.8) and hopper (1.0) are already the stock sizes in dm_control 1.0.52."""
    def text(name: str) -> str:
        value = assets[name]
        return value.decode() if isinstance(value, bytes) else value

    materials = text("./common/materials.xml")
    if _STOCK_GRID not in materials or _STOCK_DECORATION not in materials:
        raise RuntimeError("dm_control's common/materials.xml changed; the recolouring needs updating")
    if domain in GREY_FLOOR_DOMAINS:
        materials = materials.replace(_STOCK_GRID, _GREY_GRID)
    else:
        materials = materials.replace(_STOCK_GRID, _BLUE_GRID).replace(_STOCK_DECORATION, _ORANGE_DECORATION)
    skybox = text("./common/skybox.xml").replace('markrgb="1 1 1"', 'markrgb="0 0 0"')
    return {**assets, "./common/materials.xml": materials.encode(), "./common/skybox.xml": skybox.encode()}


def load_suite_env(domain: str, task: str, seed: int, recolour: bool):
    """dm_control ``suite.load`` with the domain's assets optionally swapped for the original's."""
    import importlib

    from dm_control import suite

    module = importlib.import_module(f"dm_control.suite.{domain}")
    stock = module.get_model_and_assets
    if recolour:
        module.get_model_and_assets = lambda: (stock()[0], original_assets(domain, stock()[1]))
    try:
        return suite.load(domain, task, task_kwargs={"random": seed})
    finally:
        module.get_model_and_assets = stock


def make_background(kind: str, size: int, seed: int, source: str, count: int, mode: str,
                    total_frames: int, stream: str = "reset") -> Background:
    if stream not in STREAMS:
        raise ValueError(f"unknown background stream '{stream}'; valid choices: {', '.join(STREAMS)}")
    if kind == "none":
        return Background()
    if kind == "noise":
        return NoiseBackground(size, seed, stream)
    if kind == "video":
        rng = np.random.default_rng(seed)
        return VideoBackground(load_videos(source, size, count, rng), mode, total_frames, seed, source, stream)
    raise ValueError(f"unknown background '{kind}'; valid choices: {', '.join(BACKGROUNDS)}")


class DMCEnv(gym.Env):
    """A DMC task from pixels; see the module docstring. Observations (size, size, 3) uint8."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, task: str = "cheetah_run", image_size: int = 64, action_repeat: int = 2,
                 time_limit: int = 1000, background: str = "none", video_source: str = "embedded:train",
                 num_videos: int = 0, video_mode: str = "buffer", video_frames: int = 1000,
                 background_stream: str = "reset", mask: str = "color", assets: str = "original", camera: int = 0,
                 seed: int = 0, render_mode: str | None = None):
        import mujoco

        check_render_mode(render_mode, self.metadata)
        self.render_mode = render_mode
        if task not in TASKS:
            raise ValueError(f"unknown DMC task '{task}'; valid choices: {', '.join(TASKS)}")
        if mask not in ("color", "segmentation"):
            raise ValueError(f"unknown mask '{mask}'; valid choices: color, segmentation")
        self.task_name, self.domain = task, TASKS[task][0]
        self.image_size, self.action_repeat, self.time_limit = image_size, action_repeat, time_limit
        self.mask_kind = mask
        self.env = load_suite_env(*TASKS[task], seed=seed, recolour=assets == "original")
        self.physics = self.env.physics
        self.background = make_background(background, image_size, seed, video_source, num_videos, video_mode,
                                          video_frames, background_stream)
        model = self.physics.model.ptr
        model.vis.quality.offsamples = 0
        self._renderer = mujoco.Renderer(model, image_size, image_size)
        flags = self._renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        self._camera = camera
        self._segmenter = None
        if mask == "segmentation" and background != "none":
            self._segmenter = mujoco.Renderer(model, image_size, image_size)
            self._segmenter.enable_segmentation_rendering()
        floor = [i for i in range(model.ngeom) if model.geom_type[i] == mujoco.mjtGeom.mjGEOM_PLANE
                 and model.geom_matid[i] >= 0 and mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_MATERIAL,
                                                                     model.geom_matid[i]) == "grid"]
        self._floor_geoms = np.array(floor if self.domain not in GREY_FLOOR_DOMAINS else [], dtype=np.int64)
        spec = self.env.action_spec()
        self._action_low, self._action_high = spec.minimum, spec.maximum
        self.action_space = gym.spaces.Box(-1.0, 1.0, spec.shape, np.float32)
        self.observation_space = gym.spaces.Box(0, 255, (image_size, image_size, 3), np.uint8)
        self._steps = 0
        self._shares: list[float] = []  # of the frames rendered since the last reset

    # ---- rendering -----------------------------------------------------------------------------
    def render_raw(self) -> np.ndarray:
        self._renderer.update_scene(self.physics.data.ptr, camera=self._camera)
        return self._renderer.render()

    def background_mask(self, image: np.ndarray) -> np.ndarray:
        """(H, W) bool: the pixels a background replaces."""
        if self.mask_kind == "color":
            r, g, b = (image[..., i].astype(np.int16) for i in range(3))
            return (b > g) & (b > r)
        if self._segmenter is None:  # asked for without a background (pixel-share reports)
            import mujoco

            self._segmenter = mujoco.Renderer(self.physics.model.ptr, self.image_size, self.image_size)
            self._segmenter.enable_segmentation_rendering()
        self._segmenter.update_scene(self.physics.data.ptr, camera=self._camera)
        geom = self._segmenter.render()[..., 0]  # (H, W) object ids, -1 where nothing (the sky)
        return (geom == -1) | np.isin(geom, self._floor_geoms)

    def render(self) -> np.ndarray:
        """The observation image; what render_mode="rgb_array" returns (e.g. to RecordVideo)."""
        image = self.render_raw()
        frame = self.background.next_frame()
        if frame is not None:
            mask = self.background_mask(image)
            image[mask] = frame[mask]
            self._shares.append(float(mask.mean()))
        return image

    def episode_background_share(self) -> float | None:
        """Mean share of pixels the background replaced in this episode's frames, the ones a policy
        saw (None without a background); the paper gives it per domain (text_pixel_share)."""
        return float(np.mean(self._shares)) if self._shares else None

    # ---- gym API -------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.env.task.random.seed(seed)
            self.background.reset(seed)
        self.env.reset()
        self._steps = 0
        self._shares = []
        return self.render(), {}

    def step(self, action: np.ndarray):
        action = np.clip(np.asarray(action, dtype=np.float64), -1, 1)
        scaled = self._action_low + (action + 1) / 2 * (self._action_high - self._action_low)
        reward, terminated = 0.0, False
        for _ in range(self.action_repeat):
            time_step = self.env.step(scaled)
            reward += time_step.reward or 0.0
            self._steps += 1
            if time_step.last():
                # DMC ends these tasks only by its time limit: discount stays 1, a truncation.
                terminated = time_step.discount == 0
                break
        truncated = (self._steps >= self.time_limit or time_step.last()) and not terminated
        return self.render(), reward, terminated, truncated, {}

    def provenance(self) -> dict[str, Any]:
        return {"task": self.task_name, "background": self.background.provenance(), "mask": self.mask_kind}

    def close(self) -> None:
        for renderer in (self._renderer, self._segmenter):
            if renderer is not None:
                renderer.close()
