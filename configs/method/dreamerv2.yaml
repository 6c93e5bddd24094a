# @package _global_
# DreamerV2 (Atari): the original DreamerV2/ configs.yaml (its defaults, then atari), reference section 5.1.
# This preset also sets the learning hyper-parameters it shares with V1 (agent:).
method:
  name: dreamerv2
  classes: 32  # of each of the model.stoch categorical latents
  kl_balance: 0.8
  kl_direction: original  # the TIA code's KL(prior || post); paper: KL(post || prior) as the DreamerV2 paper
  kl_free: 0.0
  discount_scale: 5.0
  reward_transform: tanh
  weight_decay: 1.0e-6
  actor_entropy_start: 3.0e-3
  actor_entropy_end: 3.0e-4
  imag_gradient_mix_start: 0.1
  imag_gradient_mix_end: 0.0
  schedule_env_steps: 10000000  # 2.5e6 agent steps at action repeat 4
  slow_target_every: 100
  train_noise: 0.0
  eval_noise: 0.001
  oversample_ends: true
  replay_capacity: 2000000  # agent steps (8 GB of 64x64 frames); episodes stay on disk when evicted
agent:
  model_lr: 2.0e-4
  actor_lr: 4.0e-5
  value_lr: 1.0e-4
  adam_eps: 1.0e-5
  grad_clip: 100.0
  kl_scale: 0.1
  horizon: 15
  discount: 0.995
  disclam: 0.95
