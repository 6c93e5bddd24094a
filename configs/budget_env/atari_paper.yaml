# @package budget
# budget=paper on Atari: the paper's Atari schedule on the original DreamerV2/ configs.yaml
# (reference sections 5.1, 5.6), in env steps = frames: 100M frames as the paper states (the original
# config runs 3e7), one update of a 50x50 batch every 16 agent steps, 50,000 random agent steps
# first, one evaluation episode every 1e5 frames. Draws use the newest 2e6 agent steps
# (method.replay_capacity, 8 GB in memory), but every episode stays in the run's replay/ folder:
# 25M agent steps of 64x64 frames, about 100 GB of disk per run.
steps: 100000000
prefill: 200000
pretrain: 0
train_every: 64
train_steps: 1
batch_size: 50
batch_length: 50
eval_every: 100000
eval_episodes: 1
log_every: 10000
checkpoint_every: 1000000
media_every: 1000000
