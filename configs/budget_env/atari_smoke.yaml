# @package _global_
# budget=smoke on Atari: episodes cut at 2,000 frames (500 agent steps), one random episode, two
# updates of the full-size model (31M parameters; a checkpoint is 0.5 GB), one episode of the agent
# and one evaluation episode. The only budget that also sets an env key: without the cut, one
# episode of the untrained agent takes longer than a whole V1 smoke run.
env:
  time_limit: 2000
budget:
  steps: 4000
  prefill: 2000
  pretrain: 1
  train_every: 2000
  train_steps: 1
  batch_size: 4
  batch_length: 16
  eval_every: 4000
  eval_episodes: 1
  log_every: 1000
  checkpoint_every: 4000
  media_every: 0
