# A CPU-sized DMC schedule: a tenth of the paper's env steps, smaller batches. Combine with a
# narrower model (model.width=0.5) for runs of a few hours on a 2-core machine.
steps: 100000
prefill: 5000
pretrain: 100
train_every: 1000
train_steps: 50
batch_size: 16
batch_length: 50
eval_every: 5000
eval_episodes: 1
log_every: 5000
checkpoint_every: 10000
media_every: 50000
