description: >-
  The paper's Table 3: Dreamer (no background, video, noise) and TIA (video, noise) on Hopper Stand,
  Walker Run and Cheetah Run, evaluated in-domain and on another video class. Without a video folder
  the backgrounds are the embedded offline set (embedded:train, transfer on embedded:transfer), not
  Kinetics; pass env.video_source=<driving_car folder> and edit the transfer env for the paper's.
  Its evaluations also measure the share of pixels the background replaces on the three domains
  the paper gives it for (random reference policy and trained runs). GPU work at the paper budget;
  budget=smoke checks the whole structure in minutes.
outputs: [table3, text_ttest, text_pixel_share]
budget: paper
seeds: [0, 1, 2, 3, 4]
budgets:
  smoke: {seeds: [0], episodes: 2}  # the structure in minutes: one seed per cell, 2 episodes per evaluation
  cpu: {seeds: [0, 1], episodes: 5, overrides: [model.width_scale=0.25]}  # the structure in a day: see configs/budget/cpu.yaml
grid:
  env: [dmc]
  env.task: [hopper_stand, walker_run, cheetah_run]
cells: []
# Each task crosses with these five training conditions (the table's columns).
conditions:
  - {method: dreamer, env.background: none}
  - {method: dreamer, env.background: video}
  - {method: tia, env.background: video}
  - {method: dreamer, env.background: noise}
  - {method: tia, env.background: noise}
evaluations:
  - {name: in_domain, episodes: 10}
  - {name: transfer, episodes: 10, env: {background: video, video_source: "embedded:transfer"}}
references: [random]
