description: >-
  The paper's Table 4 and the ManyWorld panels of Figs. 6 (with Dreamer-Inverse), 8 and 5 on one
  2-core CPU: the miniature's settings at 25,000 env steps (its 22,500 stop where TIA takes off)
  with an imagination horizon of 30 and each of TIA's two models at Dreamer's size (2.3 times
  Dreamer's world model; the paper matches them), 5 seeds per cell, 10-episode training-time
  evaluations. 127 minutes on a 2-core AMD EPYC with AVX-512 (two jobs at a time).
outputs: [table4, fig6, fig8, fig5]
# The miniature's settings (one set for every method, chosen on seeds 100 and up; docs/manyworld_cpu.md
# has the runs behind each choice) at 25,000 env steps instead of its 22,500, and TIA's model size:
# at matched capacity its task model took off about 5,000 env steps after Dreamer and had not
# converged by 27,500 (docs/manyworld_cpu.md, "TIA's size for manyworld_cpu").
extends: mini_manyworld
seeds: [0, 1, 2, 3, 4]
overrides:
  # 15 in the paper and the miniature; on seeds 110-114 Dreamer-2's and TIA's mean curves moved 0.3-3.3 %
  # over the last fifth of 25,000-32,500 env steps at 30 (Dreamer-2 up to 7.2 % at 15), at 10-31 % more
  # time per update (docs/manyworld_cpu.md, "Horizon 30 on the trial seeds")
  - agent.horizon=30
budgets:  # its mini entry in place of the miniature's; budget=smoke as the miniature's
  mini:
    overrides:
      - budget.steps=25000       # 10,000 random prefill steps, then 15,000 collected ones (1,900 updates)
      - budget.eval_episodes=10  # training-time evaluations (Fig. 6's curves): less noise for the convergence check
# TIA has the paper's lambdas (Table 2, configs/lambdas.yaml: 600 / 2.0 with 1 distractor, 150 / 2.0
# with 2). Dreamer-Inverse joins Table 4 as two more columns, as it joins the paper's Fig. 6.
cells:
  - {method: dreamer, env.distractors: 0}
  - {method: dreamer, env.distractors: 1}
  - {method: dreamer, env.distractors: 2}
  - {method: tia, env.distractors: 1, model: manyworld_tia_dreamer_size}
  - {method: tia, env.distractors: 2, model: manyworld_tia_dreamer_size}
  - {method: inverse, env.distractors: 1}
  - {method: inverse, env.distractors: 2}
evaluations:
  - {name: in_domain, episodes: 10}
  - {name: transfer, episodes: 10, env: {distractors: 3}}
references: [random, servo]
