description: >-
  The DMC panels of the paper's Fig. 6 (Cheetah Run, Walker Run, Hopper Stand with natural video):
  TIA, Dreamer and Dreamer-Inverse learning curves. (DBC and DeepMDP were external data in the paper
  and are not reproduced.) GPU work at the paper budget.
outputs: [fig6, fig8, fig5, text_ttest]
budget: paper
seeds: [0, 1, 2, 3, 4]
budgets:
  smoke: {seeds: [0], episodes: 2}  # the structure in minutes: one seed per cell, 2 episodes per evaluation
  cpu: {seeds: [0, 1], episodes: 5, overrides: [model.width_scale=0.25]}  # the structure in a day: see configs/budget/cpu.yaml
grid:
  env: [dmc]
  env.task: [cheetah_run, walker_run, hopper_stand]
  env.background: [video]
  method: [tia, dreamer, inverse]
evaluations:
  - {name: in_domain, episodes: 10}
