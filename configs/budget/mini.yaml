# CPU miniature of the ManyWorld experiments: about 1,900 updates of a 16 x 32 batch per run
# (the paper's schedule: ~100,000 updates of 50 x 50). A long random prefill and pretraining let
# the world model settle before the policy starts collecting.
steps: 25000
prefill: 10000
pretrain: 400
train_every: 250
train_steps: 25
batch_size: 16
batch_length: 32
eval_every: 2500
eval_episodes: 5
log_every: 1000
checkpoint_every: 2500
media_every: 0
