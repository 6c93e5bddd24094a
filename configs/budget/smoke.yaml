# A whole run in well under a minute on a 2-core CPU: prefill, a few updates, one evaluation, DONE.
steps: 3000
prefill: ${env.time_limit}
pretrain: 2
train_every: 250
train_steps: 2
batch_size: 4
batch_length: 16
eval_every: 3000
eval_episodes: 1
log_every: 500
checkpoint_every: 500
media_every: 0
