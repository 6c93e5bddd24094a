"""Speed and memory of the learner: ``python -m tia.bench [options]``.

For each method and model size it prints the updates per second, the share of an update spent in
the world model (its losses and backward pass), TIA's adversary (its inner Adam steps), imagination
(the behaviour learner's rollout, losses and backward pass) and the optimiser steps, the seconds
of one whole training step (replay sampling, the copy to the device, the update and the read of
its metrics, as the trainer runs a phase), the achieved GFLOP/s of the update (FLOPs counted by
torch's flop counter) beside the GFLOP/s of a large fp32 matrix multiply on the same threads in
the same process (the practical limit), the env steps per second of collection (env + rendering
+ policy), and the peak resident memory. Every configuration runs in a fresh subprocess so that
its peak memory is its own.

    python -m tia.bench      # Dreamer and TIA at the ManyWorld and DMC sizes, CPU (and CUDA if present)
    python -m tia.bench --sizes manyworld --methods dreamer,tia,inverse --batch 16x32 --repeats 5
    python -m tia.bench --preset mini   # the CPU miniature's exact settings (mini_manyworld's runs)
    python -m tia.bench --preset dmc_cpu   # a DMC run of paper_dmc budget=cpu (dmc_curves' settings)
    python -m tia.bench --preset mini --methods tia --override model=manyworld_tia   # its TIA at matched capacity
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import re
import resource
import sys
import time
from typing import Any

#: Model-size presets: (config overrides, observation shape, action dim of the env the size is for).
SIZES = {
    "manyworld": ([], (32, 32, 3), 2),
    "dmc": (["env.image_size=64", "env.time_limit=1000", "env.action_repeat=2"], (64, 64, 3), 6),
    "atari": (["env=atari"], (64, 64, 1), 18),
}
#: Presets: the experiment whose settings (overrides, at its own budget unless one is given) a preset
#: measures, and its size and threads.
PRESETS = {"mini": {"experiment": "mini_manyworld", "size": "manyworld", "threads": 1},
           "dmc_cpu": {"experiment": "dmc_curves", "budget": "cpu", "size": "dmc", "threads": 1}}
MATMUL_SIZE = 4096
#: Sizes whose env collection is timed with the size's policy (DMC's envs: ``--sections envs``).
COLLECTED_SIZES = ("manyworld", "atari")
#: What the benchmark can print: the learner's update and collection table, DMC env throughput.
SECTIONS = ("learner", "envs")


def preset_overrides(name: str, method: str) -> list[str]:
    """The config overrides of a preset for one method: its budget (else its experiment's), the
    experiment's shared overrides, that budget's own (``budgets.<budget>.overrides``) and the model
    that the experiment's cells of ``method`` name (``model: ...``), read from the experiment file so
    the benchmark measures exactly what that experiment trains."""
    import yaml

    from tia.config import config_dir

    experiment = PRESETS[name]["experiment"]
    spec = yaml.safe_load((config_dir() / "experiment" / f"{experiment}.yaml").read_text())
    if "extends" in spec:  # its settings are the pipeline's to merge (tia does not import pipeline)
        raise ValueError(f"preset '{name}': experiment {experiment} extends {spec['extends']}, whose settings a "
                         f"preset does not merge; name an experiment without 'extends:'")
    budget = PRESETS[name].get("budget", spec.get("budget", "paper"))
    own = ((spec.get("budgets") or {}).get(budget) or {}).get("overrides", [])
    cells = [cell for cell in spec.get("cells", []) if cell.get("method") == method]
    models = sorted({cell["model"] for cell in cells if "model" in cell})
    if len(models) > 1:
        raise ValueError(f"preset '{name}': the cells of {method} in {experiment} name several models "
                         f"({', '.join(models)}); a preset measures one")
    return [f"budget={budget}", *spec.get("overrides", []), *own, *(f"model={m}" for m in models)]


def config_overrides(method: str, size: str, overrides: list[str]) -> list[str]:
    """What a configuration measures: ``method`` at ``size``, then ``overrides`` (a preset's, the
    command line's ``--override``)."""
    return [f"method={method}", f"model={size}_{method}", *SIZES[size][0], *overrides]


def matmul_gflops(device: str, repeats: int = 5) -> float:
    import torch

    a = torch.randn(MATMUL_SIZE, MATMUL_SIZE, device=device)
    b = torch.randn(MATMUL_SIZE, MATMUL_SIZE, device=device)
    best = float("inf")
    for _ in range(repeats + 1):
        _sync(device)
        start = time.perf_counter()
        a @ b
        _sync(device)
        best = min(best, time.perf_counter() - start)
    return 2 * MATMUL_SIZE**3 / best / 1e9


def _sync(device: str) -> None:
    import torch

    if device.startswith("cuda"):
        torch.cuda.synchronize()


def _measure(method: str, size: str, device: str, threads: int, batch: tuple[int, int] | None,
             repeats: int, env_steps: int, overrides: list[str]) -> dict[str, Any]:
    import numpy as np
    import torch
    from torch.utils.flop_counter import FlopCounterMode

    from tia.agents.agent import Agent
    from tia.config import load
    from tia.malloc import retain_freed_memory
    from tia.train import to_batch

    if threads:
        torch.set_num_threads(threads)
    retain_freed_memory()  # as the trainer does
    _, obs_shape, action_dim = SIZES[size]
    config = load(config_overrides(method, size, overrides))
    batch_size, length = batch or (config.budget.batch_size, config.budget.batch_length)
    torch.manual_seed(0)
    agent = Agent(config, obs_shape, action_dim, device)
    rng = np.random.default_rng(0)
    data = to_batch({"obs": rng.integers(0, 256, (batch_size, length, *obs_shape), dtype=np.uint8),
                     "action": rng.uniform(-1, 1, (batch_size, length, action_dim)).astype(np.float32),
                     "reward": rng.uniform(0, 1, (batch_size, length)).astype(np.float32),
                     "discount": np.ones((batch_size, length), np.float32)}, torch.device(device))
    wm = agent.world_model
    adversary_s = [0.0]
    if hasattr(wm, "fit_adversaries"):  # time TIA's inner adversary steps inside the world-model part
        fit_adversaries = wm.fit_adversaries

        def timed_fit_adversaries(*args):
            _sync(device)
            start = time.perf_counter()
            out = fit_adversaries(*args)
            _sync(device)
            adversary_s[0] += time.perf_counter() - start
            return out

        wm.fit_adversaries = timed_fit_adversaries

    def update() -> tuple[float, float, float, float]:
        """Seconds of (world model without the adversary, adversary, imagination, optimiser steps)."""
        adversary_s[0] = 0.0
        _sync(device)
        t0 = time.perf_counter()
        agent.optimizers.zero_grad()
        post, _ = wm.compute_gradients(data, agent.optimizers, 0)
        _sync(device)
        t1 = time.perf_counter()
        agent.behavior.compute_gradients(wm, agent.imagination_start_states(post), 0)
        _sync(device)
        t2 = time.perf_counter()
        agent.apply_gradients()
        _sync(device)
        return t1 - t0 - adversary_s[0], adversary_s[0], t2 - t1, time.perf_counter() - t2

    update()  # warm-up: allocator, kernels, oneDNN primitives
    with FlopCounterMode(display=False) as counter:
        update()
    flops = counter.get_total_flops()
    times = np.array([update() for _ in range(repeats)])
    total = float(np.median(times.sum(1)))
    shares = times.sum(0) / times.sum()
    limit = matmul_gflops(device)
    result = {"method": method, "size": size, "device": device, "threads": torch.get_num_threads(),
              "batch": f"{batch_size}x{length}", "world_model_params": agent.parameter_counts()["world_model"],
              "world_model_share": shares[0], "adversary_share": shares[1], "imagination_share": shares[2],
              "optimizer_share": shares[3], "update_s": total, "updates_per_s": 1 / total, "update_gflop": flops / 1e9,
              "achieved_gflops": flops / total / 1e9, "matmul_gflops": limit,
              "fraction_of_matmul": flops / total / 1e9 / limit}
    result["train_step_s"] = _train_step_time(agent, config, device, batch_size, length, obs_shape, repeats)
    if size in COLLECTED_SIZES:
        result["collect_env_steps_per_s"] = _collection_rate(agent, config, env_steps)
    if device.startswith("cuda"):
        result["peak_gpu_mem_gib"] = torch.cuda.max_memory_allocated() / 2**30
    result["peak_rss_gib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    return result


def _train_step_time(agent, config, device: str, batch_size: int, length: int, obs_shape, repeats: int) -> float:
    """Seconds per update of a training phase as the trainer runs it: replay sampling (on the GPU
    with cuda.replay_on_device), the copy to the device, the update, and the phase's one read of
    its summed metrics."""
    import tempfile

    import numpy as np
    import torch

    from tia.replay import Replay
    from tia.train import to_batch

    rng = np.random.default_rng(1)
    on_device = device.startswith("cuda") and config.cuda.replay_on_device
    with tempfile.TemporaryDirectory() as folder:
        replay = Replay(folder, torch.device(device) if on_device else None)
        for _ in range(max(2, batch_size // 10)):
            steps = length + 10
            replay.add({"obs": rng.integers(0, 256, (steps, *obs_shape), dtype=np.uint8),
                        "action": rng.uniform(-1, 1, (steps, agent.action_dim)).astype(np.float32),
                        "reward": rng.uniform(0, 1, steps).astype(np.float32), "discount": np.ones(steps, np.float32)})
        sample = replay.sample_tensors if on_device else replay.sample

        def phase(updates: int) -> float:
            _sync(device)
            start = time.perf_counter()
            sums = None
            for _ in range(updates):
                metrics = agent.update(to_batch(sample(batch_size, length, rng), device))
                values = torch.stack(list(metrics.values())).double()
                sums = values if sums is None else sums + values
            sums.tolist()
            return (time.perf_counter() - start) / updates

        phase(1)  # warm-up
        return phase(max(repeats, 1))


def _collection_rate(agent, config, steps: int) -> float:
    """Env steps per second of the exploring policy on the env (rendering included)."""
    from tia.envs import make_env
    from tia.rollout import AgentPolicy

    env = make_env(config.env)
    policy = AgentPolicy(agent, explore=True)
    obs, _ = env.reset(seed=0)
    policy.reset(env, 0)
    start = time.perf_counter()
    for _ in range(steps):
        obs, _, terminated, truncated, _ = env.step(policy.act(obs))
        if terminated or truncated:
            obs, _ = env.reset()
            policy.reset(env, 0)
    return steps * config.env.action_repeat / (time.perf_counter() - start)


def env_throughput(task: str, background: str, mask: str, steps: int) -> dict[str, Any]:
    """Agent steps per second of one DMC env (physics x action repeat, rendering, compositing)."""
    import numpy as np

    from tia.envs.dmc import DMCEnv

    env = DMCEnv(task, background=background, mask=mask, seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, *env.action_space.shape))
    env.reset(seed=0)
    for action in actions[:20]:  # warm-up
        env.step(action)
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset(seed=1)
    rate = steps / (time.perf_counter() - start)
    env.close()
    return {"task": task, "background": background, "mask": mask, "agent_steps_per_s": rate}


def env_table(steps: int) -> str:
    from tia.envs.pixel_share import DOMAIN_TASKS

    lines = [f"{'domain':<12} {'mask':<13}" + "".join(f"{b:>10}" for b in ("none", "noise", "video"))
             + "   (agent steps/s, action repeat 2, 64x64)"]
    for domain, task in DOMAIN_TASKS.items():
        for mask in ("color", "segmentation"):
            rates = [env_throughput(task, b, mask, steps)["agent_steps_per_s"] for b in ("none", "noise", "video")]
            lines.append(f"{domain:<12} {mask:<13}" + "".join(f"{r:>10.0f}" for r in rates))
    return "\n".join(lines)


def _worker(queue, kwargs) -> None:
    try:
        queue.put(_measure(**kwargs))
    except Exception as error:  # reported in the table, the other configurations go on
        queue.put({"method": kwargs["method"], "size": kwargs["size"], "device": kwargs["device"],
                   "error": f"{type(error).__name__}: {error}"})


def run_isolated(**kwargs) -> dict[str, Any]:
    context = mp.get_context("spawn")
    queue = context.Queue()
    process = context.Process(target=_worker, args=(queue, kwargs))
    process.start()
    result = queue.get()
    process.join()
    return result


COLUMNS = [("method", "{}"), ("size", "{}"), ("device", "{}"), ("threads", "{}"), ("batch", "{}"),
           ("world_model_params", "{:,}"), ("updates_per_s", "{:.2f}"), ("world_model_share", "{:.0%}"),
           ("adversary_share", "{:.0%}"), ("imagination_share", "{:.0%}"), ("optimizer_share", "{:.0%}"),
           ("train_step_s", "{:.3f}"), ("achieved_gflops", "{:.1f}"), ("matmul_gflops", "{:.1f}"),
           ("fraction_of_matmul", "{:.0%}"), ("collect_env_steps_per_s", "{:.0f}"), ("peak_rss_gib", "{:.2f}"),
           ("peak_gpu_mem_gib", "{:.2f}")]


def format_table(results: list[dict[str, Any]]) -> str:
    columns = [c for c in COLUMNS if any(c[0] in r for r in results)]
    rows = [[fmt.format(r[key]) if key in r else "-" for key, fmt in columns] for r in results]
    header = [key for key, _ in columns]
    widths = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(header)]
    lines = [" | ".join(h.ljust(w) for h, w in zip(header, widths)),
             "-|-".join("-" * w for w in widths)]
    lines += [" | ".join(cell.ljust(w) for cell, w in zip(row, widths)) for row in rows]
    lines += [f"{r['method']} {r['size']} {r['device']}: {r['error']}" for r in results if "error" in r]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--preset", default=None, choices=sorted(PRESETS),
                        help="an experiment's exact settings: mini = mini_manyworld (ManyWorld size, its budget's "
                             "batch, its overrides, the model its cells name per method, 1 thread), dmc_cpu = "
                             "dmc_curves at budget=cpu (DMC size, 1 thread); --sizes, --batch and --threads are "
                             "then not used")
    parser.add_argument("--methods", default="dreamer,tia",
                        help="comma-separated: dreamer, tia, inverse (ManyWorld and DMC sizes), dreamerv2, tia_v2 "
                             "(Atari size); a method without a preset at a size is skipped there")
    parser.add_argument("--sizes", default="manyworld,dmc", help=f"comma-separated: {', '.join(SIZES)}")
    parser.add_argument("--devices", default="auto", help="comma-separated: cpu, cuda, auto (cpu, and cuda if present)")
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    parser.add_argument("--batch", default=None, help="BxT (default: the paper's 50x50)")
    parser.add_argument("--repeats", type=int, default=3, help="timed updates per configuration (median)")
    parser.add_argument("--env-steps", type=int, default=500,
                        help="agent steps of collection timed at the ManyWorld and Atari sizes")
    parser.add_argument("--json", default=None, help="also write the results to this file")
    parser.add_argument("--sections", default=",".join(SECTIONS), help="learner, envs (DMC env throughput)")
    parser.add_argument("--env-agent-steps", type=int, default=300, help="timed steps per DMC env")
    parser.add_argument("--override", action="append", default=[], metavar="KEY=VALUE",
                        help="a config override of every configuration measured, after the preset's "
                             "(e.g. model=manyworld_tia: TIA at matched capacity); repeatable")
    args = parser.parse_args(argv)
    methods, sizes, sections = args.methods.split(","), args.sizes.split(","), args.sections.split(",")
    devices = args.devices.split(",")
    from tia.config import METHODS, ConfigError, config_dir, load

    for name, given, valid in (("method", methods, tuple(METHODS)), ("size", sizes, tuple(SIZES)),
                               ("section", sections, SECTIONS), ("device", devices, ("auto", "cpu", "cuda"))):
        bad = [x for x in given if x not in valid]
        if bad:
            parser.error(f"unknown {name} '{bad[0]}'; valid choices: {', '.join(valid)}")
    shape = re.fullmatch(r"(\d+)x(\d+)", args.batch.lower()) if args.batch else None
    if args.batch and not shape:
        parser.error(f"--batch '{args.batch}' is not BxT (batch x sequence length, e.g. 50x50)")
    batch = (int(shape[1]), int(shape[2])) if shape else None
    preset_methods: dict[str, list[str]] = {}
    if args.preset:
        preset = PRESETS[args.preset]
        sizes, batch, args.threads = [preset["size"]], None, preset["threads"]
        try:
            preset_methods = {method: preset_overrides(args.preset, method) for method in methods}
        except ValueError as error:
            parser.error(str(error))
    for method in methods:  # a bad override is named before any configuration is measured
        for size in sizes:
            if (config_dir() / "model" / f"{size}_{method}.yaml").is_file():
                try:
                    load(config_overrides(method, size, [*preset_methods.get(method, []), *args.override]))
                except ConfigError as error:
                    parser.error(f"{method} at the {size} size: {error}")
    import torch

    if "cuda" in devices and not torch.cuda.is_available():
        parser.error("device 'cuda' asked for, but torch sees no CUDA device here")
    if "auto" in devices:
        devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    results = []
    if "learner" in sections:
        for device in devices:
            for size in sizes:
                for method in methods:
                    if not (config_dir() / "model" / f"{size}_{method}.yaml").is_file():
                        print(f"skipping {method} at the {size} size: no model preset", file=sys.stderr)
                        continue
                    print(f"measuring {method} at the {size} size on {device} ...", file=sys.stderr, flush=True)
                    results.append(run_isolated(method=method, size=size, device=device, threads=args.threads,
                                                batch=batch, repeats=args.repeats, env_steps=args.env_steps,
                                                overrides=[*preset_methods.get(method, []), *args.override]))
        print(format_table(results))
    if "envs" in sections:
        print(env_table(args.env_agent_steps))
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(results, handle, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
