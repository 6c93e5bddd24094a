# TIA. lambda_radv / lambda_os are the paper's Cheetah Run values (the original tia.yaml), kept where
# configs/lambdas.yaml (the paper's Table 2) has no entry for the domain; where it has one, its values
# replace these unless a cell or the command line sets them.
name: tia
lambda_radv: 20000.0
lambda_os: 1.5
lambda_os_warmup: 0
adversary_iters: 20
adversary_lr: 6.0e-4
distractor_kl_scale: 1.0
reward_scale: 1.0
