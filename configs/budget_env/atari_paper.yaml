# @package budget
# budget=paper on Atari: the paper's Atari schedule on the original DreamerV2/ configs.yaml
# (reference sections 5.1, 5.6), in env steps = frames: 100M frames as the paper states (the original
# config runs 3e7), one update of a 50x50 batch every 16 agent steps, 50,000 random agent steps
# first, one evaluation episode every 1e5 frames.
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
