"""ManyWorld: push the blue block onto the red goal while distractor blocks wander around it.

This is *our* ManyWorld. The paper's environment is not part of the TIA code release, and the public
`geyang/many-world` package differs (its distractors are driven by extra action dimensions, its reward
is a progress difference that sums to a few tenths). What the paper states is kept: a blue target
block the agent moves, a translucent red goal sphere, N distractor blocks in other colours, physical
collisions off but visual occlusion on, 32x32x3 RGB observations.

Scene (MuJoCo, seen straight down by an orthographic camera that spans the 0.6 m square arena):

* target block: blue, 10 cm square (about 5 px at 32x32), x/y slide joints, action = the two motor
  commands in [-1, 1]. Damping makes it velocity-controlled: a full command settles at 1 m/s within
  0.1 s; one env step is 0.05 s (5 physics steps of 10 ms), so the block moves up to 5 cm per step.
* goal: red sphere of radius 5.5 cm, alpha 0.8, drawn above everything. It sits at the centre, or,
  with ``goal_range`` > 0, uniformly in [-goal_range, goal_range]^2 at every reset.
* distractors (0 to 3): yellow, green and purple blocks of the same size (``distractor_colours``
  picks others from ``PALETTE``), drawn *above* the target block so they hide it when they overlap.
  Each chases a random waypoint at its own speed with its own random generator, seeded at reset from
  the reset seed: their motion never depends on the action.
* blocks start uniformly in [-0.2, 0.2]^2 m.

Reward per env step: ``exp(-d / 0.2)`` in (0, 1], with ``d`` the block-goal distance in metres.
Episodes last ``time_limit`` = 250 env steps (truncation only, never termination); with
``action_repeat`` the agent decides every few env steps and receives the summed rewards. Returns
lie in [0, 250], the scale of the paper's Table 4: the scripted servo policy
(:mod:`tia.envs.policies`) scores about 242-246, the uniform random policy about 90 with the goal
at the centre (about 80 with goal_range 0.2).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from tia.envs import rendering

rendering.configure()

import gymnasium as gym
import mujoco
import numpy as np

from tia.config import DISTRACTOR_COLOURS, ConfigError, ManyWorldConfig
from tia.envs import check_render_mode

ARENA_HALF = 0.3  # half-width of the visible floor, metres
BLOCK_HALF = 0.05  # half-width of every block
JOINT_RANGE = ARENA_HALF - BLOCK_HALF  # blocks stay fully inside the picture
SPAWN_RANGE = 0.2
GOAL_RADIUS = 0.055  # big and opaque enough that reconstruction cannot ignore it at 32x32
REWARD_LENGTH_SCALE = 0.2
PHYSICS_STEPS_PER_ENV_STEP = 5
#: RGBA of the distractor colours (the names of ``tia.config.DistractorColour``). Purple is the
#: nearest to the target's blue (0 0.35 1), nearer than to the floor; black the farthest of the four.
PALETTE = {"yellow": "1 0.85 0.1 1", "green": "0.15 0.75 0.15 1", "purple": "0.6 0.25 0.85 1", "black": "0.1 0.1 0.1 1"}
MAX_DISTRACTORS = len(DISTRACTOR_COLOURS)
DISTRACTOR_SPEED_RANGE = (0.4, 0.9)  # fraction of the target block's top speed


def check_config(env: ManyWorldConfig) -> None:
    """Fail early on a distractor count the scene cannot hold, or one without a colour for each block."""
    if not 0 <= env.distractors <= MAX_DISTRACTORS:
        raise ConfigError(f"'env.distractors' must be in 0..{MAX_DISTRACTORS}, got {env.distractors}")
    if len(env.distractor_colours) < env.distractors:
        raise ConfigError(f"'env.distractor_colours' names {len(env.distractor_colours)} colours for "
                          f"{env.distractors} distractors; give one per block (from {', '.join(PALETTE)})")


def _block(name: str, rgba: str, height: float) -> str:
    return f"""
    <body name="{name}" pos="0 0 {height}">
      <joint name="{name}_x" type="slide" axis="1 0 0"/>
      <joint name="{name}_y" type="slide" axis="0 1 0"/>
      <geom type="box" size="{BLOCK_HALF} {BLOCK_HALF} 0.005" rgba="{rgba}" mass="0.1"/>
    </body>"""


def scene_xml(distractors: int, colours: Sequence[str] = DISTRACTOR_COLOURS) -> str:
    """MJCF of a ManyWorld scene with ``distractors`` distractor blocks of the first ``colours``."""
    bodies = [_block("target", "0 0.35 1 1", 0.02)]
    bodies += [_block(f"distractor{i}", PALETTE[colours[i]], 0.04 + 0.02 * i) for i in range(distractors)]
    motors = [f'<motor joint="{b}_{axis}" gear="1" ctrlrange="-1 1"/>'
              for b in ["target"] + [f"distractor{i}" for i in range(distractors)] for axis in "xy"]
    return f"""
<mujoco model="manyworld">
  <option timestep="0.01"/>
  <visual>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.5 0.5 0.5" diffuse="0.5 0.5 0.5" specular="0 0 0"/>
  </visual>
  <default>
    <geom contype="0" conaffinity="0"/>
    <joint damping="0.1" limited="true" range="{-JOINT_RANGE} {JOINT_RANGE}"/>
  </default>
  <worldbody>
    <camera name="top" pos="0 0 1" xyaxes="1 0 0 0 1 0" projection="orthographic" fovy="{2 * ARENA_HALF}"/>
    <geom name="floor" type="box" size="{ARENA_HALF} {ARENA_HALF} 0.005" pos="0 0 -0.005" rgba="0.86 0.86 0.86 1"/>
    {''.join(bodies)}
    <body name="goal" mocap="true" pos="0 0 0.2">
      <geom type="sphere" size="{GOAL_RADIUS}" rgba="1 0.1 0.1 0.8"/>
    </body>
  </worldbody>
  <actuator>{''.join(motors)}</actuator>
</mujoco>"""


class ManyWorldEnv(gym.Env):
    """Gymnasium env; see the module docstring for the scene, reward and episode length."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, distractors: int = 0, image_size: int = 32, time_limit: int = 250, action_repeat: int = 2,
                 goal_range: float = 0.0, distractor_colours: Sequence[str] = DISTRACTOR_COLOURS,
                 render_mode: str | None = None):
        if not 0 <= distractors <= MAX_DISTRACTORS:
            raise ValueError(f"distractors must be in 0..{MAX_DISTRACTORS}, got {distractors}")
        unknown = [colour for colour in distractor_colours[:distractors] if colour not in PALETTE]
        if len(distractor_colours) < distractors or unknown:
            raise ValueError(f"need a colour per distractor from {', '.join(PALETTE)}, got {list(distractor_colours)}")
        check_render_mode(render_mode, self.metadata)
        self.distractors = distractors
        self.image_size = image_size
        self.time_limit = time_limit
        self.action_repeat = action_repeat
        self.goal_range = goal_range
        self.model = mujoco.MjModel.from_xml_string(scene_xml(distractors, distractor_colours))
        # Damping of 1 N s/m on a 0.1 kg block: velocity time constant 0.1 s, top speed 1 m/s.
        self.model.dof_damping[:] = 1.0
        self.data = mujoco.MjData(self.model)
        self._renderer: mujoco.Renderer | None = None
        self._goal_xy = np.zeros(2)
        self._waypoints = np.zeros((distractors, 2))
        self._speeds = np.zeros(distractors)
        self._distractor_rng = np.random.default_rng(0)
        self._steps = 0
        self.observation_space = gym.spaces.Box(0, 255, (image_size, image_size, 3), np.uint8)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.render_mode = render_mode

    # ---- state ---------------------------------------------------------------------------------
    def block_positions(self) -> np.ndarray:
        """(1 + N, 2) x/y positions: the target block first, then the distractors."""
        return self.data.qpos.reshape(-1, 2).copy()

    def target_state(self) -> dict[str, np.ndarray]:
        """True state used by the scripted servo policy: target position/velocity and goal position."""
        return {"position": self.data.qpos[:2].copy(), "velocity": self.data.qvel[:2].copy(),
                "goal": self._goal_xy.copy()}

    def _distance(self) -> float:
        return float(np.linalg.norm(self.data.qpos[:2] - self._goal_xy))

    # ---- gym API -------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        mujoco.mj_resetData(self.model, self.data)
        rng = self.np_random
        self.data.qpos[:] = rng.uniform(-SPAWN_RANGE, SPAWN_RANGE, size=self.model.nq)
        self._goal_xy = rng.uniform(-self.goal_range, self.goal_range, size=2)
        self.data.mocap_pos[0, :2] = self._goal_xy
        # The distractors get a generator of their own so that no action can shift their draws.
        self._distractor_rng = np.random.default_rng(rng.integers(2**63))
        self._waypoints = self._distractor_rng.uniform(-JOINT_RANGE, JOINT_RANGE, size=(self.distractors, 2))
        self._speeds = self._distractor_rng.uniform(*DISTRACTOR_SPEED_RANGE, size=self.distractors)
        mujoco.mj_forward(self.model, self.data)
        self._steps = 0
        return self.render(), {"distance": self._distance()}

    def _distractor_controls(self) -> np.ndarray:
        positions = self.data.qpos[2:].reshape(-1, 2)
        offsets = self._waypoints - positions
        reached = np.linalg.norm(offsets, axis=1) < 0.03
        if reached.any():
            self._waypoints[reached] = self._distractor_rng.uniform(
                -JOINT_RANGE, JOINT_RANGE, size=(int(reached.sum()), 2))
            offsets = self._waypoints - positions
        direction = offsets / np.maximum(np.linalg.norm(offsets, axis=1, keepdims=True), 1e-6)
        return (direction * self._speeds[:, None]).reshape(-1)

    def step(self, action: np.ndarray):
        """``action_repeat`` env steps with the same action (rewards summed), one rendered frame."""
        self.data.ctrl[:2] = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        reward = 0.0
        for _ in range(self.action_repeat):
            if self.distractors:
                self.data.ctrl[2:] = self._distractor_controls()
            mujoco.mj_step(self.model, self.data, nstep=PHYSICS_STEPS_PER_ENV_STEP)
            self._steps += 1
            reward += float(np.exp(-self._distance() / REWARD_LENGTH_SCALE))
            if self._steps >= self.time_limit:
                break
        truncated = self._steps >= self.time_limit
        return self.render(), reward, False, truncated, {"distance": self._distance()}

    def render(self) -> np.ndarray:
        """The observation image; what render_mode="rgb_array" returns (e.g. to RecordVideo)."""
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.image_size, self.image_size)
        self._renderer.update_scene(self.data, camera="top")
        return self._renderer.render()  # (H, W, 3) uint8, rows top-down

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
