description: >-
  The paper's Figs. 10 and 11 and its t-tests: Dreamer without and with natural-video background,
  and TIA with it, on the ten DMC domains (TIA has no lambdas for Cup Catch in the paper's Table 2,
  so only Dreamer runs there). GPU work at the paper budget.
outputs: [fig10, fig11, text_ttest]
budget: paper
seeds: [0, 1, 2, 3, 4]
budgets:
  smoke: {seeds: [0], episodes: 2}  # the structure in minutes: one seed per cell, 2 episodes per evaluation
  cpu: {seeds: [0, 1], episodes: 5, overrides: [model.width_scale=0.25]}  # the structure in a day: see configs/budget/cpu.yaml
grid:
  env: [dmc]
  env.task: [cartpole_swingup, hopper_stand, hopper_hop, cheetah_run, walker_run, walker_walk, walker_stand,
             finger_spin, reacher_easy, cup_catch]
conditions:
  - {method: dreamer, env.background: none}
  - {method: dreamer, env.background: video}
  - {method: tia, env.background: video}
exclude:
  - {method: tia, env.task: cup_catch}
evaluations:
  - {name: in_domain, episodes: 10}
