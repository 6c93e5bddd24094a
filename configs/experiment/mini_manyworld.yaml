description: >-
  CPU miniature of the paper's Table 4 (ManyWorld: Dreamer trained with 0/1/2 distractors, TIA with
  1/2, evaluated in-domain and with 3 distractors), with the ManyWorld panels of Fig. 6, Fig. 8 and
  the ManyWorld panel of Fig. 5. About 26 minutes on a 2-core Intel Xeon.
outputs: [table4, fig6, fig8, fig5]
budget: mini
seeds: [0, 1]
# What differs from the paper's settings so that ~1,650 updates (the paper: ~100,000) learn:
overrides:
  - model.width=0.5            # world models of ~0.25M parameters instead of ~1M
  - budget.steps=22500         # 10,000 random prefill steps, then 12,500 collected ones
  - agent.free_nats=1.0        # 3.0 in the paper: on these simple frames the KL sits below 3 nats and the prior would not learn
  - agent.action_init_std=1.0  # 5.0 in the paper: a saturated tanh passes little gradient early on
  - agent.imagine_starts=64    # imagine from 64 posterior states per update instead of all 512
# TIA keeps the paper's lambda_Radv (Table 2: 600 with 1 distractor, 150 with 2) but weighs the
# distractor-only reconstruction by 0.5 instead of 2.0: with 2.0 the distractor model takes over the
# whole reconstruction at this budget (the paper's failure type 1) and the task model never
# captures the target block.
cells:
  - {method: dreamer, env.distractors: 0}
  - {method: dreamer, env.distractors: 1}
  - {method: dreamer, env.distractors: 2}
  - {method: tia, env.distractors: 1, method.lambda_radv: 600.0, method.lambda_os: 0.5}
  - {method: tia, env.distractors: 2, method.lambda_radv: 150.0, method.lambda_os: 0.5}
evaluations:
  - {name: in_domain, episodes: 10}
  - {name: transfer, episodes: 10, env: {distractors: 3}}
references: [random, servo]
