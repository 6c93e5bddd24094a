description: >-
  The paper's Table 4 and the ManyWorld panels of Figs. 6 (with Dreamer-Inverse), 8 and 5 on one
  2-core CPU: the miniature's settings at 27,500 env steps (its 22,500 stop where TIA takes off),
  5 seeds per cell, 10-episode training-time evaluations. 2.3 hours on a 2-core AMD EPYC
  (8,306 s with the evaluations; 261.2 CPU-job minutes of training, two jobs at a time).
outputs: [table4, fig6, fig8, fig5]
budget: mini
seeds: [0, 1, 2, 3, 4]
# One set of settings for every method, chosen on seeds 100 and up (docs/manyworld_cpu.md has the
# runs behind each choice); the miniature (mini_manyworld) has the same at 22,500 env steps.
overrides:
  - model.width=0.5            # world models of ~0.25M parameters instead of ~1M
  - agent.free_nats=0.1        # 3.0 in the paper; at 0.3 TIA's task KL sat at the floor until a late take-off, at 0.1 every trial seed took off by 20,000 env steps
  - agent.model_lr=1.0e-3      # 6e-4 in the paper: every method takes off 2,500-5,000 env steps earlier
  - agent.action_init_std=1.0  # 5.0 in the paper; 1.0 from the first miniature on (5.0 did no worse on trial seeds, docs/manyworld_cpu.md)
  - agent.imagine_starts=64    # imagine from 64 posterior states per update instead of all 512
budgets:  # at its own budget only, so that budget=smoke stays a smoke run
  smoke: {seeds: [0], episodes: 2}  # the structure in minutes: one seed per cell, 2 episodes per evaluation
  mini:
    overrides:
      - budget.steps=27500       # 10,000 random prefill steps, then 17,500 collected ones (2,150 updates)
      - budget.eval_episodes=10  # training-time evaluations (Fig. 6's curves): less noise for the convergence check
# TIA has the paper's lambdas (Table 2, configs/lambdas.yaml: 600 / 2.0 with 1 distractor, 150 / 2.0
# with 2). Dreamer-Inverse joins Table 4 as two more columns, as it joins the paper's Fig. 6.
cells:
  - {method: dreamer, env.distractors: 0}
  - {method: dreamer, env.distractors: 1}
  - {method: dreamer, env.distractors: 2}
  - {method: tia, env.distractors: 1}
  - {method: tia, env.distractors: 2}
  - {method: inverse, env.distractors: 1}
  - {method: inverse, env.distractors: 2}
evaluations:
  - {name: in_domain, episodes: 10}
  - {name: transfer, episodes: 10, env: {distractors: 3}}
references: [random, servo]
