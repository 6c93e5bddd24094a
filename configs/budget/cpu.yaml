# The DMC experiments' CPU miniature (their budgets.cpu entries add 2 seeds, 5 evaluation episodes
# and model.width_scale=0.25): the structure of every DMC table and figure in about a day of a
# 2-core CPU (paper_dmc: 108 runs), not the paper's results. 20 episodes of 1000 env steps, the
# first 5 random, then 25 updates of a 16x50 batch per episode: 475 updates (the paper: 1M env
# steps, 100 updates of 50x50 per episode, 99,600 updates).
steps: 20000
prefill: 5000
pretrain: 100
train_every: 1000
train_steps: 25
batch_size: 16
batch_length: 50
eval_every: 2500
eval_episodes: 1
log_every: 1000
checkpoint_every: 5000
media_every: 0
