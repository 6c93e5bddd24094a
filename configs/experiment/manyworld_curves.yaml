description: >-
  The ManyWorld panels of the paper's Fig. 6: TIA, Dreamer and Dreamer-Inverse learning curves with
  1 and 2 distractors, at the paper's model size and schedule. Its Dreamer and TIA runs are those of
  the manyworld experiment (Table 4): the same configs, so they train once.
outputs: [fig6]
budget: paper
seeds: [0, 1, 2, 3, 4]
budgets:
  smoke: {seeds: [0], episodes: 2}  # the structure in minutes: one seed per cell, 2 episodes per evaluation
grid:
  method: [tia, dreamer, inverse]
  env.distractors: [1, 2]
evaluations:
  - {name: in_domain, episodes: 10}
