description: >-
  The paper's Figs. 9a and 9b: Cheetah Run with 16, 64 and 737 background videos (TIA and Dreamer).
  Offline it draws them from embedded:train_crops (1,024 clips cut from the 8 embedded sources: more
  clips, not more independent footage); for the paper's setting give a folder of at least 737
  Kinetics driving_car videos: env.video_source=<folder> on the command line.
outputs: [fig9a, fig9b]
budget: paper
seeds: [0, 1, 2, 3, 4]
budgets:
  smoke: {seeds: [0], episodes: 2}  # the structure in minutes: one seed per cell, 2 episodes per evaluation
  cpu: {seeds: [0, 1], episodes: 5, overrides: [model.width_scale=0.25]}  # the structure in a day: see configs/budget/cpu.yaml
overrides:
  - env.video_source=embedded:train_crops
grid:
  env: [dmc]
  env.task: [cheetah_run]
  env.background: [video]
  # One video and start frame drawn per episode: the original's 1000-frame buffer would hold only
  # 3-4 clips whatever the count (reference section 4.5).
  env.video_mode: [episode]
  method: [dreamer, tia]
  env.num_videos: [16, 64, 737]
evaluations:
  - {name: in_domain, episodes: 10}
