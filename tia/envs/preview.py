"""See what the agent sees: a PNG contact sheet and an mp4 of an env's observations.

    python -m tia.envs.preview env=dmc env.task=cheetah_run env.background=video [frames=48] [out=preview] [seed=0]
    python -m tia.envs.preview env=atari env.game=demon_attack

Any env preset (``env=``, default manyworld) and its ``env.<key>=value`` work. The frames come from a
uniform-random policy (seeded); grayscale frames are shown in grey; the files are ``<out>.png`` and
``<out>.mp4``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from tia.config import ConfigError, env_from_dict, env_preset, parse_command_options
from tia.envs import make_env
from tia.envs.policies import RandomPolicy

OPTIONS = ("env", "frames", "out", "seed")
INTEGER_OPTIONS = ("frames", "seed")


def collect(env, frames: int, seed: int) -> np.ndarray:
    policy = RandomPolicy()
    obs, _ = env.reset(seed=seed)
    policy.reset(env, seed)
    out = [obs]
    while len(out) < frames:
        obs, _, terminated, truncated, _ = env.step(policy.act(obs))
        out.append(obs)
        if terminated or truncated:
            obs, _ = env.reset(seed=seed + len(out))
            out.append(obs)
    images = np.stack(out[:frames])  # (N, H, W, C)
    return np.repeat(images, 3, -1) if images.shape[-1] == 1 else images  # (N, H, W, 3)


def write_png(frames: np.ndarray, path: Path, columns: int = 8, scale: int = 2) -> None:
    from PIL import Image

    rows = -(-len(frames) // columns)
    pad = np.zeros((rows * columns - len(frames), *frames.shape[1:]), np.uint8)
    grid = np.concatenate([frames, pad]).reshape(rows, columns, *frames.shape[1:])
    sheet = grid.transpose(0, 2, 1, 3, 4).reshape(rows * frames.shape[1], columns * frames.shape[2], 3)
    Image.fromarray(sheet).resize((sheet.shape[1] * scale, sheet.shape[0] * scale), Image.NEAREST).save(path)


def write_mp4(frames: np.ndarray, path: Path, fps: int = 25, scale: int = 4) -> None:
    import av

    with av.open(str(path), "w") as container:
        stream = container.add_stream("libx264", rate=fps)
        stream.height, stream.width = frames.shape[1] * scale, frames.shape[2] * scale
        stream.pix_fmt = "yuv420p"
        for frame in frames:
            big = frame.repeat(scale, 0).repeat(scale, 1)
            container.mux(stream.encode(av.VideoFrame.from_ndarray(big, format="rgb24")))
        container.mux(stream.encode(None))


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if any(a in ("-h", "--help") for a in args):
        print(__doc__)
        return 0
    try:
        options, env_overrides = parse_command_options(args, OPTIONS, INTEGER_OPTIONS)
        config = env_from_dict({**env_preset(options.get("env", "manyworld")), **env_overrides})
        frames, seed = options.get("frames", 48), options.get("seed", 0)
    except ConfigError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    env = make_env(config, seed)
    images = collect(env, frames, seed)
    out = Path(options.get("out", "preview"))
    out.parent.mkdir(parents=True, exist_ok=True)
    write_png(images, out.with_suffix(".png"))
    write_mp4(images, out.with_suffix(".mp4"))
    print(f"wrote {out.with_suffix('.png')} and {out.with_suffix('.mp4')} ({frames} frames of {config.name})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
