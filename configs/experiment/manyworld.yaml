description: >-
  The paper's Table 4 with Fig. 8 and Fig. 5 at the paper's model size
  and schedule (the paper does not state its ManyWorld budget; this is the DMC schedule, 1M env
  steps). mini_manyworld is its CPU miniature.
outputs: [table4, fig8, fig5, text_ttest]
budget: paper
seeds: [0, 1, 2, 3, 4]
budgets:
  smoke: {seeds: [0], episodes: 2}  # the structure in minutes: one seed per cell, 2 episodes per evaluation
cells:
  - {method: dreamer, env.distractors: 0}
  - {method: dreamer, env.distractors: 1}
  - {method: dreamer, env.distractors: 2}
  - {method: tia, env.distractors: 1}
  - {method: tia, env.distractors: 2}
evaluations:
  - {name: in_domain, episodes: 10}
  - {name: transfer, episodes: 10, env: {distractors: 3}}
references: [random, servo]
