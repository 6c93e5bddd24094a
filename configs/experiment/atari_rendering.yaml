description: >-
  The paper's Fig. 4: Robotank's raw frames against the reconstructions of TIA's task and distractor
  models. Its run is atari's Robotank TIA run (the same config, so it trains once for both).
outputs: [fig4]
budget: paper
seeds: [0]
budgets:
  smoke: {seeds: [0], episodes: 1, overrides: [model.width=0.25]}
  cpu: {seeds: [0], episodes: 5, overrides: [model.width=0.25, agent.imagine_starts=64]}
cells:
  - {method: tia_v2, env: atari, env.game: robotank}
evaluations:
  - {name: in_domain, episodes: 10}
