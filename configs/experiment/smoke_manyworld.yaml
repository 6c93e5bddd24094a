description: "A seconds-long miniature of Table 4's structure for tests and first checks (smoke budget)."
outputs: [table4, fig6, fig8, fig5]
budget: smoke
seeds: [0]
overrides: ["model.width=0.25", "agent.eval_samples=8"]
cells:
  - {method: dreamer, env.distractors: 0}
  - {method: tia, env.distractors: 1}
evaluations:
  - {name: in_domain, episodes: 2}
  - {name: transfer, episodes: 2, env: {distractors: 3}}
references: [random, servo]
