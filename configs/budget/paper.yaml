# The original Dreamer/TIA schedule (reference section 1.1): 1M env steps, 100 updates of a 50x50
# batch per 1000 env steps, one evaluation episode every 5000 env steps.
steps: 1000000
prefill: 5000
pretrain: 100
train_every: 1000
train_steps: 100
batch_size: 50
batch_length: 50
eval_every: 5000
eval_episodes: 1
log_every: 5000
checkpoint_every: 20000
media_every: 100000
