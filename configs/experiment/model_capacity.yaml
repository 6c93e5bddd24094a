description: >-
  The paper's Fig. 1 and Fig. 9c: Dreamer and TIA at 0.5x, 1x and 2x model width on Cheetah Run,
  without and with natural-video background. GPU work at the paper budget.
outputs: [fig1, fig9c]
budget: paper
seeds: [0, 1, 2, 3, 4]
budgets:
  smoke: {seeds: [0], episodes: 2}  # the structure in minutes: one seed per cell, 2 episodes per evaluation
  cpu: {seeds: [0, 1], episodes: 5, overrides: [model.width_scale=0.25]}  # the structure in a day: see configs/budget/cpu.yaml
grid:
  env: [dmc]
  env.task: [cheetah_run]
  env.background: [none, video]
  method: [dreamer, tia]
  model.width: [0.5, 1.0, 2.0]
evaluations:
  - {name: in_domain, episodes: 10}
