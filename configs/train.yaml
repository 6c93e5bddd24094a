# One run of the learner. Pick presets and override any key on the command line:
#   python -m tia.train method=tia env=manyworld env.distractors=2 budget=smoke seed=0 run_dir=runs/x
# Every key is documented in tia/config.py (the dataclass of the same name).
# This file's own values come first so that a preset may change them: the DreamerV2 methods set
# their learning hyper-parameters under agent: (configs/method/dreamerv2.yaml).
defaults:
  - _self_
  - method: dreamer
  - env: manyworld
  - model: ${env}_${method}   # model sizes depend on the env family and the method
  - budget: paper
  # An env family may refine a budget (configs/budget_env/<env>_<budget>.yaml): budget=paper on Atari is
  # the paper's Atari schedule, not its DMC one.
  - optional budget_env: ${env}_${budget}

# Every model preset at the paper's widths; a budget's experiments may scale them all (tia/config.py ModelConfig).
model:
  width_scale: 1.0

seed: 0
run_dir: null
device: auto
threads: 0
logger: none  # tensorboard: also write TensorBoard event files into the run directory
stop_at: null  # an env step: stop there, checkpointed, to resume later (or branch: python -m tia.branch)
# Speed options on a CUDA device (ignored on the CPU; tia/config.py CudaConfig).
cuda:
  tf32: true
  bf16: false
  fused_adam: true
  replay_on_device: true

# Learning hyper-parameters shared by every method: the original dmc config (reference section 1.11);
# the DreamerV2 methods replace some (their presets) and do not read the V1 actor's.
agent:
  model_lr: 6.0e-4
  actor_lr: 8.0e-5
  value_lr: 8.0e-5
  adam_eps: 1.0e-7
  grad_clip: 100.0
  free_nats: 3.0
  kl_scale: 1.0
  horizon: 15
  discount: 0.99
  disclam: 0.95
  expl_amount: 0.3
  action_init_std: 5.0
  action_mean_scale: 5.0
  action_min_std: 1.0e-4
  eval_samples: 100
  imagine_starts: 0
  pretrain_actor: true  # the pretraining updates train the actor too
  pretrain_value: true  # and the value head
