# TIA. lambda_radv / lambda_os default to the paper's Cheetah Run values (the original tia.yaml);
# experiments set the per-domain values of the paper's Table 2.
name: tia
lambda_radv: 20000.0
lambda_os: 1.5
lambda_os_warmup: 0
adversary_iters: 20
adversary_lr: 6.0e-4
distractor_kl_scale: 1.0
reward_scale: 1.0
