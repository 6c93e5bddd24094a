description: >-
  The paper's Fig. 7: TIA on DreamerV2 against DreamerV2 on the Atari games its text names (Demon
  Attack, Robotank, Yars Revenge; the list is the grid below), at budget=paper on Atari: 100M frames
  as the paper states (the original config runs 3e7). The paper does not state its seeds; we run 3.
  GPU work. budget=cpu is its CPU miniature (two seeds, width 0.25, 40,000 frames: minutes per
  run, 2,500 times fewer frames than the paper); budget=smoke checks the whole structure in
  minutes (one seed, width 0.25).
outputs: [fig7]
budget: paper
seeds: [0, 1, 2]
budgets:
  smoke: {seeds: [0], episodes: 1, overrides: [model.width=0.25]}
  cpu: {seeds: [0, 1], episodes: 5, overrides: [model.width=0.25, agent.imagine_starts=64]}
grid:
  env: [atari]
  env.game: [demon_attack, robotank, yars_revenge]
cells: []
conditions:
  - {method: dreamerv2}
  - {method: tia_v2}
evaluations:
  - {name: in_domain, episodes: 10}
references: [random]
