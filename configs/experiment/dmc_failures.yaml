description: >-
  The paper's Fig. 12 (understanding failure cases): TIA on Walker Run with natural video, with
  Table 2's lambdas (success), with lambda_Os ten times larger (the distractor model takes over the
  reconstruction, failure type 1) and with lambda_Radv a hundred times smaller (the distractor model
  is free to take the reward-relevant features, section 4.5). GPU work at the paper budget.
outputs: [fig12]
budget: paper
seeds: [0]
budgets:
  cpu: {episodes: 5, overrides: [model.width_scale=0.25]}  # the structure in a day: see configs/budget/cpu.yaml
grid:
  env: [dmc]
  env.task: [walker_run]
  env.background: [video]
  method: [tia]
conditions:
  - {}
  - {method.lambda_os: 2.5}
  - {method.lambda_radv: 200.0}
evaluations:
  - {name: in_domain, episodes: 10}
