import os
import subprocess
import sys

import pytest

PROBE = ("import os, tia.envs.{module}; "
         "print(os.environ['MUJOCO_GL'], os.environ['LP_NUM_THREADS'])")


@pytest.mark.parametrize("module", ["manyworld", "dmc"])
@pytest.mark.parametrize("user, expected", [({}, "egl 0"),
                                            ({"LP_NUM_THREADS": "2", "MUJOCO_GL": "osmesa"}, "osmesa 2")])
def test_importing_an_env_sets_headless_single_threaded_rendering_unless_the_user_chose(module, user, expected):
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "LP_NUM_THREADS")}
    done = subprocess.run([sys.executable, "-c", PROBE.format(module=module)], env={**env, **user},
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == expected


def test_single_threaded_rasterisation_renders_the_same_pixels():
    code = ("import hashlib, numpy as np\nfrom tia.envs.manyworld import ManyWorldEnv\n"
            "env = ManyWorldEnv(distractors=2)\nframes = [env.reset(seed=0)[0]]\nrng = np.random.default_rng(0)\n"
            "frames += [env.step(rng.uniform(-1, 1, 2))[0] for _ in range(20)]\n"
            "print(hashlib.sha1(np.stack(frames).tobytes()).hexdigest())")
    env = {k: v for k, v in os.environ.items() if k != "LP_NUM_THREADS"}
    digests = {threads: subprocess.run([sys.executable, "-c", code], env={**env, "LP_NUM_THREADS": threads},
                                       capture_output=True, text=True, check=True).stdout for threads in ("0", "2")}
    assert digests["0"] == digests["2"] and digests["0"].strip()
