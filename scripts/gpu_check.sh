#!/usr/bin/env bash
# The GPU check: does the learner train, resume and run fast on this machine's CUDA device?
#   scripts/gpu_check.sh [out_dir]          (about 5 minutes on one H100)
# 1. smoke runs of Dreamer and TIA on CUDA; 2. a TIA run killed with SIGKILL and resumed on CUDA;
# 3. python -m tia.bench --devices cuda at the ManyWorld and DMC sizes (50x50 batches);
# 4. env steps/s of a short TIA run at the paper's DMC size and schedule (100 updates of 50x50 per
#    1,000 env steps), measured after its prefill and pretraining.
# Prints one table. GPU_CHECK_DEVICE=cpu GPU_CHECK_QUICK=1 runs the same steps tiny, on the CPU (to
# check the script itself where no GPU is lent).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-gpu_check_out}
device=${GPU_CHECK_DEVICE:-cuda}
python=${PYTHON:-$( [ -x .venv/bin/python ] && echo .venv/bin/python || echo python )}
export MUJOCO_GL=${MUJOCO_GL:-egl}
mkdir -p "$out"
if [ "${GPU_CHECK_QUICK:-0}" = 1 ]; then
  small="model.width=0.25 agent.eval_samples=4 budget.steps=750"
  dmc="env.time_limit=100 budget.prefill=100 budget.pretrain=2 budget.steps=600 budget.train_every=100
       budget.train_steps=2 budget.batch_size=4 budget.batch_length=16 model.width=0.25 budget.log_every=100"
  bench="--batch 4x8 --repeats 1 --env-steps 20"
else
  small=""
  dmc="budget.steps=10000 budget.log_every=1000 budget.eval_every=100000 budget.checkpoint_every=100000"
  bench="--repeats 3"
fi
step() { echo "== $1 ($(date +%T))" >&2; }
seconds() { local start=$1; echo $(( $(date +%s) - start )); }

step "smoke runs"
for method in dreamer tia; do
  start=$(date +%s)
  rm -rf "$out/smoke_$method"
  $python -m tia.train method=$method budget=smoke $small device=$device run_dir="$out/smoke_$method" \
    > "$out/smoke_$method.log" 2>&1
  echo "$method $(seconds "$start")" >> "$out/smoke_times.txt"
done

step "kill -9 and resume"
run="$out/resumed_tia"
rm -rf "$run"
args=(method=tia budget=smoke $small budget.steps=3000 budget.checkpoint_every=500 device=$device run_dir="$run")
$python -m tia.train "${args[@]}" > "$out/resume_first.log" 2>&1 &
pid=$!
for _ in $(seq 600); do
  if [ -f "$run/checkpoints/latest.pt" ] && [ "$(wc -l < "$run/metrics.jsonl" 2>/dev/null || echo 0)" -ge 2 ]; then
    break
  fi
  sleep 0.2
done
kill -9 "$pid" 2>/dev/null || true
wait "$pid" 2>/dev/null || true
killed_done=$([ -f "$run/DONE" ] && echo yes || echo no)
$python -m tia.train "${args[@]}" > "$out/resume_second.log" 2>&1
resumed_from=$(grep -o "resuming from env step [0-9,]*" "$out/resume_second.log" | grep -o "[0-9,]*$" || echo "-")

step "benchmark"
$python -m tia.bench --devices "$device" --sizes manyworld,dmc --methods dreamer,tia --sections learner $bench \
  --json "$out/bench.json" > "$out/bench.txt" 2> "$out/bench.log"

step "TIA at the paper's DMC size and schedule"
rm -rf "$out/dmc_tia"
$python -m tia.train method=tia env=dmc budget=paper $dmc device=$device run_dir="$out/dmc_tia" \
  > "$out/dmc_tia.log" 2>&1

$python - "$out" "$device" "$killed_done" "$resumed_from" <<'PY'
import json, sys
from pathlib import Path

out, device, killed_done, resumed_from = Path(sys.argv[1]), *sys.argv[2:]
rows = []
for line in (out / "smoke_times.txt").read_text().split("\n"):
    if line.strip():
        method, seconds = line.split()
        done = (out / f"smoke_{method}" / "DONE").is_file()
        rows.append((f"smoke run, {method}", f"{'finished' if done else 'FAILED'} in {seconds} s"))
resume_ok = (out / "resumed_tia" / "DONE").is_file() and killed_done == "no" and resumed_from != "-"
rows.append(("kill -9 and resume, tia", f"{'ok' if resume_ok else 'FAILED'}: killed before the end: "
             f"{killed_done == 'no'}, resumed from env step {resumed_from}"))
for r in json.loads((out / "bench.json").read_text()):
    if "error" in r:
        rows.append((f"bench {r['method']} {r['size']}", "ERROR " + r["error"]))
        continue
    memory = f", GPU memory {r['peak_gpu_mem_gib']:.1f} GiB" if "peak_gpu_mem_gib" in r else ""
    rows.append((f"bench {r['method']} {r['size']} {r['batch']}",
                 f"{r['updates_per_s']:.2f} updates/s, whole step {r['train_step_s'] * 1000:.0f} ms, "
                 f"{r['achieved_gflops']:.0f} GFLOP/s = {r['fraction_of_matmul']:.0%} of the matmul{memory}"))
lines = [json.loads(l) for l in (out / "dmc_tia" / "metrics.jsonl").read_text().splitlines() if "time/wall" in l]
timed = [l for l in lines if l["updates"] > lines[0]["updates"]] if lines else []
if len(timed) >= 2:
    first, last = timed[0], timed[-1]
    rate = (last["env_step"] - first["env_step"]) / (last["time/wall"] - first["time/wall"])
    updates = (last["updates"] - first["updates"]) / (last["time/wall"] - first["time/wall"])
    rows.append(("TIA, paper DMC size and schedule", f"{rate:.0f} env steps/s ({updates:.1f} updates/s) from env "
                 f"step {first['env_step']:,} to {last['env_step']:,}; target 300"))
else:
    rows.append(("TIA, paper DMC size and schedule", "FAILED (see dmc_tia.log)"))
gpu = json.loads((out / "dmc_tia" / "provenance.json").read_text())["sessions"][-1]["machine"].get("gpu", device)
print(f"GPU check on {gpu}")
width = max(len(name) for name, _ in rows)
for name, value in rows:
    print(f"  {name:<{width}}  {value}")
PY
