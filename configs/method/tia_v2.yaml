# @package _global_
# TIA on DreamerV2 (Atari): DreamerV2's settings plus the paper's Atari lambdas (Table 2: lambda_Radv
# 2000, applied to the reward and the discount adversaries as the original; lambda_Os 1.0).
defaults:
  - dreamerv2
  - _self_
method:
  name: tia_v2
  lambda_radv: 2000.0
  lambda_discount_adv: 2000.0
  lambda_os: 1.0
  adversary_iters: 20
  adversary_lr: 2.0e-4
