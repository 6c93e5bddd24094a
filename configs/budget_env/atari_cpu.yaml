# @package _global_
# budget=cpu on Atari: the structure of the paper's Atari runs at minutes per run on a 2-core CPU
# (with the experiments' model.width=0.25): 40,000 frames (10,000 agent steps), the first 20,000
# random, then one update of a 16x32 batch every 16 agent steps as the original (about 300
# updates; the paper's schedule about 1.5 million of 50x50). Episodes are cut at 10,000 frames so
# that an evaluation of a policy that has not learned to lose stays short.
env:
  time_limit: 10000
budget:
  steps: 40000
  prefill: 20000
  pretrain: 100
  train_every: 64
  train_steps: 1
  batch_size: 16
  batch_length: 32
  eval_every: 10000
  eval_episodes: 1
  log_every: 2000
  checkpoint_every: 10000
  media_every: 0
