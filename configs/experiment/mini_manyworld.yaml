description: >-
  CPU miniature of the paper's Table 4 (ManyWorld: Dreamer trained with 0/1/2 distractors, TIA with
  1/2, evaluated in-domain and with 3 distractors), with the ManyWorld panels of Fig. 6, Fig. 8 and
  the ManyWorld panel of Fig. 5, with each of TIA's two models at Dreamer's size as in manyworld_cpu.
  About 38 minutes on a 2-core AMD EPYC with AVX-512 (42 on one of another kind).
outputs: [table4, fig6, fig8, fig5]
budget: mini
seeds: [0, 1]
# What differs from the paper's settings so that ~1,650 updates (the paper: ~100,000) learn
# (docs/manyworld_cpu.md has the runs behind each choice):
overrides:
  - model.width=0.5            # world models of ~0.25M parameters instead of ~1M
  - agent.free_nats=0.1        # 3.0 in the paper; at 0.3 TIA's task KL sat at the floor until a late take-off, at 0.1 every trial seed took off by 20,000 env steps
  - agent.model_lr=1.0e-3      # 6e-4 in the paper: Dreamer and TIA take off 2,500-5,000 env steps earlier
  - agent.action_init_std=1.0  # 5.0 in the paper; 1.0 from the first miniature on (5.0 did no worse on trial seeds, docs/manyworld_cpu.md)
  - agent.imagine_starts=64    # imagine from 64 posterior states per update instead of all 512
budgets:  # at its own budget only, so that budget=smoke stays a smoke run
  smoke: {seeds: [0], episodes: 2}  # the structure in minutes: one seed per cell, 2 episodes per evaluation
  mini: {overrides: [budget.steps=22500]}  # 10,000 random prefill steps, then 12,500 collected ones
# TIA has the paper's lambdas (Table 2, configs/lambdas.yaml: 600 / 2.0 with 1 distractor, 150 / 2.0
# with 2) and each of its two models at Dreamer's size (2.3 times Dreamer's world model; the paper
# matches them): at matched capacity its task model took off about 5,000 env steps after Dreamer's,
# so that its curves still rose at 22,500 (docs/manyworld_cpu.md, "TIA's size for manyworld_cpu").
cells:
  - {method: dreamer, env.distractors: 0}
  - {method: dreamer, env.distractors: 1}
  - {method: dreamer, env.distractors: 2}
  - {method: tia, env.distractors: 1, model: manyworld_tia_dreamer_size}
  - {method: tia, env.distractors: 2, model: manyworld_tia_dreamer_size}
evaluations:
  - {name: in_domain, episodes: 10}
  - {name: transfer, episodes: 10, env: {distractors: 3}}
references: [random, servo]
