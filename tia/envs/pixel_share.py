"""Share of pixels a background replaces, per DMC domain and mask kind.

    python -m tia.envs.pixel_share [--frames 100] [--seed 0]

For each paper domain, renders ``frames`` observations of a uniform-random episode from camera 0
and reports the mean share of background pixels under the colour rule (the original's, on its
recoloured assets) and under the segmentation mask, beside the paper's figures where it gives one
(results/paper_reference.yaml: Walker 63 %, Hopper 77 %, Cheetah 83 %).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import yaml

from tia.envs.dmc import TASKS, DMCEnv

#: One task per domain (the share depends on the domain's scene and camera, not the task).
DOMAIN_TASKS = {}
for _task, (_domain, _) in TASKS.items():
    DOMAIN_TASKS.setdefault(_domain, _task)
PAPER_REFERENCE = Path(__file__).resolve().parents[2] / "results" / "paper_reference.yaml"


def pixel_share(task: str, mask: str, frames: int, seed: int) -> float:
    env = DMCEnv(task, mask=mask, background="none", seed=seed)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    shares = []
    for _ in range(frames):
        shares.append(env.background_mask(env.render_raw()).mean())
        env.step(rng.uniform(-1, 1, env.action_space.shape))
    env.close()
    return float(np.mean(shares))


def paper_shares() -> dict[str, float]:
    if not PAPER_REFERENCE.exists():
        return {}
    cells = yaml.safe_load(PAPER_REFERENCE.read_text()).get("text_pixel_share", {}).get("cells", [])
    return {c["domain"]: c["percent"] for c in cells}


def table(frames: int, seed: int) -> list[dict]:
    paper = paper_shares()
    return [{"domain": domain, "task": task, "color": pixel_share(task, "color", frames, seed),
             "segmentation": pixel_share(task, "segmentation", frames, seed), "paper": paper.get(domain)}
            for domain, task in DOMAIN_TASKS.items()]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=100, help="observations per domain")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print(f"{'domain':<12} {'colour rule':>12} {'segmentation':>13} {'paper':>7}")
    for row in table(args.frames, args.seed):
        paper = f"{row['paper']}%" if row["paper"] is not None else "-"
        print(f"{row['domain']:<12} {row['color']:>11.0%} {row['segmentation']:>13.0%} {paper:>7}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
